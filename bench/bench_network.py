"""How fast is the network layer next to bare SimPy doing the same work?

Workload: every UAV of a random connected graph floods ``--floods`` messages, one
every 50 ms. It runs twice on our side:

* **network**: on :class:`netsim.radio.network.Network` alone (flooding, duplicate
  suppression, loss and latency draws, counters), driven exactly as the baseline
  drives its floods (:func:`time_network_alone`): the network layer by itself;
* **hosted**: through :func:`netsim.swarm.simulation.simulate`, which adds what a run
  needs around the network: a host per UAV, the agents' timers and callbacks,
  decision tracking and the convergence check after every event (the whole hot path
  of a run).

The baseline is the smallest bare-SimPy program with **the same event structure**:
the same floods on the same graph, one ``env.timeout`` per origination, one per
frame on the air (or, for the per-link channel, one per reception), duplicate
suppression with a set per node, a re-broadcast for each first copy and a call of a
(no-op) handler for it, as the network hands each first copy to its node. Both sides
therefore put the same events in the same queue at the same times and hand the same
number of first copies (*deliveries*; duplicates are not counted) to their nodes;
the runs assert that frames and deliveries agree. A ratio is the baseline's wall
time over ours (1.0: our layer costs nothing over the bare flood).

Channels: constant and exponential latency drawn per frame (one event carries all
receptions of a frame), and exponential latency drawn per link (one event per
reception). Best of ``--repeat`` runs each, interleaved so all sides see the same
machine load.

Run: ``python bench/bench_network.py [--nodes 60] [--degree 6] [--floods 20]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import networkx as nx
import numpy as np
import simpy

from netsim.radio.channel import ChannelConfig, ConstantLatency, ExponentialLatency
from netsim.radio.network import Network
from netsim.radio.topology import build_topology
from netsim.swarm.simulation import simulate
from protocol.base import Action, SetTimer, Transmit

PERIOD_S = 0.05
LATENCY_S = 0.005


@dataclass(frozen=True)
class Ping:
    sender: int
    size_bytes: int = 64


class Flooder:
    """Floods ``floods`` pings, one every PERIOD_S; finished after the last. ``hops``: how
    far each goes (None: the channel's TTL, a flood; 1: a one-hop broadcast)."""

    def __init__(self, uav: int, floods: int, hops: int | None = None) -> None:
        self.uav = uav
        self.decision: int | None = None
        self.view = ()
        self._left = floods
        self._hops = hops

    @property
    def finished(self) -> bool:
        return self._left == 0

    def start(self, now_s: float) -> list[Action]:
        return self.on_timer("next", now_s)

    def on_message(self, message: Ping, now_s: float) -> list[Action]:
        return []

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        self._left -= 1
        more = [SetTimer("next", PERIOD_S)] if self._left else []
        return [Transmit(Ping(self.uav), hops=self._hops), *more]


def connected_graph(n: int, degree: float, seed: int) -> nx.Graph:
    """An Erdos-Renyi graph of mean degree ``degree``, redrawn until connected."""
    rng = np.random.default_rng(seed)
    while True:
        graph = build_topology(f"er:{degree / (n - 1)}", np.zeros((n, 3)), rng)
        if nx.is_connected(graph):
            return graph


def time_network(
    graph: nx.Graph, channel: ChannelConfig, floods: int, hops: int | None = None
) -> tuple[float, int, int]:
    """Run the flood workload once through ``simulate`` (``hops``: see :class:`Flooder`);
    return (wall seconds of the whole call, its set-up and summary included, frames,
    deliveries)."""
    agents = [Flooder(k, floods, hops) for k in range(graph.number_of_nodes())]
    start = time.perf_counter()
    result = simulate(agents, graph, channel, np.random.default_rng(0), until_s=1e6)
    wall_s = time.perf_counter() - start
    assert result.converged
    return wall_s, result.counters.transmissions, result.counters.delivered


def time_network_alone(
    graph: nx.Graph, channel: ChannelConfig, floods: int
) -> tuple[float, int, int]:
    """The flood workload on :class:`~netsim.radio.network.Network` alone, driven as the
    baseline drives its floods: one ``env.timeout`` per origination calling
    ``Network.send``, and a no-op handler for each delivery, so there are no hosts,
    agents or convergence checks (``simulate``'s layer). Returns (wall seconds of
    ``env.run()``, frames, deliveries)."""
    env = simpy.Environment()
    network = Network(env, graph, channel, np.random.default_rng(0), lambda _node, _m: None)

    def originate(event: simpy.Event) -> None:
        node, k = event.value
        network.send(node, Transmit(Ping(node), hops=None))
        if k + 1 < floods:
            env.timeout(PERIOD_S, (node, k + 1)).callbacks.append(originate)

    for node in range(graph.number_of_nodes()):
        env.timeout(0.0, (node, 0)).callbacks.append(originate)
    start = time.perf_counter()
    env.run()
    wall_s = time.perf_counter() - start
    counters = network.counters()
    return wall_s, counters.transmissions, counters.delivered


def time_bare_flood(
    graph: nx.Graph, floods: int, per_link: bool, draw: bool
) -> tuple[float, int, int]:
    """The same floods in bare SimPy (module docstring); (wall seconds, frames, deliveries).

    ``draw``: exponential latencies from a numpy generator (as the network does, in
    blocks), else the constant latency; ``per_link``: one event per reception.
    """
    env = simpy.Environment()
    n = graph.number_of_nodes()
    neighbours = [sorted(graph.adj[v]) for v in range(n)]
    seen: list[set[int]] = [set() for _ in range(n)]
    rng = np.random.default_rng(0)
    block: list[float] = []
    counts = [0, 0]  # frames, deliveries

    def handle(node: int, key: int) -> None:
        """A delivery is handed to someone: the network's host and agent, here nobody."""

    def latency() -> float:
        if not draw:
            return LATENCY_S
        if not block:
            block.extend(rng.exponential(LATENCY_S, 1024).tolist())
        return block.pop()

    def transmit(node: int, key: int) -> None:
        counts[0] += 1
        if per_link:
            for receiver in neighbours[node]:
                env.timeout(latency(), (key, (receiver,))).callbacks.append(arrive)
        else:
            env.timeout(latency(), (key, neighbours[node])).callbacks.append(arrive)

    def arrive(event: simpy.Event) -> None:
        key, receivers = event.value
        for receiver in receivers:
            if key in seen[receiver]:
                continue
            seen[receiver].add(key)
            counts[1] += 1
            transmit(receiver, key)
            handle(receiver, key)

    def originate(event: simpy.Event) -> None:
        node, k = event.value
        key = k * n + node
        seen[node].add(key)
        transmit(node, key)
        if k + 1 < floods:
            env.timeout(PERIOD_S, (node, k + 1)).callbacks.append(originate)

    for node in range(n):
        env.timeout(0.0, (node, 0)).callbacks.append(originate)
    start = time.perf_counter()
    env.run()
    return time.perf_counter() - start, counts[0], counts[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--nodes", type=int, default=60)
    parser.add_argument("--degree", type=float, default=6.0, help="mean degree")
    parser.add_argument("--floods", type=int, default=20, help="floods per node")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()

    graph = connected_graph(args.nodes, args.degree, args.seed)
    print(
        f"graph: {graph.number_of_nodes()} nodes, {graph.number_of_edges()} edges, "
        f"diameter {nx.diameter(graph)}; {args.floods} floods per node"
    )
    columns = (
        ("frames", 9),
        ("deliveries", 11),
        ("network /s", 12),
        ("hosted /s", 12),
        ("bare /s", 12),
        ("network", 9),
        ("hosted", 8),
    )
    print(f"{'channel':<12}" + "".join(f"{name:>{width}}" for name, width in columns))
    channels = {
        "const 5 ms": (ChannelConfig(latency=ConstantLatency(LATENCY_S), ttl=64), False, False),
        "exp/frame": (ChannelConfig(latency=ExponentialLatency(LATENCY_S), ttl=64), False, True),
        "exp/link": (
            ChannelConfig(latency=ExponentialLatency(LATENCY_S), latency_per_link=True, ttl=64),
            True,
            True,
        ),
    }
    for label, (channel, per_link, draw) in channels.items():
        alone_s = hosted_s = bare_s = float("inf")
        for _ in range(args.repeat):
            wall_s, frames, deliveries = time_network(graph, channel, args.floods)
            hosted_s = min(hosted_s, wall_s)
            wall_s, *work = time_network_alone(graph, channel, args.floods)
            assert tuple(work) == (frames, deliveries), "not the same work"
            alone_s = min(alone_s, wall_s)
            wall_s, *work = time_bare_flood(graph, args.floods, per_link, draw)
            assert tuple(work) == (frames, deliveries), "not the same work"
            bare_s = min(bare_s, wall_s)
        print(
            f"{label:<12}{frames:>9}{deliveries:>11}{deliveries / alone_s:>12,.0f}"
            f"{deliveries / hosted_s:>12,.0f}{deliveries / bare_s:>12,.0f}"
            f"{bare_s / alone_s:>8.2f}x{bare_s / hosted_s:>7.2f}x"
        )


if __name__ == "__main__":
    main()
