"""The slow corners of issue 26, each against the same world without its faults.

Each corner is a ``netsim run`` command line a user hit that was far slower than its
size suggests. Both it and its twin (the same scenario, protocol and channel, without the
kills, cuts or loss) run to the same simulated-time bound ``--until``, so the wall-time
ratio says what the faults cost per simulated second. What each corner spends its time
on, and what avoids it, is ``docs/slow-corners.md``.

Prints per corner: simulated end, whether it converged, transmissions, wall time (best of
``--repeat``, decision and flight, as ``netsim run --no-record`` does them) and the ratio.

Run: ``python bench/bench_corners.py [--repeat 1] [--scale 1.0]`` (``--scale`` multiplies
every bound; 1.0 costs about two minutes on one core).
"""

from __future__ import annotations

import argparse
import shlex
import time

from netsim.cli import build_parser
from netsim.commands.run import config_from_args
from netsim.runner import RunConfig, run

CBAA = (
    "--scenario constrained:76x6:290384 --protocol cbaa --topology complete "
    "--latency const:0.1638670199927018 --reception logdistance --fading none "
    "--sinr-threshold 0"
)
DCSDM_LOSSY = (
    "--scenario random:61x24:105382 --latency uniform:0.0237:0.127 --latency-per-link "
    "--seed 966242650"
)
CSMA = (
    "--scenario random:50x19:796351 --latency const:1.0 --bitrate 11000000 --mac csma "
    "--round-timeout 5"
)
CORNERS: tuple[tuple[str, str, str, float], ...] = (
    (
        "cbaa, 76 UAVs, complete graph",
        CBAA,
        "--kill 7@0.2324 --kill 48@19.39 --kill 74@0.04471 --kill 40@19.46 "
        "--cut 51-26@0.9402 --cut 41-74@0 --cut 73-49@0.6898:4.681",
        2.0,
    ),
    (
        "dcsdm, 61 UAVs, 81 % loss",
        DCSDM_LOSSY,
        "--loss 0.81 --kill 5@2.372 --kill 40@0 --kill 13@0 --kill 28@0.2042 --cut 43-57@0.3681",
        40.0,
    ),
    ("dcsdm, 50 UAVs, csma, 1 s latency", CSMA, "--cut 10-9@0 --cut 15-29@0.7667", 20.0),
)
"""(label, the world, its faults, the simulated-time bound of both runs, s)."""


def config_of(command: str, until_s: float) -> RunConfig:
    """The :class:`RunConfig` ``netsim run COMMAND --until UNTIL_S`` would run."""
    argv = ["run", *shlex.split(command), "--until", repr(until_s), "--no-record"]
    return config_from_args(build_parser(argv).parse_args(argv))


def timed(config: RunConfig, repeat: int) -> tuple[float, dict]:
    """Best wall time of ``repeat`` runs of ``config``, and the last run's JSON document."""
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        result = run(config)
        best = min(best, time.perf_counter() - start)
    return best, result.to_json()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--repeat", type=int, default=1, help="best of N (default 1)")
    parser.add_argument("--scale", type=float, default=1.0, help="multiplies every --until")
    args = parser.parse_args()
    print(f"{'corner':36} {'run':9} {'until':>6} {'end':>7} conv {'frames':>7} {'wall':>8}")
    for label, world, faults, until_s in CORNERS:
        walls = {}
        for side, command in (("faults", f"{world} {faults}"), ("no faults", world)):
            wall_s, doc = timed(config_of(command, until_s * args.scale), args.repeat)
            walls[side] = wall_s
            print(
                f"{label:36} {side:9} {until_s * args.scale:6g} {doc['end_time_s']:7.2f} "
                f"{'yes ' if doc['converged'] else 'no  '} "
                f"{doc['messages']['transmissions']:7d} {wall_s:7.2f}s"
            )
        print(f"{'':36} ratio {walls['faults'] / walls['no faults']:.2f}x")


if __name__ == "__main__":
    main()
