"""The shared medium (``netsim.mac``) against the models it must reproduce, and its cost.

Prints, in one run:

1. **ALOHA**: offered load G (frames per frame time, Poisson, from many sources) against
   the throughput S at a sink that hears them all (a star): pure ALOHA against
   ``S = G exp(-2G)``, slotted against ``S = G exp(-G)`` (slot = one frame's airtime).
   Sources are many (500) so that the finite population does not bias S.
2. **CSMA**: saturated broadcast on a complete graph of n UAVs (every UAV always has a
   frame) against Bianchi's model (IEEE JSAC 2000) with a fixed window (m = 0: broadcasts
   are not acknowledged, so the window never doubles): tau = 2 / (W + 1), and both a
   success and a collision occupy the channel for airtime + DIFS. And a lone flood along a
   line: each hop costs airtime + DIFS + a mean backoff of (W - 1) / 2 slots.
3. **Cost**: the network layer under ``--mac csma`` floods against bare SimPy
   (``bench_network.py``), frames per second over frames per second; and ``paper`` decided
   under CSMA against the same run without a MAC, wall time (goals: >= 0.25x and <= 3x).

Run: ``python bench/bench_mac.py [--frames 100000] [--seconds 20]``.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from dataclasses import dataclass

import networkx as nx
import numpy as np
import simpy
from bench_network import connected_graph, time_bare_flood, time_network

from netsim.channel import ChannelConfig, ConstantLatency
from netsim.network import Network
from netsim.runner import RunConfig, run
from protocol.base import Transmit

BITRATE_BPS = 1e6
FRAME_BYTES = 125
AIRTIME_S = 8 * FRAME_BYTES / BITRATE_BPS  # 1 ms


@dataclass(frozen=True)
class Frame:
    """A frame of traffic; ``uid`` tells its copies apart."""

    uid: int
    size_bytes: int = FRAME_BYTES


def aloha_throughput(mac: str, load: float, sources: int, frames: int, seed: int) -> float:
    """Throughput S (successful frame times per frame time) at the hub of a star.

    ``frames`` frames at Poisson instants of total rate ``load / airtime``, each from a
    source drawn uniformly; S counts the frames the hub received.
    """
    graph = nx.star_graph(sources)  # node 0 is the hub
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    slot = AIRTIME_S if mac == "slotted-aloha" else None
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac=mac, slot_s=slot
    )
    heard = [0]

    def deliver(node: int, message: Frame) -> None:
        heard[0] += node == 0

    network = Network(env, graph, channel, rng, deliver)
    duration_s = frames * AIRTIME_S / load
    times = np.sort(rng.uniform(0.0, duration_s, frames))
    senders = rng.integers(1, sources + 1, frames)
    for uid, (t_s, k) in enumerate(zip(times.tolist(), senders.tolist(), strict=True)):
        event = env.timeout(t_s)
        event.callbacks.append(
            lambda _e, k=k, uid=uid: network.send(k, Transmit(Frame(uid), hops=1))
        )
    env.run()
    return heard[0] * AIRTIME_S / duration_s


def csma_saturation(n: int, seconds: float, cw: int, seed: int) -> float:
    """Throughput S of ``n`` saturated CSMA broadcasters on a complete graph over
    ``seconds``: frame times of collision-free frames per second."""
    graph = nx.complete_graph(n)
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma", cw_slots=cw
    )
    received: set[int] = set()
    network = Network(env, graph, channel, rng, lambda _node, m: received.add(m.uid))
    uid = itertools.count()
    per_uav = math.ceil(seconds / AIRTIME_S) + 1  # more than it can send: saturated
    for k in range(n):
        for _ in range(per_uav):
            network.send(k, Transmit(Frame(next(uid)), hops=1))
    env.run(until=seconds)
    return len(received) * AIRTIME_S / seconds


def line_flood_hop_delays(hops: int, floods: int, seed: int) -> np.ndarray:
    """Per-hop delays (s) of ``floods`` floods, one at a time, along a line of ``hops`` hops
    under CSMA: every hop's reception instant minus the previous hop's."""
    graph = nx.path_graph(hops + 1)
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    channel = ChannelConfig(latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma")
    heard: dict[tuple[int, int], float] = {}
    network = Network(
        env, graph, channel, rng, lambda node, m: heard.setdefault((m.uid, node), env.now)
    )
    gap_s = 2.0 * hops * (AIRTIME_S + channel.difs_s + channel.cw_slots * channel.slot_length_s)
    for uid in range(floods):
        event = env.timeout(uid * gap_s)
        event.callbacks.append(
            lambda _e, uid=uid: network.send(0, Transmit(Frame(uid), hops=hops + 1))
        )
    env.run()
    delays = [
        heard[(uid, node)] - heard[(uid, node - 1)]
        for uid in range(floods)
        for node in range(2, hops + 1)
    ]
    return np.array(delays)


def line_hop_delay_s(channel: ChannelConfig) -> float:
    """Expected hop of a lone flood on a line under CSMA: the relay finds the medium busy
    until the frame it relays has ended, so it waits DIFS and a backoff of U{0..W-1} slots,
    then sends for one airtime."""
    return AIRTIME_S + channel.difs_s + (channel.cw_slots - 1) / 2 * channel.slot_length_s


def bianchi_broadcast(n: int, cw: int, slot_s: float, airtime_s: float, difs_s: float) -> float:
    """Bianchi's saturation throughput with a fixed window ``cw`` (no retries, no ACK)."""
    tau = 2.0 / (cw + 1)
    busy = 1.0 - (1.0 - tau) ** n
    success = n * tau * (1.0 - tau) ** (n - 1) / busy
    occupied = airtime_s + difs_s  # a success and a collision alike
    return success * busy * airtime_s / ((1.0 - busy) * slot_s + busy * occupied)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100_000)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    print("1. ALOHA at a hub of 500 sources, Poisson offered load G")
    print(f"   {'mac':<14} {'G':>5} {'S':>7} {'model':>7} {'error':>7}")
    for mac, model in (
        ("aloha", lambda g: g * math.exp(-2 * g)),
        ("slotted-aloha", lambda g: g * math.exp(-g)),
    ):
        for load in (0.1, 0.25, 0.5, 1.0, 2.0):
            s = aloha_throughput(mac, load, 500, args.frames, seed=1)
            expect = model(load)
            print(f"   {mac:<14} {load:>5.2f} {s:>7.4f} {expect:>7.4f} {s / expect - 1:>+7.1%}")

    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    print(f"2. CSMA, saturated broadcast, W = {channel.cw_slots}, {args.seconds:g} s per point")
    print(f"   {'n':>4} {'S':>7} {'Bianchi':>8} {'error':>7}")
    for n in (2, 5, 10, 20, 50):
        s = csma_saturation(n, args.seconds, channel.cw_slots, seed=0)
        expect = bianchi_broadcast(
            n, channel.cw_slots, channel.slot_length_s, AIRTIME_S, channel.difs_s
        )
        print(f"   {n:>4} {s:>7.4f} {expect:>8.4f} {s / expect - 1:>+7.1%}")

    delays = line_flood_hop_delays(30, 50, seed=0)
    expect = line_hop_delay_s(channel)
    print(
        f"   a lone flood along a 30-hop line: {1e6 * delays.mean():.1f} us per hop against "
        f"{1e6 * expect:.1f} us (airtime + DIFS + mean backoff), every hop delivered"
    )

    print("3. cost of the shared medium")
    graph = connected_graph(60, 6.0, seed=1)
    csma = ChannelConfig(latency=ConstantLatency(1e-4), bitrate_bps=BITRATE_BPS, mac="csma")
    ours = bare = math.inf
    for _ in range(args.repeat):
        seconds, frames, _ = time_network(graph, csma, 20)
        ours = min(ours, seconds / frames)
        seconds, frames, _ = time_bare_flood(graph, 20, per_link=False, draw=False)
        bare = min(bare, seconds / frames)
    print(
        f"   floods under csma: {ours / bare:.2f}x bare SimPy's time per frame, "
        f"{bare / ours:.2f}x its rate (goal >= 0.25x)"
    )
    walls = {}
    for mac in ("none", "csma"):
        config = RunConfig(mac=mac, bitrate_bps=BITRATE_BPS, latency="const:0.0001", fly=False)
        best = math.inf
        for _ in range(args.repeat):
            start = time.perf_counter()
            result = run(config)
            best = min(best, time.perf_counter() - start)
        walls[mac] = best
        print(
            f"   paper, --mac {mac}: {result.end_reason} at {result.sim.decision_time_s:.3f} s, "
            f"{result.sim.counters.transmissions} frames, "
            f"{result.sim.counters.collisions} collisions, {best:.2f} s wall"
        )
    print(
        f"   paper decides under csma in {walls['csma'] / walls['none']:.2f}x the wall time "
        "of --mac none (goal <= 3x)"
    )


if __name__ == "__main__":
    main()
