"""CBAA over target slots: greedy fixed point, the slots x diameter bound, fault tolerance."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.runner import RunConfig, run
from netsim.swarm.verdict import EndReason
from protocol.base import Agent, Note, SetTimer, Transmit
from protocol.cbaa import (
    SEND_TIMER,
    SETTLE_TIMER,
    BidTable,
    CbaaAgent,
    CbaaConfig,
    filled_assignment,
    sequential_greedy,
    slot_targets,
)
from protocol.loopback import run_loopback
from protocol.problem import AllocationProblem

NAN = math.nan
# Few distinct values, so that equal scores (ties) are common; NaN = infeasible,
# negatives = feasible but not worth striking.
GAINS = st.one_of(
    st.sampled_from([NAN, NAN, -1.0, 1.0, 2.0, 2.0, 3.0, 5.0]),
    st.floats(0.5, 50.0, allow_nan=False),
)


@st.composite
def problems(draw: st.DrawFn, max_uavs: int = 7, max_targets: int = 4) -> AllocationProblem:
    """Random gain tables with ties, ineligible pairs and scarce slots (sum N_j > N_u)."""
    n_u = draw(st.integers(1, max_uavs))
    n_t = draw(st.integers(1, max_targets))
    gain = draw(st.lists(GAINS, min_size=n_u * n_t, max_size=n_u * n_t))
    required = draw(st.lists(st.integers(1, 3), min_size=n_t, max_size=n_t))
    return AllocationProblem.from_gains(
        np.reshape(gain, (n_u, n_t)), value=[10.0] * n_t, required=required
    )


@st.composite
def connected_graphs(draw: st.DrawFn, n: int) -> nx.Graph:
    """A random connected graph on n nodes: a random tree plus a few random chords."""
    graph = nx.empty_graph(n)
    for k in range(1, n):
        graph.add_edge(k, draw(st.integers(0, k - 1)))
    pairs = [(a, b) for a in range(n) for b in range(a + 1, n)]
    if pairs:
        graph.add_edges_from(draw(st.lists(st.sampled_from(pairs), max_size=n)))
    return graph


def neighbour_map(graph: nx.Graph) -> dict[int, list[int]]:
    return {k: sorted(graph[k]) for k in graph}


def assert_consensus_on_greedy(agents: list[CbaaAgent], problem: AllocationProblem) -> None:
    """Every table identical, equal to the greedy table, and conflict-free."""
    greedy = sequential_greedy(problem)
    for agent in agents:
        assert agent.winners == greedy
        assert agent.bids == agents[0].bids
    held = [k for k in greedy if k is not None]
    assert len(held) == len(set(held)), "a UAV holds two slots"
    for s, k in enumerate(greedy):
        j = slot_targets(problem.required)[s]
        if k is not None:
            assert problem.eligible[k, j]
            assert agents[0].bids[s] == problem.gain[k, j]


def assert_no_partial_target(decisions: tuple[int | None, ...], problem: AllocationProblem):
    for j, n_j in enumerate(problem.required):
        assert sum(d == j for d in decisions) in (0, n_j)


# --- the greedy reference and the outcome rule, by hand ------------------------------------


def test_greedy_is_greedy_not_optimal() -> None:
    # UAV0 takes T0 (10, the best pair) so UAV1 is left T1 (1): 11 < 9 + 8 optimal.
    problem = AllocationProblem.from_gains([[10.0, 9.0], [8.0, 1.0]], [10, 10], [1, 1])
    assert sequential_greedy(problem) == (0, 1)


def test_greedy_ties_go_to_lower_uav_then_lower_target() -> None:
    two_uavs = AllocationProblem.from_gains([[5.0], [5.0]], [10], [1])
    assert sequential_greedy(two_uavs) == (0,)
    two_targets = AllocationProblem.from_gains([[5.0, 5.0]], [10, 10], [1, 1])
    assert sequential_greedy(two_targets) == (0, None)


def test_greedy_fills_slots_in_order_and_partial_targets_are_dropped() -> None:
    # T0 (2 slots): UAV0 (4) then nobody else eligible; T1: UAV1 (2). T0 stays partial.
    problem = AllocationProblem.from_gains([[4.0, 1.0], [NAN, 2.0]], [10, 10], [2, 1])
    winners = sequential_greedy(problem)
    assert winners == (0, None, 1)
    assert filled_assignment(winners, slot_targets(problem.required), 2) == (None, 1)
    # Scarce (3 slots, 2 UAVs): both go to T0, T1 gets nothing.
    scarce = AllocationProblem.from_gains([[4.0, 1.0], [3.0, 2.0]], [10, 10], [2, 1])
    winners = sequential_greedy(scarce)
    assert winners == (0, 1, None)
    assert filled_assignment(winners, slot_targets(scarce.required), 2) == (0, 0)


def test_filled_assignment_rejects_bad_tables() -> None:
    with pytest.raises(ValueError, match="two slots"):
        filled_assignment((1, 1), (0, 1), 2)
    # With the bids, a UAV listed twice (a lost run of a split table) counts on its
    # latest, lowest bid; its other slot is empty.
    assert filled_assignment((1, 1), (0, 1), 2, bids=(5.0, 3.0)) == (None, 1)


def test_found_by_the_soak_a_split_table_missing_a_run_does_not_crash_the_agent() -> None:
    config = RunConfig(
        scenario="scarce:49x2:405993",
        topology="line",
        protocol="cbaa",
        latency="lognormal:0.01:0.5",
        loss=0.353,
        bitrate_bps=250000,
        mtu_bytes=252,
        seed=1814137495,
        until_s=120,
        kills=((27, 0.575), (30, 0.303), (36, 0.96)),
        mac="slotted-aloha",
        reception="logdistance",
        fading="rayleigh",
        static_topology=True,
        fly=False,
    )
    result = run(config)  # raised "UAV index 23 holds two slots"
    assert result.end_reason in {r.value for r in EndReason}
    with pytest.raises(ValueError, match="slots"):
        filled_assignment((1,), (0, 1), 2)
    with pytest.raises(ValueError, match="UAV index"):
        filled_assignment((2, None), (0, 1), 2)


# --- perfect channel: CBAA ends at the greedy table ------------------------------------------


@settings(max_examples=80, deadline=None)
@given(problem=problems(), data=st.data(), seed=st.integers(0, 2**32 - 1))
def test_perfect_channel_converges_to_greedy(problem, data, seed) -> None:
    n = problem.n_uavs
    complete = data.draw(st.booleans())
    neighbours = None if complete else neighbour_map(data.draw(connected_graphs(n)))
    agents = [CbaaAgent(k, problem) for k in range(n)]
    assert all(isinstance(a, Agent) for a in agents)
    run = run_loopback(agents, np.random.default_rng(seed), neighbours=neighbours)
    assert run.quiescent, "agents kept talking"
    assert all(run.finished)
    assert_consensus_on_greedy(agents, problem)
    expected = filled_assignment(sequential_greedy(problem), slot_targets(problem.required), n)
    assert run.decisions == expected
    assert_no_partial_target(run.decisions, problem)
    kinds = {kind for _, _, kind, _ in run.notes}
    assert kinds <= {"bid", "outbid", "commit"}
    assert sum(kind == "commit" for _, _, kind, _ in run.notes) == n


# --- the bound: slots x diameter rounds of synchronous exchange --------------------------------


def synchronous_rounds(
    agents: list[CbaaAgent], graph: nx.Graph, rng: np.random.Generator, max_rounds: int
) -> tuple[list[tuple[tuple[int | None, ...], ...]], int]:
    """Run rounds: deliver last round's broadcasts to neighbours, then flush coalesced sends.

    Returns the tables of all agents after every round (index 0: after ``start``)
    and the number of rounds until nobody had anything left to send.
    """
    outbox: list[tuple[int, BidTable]] = []
    armed: set[int] = set()

    def collect(k: int, actions: list) -> None:
        for action in actions:
            if isinstance(action, Transmit):
                assert action.destination is None and action.hops == 1
                outbox.append((k, action.message))
                collect(k, agents[k].on_transmitted(0.0))  # the radio is instant here
            elif isinstance(action, SetTimer) and action.key == SEND_TIMER:
                armed.add(k)

    for k, agent in enumerate(agents):
        collect(k, agent.start(0.0))
    history = [tuple(a.winners for a in agents)]
    for r in range(1, max_rounds + 1):
        if not outbox and not armed:
            return history, r - 1
        deliveries = [(k, m) for sender, m in outbox for k in graph[sender]]
        outbox.clear()
        for i in rng.permutation(len(deliveries)):
            receiver, message = deliveries[i]
            collect(receiver, agents[receiver].on_message(message, float(r)))
        for k in sorted(armed):
            armed.discard(k)
            collect(k, agents[k].on_timer(SEND_TIMER, float(r)))
        history.append(tuple(a.winners for a in agents))
    raise AssertionError(f"still talking after {max_rounds} rounds")


@settings(max_examples=80, deadline=None)
@given(problem=problems(max_uavs=8), data=st.data(), seed=st.integers(0, 2**32 - 1))
def test_consensus_within_slots_times_diameter_rounds(problem, data, seed) -> None:
    n = problem.n_uavs
    graph = data.draw(connected_graphs(n))
    diameter = nx.diameter(graph)
    config = CbaaConfig(repeats=0)  # rounds, not timers, carry the exchange here
    agents = [CbaaAgent(k, problem, config) for k in range(n)]
    history, silent_after = synchronous_rounds(
        agents, graph, np.random.default_rng(seed), max_rounds=10 * n * len(problem.required) + 10
    )
    greedy = sequential_greedy(problem)
    consensus = next(r for r, tables in enumerate(history) if set(tables) == {greedy})
    assert all(set(tables) == {greedy} for tables in history[consensus:]), "consensus broke"
    picks = sum(k is not None for k in greedy)
    n_slots = int(problem.required.sum())
    # The proof in the module docstring gives picks x D, which implies slots x D.
    assert consensus <= picks * diameter <= n_slots * diameter
    assert silent_after <= consensus + 1


def test_line_needs_information_to_cross_the_diameter() -> None:
    # One slot, the best bidder at one end of a line of 5: the far end learns of it
    # only after 4 = D rounds, so consensus takes exactly D rounds (the bound for
    # one slot is tight).
    problem = AllocationProblem.from_gains([[9.0], [1.0], [2.0], [3.0], [4.0]], [10], [1])
    agents = [CbaaAgent(k, problem, CbaaConfig(repeats=0)) for k in range(5)]
    history, _ = synchronous_rounds(agents, nx.path_graph(5), np.random.default_rng(0), 50)
    consensus = next(r for r, tables in enumerate(history) if set(tables) == {(0,)})
    assert consensus == 4


# --- faults -------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    problem=problems(),
    tables=st.data(),
    order_seed=st.integers(0, 2**32 - 1),
)
def test_merging_is_idempotent_and_commutative(problem, tables, order_seed) -> None:
    # Tables from real bids: random UAVs on random slots with their own scores.
    s_of = slot_targets(problem.required)
    # Tables of senders 1..4 over the other UAVs' real scores (agent 0 never bids here).
    messages = []
    for sender in range(1, 5):
        winners, bids = [], []
        for j in s_of:
            k = tables.draw(st.sampled_from([None, *range(1, problem.n_uavs)]))
            ok = k is not None and problem.eligible[k, j]
            winners.append(k if ok else None)
            bids.append(float(problem.gain[k, j]) if ok else 0.0)
        messages.append(BidTable(sender, tuple(winners), tuple(bids)))
    # Per slot: the highest bid, equal bids to the lower UAV index, anything beats empty.
    best = [
        max(
            (
                (m.bids[s], -m.winners[s], m.winners[s])
                for m in messages
                if m.winners[s] is not None
            ),
            default=(0.0, 0, None),
        )
        for s in range(len(s_of))
    ]
    expected = (tuple(b[2] for b in best), tuple(b[0] for b in best))
    rng = np.random.default_rng(order_seed)
    for _ in range(3):
        agent = CbaaAgent(0, problem)
        batch = messages + [messages[i] for i in rng.integers(len(messages), size=3)]
        for i in rng.permutation(len(batch)):
            agent.on_message(batch[i], 0.0)
        assert (agent.winners, agent.bids) == expected


@settings(max_examples=40, deadline=None)
@given(problem=problems(), data=st.data(), seed=st.integers(0, 2**32 - 1))
def test_duplicates_and_reordering_change_nothing(problem, data, seed) -> None:
    n = problem.n_uavs
    neighbours = neighbour_map(data.draw(connected_graphs(n)))
    agents = [CbaaAgent(k, problem) for k in range(n)]
    run = run_loopback(agents, np.random.default_rng(seed), neighbours=neighbours, duplicate_p=0.4)
    assert run.quiescent and all(run.finished)
    assert_consensus_on_greedy(agents, problem)
    assert run.decisions == filled_assignment(
        sequential_greedy(problem), slot_targets(problem.required), n
    )


@settings(max_examples=40, deadline=None)
@given(
    problem=problems(),
    data=st.data(),
    seed=st.integers(0, 2**32 - 1),
    drop_p=st.sampled_from([0.1, 0.3, 0.6, 0.9]),
)
def test_with_drops_every_agent_finishes_within_max_time(problem, data, seed, drop_p) -> None:
    n = problem.n_uavs
    neighbours = neighbour_map(data.draw(connected_graphs(n)))
    config = CbaaConfig(settle_s=0.3, max_time_s=2.0)
    agents = [CbaaAgent(k, problem, config) for k in range(n)]
    run = run_loopback(agents, np.random.default_rng(seed), neighbours=neighbours, drop_p=drop_p)
    assert run.quiescent, "agents kept talking"
    assert all(run.finished)
    commits = {uav: t for t, uav, kind, _ in run.notes if kind == "commit"}
    assert sorted(commits) == list(range(n))
    assert max(commits.values()) <= config.max_time_s
    for t, uav, _ in run.decision_changes:
        assert t <= commits[uav], "a decision changed after its commit"


def test_isolated_agents_settle_alone() -> None:
    # Every message lost: each UAV holds slot 1 of its best target in its own table,
    # so it decides on it only when that target needs one UAV, at exactly settle_s.
    problem = AllocationProblem.from_gains([[5.0, 3.0], [1.0, 4.0], [NAN, 2.0]], [10, 10], [1, 2])
    config = CbaaConfig(settle_s=0.7)
    agents = [CbaaAgent(k, problem, config) for k in range(3)]
    run = run_loopback(agents, np.random.default_rng(1), drop_p=1.0)
    assert run.decisions == (0, None, None)
    commits = [(t, uav) for t, uav, kind, _ in run.notes if kind == "commit"]
    assert sorted(commits) == [(0.7, 0), (0.7, 1), (0.7, 2)]


def test_hard_bound_cuts_settling_short() -> None:
    problem = AllocationProblem.from_gains([[5.0], [4.0], [3.0]], [10], [1])
    config = CbaaConfig(settle_s=5.0, max_time_s=1.0)
    agents = [CbaaAgent(k, problem, config) for k in range(3)]
    run = run_loopback(agents, np.random.default_rng(2))
    commit_times = [t for t, _, kind, _ in run.notes if kind == "commit"]
    assert commit_times == pytest.approx([1.0, 1.0, 1.0])
    assert run.decisions == (0, None, None)


def test_finished_agent_keeps_its_decision_but_still_answers() -> None:
    problem = AllocationProblem.from_gains([[3.0], [5.0]], [10], [1])
    weak = CbaaAgent(0, problem)
    actions = weak.start(0.0)
    assert [a.kind for a in actions if isinstance(a, Note)] == ["bid"]
    weak.on_transmitted(0.0)  # the radio took its bid
    weak.on_timer(SETTLE_TIMER, 1.0)
    assert weak.finished and weak.decision == 0
    strong = BidTable(sender=1, winners=(1,), bids=(5.0,))
    actions = weak.on_message(strong, 2.0)
    assert [a.kind for a in actions if isinstance(a, Note)] == ["outbid"]
    assert SetTimer(SEND_TIMER, CbaaConfig().coalesce_s) in actions
    assert not any(isinstance(a, SetTimer) and a.key == SETTLE_TIMER for a in actions)
    sent = weak.on_timer(SEND_TIMER, 2.002)
    tables = [a.message for a in sent if isinstance(a, Transmit)]
    assert tables == [BidTable(0, (1,), (5.0,))]  # relays the news, does not re-bid
    assert weak.decision == 0 and weak.finished
    weak.on_transmitted(2.002)
    # A neighbour that missed the news gets an answer; one that has it gets silence.
    assert SetTimer(SEND_TIMER, 0.002) in weak.on_message(BidTable(1, (None,), (0.0,)), 3.0)
    weak.on_timer(SEND_TIMER, 3.002)
    assert weak.on_message(strong, 4.0) == []


def test_outbid_notes_and_a_quiet_end() -> None:
    problem = AllocationProblem.from_gains([[3.0], [5.0]], [10], [1])
    agents = [CbaaAgent(k, problem) for k in range(2)]
    run = run_loopback(agents, np.random.default_rng(3))
    assert run.quiescent and run.decisions == (None, 0)
    notes = {(uav, kind) for _, uav, kind, _ in run.notes}
    assert notes == {(0, "bid"), (1, "bid"), (0, "outbid"), (0, "commit"), (1, "commit")}
    # Both bid at once (2 tables) and cross: UAV 0 learns it is outbid and sends its
    # new table, UAV 1 answers UAV 0's stale bid (2 more); each bid table and UAV 0's
    # change are repeated, but UAV 0's second cycle restarts its first: 2 cycles.
    assert run.transmissions == 4 + 2 * CbaaConfig().repeats


# --- knowledge, encoding, validation ------------------------------------------------------


def test_agent_reads_only_its_own_row() -> None:
    rng = np.random.default_rng(4)
    base = rng.uniform(1.0, 9.0, size=(4, 3))
    other = rng.uniform(1.0, 9.0, size=(4, 3))
    other[2] = base[2]
    a, b = (AllocationProblem.from_gains(g, [10, 10, 10], [1, 2, 1]) for g in (base, other))
    first, second = CbaaAgent(2, a), CbaaAgent(2, b)
    assert first.start(0.0) == second.start(0.0)
    probe = BidTable(0, (0, None, 1, 3), (9.5, 0.0, 0.5, 0.1))
    assert first.on_message(probe, 0.1) == second.on_message(probe, 0.1)
    assert first.on_timer(SEND_TIMER, 0.2) == second.on_timer(SEND_TIMER, 0.2)


def test_message_size_is_header_plus_winner_and_bid_per_slot() -> None:
    problem = AllocationProblem.from_gains([[5.0, 3.0]], [10, 10], [3, 2])
    (transmit,) = [a for a in CbaaAgent(0, problem).start(0.0) if isinstance(a, Transmit)]
    assert transmit.destination is None and transmit.hops == 1
    # 1 (kind) + 2 (sender) + 2 (first slot) + 2 (slot count) + 5 slots x (2 winner + 8 bid)
    assert transmit.message.size_bytes == 7 + 5 * 10


def test_a_table_waits_for_the_radio_instead_of_queueing_behind_the_last() -> None:
    problem = AllocationProblem.from_gains([[3.0], [5.0]], [10], [1])
    agent = CbaaAgent(0, problem)
    assert any(isinstance(a, Transmit) for a in agent.start(0.0))
    agent.on_message(BidTable(1, (1,), (5.0,)), 0.001)  # outbid while the radio is busy
    assert not any(isinstance(a, Transmit) for a in agent.on_timer(SEND_TIMER, 0.003))
    (later,) = [a.message for a in agent.on_transmitted(0.004) if isinstance(a, Transmit)]
    assert later.winners == (1,)  # the table as it is when the radio frees


def test_a_table_larger_than_the_mtu_goes_in_runs_of_slots() -> None:
    problem = AllocationProblem.from_gains([[5.0, 3.0]], [10, 10], [6, 5])  # 11 slots
    agent = CbaaAgent(0, problem, mtu_bytes=64)  # (64 - 7) // 10 = 5 slots a frame
    frames = [a.message for a in agent.start(0.0) if isinstance(a, Transmit)]
    assert [(f.first, len(f.winners)) for f in frames] == [(0, 5), (5, 5), (10, 1)]
    assert max(f.size_bytes for f in frames) <= 64
    # Runs merge like whole tables: a receiver of all three holds the sender's table.
    receiver = CbaaAgent(0, AllocationProblem.from_gains([[NAN, NAN]], [10, 10], [6, 5]))
    for frame in frames:
        receiver.on_message(BidTable(1, frame.winners, frame.bids, first=frame.first), 0.0)
    assert receiver.winners == agent.winners
    with pytest.raises(ValueError, match="covers slots"):
        receiver.on_message(BidTable(1, (0,) * 5, (1.0,) * 5, first=8), 0.0)


def test_commit_waits_for_neighbours_to_agree_and_gives_up_on_silent_ones() -> None:
    """UAV 0 hears UAV 1's stale table, then silence: it probes, then takes UAV 1 to be gone."""
    problem = AllocationProblem.from_gains([[5.0], [4.0]], [10], [1])
    config = CbaaConfig(settle_s=1.0, probes=2)
    agent = CbaaAgent(0, problem, config)
    agent.start(0.0)
    agent.on_message(BidTable(1, (None,), (0.0,)), 0.01)  # lacks our bid: disagrees
    assert agent.decision is None  # nothing promised before the commit
    times = [1.0, 1.5, 2.0]
    agent.on_transmitted(0.0)
    for t in times[:-1]:
        actions = agent.on_timer(SETTLE_TIMER, t)
        probes = [a.message for a in actions if isinstance(a, Transmit)]
        assert probes and all(p.probe for p in probes) and not agent.finished
        agent.on_transmitted(t)
    agent.on_timer(SETTLE_TIMER, times[-1])
    assert agent.finished and agent.decision == 0
    # An agreeing neighbour lets it commit at the first settle instead.
    agent = CbaaAgent(0, problem, config)
    agent.start(0.0)
    agent.on_message(BidTable(1, (0,), (5.0,)), 0.01)
    assert (
        next(a for a in agent.on_timer(SETTLE_TIMER, 1.0) if isinstance(a, Note)).kind == "commit"
    )


def test_a_probe_is_answered_even_by_an_agreeing_neighbour() -> None:
    problem = AllocationProblem.from_gains([[5.0], [4.0]], [10], [1])
    agent = CbaaAgent(1, problem)
    agent.on_message(BidTable(0, (0,), (5.0,)), 0.0)
    agent.on_timer(SEND_TIMER, 0.002)
    answer = agent.on_message(BidTable(0, (0,), (5.0,), probe=True), 0.1)
    assert SetTimer(SEND_TIMER, CbaaConfig().coalesce_s) in answer


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("coalesce_s", -0.1),
        ("rebroadcast_s", 0.0),
        ("settle_s", -1.0),
        ("max_time_s", NAN),
        ("repeats", -1),
        ("repeats", 1.5),
        ("probes", 0),
    ],
)
def test_config_rejects_bad_values(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=field):
        CbaaConfig(**{field: value})


def test_bad_input_is_named() -> None:
    problem = AllocationProblem.from_gains([[5.0], [4.0]], [10], [2])
    with pytest.raises(ValueError, match="uav"):
        CbaaAgent(2, problem)
    agent = CbaaAgent(0, problem)
    with pytest.raises(ValueError, match="slots"):
        agent.on_message(BidTable(1, (1, None, None), (4.0, 0.0, 0.0)), 0.0)
    with pytest.raises(ValueError, match="bids"):
        BidTable(1, (1, None), (4.0,))
    with pytest.raises(TypeError, match="foreign"):
        agent.on_message(Note("bid", "x"), 0.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="timer"):
        agent.on_timer("nonsense", 0.0)
