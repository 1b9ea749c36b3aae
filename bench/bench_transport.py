"""DCSDM and CBAA on a shared radio: the table of the transport's first goal.

Each row is one world and one medium, run for both protocols in the same process, in
the world of t = 0 (links and gains as at the start: ``bench_run.STILL``), where the
reference decision is defined. It prints, per protocol, how the run ended, whether it
reached its reference decision, the decision time, frames, collisions and receptions,
then DCSDM's ratios to CBAA (frames, collisions, decision time). Every count is exact and
determined by the seed; the wall time is the process's and varies with the machine.

The rows (``--rows all``, the default): ``paper`` under ALOHA, slotted ALOHA and CSMA at
1 Mbit/s; ``random:100x20`` and ``random:50x15`` under CSMA at 1 Mbit/s and 250 kbit/s.
``--transport flood`` runs them as the agents sent before jitter and pacing (the
``paced`` default, ``protocol.pacing``), for the before-and-after.

Run: ``python bench/bench_transport.py [--transport paced|flood] [--relay all|backbone]
[--rows paper|random|all] [--workers 2] [--csv FILE]``.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from netsim.runner import RunConfig, run

STILL = {"static_topology": True, "stale_information": True}
UNTIL_S = 120.0
"""Simulated-time bound of every run, seconds (a run that reaches it says so)."""


@dataclass(frozen=True)
class Row:
    """One world on one medium."""

    scenario: str
    mac: str
    bitrate_bps: float

    @property
    def label(self) -> str:
        return f"{self.scenario} {self.mac} {self.bitrate_bps / 1e3:g} kbit/s"


PAPER_ROWS = tuple(Row("paper", mac, 1e6) for mac in ("aloha", "slotted-aloha", "csma"))
RANDOM_ROWS = tuple(
    Row(world, "csma", rate) for world in ("random:100x20", "random:50x15") for rate in (1e6, 250e3)
)


def measure(row: Row, protocol: str, transport: str, relay: str) -> dict[str, object]:
    """Run ``protocol`` on ``row`` and return the table's columns for it."""
    start = time.perf_counter()
    result = run(
        RunConfig(
            scenario=row.scenario,
            protocol=protocol,
            mac=row.mac,
            bitrate_bps=row.bitrate_bps,
            transport=transport,
            relay=relay if protocol != "cbaa" else "all",
            until_s=UNTIL_S,
            fly=False,
            **STILL,
        )
    )
    c = result.sim.counters
    return {
        "row": row.label,
        "protocol": protocol,
        "transport": transport,
        "relay": relay if protocol != "cbaa" else "all",
        "end": result.verdict.end_reason.value,
        "reference": result.assignment == result.reference,
        "decision_s": result.sim.decision_time_s,
        "frames": c.transmissions,
        "collisions": c.collisions,
        "receptions": c.receptions,
        "bytes": c.bytes_sent,
        "wall_s": round(time.perf_counter() - start, 1),
    }


def _ratio(a: object, b: object) -> str:
    if not isinstance(a, int | float) or not isinstance(b, int | float) or b == 0:
        return "-"
    return f"{a / b:.2f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--transport", choices=("paced", "flood"), default="paced")
    parser.add_argument("--relay", choices=("all", "backbone"), default="all")
    parser.add_argument("--rows", choices=("paper", "random", "all"), default="all")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--csv", help="also write the rows to this CSV file")
    args = parser.parse_args()
    rows = {"paper": PAPER_ROWS, "random": RANDOM_ROWS, "all": PAPER_ROWS + RANDOM_ROWS}[args.rows]
    jobs = [(row, p, args.transport, args.relay) for row in rows for p in ("dcsdm", "cbaa")]
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = list(pool.map(measure, *zip(*jobs, strict=True)))
    print(f"transport {args.transport}, DCSDM relay {args.relay}; still world, until {UNTIL_S:g} s")
    head = "row                              proto  end          ref    decided  frames  collis."
    print(head + "  recept.  wall  | DCSDM/CBAA: frames collis. time")
    for dcsdm, cbaa in zip(results[::2], results[1::2], strict=True):
        for r in (dcsdm, cbaa):
            t = r["decision_s"]
            line = (
                f"{r['row']:32s} {r['protocol']:6s} {r['end']:12s} {r['reference']!s:6s}"
                f" {t if t is None else f'{t:7.3f}'!s:>7s} {r['frames']:7d} {r['collisions']:8d}"
                f" {r['receptions']:8d} {r['wall_s']:5.1f}"
            )
            if r is dcsdm:
                line += "  | " + "  ".join(
                    _ratio(dcsdm[k], cbaa[k]) for k in ("frames", "collisions", "decision_s")
                )
            print(line)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(results[0]))
            writer.writeheader()
            writer.writerows(results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
