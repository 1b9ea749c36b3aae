"""What each reading of DCSDM's open points changes, on the compare worlds (docs/readings.md).

For every world (``paper``, ``swarmA``, ``swarmB``, and ``WORLD:NUxNT:k`` for the three
families of ``netsim compare``, its three sizes and ``k = 0 .. --trials - 1``) and every
reading of :data:`READINGS`, the reference solver decides (``protocol.dcsdm``: the
decision the agents reach on a perfect channel, tested equal in tests/test_dcsdm.py),
and the decision is scored as ``netsim compare`` scores it (``analysis.compare.score``).

Prints, per reading and world family: the worlds whose decision differs from today's
reading, mean G/G*, the worlds on which every target is struck, Eq. 7 breaches, and the
reference's mean rounds, epochs, records and record bytes (what must cross the network
at the least; ``netsim compare --methods dcsdm,dcsdm:READING,...`` gives the simulated
frames); mean G/G* per reading, family and size. Then the paired Wilcoxon tests of
today's reading against each other one (``analysis.compare.paired_tests``: per family
and size, Holm-adjusted), and the paper's Table 3 scored beside every reading's
decision on ``paper``.

Run: ``python bench/bench_readings.py [--trials 20]`` (20: 183 worlds, about a minute on
one core, the MILP optimum of every world included).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

import numpy as np

from analysis.compare import (
    SIZES,
    WORLDS,
    format_tests,
    paired_tests,
    paper_table3,
    score,
)
from analysis.objective import violations
from analysis.optimum import optimal_assignment
from netsim.flight.engagement import compute_engagement
from protocol.dcsdm import DEFAULT_READING, Reading, Rules, solve_reference
from scenarios.builtin import get_scenario

READINGS = (
    DEFAULT_READING,
    "invite-eligible",
    "single-pass",
    "resign",
    "no-tiers",
    "set-aside-most-missing",
    "invite-eligible+single-pass",
)
"""Today's reading, each other choice alone, and the issue's literal pair (docs/readings.md)."""

NAMED = ("paper", "swarmA", "swarmB")


def worlds(trials: int) -> list[tuple[str, str, int, str]]:
    """(family, size, trial, scenario name) of every world measured."""
    named = [("named", name, 0, name) for name in NAMED]
    drawn = [(w, s, k, f"{w}:{s}:{k}") for w in WORLDS for s in SIZES for k in range(trials)]
    return named + drawn


def measure(trials: int) -> list[dict[str, Any]]:
    """One row per (world, reading): the decision, its scores and its cost in rounds."""
    rows = []
    for family, size, trial, name in worlds(trials):
        problem = compute_engagement(get_scenario(name)).problem
        optimum = optimal_assignment(problem)
        today = None
        for reading in READINGS:
            result = solve_reference(problem, Rules(reading=Reading.parse(reading)))
            if reading == DEFAULT_READING:
                today = result.assignment
            scored = score(problem, result.assignment, optimum)
            records = [r for round_ in result.records for r in round_]
            rows.append(
                {
                    "world": family,
                    "size": size,
                    "trial": trial,
                    "method": "dcsdm" if reading == DEFAULT_READING else f"dcsdm:{reading}",
                    "reading": reading,
                    "G": scored.G,
                    "eq18": scored.eq18,
                    "ratio": scored.G / optimum.G if optimum.G > 0 else float("nan"),
                    "all_struck": scored.struck_share == 1.0,
                    "eq7_breaches": len(violations(problem, result.assignment))
                    - len(violations(problem, result.assignment, priority=False)),
                    "differs": result.assignment != today,
                    "rounds": result.rounds,
                    "epochs": result.epochs,
                    "records": len(records),
                    "record_bytes": sum(r.size_bytes for r in records),
                }
            )
    return rows


def format_readings(rows: Sequence[dict[str, Any]]) -> str:
    """The per-reading, per-family table (module docstring)."""
    header = (
        f"{'reading':<30}{'worlds':<12}{'n':>4}{'differ':>8}{'G/G*':>8}{'all struck':>11}"
        f"{'Eq.7 br':>8}{'rounds':>8}{'epochs':>7}{'records':>8}{'rec kB':>8}"
    )
    lines = [header, "-" * len(header)]
    families = ("named", *WORLDS, "all")
    for reading in READINGS:
        for family in families:
            own = [r for r in rows if r["reading"] == reading and family in ("all", r["world"])]
            n = len(own)

            def mean(key: str, own: list[dict[str, Any]] = own) -> float:
                return float(np.mean([r[key] for r in own]))

            lines.append(
                f"{reading:<30}{family:<12}{n:>4}{sum(r['differs'] for r in own):>8}"
                f"{mean('ratio'):>8.4f}{sum(r['all_struck'] for r in own):>11}"
                f"{sum(r['eq7_breaches'] for r in own):>8}{mean('rounds'):>8.1f}"
                f"{mean('epochs'):>7.2f}{mean('records'):>8.1f}{mean('record_bytes') / 1e3:>8.2f}"
            )
    return "\n".join(lines)


def format_ratios(rows: Sequence[dict[str, Any]]) -> str:
    """Mean G/G* per reading (rows) and drawn world family and size (columns)."""
    cells = [(w, s) for w in WORLDS for s in SIZES]
    lines = [f"{'reading':<30}" + "".join(f"{w[:6] + ' ' + s:>15}" for w, s in cells)]
    for reading in READINGS:
        means = [
            np.mean(
                [
                    r["ratio"]
                    for r in rows
                    if (r["reading"], r["world"], r["size"]) == (reading, w, s)
                ]
            )
            for w, s in cells
        ]
        lines.append(f"{reading:<30}" + "".join(f"{m:>15.4f}" for m in means))
    return "\n".join(lines)


def format_table3() -> str:
    """The paper's Table 3 beside the optimum and every reading's decision on ``paper``."""
    problem = compute_engagement(get_scenario("paper")).problem
    optimum = optimal_assignment(problem)
    decisions = {"paper Table 3": paper_table3(problem), "optimum (MILP)": optimum.assignment}
    for reading in READINGS:
        rules = Rules(reading=Reading.parse(reading))
        decisions[f"dcsdm:{reading}"] = solve_reference(problem, rules).assignment
    lines = [f"{'decision':<36}{'G':>9}{'G/G*':>8}{'Eq. 18':>9}  checker"]
    for label, assignment in decisions.items():
        scored = score(problem, assignment, optimum)
        broken = "; ".join(violations(problem, assignment)) or "no violation"
        lines.append(
            f"{label:<36}{scored.G:>9.2f}{scored.G / optimum.G:>8.4f}{scored.eq18:>9.2f}  {broken}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--trials", type=int, default=20, help="trials per family and size")
    args = parser.parse_args()
    rows = measure(args.trials)
    drawn = [r for r in rows if r["world"] != "named"]
    print(format_readings(rows))
    print()
    print(format_ratios(drawn))
    print()
    print(format_tests(paired_tests(drawn)))
    print()
    print(format_table3())


if __name__ == "__main__":
    main()
