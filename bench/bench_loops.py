"""The run's two event loops: what the decisions cost, and what the mission's own loop costs.

A run has one loop per decision (``netsim.swarm.simulation.simulate``: the first, and one
per restrike wave) and one mission environment for the UAVs' lives
(``netsim.swarm.mission``). This bench measures, per case, the SimPy events and wall time
of each: the decisions (every call of ``netsim.runner.wiring.decide``), the mission's
environment (its ``run``, which calls the waves' decisions, less their time), and the
whole run. The numbers back the choice written in ``netsim.swarm.simulation``'s docstring
("One loop per decision").

Run: ``python bench/bench_loops.py [--repeat 3]`` (best of ``--repeat`` wall times; event
counts are exact and seed-determined). About half a minute.
"""

from __future__ import annotations

import argparse
import shlex
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import simpy

from netsim.cli import build_parser
from netsim.commands.run import config_from_args
from netsim.runner import RunConfig, run, wiring
from netsim.swarm import mission

CASES = (
    ("paper, a striker lost in flight (one wave)", "--scenario paper --kill 3@4"),
    ("paper, two lost (two waves)", "--scenario paper --kill 3@4 --kill 12@6"),
    ("swarmA, cbaa, two kills", "--scenario swarmA --protocol cbaa --kill 2@3 --kill 5@0.02"),
    ("paper, no loss in flight", "--scenario paper"),
)
"""(label, ``netsim run`` options)."""


@dataclass
class Tally:
    """What one run spent, in events and seconds, per loop."""

    decisions: int = 0
    decision_events: int = 0
    decision_s: float = 0.0
    mission_events: int = 0
    mission_s: float = 0.0
    total_s: float = 0.0


class _CountingEnvironment(simpy.Environment):
    """The mission's environment, counting the events it processes."""

    tally: Tally

    def step(self) -> None:
        self.tally.mission_events += 1
        super().step()

    def run(self, until: object = None) -> object:
        start = time.perf_counter()
        decided_s = self.tally.decision_s
        try:
            return super().run(until)
        finally:
            # The waves decide inside the mission's run: their time is the decisions'.
            self.tally.mission_s += time.perf_counter() - start
            self.tally.mission_s -= self.tally.decision_s - decided_s


@contextmanager
def measured(tally: Tally) -> Iterator[None]:
    """Count and time every decision and the mission's loop while the block runs."""
    decide = wiring.decide

    def timed_decide(*args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        decision = decide(*args, **kwargs)
        tally.decision_s += time.perf_counter() - start
        tally.decisions += 1
        tally.decision_events += decision.sim.simpy_events
        return decision

    init = mission.Mission.__init__

    def counting_init(self: mission.Mission, *args: object, **kwargs: object) -> None:
        init(self, *args, **kwargs)
        self.env = _CountingEnvironment()  # nothing is scheduled on it yet
        self.env.tally = tally

    wiring.decide, mission.Mission.__init__ = timed_decide, counting_init
    try:
        yield
    finally:
        wiring.decide, mission.Mission.__init__ = decide, init


def config_of(options: str) -> RunConfig:
    """The :class:`RunConfig` of ``netsim run OPTIONS --no-record``."""
    argv = ["run", *shlex.split(options), "--no-record", "--quiet"]
    return config_from_args(build_parser(argv).parse_args(argv))


def measure(config: RunConfig, repeat: int) -> Tally:
    """The best of ``repeat`` runs of ``config`` (events are the same in each)."""
    best: Tally | None = None
    for _ in range(repeat):
        tally = Tally()
        with measured(tally):
            start = time.perf_counter()
            run(config)
            tally.total_s = time.perf_counter() - start
        if best is None or tally.total_s < best.total_s:
            best = tally
    assert best is not None
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(
        f"{'case':44} {'decisions':>9} {'events':>7} {'dec s':>6} "
        f"{'mission ev':>10} {'mission s':>9} {'run s':>6}"
    )
    for label, options in CASES:
        t = measure(config_of(options), args.repeat)
        print(
            f"{label:44} {t.decisions:9d} {t.decision_events:7d} {t.decision_s:6.3f} "
            f"{t.mission_events:10d} {t.mission_s:9.4f} {t.total_s:6.3f}"
        )


if __name__ == "__main__":
    main()
