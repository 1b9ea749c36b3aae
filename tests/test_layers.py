"""netsim's imports flow one way: no circle, no import back up a layer, and protocol/ and
scenarios/ import no netsim (the check is bench/layers.py)."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import layers


def test_netsim_has_no_circle_and_no_upward_import() -> None:
    graph = layers.import_graph()
    assert "netsim.runner" in graph and "netsim.radio.channel" in graph
    assert layers.violations(graph) == []


def test_the_layers_run_from_the_radio_up_to_the_command_line() -> None:
    order = [layers.layer_of(m) for m in ("netsim.errors", "netsim.radio.mac", "netsim.runner")]
    assert order == sorted(order) and len(set(order)) == 3
    assert layers.layer_of("netsim.commands.run") > layers.layer_of("netsim.recording")


def _tree(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_an_upward_import_a_lazy_circle_and_an_impure_protocol_are_each_caught(
    tmp_path: Path,
) -> None:
    _tree(
        tmp_path,
        {
            "netsim/__init__.py": "",
            "netsim/radio/__init__.py": "",
            "netsim/radio/channel.py": "from netsim.runner import RunConfig\n",
            "netsim/swarm/__init__.py": "",
            "netsim/swarm/mission.py": (
                "from typing import TYPE_CHECKING\n"
                "if TYPE_CHECKING:\n    from netsim.swarm.verdict import Decision\n"
            ),
            "netsim/swarm/verdict.py": "def f():\n    from netsim.swarm import mission\n",
            "netsim/runner.py": "import netsim.radio.channel\n",
            "protocol/__init__.py": "",
            "protocol/agent.py": "from netsim.errors import UserError\n",
            "scenarios/__init__.py": "",
        },
    )
    found = layers.violations(layers.import_graph(tmp_path), tmp_path)
    assert "upward import: netsim.radio.channel (radio) imports netsim.runner (run)" in found
    circles = [f for f in found if f.startswith("circle:")]
    assert len(circles) == 2  # channel <-> runner, mission <-> verdict
    assert any("netsim.swarm.mission" in c and "netsim.swarm.verdict" in c for c in circles)
    assert "protocol.agent imports netsim.errors: protocol/ must not import netsim" in found
    assert len(found) == 4
