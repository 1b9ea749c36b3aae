"""The mission: each UAV's life as a SimPy process, and restrike waves after losses in flight.

A decision is not the end of the story: the strikers fly it, and one can die on the way.
Its team then arrives short, unless the swarm re-decides. This module flies the first
decision and, whenever a striker is lost, a *restrike wave*: a new decision among the
UAVs that can still take part, over the targets not yet struck, flown from where they
are.

The life of a UAV (:func:`uav_life`)
------------------------------------
One SimPy process per UAV, in one mission environment whose clock is the run's:

1. it flies its part of the current wave (straight and level while its swarm decides,
   then its strike, :mod:`netsim.flight.flying`), until that part ends: it arrives, it dies,
   or (a reserve) the mission ends;
2. if it dies as a striker before its team's strike, its teammates notice after
   :attr:`RestrikeRules.detection_s` (missed heartbeats) and call a restrike wave;
3. if a restrike wave takes it (a reserve, or a teammate of the lost UAV still in level
   flight), it leaves its part at the wave's start and flies its part of that wave.

A user who wants a UAV to behave otherwise (say, to abort on low fuel) edits that one
generator. The decision of a wave runs in its own event loop
(:func:`netsim.swarm.simulation.simulate`, where messages travel on the network's callback
path); the mission's processes see its outcome as the commits and flights it produced.
Why one loop per decision and not one for the whole run, measured: ``netsim.swarm.simulation``,
"One loop per decision".

Restrike waves (:meth:`Mission.restrike`)
-----------------------------------------
A wave starts at the first instant of the flight's 50 ms sample grid at or after the
detection (so that its flight continues the previous one sample for sample), or after
the previous wave's decision has ended, whichever is later. At that instant:

- **targets offered**: every target not yet struck and not held by an *intact* team (all
  members alive, strike still to come); the lost UAV's target is one of them;
- **UAVs taking part**: every live reserve, and every live member of a team that lost a
  UAV, as long as it is still in level flight (waiting, loitering or on its arc); a member
  already in its dive cannot pull out and flies on (its team's strike is lost);
- the wave's world is a :class:`~scenarios.model.Scenario` of those UAVs in their states
  of that instant and those targets, so the same protocol, channel and mobility run on it
  as on the first decision; its graph is the topology spec at their positions (a range
  topology) or the first graph's links among them (a fixed one); kills, cuts and jammers
  keep their absolute times. Its random draws come from a generator of its own, seeded
  from the run's seed and the wave's number.

A loss whose target a wave has offered since it happened (two losses noticed together)
calls no wave of its own. Waves are at most as many as the kills in flight, so a mission
always ends.

The mission as flown (:attr:`MissionResult.flight`)
---------------------------------------------------
One :class:`~netsim.flight.flying.FlightResult` on one grid: each UAV's samples come from the
wave it was flying at each instant; its per-UAV figures (assignment, outcome, times of
the strike) are those of the last wave it took part in, on the mission clock; ``path_m``
adds up what it flew in every wave (up to the instant it left each one, 50 ms chords
within a wave it left: under 1e-4 of an arc's length). ``targets`` has, per target, the
last team that attacked it.

One idea that reads best whole (some 690 lines): the lives, the waves and the stitched
flight are three views of one :class:`Mission`'s parts (which wave each UAV flies, from
when), which the lives advance, the waves append to and the stitching reads back.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import NamedTuple

import networkx as nx
import numpy as np
import simpy

from netsim.flight import kinematics as kin
from netsim.flight.engagement import Engagement, compute_engagement
from netsim.flight.flying import FlightResult, TargetFlight, fly_decision
from netsim.flight.outcome import Outcome, StrikeRules, attack_counts, strike_outcome
from netsim.radio.topology import RANGE_TOPOLOGIES, build_topology
from netsim.swarm.mobility import Cut, Jam
from netsim.swarm.simulation import commit_times_s
from netsim.swarm.verdict import Decision
from scenarios.model import Scenario, UAVState

SAMPLE_S = 0.05
"""The flight's sample step, seconds: waves start on this grid."""

MAX_DETECTION_S = 60.0
"""Longest detection delay a run accepts, seconds: far beyond any heartbeat, and a bound
on how long a mission's flight can run on after its last strike."""

Decide = Callable[
    [Scenario, Engagement, nx.Graph, np.random.Generator, dict, tuple, tuple], Decision
]
"""``decide(scenario, engagement, graph, rng, kills, cuts, jams)``: one decision of the
swarm of ``scenario`` (``netsim.runner.wiring.decide`` with the run's config)."""


@dataclass(frozen=True)
class RestrikeRules:
    """When survivors re-decide (module docstring).

    Parameters
    ----------
    enabled : run restrike waves at all (default True).
    detection_s : seconds from a striker's death to its teammates' noticing it
        (default 0.5 s: a few missed heartbeats of 0.1 s), at most
        :data:`MAX_DETECTION_S`.
    """

    enabled: bool = True
    detection_s: float = 0.5


@dataclass(frozen=True)
class Wave:
    """One restrike wave (indices are the scenario's, from 0; times on the mission clock).

    cause : what called it, in words; start_s : when it started.
    uavs, targets : who took part, and what was offered.
    end_reason : how its decision ended (``netsim.swarm.verdict.EndReason``'s values).
    decision_time_s : when its last decision change happened (None: nobody decided).
    assignment : (UAV, target) for every UAV that committed in it.
    transmissions, bytes_sent : its decision's traffic.
    """

    index: int
    cause: str
    start_s: float
    uavs: tuple[int, ...]
    targets: tuple[int, ...]
    end_reason: str
    decision_time_s: float | None
    assignment: tuple[tuple[int, int], ...]
    transmissions: int
    bytes_sent: int


@dataclass(frozen=True, eq=False)
class _Part:
    """A UAV's part in one wave: row ``row`` of that wave's flight, from ``start_s``."""

    wave: int
    start_s: float
    flight: FlightResult
    row: int
    targets: tuple[int, ...]  # the wave's target index -> the scenario's

    @property
    def target(self) -> int | None:
        j = self.flight.assignment[self.row]
        return None if j is None else self.targets[j]

    @property
    def end_s(self) -> float:
        """When its part ends (arrival, death, window end), on the mission clock."""
        return self.start_s + float(self.flight.end_time_s[self.row])

    @property
    def commit_s(self) -> float:
        """When it committed in this part (its death if it never did), mission clock."""
        commit = float(self.flight.commit_time_s[self.row])
        return self.start_s + commit if math.isfinite(commit) else self.end_s


class _Attack(NamedTuple):
    """A team sent at ``target`` by wave ``wave``, to arrive at ``arrival_s`` (mission clock)."""

    wave: int
    target: int
    members: tuple[int, ...]
    arrival_s: float


class Paths(NamedTuple):
    """What each UAV flew as a striker, metres, by UAV index (0 for one that never was).

    charged_m : from t = 0 to the end of its last strike (a striker released to reserve
        by a wave pays for its strike, not for its flight as a reserve afterwards);
    deciding_m : of that, until its last strike's plan started (straight flight while
        deciding or waiting, and any earlier, aborted strike);
    loitering_m : its last strike's loiter.
    """

    charged_m: np.ndarray
    deciding_m: np.ndarray
    loitering_m: np.ndarray


@dataclass(frozen=True, eq=False)
class MissionResult:
    """The mission as flown (module docstring), its restrike waves and its outcome;
    ``lives`` is how each UAV's process ended (:func:`uav_life`; None: a reserve to the end)."""

    flight: FlightResult
    waves: tuple[Wave, ...]
    outcome: Outcome
    lives: tuple[str | None, ...]


def fly_decision_of(
    scenario: Scenario, engagement: Engagement, decision: Decision, kills: Mapping[int, float]
) -> FlightResult:
    """Fly ``decision.assignment`` (``netsim.swarm.verdict.decided_assignment``: the common view
    when the swarm agreed, which leaves out a dead UAV's promise the swarm released, else
    each UAV's own commitment), each UAV from its own commit; kills too."""
    sim = decision.sim
    commit = commit_times_s(sim)
    chosen = tuple(
        d if t is not None else None for d, t in zip(decision.assignment, commit, strict=True)
    )
    kill_time = [kills.get(k) for k in range(scenario.n_uavs)]
    return fly_decision(scenario, engagement, chosen, commit, kill_time, sample_dt_s=SAMPLE_S)


def uav_life(env: simpy.Environment, k: int, mission: Mission):
    """UAV ``k``'s life (module docstring, "The life of a UAV"); returns how it ended:
    "arrived", "killed", "time limit" (its flight window closed first), or nothing for
    a reserve that no wave took (its process waits when the mission is over)."""
    while True:
        part = mission.parts[k][-1]
        called = mission.call_event(k)  # a restrike wave takes it: its part there follows
        how = part.flight.outcome[part.row]
        if how == "reserve":
            # Flies straight and level on, until a wave takes it.
            yield called
            continue
        # Deciding: straight and level while its swarm talks, until it commits (a UAV
        # killed before it committed never does, and dies in this phase).
        fired = yield called | env.timeout(max(part.commit_s - env.now, 0.0))
        if called in fired:
            continue
        # Striking: its team's plan, until it arrives or dies.
        fired = yield called | env.timeout(max(part.end_s - env.now, 0.0))
        if called in fired:
            continue
        if how == "killed":
            mission.lost(k)
        return how


class Mission:
    """The mission's state and services, shared by the UAVs' processes.

    Parameters
    ----------
    scenario, engagement : the world at t = 0.
    first : the first decision; graph, spec : its graph at t = 0 and the topology spec;
    static : the links stay those of t = 0 (``--static-topology``), in every wave too.
    kills : UAV index -> kill time (s); cuts, jams : link faults (absolute times).
    decide : how a wave decides (:data:`Decide`).
    rules : restrike rules; seed : the run's seed (each wave seeds a generator of its own).
    strike_rules : when a strike counts (a wave is not offered a struck target).
    """

    def __init__(
        self,
        scenario: Scenario,
        engagement: Engagement,
        first: Decision,
        graph: nx.Graph,
        spec: str,
        static: bool,
        kills: Mapping[int, float],
        cuts: tuple[Cut, ...],
        jams: tuple[Jam, ...],
        decide: Decide,
        rules: RestrikeRules,
        seed: int,
        strike_rules: StrikeRules,
    ) -> None:
        self.env = simpy.Environment()
        self.scenario, self.engagement = scenario, engagement
        self._graph, self._spec, self._static = graph, spec, static
        self._kills, self._cuts, self._jams = dict(kills), cuts, jams
        self._decide, self.rules, self._seed = decide, rules, seed
        self._strike_rules = strike_rules
        self._speeds = np.array([u.speed_mps for u in scenario.uavs])
        flight = fly_decision_of(scenario, engagement, first, self._kills)
        everything = tuple(range(scenario.n_targets))
        self.parts: list[list[_Part]] = [
            [_Part(0, 0.0, flight, k, everything)] for k in range(scenario.n_uavs)
        ]
        self._flights: list[tuple[float, FlightResult, tuple[int, ...], tuple[int, ...]]] = [
            (0.0, flight, tuple(range(scenario.n_uavs)), everything)
        ]
        self._calls: dict[int, simpy.Event] = {}
        self._busy_until_s = first.sim.end_s
        self.waves: list[Wave] = []

    def call_event(self, k: int) -> simpy.Event:
        """The event a wave triggers when it takes UAV ``k`` (a fresh one for each part)."""
        event = self._calls.get(k)
        if event is None or event.triggered:
            event = self._calls[k] = self.env.event()
        return event

    def lost(self, k: int) -> None:
        """Striker ``k`` died: if its team's strike is still to come, have it noticed."""
        part = self.parts[k][-1]
        local = part.flight.assignment[part.row]
        if not self.rules.enabled or local is None:
            return
        if self.env.now < part.start_s + part.flight.targets[local].arrival_time_s:
            self.env.process(self._detect(k, part.targets[local]))

    def _alive(self, k: int, t_s: float) -> bool:
        return self._kills.get(k, math.inf) > t_s

    def _detect(self, k: int, j: int):
        yield self.env.timeout(self.rules.detection_s)
        while True:
            # After the wave deciding now (if any), on the sample grid; a wave that began
            # meanwhile (another loss noticed at the same time) moves the start again.
            start_s = math.ceil(max(self.env.now, self._busy_until_s) / SAMPLE_S - 1e-9)
            start_s *= SAMPLE_S
            if start_s > self.env.now:
                yield self.env.timeout(start_s - self.env.now)
            if self._busy_until_s <= start_s + 1e-9:
                break
        if any(w.start_s >= self._kills[k] and j in w.targets for w in self.waves):
            return  # a wave since the loss offered its target again: it is handled
        uav, target = self.scenario.uavs[k].id, self.scenario.targets[j].id
        self.restrike(f"UAV {uav} (T{target}) killed at {self._kills[k]:.2f} s", start_s)

    # --- what the swarm looks like at an instant --------------------------------------

    def attacks(self) -> list[_Attack]:
        """Every team any wave sent at a target, in wave order."""
        out = []
        for wave, (start_s, flight, uavs, targets) in enumerate(self._flights):
            for local, team in sorted(flight.targets.items()):
                members = tuple(uavs[row] for row in team.members)
                arrival_s = start_s + team.arrival_time_s
                out.append(_Attack(wave, targets[local], members, arrival_s))
        return out

    def flown(self, attack: _Attack) -> tuple[int, ...]:
        """The attack's members that flew their part to its end (no later wave took them)."""
        return tuple(k for k in attack.members if self.parts[k][-1].wave == attack.wave)

    def _counts(self, attack: _Attack) -> tuple[bool, float]:
        """Whether ``attack`` counts, and when it struck (mission clock)."""
        start_s, flight, uavs, _ = self._flights[attack.wave]
        row_of = {k: row for row, k in enumerate(uavs)}
        ok, when = attack_counts(
            flight,
            [row_of[k] for k in self.flown(attack)],
            int(self.engagement.required[attack.target]),
            self._speeds[list(uavs)],
            self.scenario.detonation_multiple,
            self._strike_rules,
        )
        return ok, start_s + when

    def state_at(self, k: int, t_s: float) -> UAVState | None:
        """UAV ``k``'s state at the sample instant ``t_s`` if it is in level flight, else None."""
        part = self.parts[k][-1]
        flight, row = part.flight, part.row
        i = round((t_s - part.start_s) / SAMPLE_S)
        if i < flight.t_s.size and np.isfinite(flight.x_m[row, i]):
            x, y, z, speed, yaw, pitch = (
                float(c[row, i])
                for c in (
                    flight.x_m,
                    flight.y_m,
                    flight.z_m,
                    flight.speed_mps,
                    flight.yaw_rad,
                    flight.pitch_rad,
                )
            )
        elif flight.outcome[row] == "reserve":
            # Past its wave's window a reserve still flies straight and level.
            final = flight.final.take([row])
            speed, yaw = float(final.speed_mps[0]), float(final.yaw_rad[0])
            run = speed * (t_s - part.end_s)
            x = float(final.x_m[0]) + run * math.cos(yaw)
            y = float(final.y_m[0]) + run * math.sin(yaw)
            z, pitch = float(final.z_m[0]), 0.0
        else:
            return None
        if abs(pitch) > 1e-9:
            return None
        return UAVState(self.scenario.uavs[k].id, (x, y, z), speed, yaw, 0.0)

    # --- a restrike wave ----------------------------------------------------------------

    def restrike(self, cause: str, start_s: float) -> None:
        """Run a restrike wave at ``start_s`` (module docstring); a no-op if nobody or
        nothing is left for one."""
        n = self.scenario.n_uavs
        struck, held, broken = set(), set(), set()
        for attack in self.attacks():
            ok, when = self._counts(attack)
            if ok and when <= start_s:
                struck.add(attack.target)
            if attack.arrival_s <= start_s or len(self.flown(attack)) < len(attack.members):
                continue  # done, or already re-decided
            if all(self._alive(k, start_s) for k in attack.members):
                held.add(attack.target)
            else:
                broken.update(attack.members)
        offered = tuple(j for j in range(self.scenario.n_targets) if j not in struck | held)
        taking = []
        for k in range(n):
            if not self._alive(k, start_s):
                continue
            part = self.parts[k][-1]
            reserve = part.flight.outcome[part.row] == "reserve"
            if not (reserve or (k in broken and part.target in offered)):
                continue
            state = self.state_at(k, start_s)
            if state is not None:
                taking.append((k, state))
        if not offered or not taking:
            return
        uavs = tuple(k for k, _ in taking)
        world = dataclasses.replace(
            self.scenario,
            uavs=tuple(state for _, state in taking),
            targets=tuple(self.scenario.targets[j] for j in offered),
        )
        engagement = compute_engagement(world)
        wave = len(self._flights)
        rng = np.random.default_rng(np.random.SeedSequence(self._seed, spawn_key=(wave,)))
        local = {k: row for row, k in enumerate(uavs)}
        kills = {local[k]: t - start_s for k, t in self._kills.items() if k in local}
        cuts = tuple(
            Cut(local[c.a], local[c.b], max(c.start_s - start_s, 0.0), c.end_s - start_s)
            for c in self._cuts
            if c.a in local and c.b in local and c.end_s > start_s
        )
        jams = tuple(
            dataclasses.replace(
                jam, start_s=max(jam.start_s - start_s, 0.0), end_s=jam.end_s - start_s
            )
            for jam in self._jams
            if jam.end_s > start_s
        )
        graph = self._wave_graph(world, uavs, rng)
        decision = self._decide(world, engagement, graph, rng, kills, cuts, jams)
        flight = fly_decision_of(world, engagement, decision, kills)
        self._flights.append((start_s, flight, uavs, offered))
        sim = decision.sim
        self._busy_until_s = start_s + sim.end_s
        for row, k in enumerate(uavs):
            self.parts[k].append(_Part(wave, start_s, flight, row, offered))
            self.call_event(k).succeed()
        self.waves.append(
            Wave(
                index=wave,
                cause=cause,
                start_s=start_s,
                uavs=uavs,
                targets=offered,
                end_reason=str(decision.verdict.end_reason),
                decision_time_s=None
                if sim.decision_time_s is None
                else start_s + sim.decision_time_s,
                assignment=tuple(
                    (uavs[row], offered[j])
                    for row, j in enumerate(flight.assignment)
                    if j is not None
                ),
                transmissions=sim.counters.transmissions,
                bytes_sent=sim.counters.bytes_sent,
            )
        )

    def _wave_graph(
        self, world: Scenario, uavs: tuple[int, ...], rng: np.random.Generator
    ) -> nx.Graph:
        """A range topology at the wave's positions; a fixed one's (or a static range
        topology's) links of t = 0 among ``uavs``."""
        if self._spec.partition(":")[0] in RANGE_TOPOLOGIES and not self._static:
            positions = np.array([u.position_m for u in world.uavs], dtype=float)
            return build_topology(self._spec, positions, rng)
        return nx.relabel_nodes(
            self._graph.subgraph(uavs), {k: row for row, k in enumerate(uavs)}, copy=True
        )

    # --- the mission as flown -----------------------------------------------------------

    def stitched(self) -> tuple[FlightResult, Paths]:
        """The mission as one flight (module docstring, "The mission as flown"), and what
        its strikers flew (:class:`Paths`)."""
        n = self.scenario.n_uavs
        end_s = max(start + float(flight.t_s[-1]) for start, flight, _, _ in self._flights)
        count = round(end_s / SAMPLE_S) + 1
        series = np.full((6, n, count), np.nan)
        names = ("commit_time_s", "start_time_s", "planned_arrival_s", "arrival_time_s")
        scalars = {
            name: np.full(n, np.nan)
            for name in (*names, "loiter_s", "end_time_s", "impact_speed_mps", "miss_m", "path_m")
        }
        final = np.full((n, 6), np.nan)
        assignment: list[int | None] = [None] * n
        outcome = [""] * n
        paths = Paths(np.zeros(n), np.zeros(n), np.zeros(n))
        for k in range(n):
            parts = self.parts[k]
            kill_s = self._kills.get(k, math.inf)
            flown = 0.0
            for p, part in enumerate(parts):
                last = p + 1 == len(parts)
                until_s = end_s if last else parts[p + 1].start_s
                states, length = self._samples(part, min(until_s, kill_s), last)
                first = round(part.start_s / SAMPLE_S)
                series[:, k, first : first + states.shape[1]] = states
                if part.target is not None:
                    # Everything up to the end of its last strike is what striking cost it;
                    # before that strike's plan started it flew straight (or an aborted strike).
                    plan_s = float(part.flight.start_time_s[part.row])
                    speed = float(part.flight.speed_mps[part.row, 0])
                    paths.charged_m[k] = flown + length
                    paths.deciding_m[k] = flown + min(speed * plan_s, length)
                    paths.loitering_m[k] = min(
                        speed * float(part.flight.loiter_s[part.row]), length
                    )
                flown += length
            part = parts[-1]
            flight, row = part.flight, part.row
            for name in names:
                scalars[name][k] = part.start_s + getattr(flight, name)[row]
            for name in ("loiter_s", "impact_speed_mps", "miss_m"):
                scalars[name][k] = getattr(flight, name)[row]
            scalars["path_m"][k] = flown
            how = flight.outcome[row]
            if how == "reserve":
                # Straight and level to the end of the mission, or to its death.
                stop_s = min(end_s, kill_s)
                how = "killed" if kill_s < end_s else how
                scalars["end_time_s"][k] = stop_s
                final[k] = self._state_at_end(part, stop_s)
            else:
                scalars["end_time_s"][k] = part.end_s
                final[k] = flight.final.as_array()[row]
            assignment[k], outcome[k] = part.target, how
        stitched_targets = {
            attack.target: self._target_flight(attack, outcome, scalars)
            for attack in self.attacks()
        }
        flight = FlightResult(
            t_s=np.arange(count) * SAMPLE_S,
            x_m=series[0],
            y_m=series[1],
            z_m=series[2],
            speed_mps=series[3],
            yaw_rad=series[4],
            pitch_rad=series[5],
            uav_ids=tuple(u.id for u in self.scenario.uavs),
            target_ids=tuple(t.id for t in self.scenario.targets),
            assignment=tuple(assignment),
            outcome=tuple(outcome),
            final=kin.PointMass(*final.T),
            targets=stitched_targets,
            **scalars,
        )
        return flight, paths

    def _samples(self, part: _Part, until_s: float, last: bool) -> tuple[np.ndarray, float]:
        """The (6, m) samples of ``part`` from its start up to ``until_s`` (included if
        ``last``), and the path it flew until then; a reserve flies on straight and level
        past its wave's window."""
        flight, row = part.flight, part.row
        stop = math.floor((until_s - part.start_s) / SAMPLE_S + 1e-9) + (1 if last else 0)
        columns = (
            flight.x_m,
            flight.y_m,
            flight.z_m,
            flight.speed_mps,
            flight.yaw_rad,
            flight.pitch_rad,
        )
        states = np.stack([c[row, :stop] for c in columns])
        reserve = flight.outcome[row] == "reserve"
        if reserve and stop > states.shape[1]:
            extra_t = part.start_s + np.arange(states.shape[1], stop) * SAMPLE_S
            extra = np.stack([self._state_at_end(part, t) for t in extra_t], axis=1)
            states = np.concatenate((states, extra), axis=1)
        if reserve and until_s >= part.end_s:
            # Past its wave's window a reserve flies straight on at its speed.
            speed = float(flight.final.speed_mps[row])
            return states, float(flight.path_m[row]) + speed * (until_s - part.end_s)
        if last:
            return states, float(flight.path_m[row])
        # Left for a later wave at ``until_s``: the path up to the sample there.
        upto = np.stack([c[row, : stop + 1] for c in columns[:3]])
        return states, float(np.sum(np.linalg.norm(np.diff(upto, axis=1), axis=0)))

    def _state_at_end(self, part: _Part, t_s: float) -> np.ndarray:
        """A reserve's state at ``t_s`` past its wave's window (straight and level)."""
        x, y, z, speed, yaw, pitch = part.flight.final.as_array()[part.row]
        run = speed * max(t_s - part.end_s, 0.0)
        return np.array([x + run * math.cos(yaw), y + run * math.sin(yaw), z, speed, yaw, pitch])

    def _target_flight(
        self, attack: _Attack, outcome: list[str], scalars: dict[str, np.ndarray]
    ) -> TargetFlight:
        """The attack's figures over the members that flew it and arrived."""
        _, flight, _, targets = self._flights[attack.wave]
        local = targets.index(attack.target)
        hit = [k for k in self.flown(attack) if outcome[k] == "arrived"]
        arrival, impact, miss = (
            scalars[n][hit] for n in ("arrival_time_s", "impact_speed_mps", "miss_m")
        )
        return TargetFlight(
            members=attack.members,
            arrival_time_s=attack.arrival_s,
            arrival_spread_s=float(np.ptp(arrival)) if hit else math.nan,
            min_impact_speed_mps=float(impact.min()) if hit else math.nan,
            required_impact_speed_mps=flight.targets[local].required_impact_speed_mps,
            max_miss_m=float(miss.max()) if hit else math.nan,
        )


def fly_mission(
    scenario: Scenario,
    engagement: Engagement,
    first: Decision,
    graph: nx.Graph,
    spec: str,
    static: bool,
    kills: Mapping[int, float],
    cuts: tuple[Cut, ...],
    jams: tuple[Jam, ...],
    decide: Decide,
    rules: RestrikeRules,
    seed: int,
    planned: frozenset[int],
    strike_rules: StrikeRules | None = None,
) -> MissionResult:
    """Fly the first decision, restrike after losses in flight, and score the mission.

    Parameters
    ----------
    scenario, engagement : the world at t = 0 and its gains.
    first : the first decision (``netsim.runner.wiring.decide``).
    graph, spec : its communication graph at t = 0, and the topology spec.
    static : the links stay those of t = 0 (``--static-topology``), in every wave too.
    kills : UAV index -> kill time (s); cuts, jams : link faults (absolute times).
    decide : how a restrike wave decides (:data:`Decide`).
    rules : restrike rules; seed : the run's seed.
    planned : the targets of the method's reference decision (``netsim.flight.outcome``).
    strike_rules : when a strike counts (default :class:`~netsim.flight.outcome.StrikeRules`).

    Returns
    -------
    The :class:`MissionResult`.
    """
    strike_rules = strike_rules or StrikeRules()
    mission = Mission(
        scenario,
        engagement,
        first,
        graph,
        spec,
        static,
        kills,
        cuts,
        jams,
        decide,
        rules,
        seed,
        strike_rules,
    )
    lives = [mission.env.process(uav_life(mission.env, k, mission)) for k in range(scenario.n_uavs)]
    mission.env.run()
    flight, paths = mission.stitched()
    attacks = [(a.target, a.members, mission.flown(a)) for a in mission.attacks()]
    live = [k for k, alive in enumerate(first.sim.alive) if alive]
    outcome = strike_outcome(
        engagement,
        flight,
        attacks,
        first.motion.reachable(first.sim.end_s, live),
        planned,
        paths,
        np.array([u.speed_mps for u in scenario.uavs]),
        scenario.detonation_multiple,
        strike_rules,
    )
    return MissionResult(
        flight=flight,
        waves=tuple(mission.waves),
        outcome=outcome,
        lives=tuple(life.value if life.triggered else None for life in lives),
    )
