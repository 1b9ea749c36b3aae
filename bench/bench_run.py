"""Whole decisions: slow radios, long latency, growth with N, and the command's overhead.

Prints, in one run (every count is exact and seed-determined; wall times are
best-of-``--repeat``, so compare ratios run to run, not seconds):

1. ``paper`` without loss at 1 Mbit/s, 250 kbit/s and 57.6 kbit/s: does DCSDM reach
   the reference decision, in what decision time, with how many bytes, beside two
   lower bounds computed from the reference run (:func:`lower_bounds`);
2. ``paper`` at ``const:0.5`` against ``const:0.005``: transmissions and their ratio;
3. bytes and CPU per decision against N (``random:Nx10:0``, lossless) and the
   fitted exponents over the benchmark's series 25-200 (and to 400);
4. ``netsim run`` on paper (decide, fly, record), timed as a command, against its own
   work (``run`` + ``write_recording`` in a warm process);
5. the network layer, alone and hosted by ``simulate``, against bare SimPy doing the
   same work (``bench_network.py``).

Parts 1-3 measure the transport, so they run in the world of t = 0 (:data:`STILL`: links
and gains as at the start, what the reference decision is computed on); what the moving
swarm costs is ``bench/bench_mobility.py``. The long scale runs (1000x100, 2000x200) are
``bench/bench_scale.py``.

Run: ``python bench/bench_run.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import networkx as nx
import numpy as np
from bench_network import (
    LATENCY_S,
    connected_graph,
    time_bare_flood,
    time_network,
    time_network_alone,
)

from netsim.radio.channel import ChannelConfig, ConstantLatency
from netsim.recording import write_recording
from netsim.runner import RunConfig, RunResult, run
from protocol.dcsdm import PublicState, Record, advance, bid_table, initial_state, own_record
from protocol.gossip import FRAME_HEADER_BYTES, SECTION_HEADER_BYTES

BITRATES = (1e6, 250e3, 57.6e3)
STILL = {"static_topology": True, "stale_information": True}


def lower_bounds(
    result: RunResult, latency_s: float, bitrate_bps: float | None
) -> tuple[int, float]:
    """(bytes, seconds) that any transport of this decision's records needs at least.

    Replays the reference rounds. Bytes: a round's records that matter (in a BID round
    the bid table and the "no bid"s, see ``protocol.dcsdm.bid_table``) must each reach
    every other UAV, and one transmission reaches at most Delta (the largest degree)
    UAVs, so a record of b bytes costs at least b * ceil((N - 1) / Delta) on the air.
    Time: UAV x can close round r only once every speaker s of r has closed round r - 1
    and s's record has travelled the d(s, x) hops to x, each hop taking the latency
    plus the airtime of a frame holding only that record:
    ``t_r(x) = max_s (t_{r-1}(s) + d(s, x) * hop)``; the bound is ``max_x t_R(x)``, the
    time by which the last UAV could have finished.
    """
    problem, graph = result.problem, result.graph
    n = problem.n_uavs
    per_record_copies = -(-(n - 1) // max(d for _, d in graph.degree))
    dist = dict(nx.all_pairs_shortest_path_length(graph))
    state: PublicState = initial_state(problem.value, problem.required, n)
    total_bytes = 0
    finish = np.zeros(n)  # t_{r-1}(x)
    while not state.done:
        records: dict[int, Record] = {
            k: own_record(state, k, problem.gain[k]) for k in sorted(state.speakers)
        }
        matter = list(records.values())
        if state.phase.value == "bid":
            table, passes = bid_table(state, matter)
            matter = [b for offers in table.values() for b in offers]
            matter += [records[k] for k in passes]
        total_bytes += sum(r.size_bytes for r in matter) * per_record_copies
        if records:
            new = np.zeros(n)
            for k, record in records.items():
                size = FRAME_HEADER_BYTES + SECTION_HEADER_BYTES + record.size_bytes
                hop = latency_s + (0.0 if bitrate_bps is None else 8 * size / bitrate_bps)
                reach = np.array([dist[k].get(x, np.inf) for x in range(n)]) * hop
                new = np.maximum(new, finish[k] + reach)
            finish = np.maximum(finish, new)
        state = advance(state, records)
    return total_bytes, float(finish[np.isfinite(finish)].max())


def best(config: RunConfig, repeat: int) -> tuple[float, RunResult]:
    wall, result = float("inf"), None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run(config)
        wall = min(wall, time.perf_counter() - start)
    return wall, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    print("1. paper, no loss, DCSDM on slow radios (const 5 ms per hop)")
    print(
        "   bitrate      conv  =ref  decision_s  end_s  lb_s   frames  bytes   lb_bytes  max_frame"
    )
    for bitrate in BITRATES:
        _, result = best(RunConfig(bitrate_bps=bitrate, fly=False, **STILL), 1)
        c = result.sim.counters
        lb_bytes, lb_s = lower_bounds(result, 0.005, bitrate)
        print(
            f"   {bitrate / 1e3:>6.1f} kbit/s {result.converged!s:>5} "
            f"{result.assignment == result.reference!s:>5} {result.sim.decision_time_s:>10.3f} "
            f"{result.sim.end_s:>6.3f} {lb_s:>5.3f} {c.transmissions:>7} {c.bytes_sent:>6} "
            f"{lb_bytes:>9} {c.max_frame_bytes:>9}"
        )

    print("2. paper, latency per hop: transmissions")
    frames = {}
    for latency in ("const:0.005", "const:0.5"):
        _, result = best(RunConfig(latency=latency, fly=False, **STILL), 1)
        frames[latency] = result.sim.counters.transmissions
        print(
            f"   {latency:<12} converged {result.converged}, decision "
            f"{result.sim.decision_time_s:.2f} s, {frames[latency]} transmissions"
        )
    print(f"   ratio {frames['const:0.5'] / frames['const:0.005']:.2f}x (goal <= 2x)")

    print("3. bytes and CPU per decision against N (random:Nx10:0, lossless)")
    print("   N     frames      bytes  decision_s  wall_s   cpu_s")
    sizes, volume, cpu = [], [], []
    for n in (25, 50, 100, 200, 400):
        config = RunConfig(scenario=f"random:{n}x10:0", fly=False, **STILL)
        start_cpu = time.process_time()
        wall, result = best(config, 1)
        cpu.append(time.process_time() - start_cpu)
        c = result.sim.counters
        sizes.append(n)
        volume.append(c.bytes_sent)
        print(
            f"   {n:<5} {c.transmissions:>7} {c.bytes_sent:>10} "
            f"{result.sim.decision_time_s:>10.3f} {wall:>7.2f} {cpu[-1]:>7.2f}"
        )

    def fit(series: list[float], k: int) -> float:
        return float(np.polyfit(np.log(sizes[:k]), np.log(series[:k]), 1)[0])

    print(
        f"   bytes ~ N^{fit(volume, 4):.3f} over 25-200, "
        f"N^{fit(volume, 5):.3f} over 25-400 (goal <= 1.5 over the series)"
    )
    print(
        f"   CPU of a run (engagement, simulation, optimum) ~ N^{fit(cpu, 5):.2f} over "
        "25-400 (goal <= 2)"
    )

    print("4. netsim run on paper (decide, fly, record): command vs its own work")
    # As a user's Python runs it: bytecode is cached after the first run (some sandboxes
    # set PYTHONDONTWRITEBYTECODE, which recompiles every module of ours on every start).
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory() as tmp:
        command = [sys.executable, "-m", "netsim.cli", "run", "--force", "--record", f"{tmp}/a.rrd"]
        subprocess.run(command, check=True, capture_output=True, env=env)  # writes bytecode
        total = work = float("inf")
        for _ in range(args.repeat):  # interleaved, so both see the same machine load
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            total = min(total, time.perf_counter() - start)
            start = time.perf_counter()
            result = run(RunConfig(log_transmissions=True))
            write_recording(result, result.flight, Path(tmp) / "b.rrd")
            work = min(work, time.perf_counter() - start)
    print(f"   command {total:.2f} s, its work {work:.2f} s: {total / work:.2f}x (goal <= 2x)")

    print("5. network layer vs bare SimPy, the same floods (bench_network.py)")
    graph = connected_graph(60, 6.0, seed=1)
    channel = ChannelConfig(latency=ConstantLatency(LATENCY_S), ttl=64)
    alone = hosted = bare = float("inf")
    for _ in range(args.repeat):
        alone = min(alone, time_network_alone(graph, channel, 20)[0])
        hosted = min(hosted, time_network(graph, channel, 20)[0])
        bare = min(bare, time_bare_flood(graph, 20, per_link=False, draw=False)[0])
    print(
        f"   const 5 ms, one event per frame: the network layer {bare / alone:.2f}x "
        f"(goal >= 0.5x), hosted by simulate {bare / hosted:.2f}x"
    )


if __name__ == "__main__":
    main()
