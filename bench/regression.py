"""Regression set: seeded ``netsim run`` command lines whose JSON must not change.

Each case is a small ``netsim run`` command line (a few seconds at most) run in-process
through the CLI, as a user would type it, with ``--json --no-record --quiet``. Together
they cover every protocol, every medium access (none, ALOHA, slotted ALOHA, CSMA), the
moving swarm (range links that follow the UAVs, fresh and stale gains), kills in the
decision and in flight (restrike waves, and none with ``--no-restrike``), cut links and
jammers, a partitioned swarm (swarmB), loss (independent and in bursts), the reception
model and ``--export``. Each case's document is stored in ``bench/regression/<name>.json``;
a code change that should not change behaviour (a move, a split) must leave every one
the same.

What is stored is the ``netsim run --json`` document with its wall-clock fields removed
(:data:`WALL_CLOCK_KEYS`). The document holds none today (``RunResult.to_json`` keeps
wall time out of it, so that the same config gives the same document; the run's wall
time is ``RunResult.wall_s`` and the summary's ``wall time:`` line, neither in it), so
nothing is removed unless one is added. An export case adds ``export``: each exported
file, its text by lines when small, else its line count and SHA-256, with the temporary
export directory's path replaced by ``EXPORT``.

Run: ``python bench/regression.py --check`` (one line per case: ``same``, or ``differs``
and the first differing JSON path; exit status 1 on any difference), ``--update`` (store
today's documents, after a deliberate behaviour change), ``--only NAME`` (repeatable).
The whole set takes about a minute on one core. ``tests/test_regression.py`` runs its
cheapest cases in CI.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import io
import json
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

from netsim.cli import main as netsim_main

STORE = Path(__file__).resolve().parent / "regression"
"""Where the stored documents live, one ``<name>.json`` per case."""

WALL_CLOCK_KEYS: frozenset[str] = frozenset()
"""Keys of the run document (at any depth) that hold a wall-clock time, removed before
comparing. Empty: ``netsim run --json`` holds no wall time (module docstring)."""

INLINE_EXPORT_BYTES = 4096
"""An exported file up to this size is stored by lines; a larger one by digest."""

CASES: dict[str, str] = {
    # Every protocol on the paper's swarm (20 UAVs, range links that follow the UAVs).
    "paper-dcsdm": "--scenario paper",
    "paper-dcsdm-vector": "--scenario paper --protocol dcsdm-vector",
    "paper-cbaa": "--scenario paper --protocol cbaa",
    "paper-static-stale": "--scenario paper --static-topology --stale-information",
    "paper-backbone": "--scenario paper --relay backbone --seed 2",
    "paper-moving-knn": "--scenario paper --topology knn:3 --latency const:0.1 --seed 3",
    # The small swarms, connected (A) and partitioned (B).
    "swarmA-dcsdm": "--scenario swarmA",
    "swarmA-cbaa": "--scenario swarmA --protocol cbaa --seed 1",
    "swarmB-dcsdm": "--scenario swarmB",
    "swarmB-dcsdm-vector": "--scenario swarmB --protocol dcsdm-vector",
    "swarmB-cbaa": "--scenario swarmB --protocol cbaa",
    # Loss, latency models and per-hop processing.
    "swarmA-loss": "--scenario swarmA --loss 0.3 --seed 4",
    "swarmA-burst": "--scenario swarmA --loss 0.05 --burst ge:0.1:0.3:0.8 --seed 5",
    "swarmA-latency": "--scenario swarmA --latency exp:0.01 --latency-per-link "
    "--processing 0.001 --seed 6",
    "swarmA-cbaa-loss": "--scenario swarmA --protocol cbaa --loss 0.2 --seed 7",
    # Every medium access, the paced and the flood transport, the reception model.
    "swarmA-aloha": "--scenario swarmA --mac aloha --bitrate 1e6 --seed 1",
    "swarmA-slotted-aloha": "--scenario swarmA --mac slotted-aloha --bitrate 250e3 --seed 2",
    "swarmA-csma": "--scenario swarmA --mac csma --bitrate 1e6 --seed 3",
    "swarmA-csma-flood": "--scenario swarmA --mac csma --bitrate 1e6 --transport flood",
    "swarmA-cbaa-csma": "--scenario swarmA --protocol cbaa --mac csma --bitrate 250e3",
    "paper-csma-logdistance": "--scenario paper --mac csma --bitrate 1e6 --reception "
    "logdistance --fading rayleigh --sensing-range 400 --topology radio --seed 8",
    "swarmA-mtu-bianchi": "--scenario swarmA --mac csma --bitrate 250e3 --mtu 252 "
    "--cw-counting bianchi --capture none --seed 9",
    # Kills: in the decision, in flight (a restrike wave), in flight without restrikes.
    "swarmA-kill-decision": "--scenario swarmA --kill 3@0.01",
    "paper-kill-flight": "--scenario paper --kill 3@4",
    "paper-kill-no-restrike": "--scenario paper --kill 3@4 --no-restrike",
    "swarmA-kills-restrike-cbaa": "--scenario swarmA --protocol cbaa --kill 2@3 --kill 5@0.02 "
    "--restrike-detection 1.0",
    # Cut links and a jammer, a time bound.
    "paper-cut-jam": "--scenario paper --cut 5-6@0:2 --cut 10-11@0.1 --jam 50,0,30@0:1",
    "swarmA-time-bound": "--scenario swarmA --loss 0.9 --until 0.5 --seed 3",
    "random-20x10": "--scenario random:20x10:1 --seed 1",
    # --export: the files a user re-runs from.
    "swarmA-export": "--scenario swarmA --kill 2@3 --export {export}",
}
"""Case name -> ``netsim run`` options (``{export}``: a temporary export directory)."""

CHEAP_CASES = ("swarmA-dcsdm", "swarmB-cbaa", "swarmA-export")
"""The cases ``tests/test_regression.py`` runs in CI."""


def run_case(name: str) -> dict[str, Any]:
    """The stored form of case ``name``: its JSON document, wall-clock fields removed.

    Parameters
    ----------
    name : a key of :data:`CASES`.

    Returns
    -------
    The document as JSON would read it back (so floats compare as they are stored).

    Raises
    ------
    RuntimeError : when ``netsim run`` exits with a status other than 0.
    """
    with tempfile.TemporaryDirectory() as tmp:
        export = Path(tmp) / "export"
        options = CASES[name].format(export=export)
        argv = ["run", *shlex.split(options), "--json", "--no-record", "--quiet"]
        out, err = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = netsim_main(argv)
        if status != 0:
            raise RuntimeError(f"{name}: netsim run exited {status}: {err.getvalue().strip()}")
        document = strip_wall_clock(json.loads(out.getvalue().replace(str(export), "EXPORT")))
        if export.is_dir():
            document["export"] = {
                path.name: exported_file(path.read_text().replace(str(export), "EXPORT"))
                for path in sorted(export.iterdir())
            }
    return json.loads(json.dumps(document))


def exported_file(text: str) -> Any:
    """An exported file's stored form: its lines when small, else their count and digest."""
    if len(text.encode()) <= INLINE_EXPORT_BYTES:
        return text.splitlines()
    return {"lines": text.count("\n"), "sha256": hashlib.sha256(text.encode()).hexdigest()}


def strip_wall_clock(value: Any) -> Any:
    """``value`` without the keys of :data:`WALL_CLOCK_KEYS`, at any depth."""
    if isinstance(value, dict):
        return {k: strip_wall_clock(v) for k, v in value.items() if k not in WALL_CLOCK_KEYS}
    if isinstance(value, list):
        return [strip_wall_clock(v) for v in value]
    return value


def first_difference(stored: Any, today: Any, path: str = "$") -> str | None:
    """The JSON path of the first place where ``today`` differs from ``stored``, or None.

    Keys are walked in the stored document's order, then keys only ``today`` has;
    ``$.messages.transmissions``, ``$.outcome.waves[0]`` name a place.
    """
    if isinstance(stored, dict) and isinstance(today, dict):
        for key in [*stored, *(k for k in today if k not in stored)]:
            if key not in stored or key not in today:
                return f"{path}.{key}"
            found = first_difference(stored[key], today[key], f"{path}.{key}")
            if found:
                return found
        return None
    if isinstance(stored, list) and isinstance(today, list):
        for i, (a, b) in enumerate(zip(stored, today, strict=False)):
            found = first_difference(a, b, f"{path}[{i}]")
            if found:
                return found
        return None if len(stored) == len(today) else f"{path}[{min(len(stored), len(today))}]"
    same = stored == today and type(stored) is type(today)
    return None if same else path


def stored_path(name: str) -> Path:
    """Where case ``name``'s document is stored."""
    return STORE / f"{name}.json"


def check_case(name: str) -> str | None:
    """Run case ``name`` and compare it with its stored document.

    Returns
    -------
    None when they are the same; else the first differing JSON path (``$`` when nothing
    is stored yet).
    """
    path = stored_path(name)
    if not path.exists():
        return "$ (nothing stored)"
    return first_difference(json.loads(path.read_text()), run_case(name))


def update_case(name: str) -> None:
    """Run case ``name`` and store its document."""
    STORE.mkdir(exist_ok=True)
    stored_path(name).write_text(json.dumps(run_case(name), indent=1) + "\n")


def main(argv: list[str] | None = None) -> int:
    """Check (default) or update the stored documents; returns the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    what = parser.add_mutually_exclusive_group()
    what.add_argument("--check", action="store_true", help="compare with the store (default)")
    what.add_argument("--update", action="store_true", help="rewrite the store")
    parser.add_argument("--only", action="append", choices=sorted(CASES), help="one case")
    args = parser.parse_args(argv)
    names = args.only or list(CASES)
    differing = 0
    for name in names:
        if args.update:
            update_case(name)
            print(f"{name}: stored")
            continue
        found = check_case(name)
        differing += found is not None
        print(f"{name}: same" if found is None else f"{name}: differs at {found}", flush=True)
    if not args.update:
        print(f"{len(names) - differing} of {len(names)} the same")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
