"""Large swarms: one decision of ``random:1000x100`` (and ``2000x200``) per protocol.

Each run goes in a child process of its own, so its peak memory is its own (read from
``getrusage`` of the child). Prints, per run: how it ended, the simulated decision
time, frames, bytes, the largest frame, SimPy events, dead timer expiries, round
timeouts, wall time, peak RSS, and the views of the decision in all and within each
component of the range graph at t = 0 (a component of one UAV decides alone, so a
world whose graph is split cannot converge, however well each side agrees); while it
runs, one progress line every ``--every`` seconds (wall and simulated time), so a run
that will take hours shows it.

These are the issue's scale goals (60 s wall and 2 GB at 1000x100, 10 % loss); they
take minutes to hours and stay out of the test run.

Run: ``python bench/bench_scale.py [--sizes 1000x100,2000x200] [--protocols dcsdm,cbaa]
[--loss 0.1] [--wall 3600] [--relay backbone]`` (``--relay`` applies to DCSDM; its runs
show as ``dcsdm/bb``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

CHILD = r"""
import json, resource, sys, time
import simpy
from netsim.runner import RunConfig, run

scenario, protocol, relay = sys.argv[1], sys.argv[2], sys.argv[5]
loss, every = float(sys.argv[3]), float(sys.argv[4])
start = time.perf_counter()
last = [start]
step = simpy.Environment.step


def reporting_step(env):
    # Progress from inside the event loop: the run is one call that may take an hour.
    now = time.perf_counter()
    if now - last[0] > every:
        last[0] = now
        line = f"  {now - start:6.0f} s wall, {env.now:.3f} s simulated"
        print(line, file=sys.stderr, flush=True)
    return step(env)


simpy.Environment.step = reporting_step
r = run(RunConfig(scenario=scenario, protocol=protocol, loss=loss, fly=False, relay=relay))
c = r.sim.counters
print(json.dumps({
    "end_reason": r.end_reason,
    "decision_time_s": r.sim.decision_time_s,
    "frames": c.transmissions,
    "bytes": c.bytes_sent,
    "max_frame_bytes": c.max_frame_bytes,
    "events": r.sim.simpy_events,
    "dead_timer_events": r.sim.dead_timer_events,
    "timeouts": sum(1 for e in r.sim.log if e.kind == "timeout"),
    "wall_s": time.perf_counter() - start,
    "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,  # KiB on Linux
    "components": [len(c) for c in r.sim.network.components],
    "views": r.partition.views,
    "component_views": list(r.partition.component_views),
}))
"""


def measure(
    scenario: str, protocol: str, loss: float, wall_s: float, every_s: float, relay: str = "all"
) -> dict:
    """Run one decision in a child process; its result, or how it was stopped."""
    start = time.perf_counter()
    try:
        done = subprocess.run(
            [sys.executable, "-c", CHILD, scenario, protocol, str(loss), str(every_s), relay],
            stdout=subprocess.PIPE,
            text=True,
            timeout=wall_s,
            check=True,
        )
        result = json.loads(done.stdout)
    except subprocess.TimeoutExpired:
        result = {"end_reason": f"stopped after {wall_s:.0f} s wall"}
    result.setdefault("wall_s", time.perf_counter() - start)
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--sizes", default="1000x100,2000x200")
    parser.add_argument("--protocols", default="dcsdm,cbaa")
    parser.add_argument("--loss", type=float, default=0.1)
    parser.add_argument("--wall", type=float, default=3600.0, help="wall bound per run, s")
    parser.add_argument("--every", type=float, default=30.0, help="progress period, s")
    parser.add_argument(
        "--relay", choices=("all", "backbone"), default="all", help="DCSDM's relays (--relay)"
    )
    args = parser.parse_args()
    header = f"{'scenario':<18} {'protocol':<8} {'end':<12} {'decided':>8} {'frames':>9}"
    header += f" {'MB sent':>8} {'max B':>6} {'events':>9} {'dead':>5} {'t/o':>4}"
    header += f" {'wall s':>7} {'peak MB':>8}  views (per component of t = 0)"
    print(header)
    for size in args.sizes.split(","):
        for protocol in args.protocols.split(","):
            relay = args.relay if protocol.startswith("dcsdm") else "all"
            r = measure(f"random:{size}", protocol, args.loss, args.wall, args.every, relay)
            if relay != "all":
                protocol = f"{protocol}/bb"
            if "frames" not in r:
                print(f"{'random:' + size:<18} {protocol:<8} {r['end_reason']}", flush=True)
                continue
            print(
                f"{'random:' + size:<18} {protocol:<8} {r['end_reason']:<12} "
                f"{r['decision_time_s'] or float('nan'):8.3f} {r['frames']:9d} "
                f"{r['bytes'] / 1e6:8.1f} {r['max_frame_bytes']:6d} {r['events']:9d} "
                f"{r['dead_timer_events']:5d} {r['timeouts']:4d} {r['wall_s']:7.1f} "
                f"{r['peak_mb']:8.0f}  {r['views']} ("
                + ", ".join(
                    f"{v} in {n}"
                    for n, v in zip(r["components"], r["component_views"], strict=True)
                )
                + ")",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
