"""The network layer alone: flooding, TTL, unicast, loss, latency, bitrate queueing, kills."""

from __future__ import annotations

import itertools
from collections import Counter
from dataclasses import dataclass

import networkx as nx
import numpy as np
import pytest
import simpy
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.radio.channel import ChannelConfig, ConstantLatency, ExponentialLatency, UniformLatency
from netsim.radio.network import Network
from netsim.radio.traffic import TrafficCounters
from protocol.base import Transmit

SETTINGS = settings(max_examples=30, deadline=None)
LATENCY_S = 0.005


@dataclass(frozen=True)
class Msg:
    sender: int
    tag: int = 0
    size_bytes: int = 40


@dataclass
class Run:
    network: Network
    received: list[tuple[float, int, Msg]]  # (t_s, node, message) as the agents got them

    @property
    def counters(self) -> TrafficCounters:
        return self.network.counters()

    def first_arrival_s(self) -> dict[int, float]:
        arrivals: dict[int, float] = {}
        for t_s, node, _ in self.received:
            arrivals.setdefault(node, t_s)
        return arrivals


def run(
    graph: nx.Graph,
    channel: ChannelConfig,
    sends: list[tuple[int, Transmit]],
    *,
    seed: int = 0,
    dead: tuple[int, ...] = (),
    kill_at: dict[int, float] | None = None,
) -> Run:
    """Send ``sends`` at t = 0 (``dead`` nodes killed first) and run until nothing is left."""
    env = simpy.Environment()
    received: list[tuple[float, int, Msg]] = []
    network = Network(
        env,
        graph,
        channel,
        np.random.default_rng(seed),
        lambda node, message: received.append((env.now, node, message)),
        log_transmissions=True,
    )
    for node in dead:
        network.kill(node)
    for node, t_s in (kill_at or {}).items():
        env.timeout(t_s).callbacks.append(lambda _e, node=node: network.kill(node))
    for node, transmit in sends:
        network.send(node, transmit)
    env.run()
    assert network.in_flight == 0
    return Run(network, received)


@st.composite
def connected_graphs(draw, min_nodes: int = 2, max_nodes: int = 18) -> nx.Graph:
    """A random spanning tree plus random extra edges: always connected."""
    n = draw(st.integers(min_nodes, max_nodes))
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    for v in range(1, n):
        graph.add_edge(v, draw(st.integers(0, v - 1)))
    extra = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=2 * n))
    graph.add_edges_from((a, b) for a, b in extra if a != b)
    return graph


def _hops_from(graph: nx.Graph, origin: int) -> dict[int, int]:
    return nx.single_source_shortest_path_length(graph, origin)


@given(graph=connected_graphs(), data=st.data())
@SETTINGS
def test_a_flood_costs_n_transmissions_and_reaches_everyone_once(graph: nx.Graph, data) -> None:
    n = graph.number_of_nodes()
    origin = data.draw(st.integers(0, n - 1))
    processing_s = data.draw(st.sampled_from([0.0, 0.002]))
    channel = ChannelConfig(latency=ConstantLatency(LATENCY_S), processing_s=processing_s, ttl=n)
    result = run(graph, channel, [(origin, Transmit(Msg(origin), hops=None))])
    c = result.counters
    deliveries = Counter(node for _, node, _ in result.received)
    assert deliveries == Counter({v: 1 for v in range(n) if v != origin})
    assert (c.originated, c.transmissions, c.relays, c.delivered) == (1, n, n - 1, n - 1)
    # Every node broadcasts once to all its neighbours; all but the first copies are duplicates.
    assert c.receptions == 2 * graph.number_of_edges()
    assert c.duplicates == c.receptions - (n - 1)
    assert c.bytes_sent == n * Msg(origin).size_bytes
    assert c.dropped == c.unroutable == 0
    # The first copy travels a shortest path; each hop costs latency + processing.
    hops = _hops_from(graph, origin)
    for node, t_s in result.first_arrival_s().items():
        assert t_s == pytest.approx(hops[node] * (LATENCY_S + processing_s))


@given(n=st.integers(2, 25), data=st.data())
@SETTINGS
def test_hop_limit_on_a_line_reaches_exactly_k_hops(n: int, data) -> None:
    k = data.draw(st.integers(1, n + 2))
    line = nx.path_graph(n)
    by_ttl = run(line, ChannelConfig(ttl=k), [(0, Transmit(Msg(0), hops=None))])
    by_hops = run(line, ChannelConfig(ttl=100), [(0, Transmit(Msg(0), hops=k))])
    reach = min(k, n - 1)
    for result in (by_ttl, by_hops):
        assert sorted(node for _, node, _ in result.received) == list(range(1, reach + 1))
        # Nodes 0 .. k-1 transmit; the node k hops out would relay only past the limit.
        assert result.counters.transmissions == (k if k < n else n)


@given(graph=connected_graphs(), data=st.data())
@SETTINGS
def test_one_hop_broadcast_reaches_neighbours_only(graph: nx.Graph, data) -> None:
    origin = data.draw(st.integers(0, graph.number_of_nodes() - 1))
    result = run(graph, ChannelConfig(), [(origin, Transmit(Msg(origin)))])
    assert sorted(node for _, node, _ in result.received) == sorted(graph.adj[origin])
    assert (result.counters.transmissions, result.counters.relays) == (1, 0)


@given(graph=connected_graphs(min_nodes=3), data=st.data())
@SETTINGS
def test_flooded_unicast_is_delivered_only_at_its_destination(graph: nx.Graph, data) -> None:
    n = graph.number_of_nodes()
    origin, destination = data.draw(
        st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True)
    )
    result = run(
        graph, ChannelConfig(ttl=n), [(origin, Transmit(Msg(origin), destination, hops=None))]
    )
    assert [node for _, node, _ in result.received] == [destination]
    hops = _hops_from(graph, origin)
    assert result.received[0][0] == pytest.approx(hops[destination] * LATENCY_S)
    # The destination does not relay, so the flood covers what is reachable without it.
    without_destination = graph.subgraph(set(graph) - {destination})
    assert result.counters.transmissions == len(
        nx.node_connected_component(without_destination, origin)
    )


@given(graph=connected_graphs(min_nodes=3), data=st.data())
@SETTINGS
def test_shortest_path_unicast_costs_path_length_transmissions(graph: nx.Graph, data) -> None:
    n = graph.number_of_nodes()
    origin, destination = data.draw(
        st.lists(st.integers(0, n - 1), min_size=2, max_size=2, unique=True)
    )
    channel = ChannelConfig(routing="shortest", ttl=n)
    result = run(graph, channel, [(origin, Transmit(Msg(origin), destination, hops=None))])
    length = nx.shortest_path_length(graph, origin, destination)
    assert [node for _, node, _ in result.received] == [destination]
    assert result.received[0][0] == pytest.approx(length * LATENCY_S)
    c = result.counters
    assert (c.transmissions, c.receptions, c.relays, c.duplicates) == (
        length,
        length,
        length - 1,
        0,
    )
    # Each hop is addressed to the next node of a shortest path.
    path = [r.sender for r in result.network.transmission_log()] + [destination]
    assert len(path) == length + 1 and all(
        graph.has_edge(a, b) for a, b in itertools.pairwise(path)
    )


def test_shortest_path_unicast_without_a_route_or_hops_is_unroutable() -> None:
    graph = nx.path_graph(4)
    graph.add_node(4)  # isolated
    routed = ChannelConfig(routing="shortest")
    nowhere = run(graph, routed, [(0, Transmit(Msg(0), 4, hops=None))])
    too_far = run(graph, routed, [(0, Transmit(Msg(0), 3, hops=2))])
    assert nowhere.received == [] and nowhere.counters.unroutable == 1
    assert nowhere.counters.transmissions == 0
    assert too_far.received == [] and too_far.counters.unroutable == 1
    assert too_far.counters.transmissions == 2


def test_total_loss_delivers_nothing() -> None:
    graph = nx.complete_graph(5)
    result = run(graph, ChannelConfig(loss=1.0), [(0, Transmit(Msg(0), hops=None))])
    c = result.counters
    assert result.received == []
    assert (c.transmissions, c.receptions, c.dropped) == (1, 0, 4)


def test_bitrate_queues_a_burst_one_frame_after_another() -> None:
    size_bytes, bitrate_bps, processing_s = 500, 100_000.0, 0.001
    airtime_s = 8 * size_bytes / bitrate_bps
    channel = ChannelConfig(bitrate_bps=bitrate_bps, processing_s=processing_s)
    burst = [(0, Transmit(Msg(0, tag=i, size_bytes=size_bytes))) for i in range(6)]
    result = run(nx.path_graph(2), channel, burst)
    assert [m.tag for _, _, m in result.received] == list(range(6))
    arrivals = [t for t, _, _ in result.received]
    expected = [processing_s + (i + 1) * airtime_s + LATENCY_S for i in range(6)]
    assert arrivals == pytest.approx(expected)
    # Frames go on the air back to back, each after the previous one's airtime.
    starts = [r.t_s for r in result.network.transmission_log()]
    assert np.diff(starts) == pytest.approx([airtime_s] * 5)


def test_each_node_has_its_own_transmitter() -> None:
    airtime_s = 8 * 40 / 8_000.0
    both = [(0, Transmit(Msg(0))), (2, Transmit(Msg(2)))]
    result = run(nx.path_graph(3), ChannelConfig(bitrate_bps=8_000.0), both)
    assert [(node, m.sender) for _, node, m in result.received] == [(1, 0), (1, 2)]
    assert [t for t, _, _ in result.received] == pytest.approx([airtime_s + LATENCY_S] * 2)


def test_a_dead_node_cuts_a_line_flood() -> None:
    n, middle = 9, 4
    result = run(
        nx.path_graph(n), ChannelConfig(), [(0, Transmit(Msg(0), hops=None))], dead=(middle,)
    )
    assert sorted(node for _, node, _ in result.received) == list(range(1, middle))
    assert result.counters.transmissions == middle
    assert result.network.node_counters()[middle] == TrafficCounters()
    assert not result.network.is_alive(middle)


def test_a_dead_node_is_not_even_a_lossy_receiver() -> None:
    star = nx.star_graph(6)  # hub 0, leaves 1..6
    result = run(star, ChannelConfig(loss=0.5), [(0, Transmit(Msg(0)))] * 40, seed=3, dead=(2,))
    assert result.network.node_counters()[2] == TrafficCounters()
    c = result.counters
    assert c.receptions + c.dropped == 40 * 5
    assert 0 < c.dropped < 40 * 5


def test_receptions_on_their_way_to_a_node_that_dies_are_ignored() -> None:
    # Node 2 would hear the flood at 2 * latency; it dies at 1.5 * latency.
    line = nx.path_graph(4)
    result = run(
        line, ChannelConfig(), [(0, Transmit(Msg(0), hops=None))], kill_at={2: 1.5 * LATENCY_S}
    )
    assert [node for _, node, _ in result.received] == [1]
    assert result.network.node_counters()[2] == TrafficCounters()


def test_frames_queued_by_a_node_that_dies_never_go_on_air() -> None:
    airtime_s = 8 * 40 / 8_000.0
    burst = [(0, Transmit(Msg(0, tag=i))) for i in range(3)]
    channel = ChannelConfig(bitrate_bps=8_000.0)
    result = run(nx.path_graph(2), channel, burst, kill_at={0: 1.5 * airtime_s})
    # The first frame went on the air at 0, the second at airtime_s; the third is lost.
    assert result.counters.transmissions == 2
    assert [m.tag for _, _, m in result.received] == [0, 1]


def test_one_event_per_frame_or_per_reception_gives_the_same_traffic() -> None:
    """Batching the receptions of a frame into one event must not change anything."""
    graph = nx.random_regular_graph(4, 16, seed=3)
    sends = [(v, Transmit(Msg(v), hops=None)) for v in range(0, 16, 3)]
    batched = run(graph, ChannelConfig(latency=ConstantLatency(LATENCY_S)), sends)
    per_link = ChannelConfig(latency=UniformLatency(LATENCY_S, LATENCY_S), latency_per_link=True)
    single = run(graph, per_link, sends)
    assert batched.received == single.received
    assert batched.counters == single.counters


@pytest.mark.parametrize("per_link", [False, True])
def test_hop_latency_has_the_model_mean_and_the_chosen_granularity(per_link: bool) -> None:
    leaves, frames, model = 5, 3000, ExponentialLatency(0.01)
    channel = ChannelConfig(latency=model, latency_per_link=per_link)
    result = run(
        nx.star_graph(leaves), channel, [(0, Transmit(Msg(0, tag=i))) for i in range(frames)]
    )
    arrival_s = np.empty((frames, leaves))
    for t_s, node, message in result.received:
        arrival_s[message.tag, node - 1] = t_s  # every frame is sent at t = 0
    assert len(result.received) == frames * leaves
    same_for_all = np.all(arrival_s == arrival_s[:, :1])
    assert same_for_all != per_link
    samples = arrival_s.ravel() if per_link else arrival_s[:, 0]
    stderr = model.mean_s / np.sqrt(samples.size)  # an exponential's sd is its mean
    assert abs(samples.mean() - model.mean_s) < 5 * stderr


def _lossy_traffic(seed: int) -> Run:
    graph = nx.random_regular_graph(3, 20, seed=1)
    channel = ChannelConfig(latency=ExponentialLatency(0.01), latency_per_link=True, loss=0.3)
    sends = [(v, Transmit(Msg(v), hops=None)) for v in range(20)]
    return run(graph, channel, sends, seed=seed)


def test_same_seed_same_traffic_and_different_seeds_differ() -> None:
    a, b, c = _lossy_traffic(5), _lossy_traffic(5), _lossy_traffic(6)
    assert a.received == b.received and a.counters == b.counters
    assert a.network.transmission_log() == b.network.transmission_log()
    assert a.received != c.received


def test_counters_add_up() -> None:
    result = _lossy_traffic(5)
    c, per_node = result.counters, result.network.node_counters()
    assert sum(per_node, TrafficCounters()) == c
    assert c.delivered == len(result.received)
    log = result.network.transmission_log()
    assert len(log) == c.transmissions
    assert sum(len(r.receivers) for r in log) == c.receptions
    assert sum(len(r.lost) for r in log) == c.dropped
    assert c.relays == sum(1 for r in log if r.sender != r.origin)


def test_transmission_log_is_opt_in() -> None:
    env = simpy.Environment()
    network = Network(
        env, nx.path_graph(3), ChannelConfig(), np.random.default_rng(0), lambda *_: None
    )
    network.send(0, Transmit(Msg(0), hops=None))
    env.run()
    assert network.transmission_log() == ()
    assert network.counters().transmissions == 3


@pytest.mark.parametrize(
    ("transmit", "needle"),
    [
        (Transmit(Msg(0), hops=0), "hops"),
        (Transmit(Msg(0), destination=0), "destination"),
        (Transmit(Msg(0), destination=7), "destination"),
    ],
)
def test_bad_transmits_are_rejected(transmit: Transmit, needle: str) -> None:
    env = simpy.Environment()
    network = Network(
        env, nx.path_graph(3), ChannelConfig(), np.random.default_rng(0), lambda *_: None
    )
    with pytest.raises(ValueError, match=needle):
        network.send(0, transmit)


def test_graph_nodes_must_be_indices() -> None:
    graph = nx.relabel_nodes(nx.path_graph(3), {0: 1, 1: 2, 2: 3})
    with pytest.raises(ValueError, match=r"0 \.\. n-1"):
        Network(
            simpy.Environment(), graph, ChannelConfig(), np.random.default_rng(0), lambda *_: None
        )
