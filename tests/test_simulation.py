"""UAV hosts and the run loop, driven by toy agents: convergence, time bound, timers, kills."""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.radio.channel import ChannelConfig, ConstantLatency, ExponentialLatency
from netsim.swarm.simulation import (
    LIVELOCK_WINDOW_S,
    DecisionChange,
    EndReason,
    LivelockError,
    LogEntry,
    livelock_events,
    simulate,
)
from protocol.base import Action, Note, SetTimer, Transmit

LATENCY_S = 0.005
CHANNEL = ChannelConfig(latency=ConstantLatency(LATENCY_S), ttl=64)


@dataclass(frozen=True)
class Hello:
    sender: int
    size_bytes: int = 32


@dataclass
class HearAll:
    """Floods a hello at start (and every ``period_s`` if given, forever).

    ``decision`` is the smallest UAV index heard so far (itself included), so the
    swarm "decides" on UAV 0 once its hello has crossed the network; ``finished``
    once it has heard from all ``n``.
    """

    uav: int
    n: int
    period_s: float | None = None
    heard: set[int] = field(default_factory=set)
    calls: list[tuple[str, float]] = field(default_factory=list)
    decision: int | None = None

    @property
    def finished(self) -> bool:
        return len(self.heard) == self.n

    def _hello(self) -> list[Action]:
        again = [SetTimer("again", self.period_s)] if self.period_s else []
        return [Transmit(Hello(self.uav), hops=None), *again]

    def start(self, now_s: float) -> list[Action]:
        self.calls.append(("start", now_s))
        self.heard.add(self.uav)
        self.decision = self.uav
        return self._hello()

    def on_message(self, message: Hello, now_s: float) -> list[Action]:
        self.calls.append(("message", now_s))
        self.heard.add(message.sender)
        self.decision = min(self.heard)
        return []

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        self.calls.append((key, now_s))
        return self._hello()


def swarm(n: int, period_s: float | None = None) -> list[HearAll]:
    return [HearAll(k, n, period_s) for k in range(n)]


@st.composite
def connected_graphs(draw, max_nodes: int = 14) -> nx.Graph:
    n = draw(st.integers(2, max_nodes))
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    for v in range(1, n):
        graph.add_edge(v, draw(st.integers(0, v - 1)))
    extra = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=n))
    graph.add_edges_from((a, b) for a, b in extra if a != b)
    return graph


@given(graph=connected_graphs())
@settings(max_examples=30, deadline=None)
def test_lossless_run_converges_at_the_times_the_graph_dictates(graph: nx.Graph) -> None:
    n = graph.number_of_nodes()
    agents = swarm(n)
    result = simulate(agents, graph, CHANNEL, np.random.default_rng(0), until_s=10.0)
    eccentricity = nx.eccentricity(graph)
    assert result.converged and result.end_reason is EndReason.CONVERGED
    assert result.decisions == (0,) * n
    # UAV v has heard everyone once the farthest hello arrived, after ecc(v) hops.
    assert result.finish_times_s == pytest.approx([eccentricity[v] * LATENCY_S for v in range(n)])
    # The last decision change is UAV 0's hello reaching the node farthest from it.
    assert result.decision_time_s == pytest.approx(eccentricity[0] * LATENCY_S)
    # The run waits for the last relayed copies, one hop past the diameter.
    assert result.end_s == pytest.approx((nx.diameter(graph) + 1) * LATENCY_S)
    # n start events, then one event per transmission (constant latency), n per flood.
    assert result.counters.transmissions == n * n
    assert result.simpy_events == n + n * n
    assert result.network.connected and result.network.nodes == n


def test_decision_changes_on_a_line_are_recorded_in_time_order() -> None:
    n = 6
    result = simulate(swarm(n), nx.path_graph(n), CHANNEL, np.random.default_rng(0), until_s=1.0)
    # UAV i starts on itself, then hears i-1, i-2, ..., 0, one hop (one latency) apart.
    expected = [DecisionChange(0.0, i, i) for i in range(n)] + [
        DecisionChange(h * LATENCY_S, i, i - h) for h in range(1, n) for i in range(h, n)
    ]
    assert [(c.uav, c.decision) for c in result.decision_changes] == [
        (c.uav, c.decision) for c in expected
    ]
    assert [c.t_s for c in result.decision_changes] == pytest.approx([c.t_s for c in expected])
    assert result.decision_time_s == pytest.approx((n - 1) * LATENCY_S)


def test_total_loss_ends_at_the_time_bound_without_converging() -> None:
    n = 5
    channel = ChannelConfig(loss=1.0)
    result = simulate(
        swarm(n, period_s=0.1), nx.complete_graph(n), channel, np.random.default_rng(1), 3.0
    )
    assert not result.converged and result.end_reason is EndReason.TIME_BOUND
    assert result.end_s == 3.0
    assert result.counters.receptions == 0 and result.counters.dropped > 0
    assert result.finish_times_s == (None,) * n
    assert result.decisions == tuple(range(n))
    assert result.decision_time_s == 0.0


def test_a_run_with_nothing_left_to_happen_is_stalled() -> None:
    n = 4
    result = simulate(
        swarm(n), nx.complete_graph(n), ChannelConfig(loss=1.0), np.random.default_rng(1), 3.0
    )
    assert result.end_reason is EndReason.STALLED and not result.converged
    assert result.end_s == 0.0


def _lossy(seed: int):
    n = 8
    channel = ChannelConfig(latency=ExponentialLatency(0.004), loss=0.3)
    return simulate(
        swarm(n, period_s=0.05), nx.cycle_graph(n), channel, np.random.default_rng(seed), 20.0
    )


def test_periodic_rebroadcast_converges_under_loss() -> None:
    result = _lossy(2)
    assert result.converged
    assert result.decisions == (0,) * 8
    assert result.counters.dropped > 0
    assert result.end_s >= max(result.finish_times_s)


def test_same_seed_same_result_different_seed_different_result() -> None:
    assert _lossy(3) == _lossy(3)
    assert _lossy(3) != _lossy(4)


@dataclass
class TimerProbe:
    """Checks re-arming: 'a' set for t=10, re-armed at t=1 for t=2, then for t=22."""

    uav: int = 0
    calls: list[tuple[str, float]] = field(default_factory=list)
    decision: int | None = None

    @property
    def finished(self) -> bool:
        return sum(1 for key, _ in self.calls if key == "a") == 2

    def start(self, now_s: float) -> list[Action]:
        return [SetTimer("a", 10.0), SetTimer("b", 1.0)]

    def on_message(self, message: object, now_s: float) -> list[Action]:
        raise AssertionError("nobody sends anything")

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        self.calls.append((key, now_s))
        self.decision = len(self.calls)
        again = [SetTimer("a", 1.0 if key == "b" else 20.0)] if len(self.calls) < 3 else []
        return [Note("tick", f"{key} fired"), *again]


def test_rearmed_timers_forget_their_old_expiry() -> None:
    probe = TimerProbe()
    graph = nx.empty_graph(1)
    result = simulate([probe], graph, CHANNEL, np.random.default_rng(0), until_s=100.0)
    assert probe.calls == [("b", 1.0), ("a", 2.0), ("a", 22.0)]
    assert result.converged and result.end_s == 22.0
    assert result.finish_times_s == (22.0,)
    assert result.log == (
        LogEntry(1.0, 0, "tick", "b fired"),
        LogEntry(2.0, 0, "tick", "a fired"),
        LogEntry(22.0, 0, "tick", "a fired"),
    )
    assert [c.t_s for c in result.decision_changes] == [1.0, 2.0, 22.0]


def test_killing_the_middle_of_a_line_cuts_it_in_two() -> None:
    n, middle = 9, 4
    agents = swarm(n, period_s=0.1)
    result = simulate(
        agents, nx.path_graph(n), CHANNEL, np.random.default_rng(0), 2.0, kills={middle: 0.0}
    )
    assert result.end_reason is EndReason.TIME_BOUND
    assert [a.heard for a in agents[:middle]] == [set(range(middle))] * middle
    assert [a.heard for a in agents[middle + 1 :]] == [set(range(middle + 1, n))] * (n - middle - 1)
    assert agents[middle].calls == []  # killed at t = 0: never started
    assert result.alive == tuple(v != middle for v in range(n))
    assert result.node_counters[middle].transmissions == 0
    assert LogEntry(0.0, middle, "kill", "UAV killed") in result.log


def test_a_uav_killed_mid_run_stops_and_is_left_out() -> None:
    # Line 0-1-2-3: UAV 0 dies at 7 ms, after its hello left and before it heard 2 or 3.
    agents = swarm(4, period_s=0.05)
    kill_s = 0.007
    result = simulate(
        agents, nx.path_graph(4), CHANNEL, np.random.default_rng(0), 1.0, kills={0: kill_s}
    )
    assert result.converged  # the three live UAVs heard everyone, UAV 0 included
    assert all(t <= kill_s for _, t in agents[0].calls)
    assert agents[0].heard == {0, 1}
    assert result.finish_times_s[0] is None
    assert result.decisions[1:] == (0, 0, 0)
    assert result.decision_time_s == pytest.approx(3 * LATENCY_S)
    assert result.alive == (False, True, True, True)


@dataclass
class Flipper:
    """Decides on itself, changes its mind to None at ``flip_s``; may never finish."""

    uav: int
    flip_s: float
    finishes: bool = True
    decision: int | None = None
    flipped: bool = False

    @property
    def finished(self) -> bool:
        return self.flipped and self.finishes

    def start(self, now_s: float) -> list[Action]:
        self.decision = self.uav
        return [SetTimer("flip", self.flip_s)]

    def on_message(self, message: object, now_s: float) -> list[Action]:
        return []

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        self.flipped, self.decision = True, None
        return []


def test_decision_time_counts_only_uavs_alive_at_the_end() -> None:
    agents = [Flipper(0, 1.0), Flipper(1, 2.0, finishes=False)]
    result = simulate(
        agents, nx.path_graph(2), CHANNEL, np.random.default_rng(0), 10.0, kills={1: 3.0}
    )
    assert result.converged and result.end_s == 3.0
    assert result.decision_time_s == 1.0
    assert result.decisions == (None, None)
    assert [(c.t_s, c.uav) for c in result.decision_changes] == [
        (0.0, 0),
        (0.0, 1),
        (1.0, 0),
        (2.0, 1),
    ]


def test_transmission_log_is_opt_in() -> None:
    n = 4
    graph = nx.complete_graph(n)
    quiet = simulate(swarm(n), graph, CHANNEL, np.random.default_rng(0), 1.0)
    logged = simulate(
        swarm(n), graph, CHANNEL, np.random.default_rng(0), 1.0, log_transmissions=True
    )
    assert quiet.transmissions == ()
    assert len(logged.transmissions) == logged.counters.transmissions == n * n
    assert {r.kind for r in logged.transmissions} == {"Hello"}


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"until_s": 0.0}, "until_s"),
        ({"until_s": float("inf")}, "until_s"),
        ({"kills": {5: 1.0}}, "kills"),
        ({"kills": {0: -1.0}}, "kills"),
    ],
)
def test_bad_run_inputs_are_rejected(kwargs: dict, needle: str) -> None:
    options = {"until_s": 1.0, **kwargs}
    with pytest.raises(ValueError, match=needle):
        simulate(swarm(3), nx.path_graph(3), CHANNEL, np.random.default_rng(0), **options)


def test_agents_and_graph_must_match() -> None:
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match=r"agents\[1\]\.uav"):
        simulate([HearAll(0, 2), HearAll(0, 2)], nx.path_graph(2), CHANNEL, rng, 1.0)
    with pytest.raises(ValueError, match="graph nodes"):
        simulate(swarm(3), nx.path_graph(4), CHANNEL, rng, 1.0)


def test_agent_mistakes_are_loud() -> None:
    @dataclass
    class Bad:
        uav: int
        reply: object
        decision: int | None = None
        finished: bool = False

        def start(self, now_s: float) -> list:
            return [self.reply]

    rng = np.random.default_rng(0)
    with pytest.raises(TypeError, match="not an Action"):
        simulate([Bad(0, "hello")], nx.empty_graph(1), CHANNEL, rng, 1.0)
    with pytest.raises(ValueError, match="delay_s"):
        simulate([Bad(0, SetTimer("t", -1.0))], nx.empty_graph(1), CHANNEL, rng, 1.0)


def test_a_killed_uavs_timers_are_void() -> None:
    # Nobody can finish (they wait for a UAV that does not exist), so the run lasts.
    agents = [HearAll(k, n=4, period_s=0.05) for k in range(3)]
    result = simulate(
        agents, nx.complete_graph(3), CHANNEL, np.random.default_rng(0), 1.0, kills={1: 0.12}
    )
    assert result.end_reason is EndReason.TIME_BOUND
    timer_times = [t for key, t in agents[1].calls if key == "again"]
    assert timer_times == pytest.approx([0.05, 0.10])
    assert max(t for key, t in agents[0].calls if key == "again") > 0.9  # live timers go on
    # UAV 1 sent at 0, 0.05 and 0.10: three floods of its own, nothing after it died.
    assert result.node_counters[1].originated == 3


@dataclass
class Ticker:
    """Never finishes: re-arms one timer ``delay_s`` after each expiry, ``fired`` counts."""

    uav: int
    delay_s: float
    fired: int = 0
    decision: int | None = None
    finished: bool = False

    def start(self, now_s: float) -> list[Action]:
        return [SetTimer("tick", self.delay_s)]

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        self.fired += 1
        return [SetTimer("tick", self.delay_s)]


def run_alone(agent: Ticker, until_s: float, budget: int):
    """``agent`` alone on a graph of one node, with an event budget of ``budget``."""
    rng = np.random.default_rng(0)
    return simulate([agent], nx.empty_graph(1), CHANNEL, rng, until_s, max_events_per_window=budget)


@pytest.mark.parametrize("delay_s", [0.0, 1e-9], ids=["clock-stopped", "clock-crawling"])
def test_a_livelock_ends_as_a_failure_when_its_event_budget_runs_out(delay_s: float) -> None:
    agent = Ticker(0, delay_s)
    with pytest.raises(LivelockError, match="livelock: 500 SimPy events within"):
        run_alone(agent, 10.0, budget=500)
    assert agent.fired == 500 - 1  # the start, then one expiry per event
    assert 500 * delay_s < LIVELOCK_WINDOW_S


def test_the_event_budget_leaves_a_run_whose_clock_advances_alone() -> None:
    agent = Ticker(0, 1e-3)  # 1,000 events per simulated second: 100 per 0.1 s window
    result = run_alone(agent, 2.0, budget=100)
    assert result.end_reason is EndReason.TIME_BOUND
    assert result.simpy_events > 1_900 and agent.fired == result.simpy_events - 1


def test_the_default_budget_grows_with_the_pairs_of_uavs() -> None:
    assert livelock_events(1) == 1_000_004
    assert livelock_events(2000) == 17_000_000
