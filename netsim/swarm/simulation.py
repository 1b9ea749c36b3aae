"""Running protocol agents on the simulated network until they agree or time runs out.

Each UAV gets a *host* that owns its agent (``protocol.base.Agent``) and carries out
what the agent returns: a :class:`~protocol.base.Transmit` goes to the network, a
:class:`~protocol.base.SetTimer` arms a timer, a :class:`~protocol.base.Note` is
logged. After every call into the agent the host records whether ``decision``
changed and whether the agent became ``finished``.

Choices
-------
- **Hosts are callbacks, not SimPy processes.** An agent is itself a callback-driven
  state machine, so a process per UAV would only add an inbox and two context
  switches per message; as callbacks, one delivered message costs exactly the one
  reception event the network already schedules. (A UAV's life -- fly, commit,
  strike or die -- is a SimPy process, in ``netsim.swarm.mission``; it sees a decision
  through the commits this loop produces.)
- **Timers** are ``simpy.Timeout`` events, at most one queued per key. Re-arming a
  key to a later time only moves its deadline: when the queued event fires early it
  queues itself again for the rest, so the event queue never fills with dead
  expiries (agents re-arm their timers on every message). Re-arming to an *earlier*
  time queues a fresh event, tagged with a new generation number; the old one is
  then dead and is ignored when it fires (``SimResult.dead_timer_events`` counts
  them, so a protocol that moves timers earlier shows up).
- **Transmit done.** When an agent has ``on_transmitted``, the host asks the
  network for the transmit-done signal of the frames it originates and passes it
  on (``protocol.base``), so the agent can pace itself to its radio.
- **Simultaneous arrivals.** When an agent has ``on_messages``, the messages that
  reach it at one instant are handed over together, by one zero-delay event queued
  behind them (one more event per UAV and instant; with the default constant
  latency a wave of frames arrives in such batches).
- **Start and kills.** All agents start at t = 0, in UAV order. A UAV killed at time T
  does nothing at or after T: kill events are scheduled before anything else, so at
  equal times they run first (SimPy orders equal times by scheduling order). A UAV
  killed at T = 0 never starts. A kill voids the UAV's timers, silences its radio and
  logs a ``kill`` note.
- **Ending.** The run converges at the first instant when every live UAV's agent is
  finished *and* the network has nothing in flight (pending timers do not count). It
  stops at ``until_s`` (events at exactly ``until_s`` still run) if it has not, and
  reports ``stalled`` if nothing at all is left to happen before then, e.g. agents
  waiting for messages that were lost and will never be re-sent.
- **Moving links.** With a ``links`` schedule (``netsim.swarm.mobility.MovingLinks``) the run
  loop sets the network's links to ``links.edges_at(t)`` at every instant of its grid
  (``links.step_s``) before it runs any event after that instant; the grid has no event
  of its own, so a run with nothing left to happen still stalls, and a run that
  converged stops without ticking on. Every link that appears or breaks is a
  :class:`LinkChange`.
- **Decision time** is the time of the last change of ``decision`` among the UAVs
  alive at the end (None if none of them ever changed it). A UAV's finish time is
  the last time it *became* finished (an agent that un-finishes loses its time).
- **A livelock is a failure, not a hang.** The loop has an event budget: when
  :func:`livelock_events` events (1,000,000 + 4 n^2 for n UAVs) pass within
  :data:`LIVELOCK_WINDOW_S` of simulated time, it raises :class:`LivelockError`. Events
  that keep the clock standing still (a timer re-armed for less than a float can add to
  ``now`` fired again at the same instant 32 million times before ``protocol.pacing``
  was fixed, ``tests/test_pacing.py``) would otherwise never let ``until_s`` end the run.
  A legitimate instant holds at most a few events per pair of UAVs (every frame heard by
  every neighbour, one event each with per-link latency, and the agents' replies); the
  largest run measured, ``random:2000x200``, averaged 4,250 events per UAV and simulated
  second (docs/benchmarks.md): 8,500 per millisecond for the swarm, against a budget of
  17 million.

One loop per decision
---------------------
Each decision (the run's first, and each restrike wave's) runs in an environment of its
own, and the UAVs' lives run in the mission's (``netsim.swarm.mission``), which replays
the decisions' commits on its clock. We keep the two rather than share one environment:

- **Nothing crosses while a decision runs.** Everything a decision depends on is fixed
  before it starts: the kills, cuts and jammers are scheduled facts (relative to the
  wave's start), and where the UAVs are comes from their plans
  (``netsim.swarm.mobility``), not from the mission's processes. So a decision run alone
  and replayed is exactly the decision a shared loop would run; the mission only needs
  its outcome (commits, and when it ended, after which a later loss may call a wave).
- **The flights need the decision first.** A team's flight (the time-consistent arrival,
  ``netsim.flight.timing``) depends on every member's commit, and the first decision's
  flights are one vectorised pass over all UAVs once it has ended
  (``netsim.flight.flying.fly_decision``); in a shared loop each team would have to be
  planned alone when its last member commits, and its members' lives handed their parts
  then.
- **The ending needs a queue of the decision's own.** "Stalled" is "nothing is left to
  happen" (``peek() == inf``), and convergence is checked after every event of the
  decision; in a shared environment the lives' pending timeouts are always there, so the
  loop would have to count its own pending events (timers, frames, the moving links'
  grid) instead of asking the queue.
- **The mission's loop is small.** ``python bench/bench_loops.py``: on ``paper`` with a
  striker lost in flight (one wave), the decisions process 6,277 SimPy events and the
  mission's environment 96 (61 without a loss, 107 with two waves); its wall time is the
  waves' flights, not its events. One loop would save no measurable time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Protocol

import networkx as nx
import numpy as np
import simpy

from netsim.radio.channel import ChannelConfig
from netsim.radio.network import Jammed, Network, Positions
from netsim.radio.topology import NetworkSummary, describe_network
from netsim.radio.traffic import TrafficCounters, TransmissionRecord
from protocol.base import Action, Agent, Message, Note, SetTimer, Transmit

LIVELOCK_WINDOW_S = 1e-3
"""Simulated time in which :func:`livelock_events` events are a livelock, seconds."""


class LivelockError(RuntimeError):
    """The decision's events kept coming without its clock advancing (module docstring):
    a protocol or simulator bug, never a property of the input."""


def livelock_events(n_uavs: int) -> int:
    """The event budget of a decision among ``n_uavs`` UAVs: this many events within
    :data:`LIVELOCK_WINDOW_S` of simulated time end it as a livelock (module docstring)."""
    return 1_000_000 + 4 * n_uavs * n_uavs


class EndReason(StrEnum):
    """Why a simulation stopped."""

    CONVERGED = "converged"
    """Every live agent finished and nothing was in flight."""
    TIME_BOUND = "time_bound"
    """``until_s`` was reached first."""
    STALLED = "stalled"
    """Nothing was left to happen before ``until_s`` while some live agent was unfinished."""


@dataclass(frozen=True)
class LogEntry:
    """A protocol note (or a ``kill``) at simulated time ``t_s`` from UAV index ``uav``."""

    t_s: float
    uav: int
    kind: str
    text: str


@dataclass(frozen=True)
class DecisionChange:
    """UAV ``uav`` switched its ``decision`` (target index or None) at time ``t_s``."""

    t_s: float
    uav: int
    decision: int | None


@dataclass(frozen=True)
class LinkChange:
    """The link between UAV indices ``a < b`` came up (``up``) or broke at ``t_s``."""

    t_s: float
    a: int
    b: int
    up: bool


class LinkSchedule(Protocol):
    """Links that change over time (``netsim.swarm.mobility.MovingLinks``)."""

    step_s: float
    """Grid of link updates, seconds."""

    @property
    def changes_over_time(self) -> bool:
        """False when the links never change: the run loop then keeps no grid."""

    def edges_at(self, t_s: float) -> frozenset[tuple[int, int]]:
        """The links at ``t_s``, as pairs ``(a, b)`` with ``a < b``."""


Decided = Callable[[int, int | None, float], None]
"""``decided(uav, decision, t_s)``: called whenever a UAV's ``decision`` changes."""


@dataclass(frozen=True)
class SimResult:
    """Everything one run produced.

    Attributes
    ----------
    converged : True iff ``end_reason`` is ``converged``.
    end_reason : why the run stopped.
    end_s : simulated time the run stopped, seconds (``until_s`` at the time bound).
    decision_time_s : time of the last decision change among live UAVs, or None.
    decisions : final ``decision`` per UAV index (a dead UAV's: its last one).
    finish_times_s : per UAV, when its agent became finished, None if it is not.
    alive : per UAV, False if it was killed.
    decision_changes : every change of ``decision``, in time order.
    log : notes and kills, in time order.
    counters : network totals; ``node_counters`` the same per UAV index.
    transmissions : per-frame log, empty unless ``log_transmissions`` was set.
    simpy_events : number of SimPy events processed (the cost of the run).
    dead_timer_events : timer expiries that found their timer superseded.
    network : summary of the communication graph at t = 0.
    link_changes : every link that came up or broke (moving links only), in time order.
    busy_share : with a shared medium (``netsim.radio.mac``), the mean share of the run a node's
        medium was busy; None without.
    """

    converged: bool
    end_reason: EndReason
    end_s: float
    decision_time_s: float | None
    decisions: tuple[int | None, ...]
    finish_times_s: tuple[float | None, ...]
    alive: tuple[bool, ...]
    decision_changes: tuple[DecisionChange, ...]
    log: tuple[LogEntry, ...]
    counters: TrafficCounters
    node_counters: tuple[TrafficCounters, ...]
    transmissions: tuple[TransmissionRecord, ...]
    simpy_events: int
    dead_timer_events: int
    network: NetworkSummary
    link_changes: tuple[LinkChange, ...] = ()
    busy_share: float | None = None


class _Progress:
    """What hosts report to the run loop: unfinished live UAVs, logs, decision changes."""

    __slots__ = ("changes", "dead_timers", "decided", "log", "unfinished")

    def __init__(self, n_uavs: int, decided: Decided | None) -> None:
        # A UAV that has not started yet counts as unfinished.
        self.unfinished = n_uavs
        self.log: list[LogEntry] = []
        self.changes: list[DecisionChange] = []
        self.dead_timers = 0
        self.decided = decided


class _Timer:
    """One armed timer key: its deadline, when its queued event fires, its generation."""

    __slots__ = ("deadline_s", "due_s", "generation")

    def __init__(self, deadline_s: float, generation: int) -> None:
        self.deadline_s = deadline_s
        self.due_s = deadline_s
        self.generation = generation


class _Host:
    """Carries out one agent's actions; see the module docstring."""

    def __init__(
        self, agent: Agent, env: simpy.Environment, network: Network, progress: _Progress
    ) -> None:
        self.agent = agent
        self.uav = agent.uav
        self.alive = True
        self.finished = False
        self.finish_time_s: float | None = None
        self._env = env
        self._network = network
        self._progress = progress
        self._decision = agent.decision
        self._timers: dict[str, _Timer] = {}
        self._generation = 0
        self._on_transmitted = getattr(agent, "on_transmitted", None)
        self._on_messages = getattr(agent, "on_messages", None)
        self._inbox: list[Message] = []
        if self._on_messages is None:
            # One delivery per call: the per-reception hot path, without the batching.
            self.receive = self._receive_one

    def start(self, _event: simpy.Event) -> None:
        if self.alive:
            self._react(self.agent.start(self._env.now))

    def _receive_one(self, message: Message) -> None:
        if self.alive:
            self._react(self.agent.on_message(message, self._env.now))

    def receive(self, message: Message) -> None:
        """Queue ``message`` for this instant's batch (agents with ``on_messages``; for
        the others ``__init__`` puts :meth:`_receive_one` in its place)."""
        if not self.alive:
            return
        # Batch what arrives at this instant: the flush, queued now, runs after every
        # delivery already queued for the same time (SimPy keeps equal times in order).
        if not self._inbox:
            flush = simpy.Timeout(self._env, 0.0)
            flush.callbacks.append(self._flush)
        self._inbox.append(message)

    def _flush(self, _event: simpy.Event) -> None:
        batch, self._inbox = self._inbox, []
        if self.alive and batch:
            self._react(self._on_messages(batch, self._env.now))

    def transmitted(self) -> None:
        if self.alive and self._on_transmitted is not None:
            self._react(self._on_transmitted(self._env.now))

    def kill(self, _event: simpy.Event) -> None:
        self.alive = False
        self._timers.clear()
        self._network.kill(self.uav)
        if not self.finished:
            self._progress.unfinished -= 1
        self._progress.log.append(LogEntry(self._env.now, self.uav, "kill", "UAV killed"))

    def _expire(self, event: simpy.Event) -> None:
        key, generation = event.value
        timer = self._timers.get(key)
        if timer is None or timer.generation != generation:
            if self.alive:
                self._progress.dead_timers += 1
            return
        now = self._env.now
        if timer.deadline_s > now:
            # Re-armed to a later time since this event was queued: wait for the rest.
            timer.due_s = timer.deadline_s
            again = simpy.Timeout(self._env, timer.deadline_s - now, event.value)
            again.callbacks.append(self._expire)
            return
        del self._timers[key]
        self._react(self.agent.on_timer(key, now))

    def _react(self, actions: list[Action]) -> None:
        if actions:
            self._carry_out(actions)
        decision = self.agent.decision
        if decision != self._decision:
            self._decision = decision
            self._progress.changes.append(DecisionChange(self._env.now, self.uav, decision))
            if self._progress.decided is not None:
                self._progress.decided(self.uav, decision, self._env.now)
        finished = bool(self.agent.finished)
        if finished != self.finished:
            self.finished = finished
            self.finish_time_s = self._env.now if finished else None
            self._progress.unfinished += -1 if finished else 1

    def _carry_out(self, actions: list[Action]) -> None:
        now = self._env.now
        for action in actions:
            if isinstance(action, Transmit):
                self._network.send(self.uav, action)
            elif isinstance(action, SetTimer):
                self._arm(action)
            elif isinstance(action, Note):
                self._progress.log.append(LogEntry(now, self.uav, action.kind, action.text))
            else:
                raise TypeError(f"agent {self.uav} returned {action!r}, which is not an Action")

    def _arm(self, timer: SetTimer) -> None:
        if not (math.isfinite(timer.delay_s) and timer.delay_s >= 0.0):
            raise ValueError(
                f"agent {self.uav}: SetTimer({timer.key!r}).delay_s must be a finite "
                f"number of seconds >= 0, got {timer.delay_s}"
            )
        deadline_s = self._env.now + timer.delay_s
        armed = self._timers.get(timer.key)
        if armed is not None and armed.due_s <= deadline_s:
            armed.deadline_s = deadline_s
            return
        self._generation += 1
        self._timers[timer.key] = _Timer(deadline_s, self._generation)
        event = simpy.Timeout(self._env, timer.delay_s, (timer.key, self._generation))
        event.callbacks.append(self._expire)


def simulate(
    agents: Sequence[Agent],
    graph: nx.Graph,
    channel: ChannelConfig,
    rng: np.random.Generator,
    until_s: float,
    kills: Mapping[int, float] | None = None,
    *,
    log_transmissions: bool = False,
    links: LinkSchedule | None = None,
    jammed: Jammed | None = None,
    decided: Decided | None = None,
    positions: Positions | None = None,
    max_events_per_window: int | None = None,
) -> SimResult:
    """Run ``agents`` over ``graph`` until they converge or ``until_s`` is reached.

    Parameters
    ----------
    agents : one agent per UAV, ``agents[k].uav == k``.
    graph : communication graph with nodes ``0 .. len(agents)-1``.
    channel : channel model (latency, loss, bitrate, TTL, routing).
    rng : the only source of randomness of the run (same seed, same result).
    until_s : simulated-time bound in seconds (finite, > 0); every run ends.
    kills : UAV index -> time in seconds at which that UAV dies.
    log_transmissions : keep a per-frame log in ``SimResult.transmissions``.
    links : links that change over time (module docstring); None: ``graph`` throughout.
    jammed : reception filter of jammers (``netsim.radio.network``); None: no jammer.
    decided : called at every change of a UAV's ``decision`` (``netsim.swarm.mobility`` flies
        a team once it is complete).
    positions : where the UAVs are (``netsim.radio.network.Positions``), for the log-distance
        reception model.
    max_events_per_window : the event budget: this many events within
        :data:`LIVELOCK_WINDOW_S` raise :class:`LivelockError` (default
        :func:`livelock_events` of the number of UAVs).

    Returns
    -------
    A :class:`SimResult`. Raises ValueError on inconsistent inputs, :class:`LivelockError`
    when the budget runs out.
    """
    kills = dict(kills or {})
    n = len(agents)
    if n == 0:
        raise ValueError("agents must not be empty")
    for k, agent in enumerate(agents):
        if agent.uav != k:
            raise ValueError(f"agents[{k}].uav must be {k}, got {agent.uav}")
    if set(graph.nodes) != set(range(n)):
        raise ValueError(f"graph nodes must be the UAV indices 0..{n - 1}")
    if not (math.isfinite(until_s) and until_s > 0.0):
        raise ValueError(f"until_s must be a finite time > 0 s, got {until_s}")
    for uav, t_s in kills.items():
        if not (isinstance(uav, int) and 0 <= uav < n):
            raise ValueError(f"kills: UAV index must be in 0..{n - 1}, got {uav!r}")
        if not (math.isfinite(t_s) and t_s >= 0.0):
            raise ValueError(f"kills: time of UAV {uav} must be finite and >= 0 s, got {t_s}")

    env = simpy.Environment()
    progress = _Progress(n, decided)
    hosts: list[_Host] = []
    paced = any(hasattr(agent, "on_transmitted") for agent in agents)
    receivers: list = []
    network = Network(
        env,
        graph,
        channel,
        rng,
        lambda node, message: receivers[node](message),
        log_transmissions=log_transmissions,
        transmitted=(lambda node: hosts[node].transmitted()) if paced else None,
        jammed=jammed,
        positions=positions,
    )
    hosts.extend(_Host(agent, env, network, progress) for agent in agents)
    receivers.extend(host.receive for host in hosts)
    # Kills first, so that a kill precedes every other event at the same instant.
    for uav, t_s in sorted(kills.items()):
        env.timeout(t_s).callbacks.append(hosts[uav].kill)
    for host in hosts:
        env.timeout(0.0).callbacks.append(host.start)

    budget = livelock_events(n) if max_events_per_window is None else max_events_per_window
    if budget < 1:
        raise ValueError(f"max_events_per_window must be >= 1, got {budget}")
    events, check_at, checked_s = 0, budget, 0.0
    peek, step = env.peek, env.step
    changes: list[LinkChange] = []
    grid_s = links.step_s if links is not None and links.changes_over_time else math.inf
    tick, grid_t_s = 0, 0.0 if grid_s < math.inf else math.inf  # the next grid instant
    while True:
        if progress.unfinished == 0 and network.in_flight == 0:
            reason, end_s = EndReason.CONVERGED, env.now
            break
        next_s = peek()
        if next_s > until_s:
            reason = EndReason.STALLED if next_s == math.inf else EndReason.TIME_BOUND
            end_s = env.now if reason is EndReason.STALLED else until_s
            break
        # Grid instants up to the next event (none once nothing is left to happen).
        while grid_t_s <= next_s:
            assert links is not None
            added, removed = network.set_links(links.edges_at(grid_t_s))
            changes.extend(LinkChange(grid_t_s, a, b, True) for a, b in added)
            changes.extend(LinkChange(grid_t_s, a, b, False) for a, b in removed)
            tick += 1
            grid_t_s = tick * grid_s
        step()
        events += 1
        if events == check_at:
            if env.now - checked_s < LIVELOCK_WINDOW_S:
                raise LivelockError(
                    f"livelock: {budget:,} SimPy events within {env.now - checked_s:.3g} s of "
                    f"simulated time, at t = {env.now:.9g} s (until_s = {until_s:g} s); a "
                    "protocol or simulator bug: please report the run that made it"
                )
            check_at, checked_s = events + budget, env.now

    alive = tuple(host.alive for host in hosts)
    live_changes = [c.t_s for c in progress.changes if alive[c.uav]]
    return SimResult(
        converged=reason is EndReason.CONVERGED,
        end_reason=reason,
        end_s=end_s,
        decision_time_s=max(live_changes) if live_changes else None,
        decisions=tuple(host.agent.decision for host in hosts),
        finish_times_s=tuple(host.finish_time_s for host in hosts),
        alive=alive,
        decision_changes=tuple(progress.changes),
        log=tuple(progress.log),
        counters=network.counters(),
        node_counters=network.node_counters(),
        transmissions=network.transmission_log(),
        simpy_events=events,
        dead_timer_events=progress.dead_timers,
        network=describe_network(graph),
        link_changes=tuple(changes),
        busy_share=network.busy_share(),
    )


def commit_times_s(sim: SimResult) -> tuple[float | None, ...]:
    """Per UAV, when it took its final decision (its last decision change), or None."""
    times: list[float | None] = [None] * len(sim.decisions)
    for change in sim.decision_changes:
        times[change.uav] = change.t_s
    return tuple(times)
