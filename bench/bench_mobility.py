"""The price of a moving swarm: wall time with mobility on against the static run.

Mobility on (the default) moves range-topology links on a 10 ms grid, flies complete teams
for their positions in the graph, and computes fresh gains whenever a UAV publishes;
the static run (``--static-topology --stale-information``) does none of it. Both run
the same world to the same kind of end (decide, then fly the mission), one after the
other in this process, best of ``--repeat``; the ratio is what to compare run to run.

Goals (the mobility issue): paper decide + fly within 1.5x of the static run, and
random:200x20 within 2x.

Run: ``python bench/bench_mobility.py [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import time

from netsim.runner import RunConfig, run

STATIC = {"static_topology": True, "stale_information": True}
CASES = (("paper", 1.5), ("random:200x20", 2.0))


def best_of(config: RunConfig, repeat: int) -> tuple[float, object]:
    """Best wall time (s) of ``repeat`` runs of ``config``, and the last result."""
    best, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run(config)
        best = min(best, time.perf_counter() - start)
    return best, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(f"{'world':<16} {'moving s':>9} {'static s':>9} {'ratio':>6} {'goal':>5}  links  events")
    for scenario, goal in CASES:
        repeat = args.repeat if scenario == "paper" else max(1, args.repeat // 2)
        moving, mine = best_of(RunConfig(scenario=scenario), repeat)
        still, theirs = best_of(RunConfig(scenario=scenario, **STATIC), repeat)
        print(
            f"{scenario:<16} {moving:>9.2f} {still:>9.2f} {moving / still:>6.2f} {goal:>5.1f}"
            f"  {len(mine.sim.link_changes):>5}  {mine.sim.simpy_events} / "
            f"{theirs.sim.simpy_events}"
        )


if __name__ == "__main__":
    main()
