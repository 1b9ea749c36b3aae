"""The README's Quickstart: its command prints what the README says it prints.

The README shows an excerpt of ``netsim run --topology swarmA``; this test runs that
command (without the recording, which prints only its path) and finds every line of the
excerpt in the output, in order, so that the README cannot go stale.
"""

from __future__ import annotations

import re
from pathlib import Path

from netsim.cli import main
from scenarios.builtin import get_scenario

README = Path(__file__).resolve().parents[1] / "README.md"
COMMAND = "netsim run --topology swarmA"


def quickstart_excerpt() -> list[str]:
    """The lines of the first ``text`` block of the README's Quickstart section."""
    section = README.read_text(encoding="utf-8").split("## Quickstart", 1)[1].split("\n## ", 1)[0]
    assert COMMAND in section
    blocks = re.findall(r"```text\n(.*?)```", section, flags=re.DOTALL)
    assert blocks, "the Quickstart shows no output"
    return blocks[0].splitlines()


def matches(shown: str, printed: str) -> bool:
    """A shown line is a printed line; one ending in ``...`` only has to begin it."""
    return printed.startswith(shown[:-3]) if shown.endswith("...") else printed == shown


def test_the_quickstart_run_prints_the_lines_the_readme_shows(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main([*COMMAND.split()[1:], "--no-record"]) == 0
    printed = capsys.readouterr().out.splitlines()
    shown = [line for line in quickstart_excerpt() if line != "..."]
    assert len(shown) >= 10
    rest = iter(printed)  # in order: each shown line is found after the one before
    for line in shown:
        assert any(matches(line, candidate) for candidate in rest), line


def test_swarm_a_asks_for_more_uavs_than_it_has_and_leaves_its_b_targets():
    # The README's explanation: 8 UAVs asked for, 6 there, the B targets (value 100) unstruck.
    scenario = get_scenario("swarmA")
    assert (scenario.n_uavs, sum(t.required for t in scenario.targets)) == (6, 8)
    unstruck = [line.split()[0] for line in quickstart_excerpt() if line.endswith(": -")]
    assert unstruck == ["T3", "T5"]
    by_id = {f"T{t.id}": t for t in scenario.targets}
    assert {(by_id[t].kind, by_id[t].value) for t in unstruck} == {("B", 100.0)}
