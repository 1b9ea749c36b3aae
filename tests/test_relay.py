"""Backbone relaying: the coverage condition, and DCSDM deciding with fewer forwarders."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from netsim.runner import RunConfig, run
from protocol.dcsdm import mask_of, solve_reference
from protocol.dcsdm_agent import DcsdmAgent, DcsdmConfig, Relay, covered_by_higher
from protocol.gossip import SharedRounds
from protocol.loopback import run_loopback
from protocol.problem import AllocationProblem

# The loopback network is infinitely fast: a forwarding delay longer than the relay
# decision's refresh (10 ms) lets the relays change while the swarm decides.
BACKBONE = DcsdmConfig(relay=Relay.BACKBONE, forward_delay_s=0.02)


def relays_of(graph: nx.Graph) -> set[int]:
    """The UAVs that must forward, each judging from its true neighbours' true lists."""
    lists = {v: mask_of(graph[v]) for v in graph}
    return {v for v in graph if not covered_by_higher(v, lists[v], {k: lists[k] for k in graph[v]})}


@st.composite
def range_graphs(draw) -> nx.Graph:
    """Connected unit-disk graphs of up to 40 UAVs, sparse to complete."""
    n = draw(st.integers(1, 40))
    radius = draw(st.floats(0.15, 1.5))
    seed = draw(st.integers(0, 2**32 - 1))
    graph = nx.random_geometric_graph(n, radius, seed=seed)
    giant = max(nx.connected_components(graph), key=len)
    return nx.convert_node_labels_to_integers(graph.subgraph(giant))


@settings(max_examples=300, deadline=None)
@given(graph=range_graphs())
def test_the_relays_form_a_connected_dominating_set(graph):
    relays = relays_of(graph)
    assert relays and nx.is_dominating_set(graph, relays)
    assert nx.is_connected(graph.subgraph(relays))


def test_on_a_dense_graph_a_third_of_the_uavs_relay():
    """The family's 1,000-UAV graph density: the coverage condition keeps about a third.

    (A greedy connected dominating set of the family's own 1,000-UAV graph has 12 %; this
    local rule, in which each UAV judges from two hops, keeps 32 % of it.)
    """
    graph = nx.random_geometric_graph(1000, 0.073, seed=1)  # mean degree about 16
    giant = graph.subgraph(max(nx.connected_components(graph), key=len))
    share = len(relays_of(giant)) / giant.number_of_nodes()
    assert 0.2 < share < 0.45


def test_a_star_leaves_forwarding_to_its_centre_and_a_line_to_its_inner_uavs():
    assert relays_of(nx.star_graph(6)) == {0}
    assert relays_of(nx.path_graph(5)) == {1, 2, 3}


def test_a_uav_relays_while_a_neighbours_list_is_missing():
    # UAV 0 hears 1 and 2; 2 would cover it, but 1 has sent no list yet.
    assert covered_by_higher(0, 0b110, {1: 0b101, 2: 0b1011})
    assert not covered_by_higher(0, 0b110, {1: None, 2: 0b1011})


def agents_on(problem: AllocationProblem, config: DcsdmConfig) -> list[DcsdmAgent]:
    store = SharedRounds()
    return [DcsdmAgent(k, problem, config, store) for k in range(problem.n_uavs)]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph=range_graphs(), seed=st.integers(0, 2**32 - 1), data=st.data())
def test_backbone_agents_reach_the_reference_decision_on_a_range_graph(graph, seed, data):
    n = graph.number_of_nodes()
    rng = np.random.default_rng(seed)
    n_t = data.draw(st.integers(1, 4))
    gain = np.round(rng.uniform(-20, 90, (n, n_t)), -1)
    required = [data.draw(st.integers(1, 3)) for _ in range(n_t)]
    problem = AllocationProblem.from_gains(gain.tolist(), [200.0] * n_t, required)
    reference = solve_reference(problem, BACKBONE.rules)
    agents = agents_on(problem, BACKBONE)
    neighbours = {v: list(graph[v]) for v in graph}
    result = run_loopback(agents, rng, neighbours=neighbours)
    assert result.quiescent and all(result.finished)
    assert result.decisions == reference.assignment
    assert {a.view for a in agents} == {reference.assignment}
    assert not any(kind == "timeout" for _, _, kind, _ in result.notes)
    # The relays at the end hold lists of the whole graph: the true ones and perhaps a
    # few that last decided before every list had arrived, but never all when some
    # UAV need not relay.
    relaying = {a.uav for a in agents if a.relaying}
    assert relaying >= relays_of(graph)
    assert relaying != set(graph) or relays_of(graph) == set(graph)


def test_a_pull_that_comes_again_is_answered_by_every_neighbour():
    """Four UAVs that all hear each other, except that UAV 0 never hears UAV 3.

    The lists make UAV 3 the only relay (highest priority, it covers everyone), and UAVs
    1 and 2 non-relays, which forward no one's records. So UAV 3's records reach UAV 0
    only when UAV 0, having seen them in a neighbour's summary, pulls twice with the same
    summary: the second pull is answered by every neighbour, and no round times out.
    """
    gain = [[80, 60], [30, 70], [40, 80], [90, 30]]
    problem = AllocationProblem.from_gains(gain, [100, 100], [2, 2])
    reference = solve_reference(problem, BACKBONE.rules)
    agents = agents_on(problem, BACKBONE)
    result = run_loopback(
        agents,
        np.random.default_rng(0),
        drop_if=lambda receiver, message: receiver == 0 and message.sender == 3,
    )
    assert result.quiescent and all(result.finished)
    assert {a.view for a in agents} == {reference.assignment}
    assert not any(kind == "timeout" for _, _, kind, _ in result.notes)
    assert [a.relaying for a in agents] == [False, False, False, True]


@pytest.fixture(scope="module")
def hundred() -> dict[str, object]:
    return {
        relay: run(RunConfig(scenario="random:100x10:0", relay=relay, fly=False))
        for relay in ("all", "backbone")
    }


def test_backbone_relaying_decides_the_same_with_half_the_frames(hundred):
    flood, backbone = hundred["all"], hundred["backbone"]
    assert flood.converged and backbone.converged
    assert backbone.assignment == flood.assignment == backbone.reference
    assert backbone.sim.counters.transmissions < 0.7 * flood.sim.counters.transmissions
    assert backbone.sim.counters.bytes_sent < 0.7 * flood.sim.counters.bytes_sent
    assert backbone.sim.counters.max_frame_bytes <= backbone.config.mtu_bytes
    assert backbone.to_json()["config"]["relay"] == "backbone"


def test_relay_is_refused_for_cbaa():
    from netsim.errors import UserError

    with pytest.raises(UserError, match="--relay"):
        run(RunConfig(protocol="cbaa", relay="backbone", fly=False))
