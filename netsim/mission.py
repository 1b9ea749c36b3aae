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
   then its strike, :mod:`netsim.flight`), until that part ends: it arrives, it dies,
   or (a reserve) the mission ends;
2. if it dies as a striker before its team's strike, its teammates notice after
   :attr:`RestrikeRules.detection_s` (missed heartbeats) and call a restrike wave;
3. if a restrike wave takes it (a reserve, or a teammate of the lost UAV still in level
   flight), it leaves its part at the wave's start and flies its part of that wave.

A user who wants a UAV to behave otherwise (say, to abort on low fuel) edits that one
generator. The decision of a wave runs in its own event loop
(:func:`netsim.simulation.simulate`, where messages travel on the network's callback
path); the mission's processes see its outcome as the commits and flights it produced.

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

Waves are at most as many as the kills in flight, so a mission always ends.

The mission as flown (:attr:`MissionResult.flight`)
---------------------------------------------------
One :class:`~netsim.flight.FlightResult` on one grid: each UAV's samples come from the
wave it was flying at each instant; its per-UAV figures (assignment, outcome, times of
the strike) are those of the last wave it took part in, on the mission clock; ``path_m``
adds up what it flew in every wave (up to the instant it left each one, 50 ms chords
within a wave it left: under 1e-4 of an arc's length). ``targets`` has, per target, the
last team that attacked it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import networkx as nx
import numpy as np
import simpy

from netsim import kinematics as kin
from netsim.engagement import Engagement, compute_engagement
from netsim.flight import FlightResult, TargetFlight, fly_decision
from netsim.mobility import Cut, Jam
from netsim.outcome import Outcome, StrikeRules, attack_counts, strike_outcome
from netsim.simulation import commit_times_s
from netsim.topology import RANGE_TOPOLOGIES, build_topology
from scenarios.model import Scenario, UAVState

if TYPE_CHECKING:
    from netsim.runner import Decision

SAMPLE_S = 0.05
"""The flight's sample step, seconds: waves start on this grid."""

Decide = Callable[
    [Scenario, Engagement, nx.Graph, np.random.Generator, dict, tuple, tuple], "Decision"
]
"""``decide(scenario, engagement, graph, rng, kills, cuts, jams)``: one decision of the
swarm of ``scenario`` (``netsim.runner.decide`` with the run's config)."""


@dataclass(frozen=True)
class RestrikeRules:
    """When survivors re-decide (module docstring).

    Parameters
    ----------
    enabled : run restrike waves at all (default True).
    detection_s : seconds from a striker's death to its teammates' noticing it
        (default 0.5 s: a few missed heartbeats of 0.1 s).
    """

    enabled: bool = True
    detection_s: float = 0.5


@dataclass(frozen=True)
class Wave:
    """One restrike wave (indices are the scenario's, from 0; times on the mission clock).

    cause : what called it, in words; start_s : when it started.
    uavs, targets : who took part, and what was offered.
    end_reason : how its decision ended (``netsim.runner.EndReason``'s values).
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
        return self.start_s + float(self.flight.end_time_s[self.row])


class _Attack(NamedTuple):
    """A team sent at ``target`` by wave ``wave``, to arrive at ``arrival_s`` (mission clock)."""

    wave: int
    target: int
    members: tuple[int, ...]
    arrival_s: float


@dataclass(frozen=True, eq=False)
class MissionResult:
    """The mission as flown (module docstring), its restrike waves and its outcome."""

    flight: FlightResult
    waves: tuple[Wave, ...]
    outcome: Outcome


def fly_decision_of(
    scenario: Scenario, engagement: Engagement, decision: Decision, kills: Mapping[int, float]
) -> FlightResult:
    """Fly what each UAV of ``decision`` committed to, from its own commit; kills too."""
    sim = decision.sim
    commit = commit_times_s(sim)
    chosen = tuple(d if t is not None else None for d, t in zip(sim.decisions, commit, strict=True))
    kill_time = [kills.get(k) for k in range(scenario.n_uavs)]
    return fly_decision(scenario, engagement, chosen, commit, kill_time, sample_dt_s=SAMPLE_S)


def uav_life(env: simpy.Environment, k: int, mission: Mission):
    """UAV ``k``'s life (module docstring, "The life of a UAV"); returns how it ended."""
    while True:
        part = mission.parts[k][-1]
        called = mission.call_event(k)
        how = part.flight.outcome[part.row]
        if how == "reserve":
            # A reserve flies on until a wave takes it; if none does, its process simply
            # waits when the queue runs dry, and the mission ends.
            yield called
            continue
        mission.busy += 1
        fired = yield called | env.timeout(max(part.end_s - env.now, 0.0))
        mission.busy -= 1
        if called in fired:
            continue  # the wave appended our part in it
        if how == "killed":
            mission.lost(k)
        return how


class Mission:
    """The mission's state and services, shared by the UAVs' processes.

    Parameters
    ----------
    scenario, engagement : the world at t = 0.
    first : the first decision; graph, spec : its graph at t = 0 and the topology spec.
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
        self._graph, self._spec = graph, spec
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
        self.busy = 0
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
        self.busy += 1
        yield self.env.timeout(self.rules.detection_s)
        start_s = max(self.env.now, self._busy_until_s)
        start_s = math.ceil(start_s / SAMPLE_S - 1e-9) * SAMPLE_S
        yield self.env.timeout(start_s - self.env.now)
        uav, target = self.scenario.uavs[k].id, self.scenario.targets[j].id
        self.restrike(f"UAV {uav} (T{target}) killed at {self._kills[k]:.2f} s", start_s)
        self.busy -= 1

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
        """A range topology at the wave's positions; a fixed one's links among ``uavs``."""
        if self._spec.partition(":")[0] in RANGE_TOPOLOGIES:
            positions = np.array([u.position_m for u in world.uavs], dtype=float)
            return build_topology(self._spec, positions, rng)
        return nx.relabel_nodes(
            self._graph.subgraph(uavs), {k: row for row, k in enumerate(uavs)}, copy=True
        )

    # --- the mission as flown -----------------------------------------------------------

    def stitched(self) -> FlightResult:
        """The mission as one flight (module docstring, "The mission as flown")."""
        n = self.scenario.n_uavs
        end_s = max(start + float(flight.t_s[-1]) for start, flight, _, _ in self._flights)
        count = round(end_s / SAMPLE_S) + 1
        t_s = np.arange(count) * SAMPLE_S
        series = np.full((6, n, count), np.nan)
        scalars = {
            name: np.full(n, np.nan)
            for name in (
                "commit_time_s",
                "start_time_s",
                "loiter_s",
                "planned_arrival_s",
                "end_time_s",
                "arrival_time_s",
                "impact_speed_mps",
                "miss_m",
                "path_m",
            )
        }
        final = np.full((n, 6), np.nan)
        assignment: list[int | None] = [None] * n
        outcome = [""] * n
        for k in range(n):
            parts = self.parts[k]
            path = 0.0
            for p, part in enumerate(parts):
                until_s = parts[p + 1].start_s if p + 1 < len(parts) else end_s
                states, length = self._samples(part, until_s, last=p + 1 == len(parts))
                first = round(part.start_s / SAMPLE_S)
                series[:, k, first : first + states.shape[1]] = states
                path += length
            part = parts[-1]
            flight, row = part.flight, part.row
            for name in ("commit_time_s", "start_time_s", "planned_arrival_s", "arrival_time_s"):
                scalars[name][k] = part.start_s + getattr(flight, name)[row]
            for name in ("loiter_s", "impact_speed_mps", "miss_m"):
                scalars[name][k] = getattr(flight, name)[row]
            reserve = flight.outcome[row] == "reserve"
            scalars["end_time_s"][k] = end_s if reserve else part.end_s
            scalars["path_m"][k] = path
            final[k] = self._state_at_end(part, end_s) if reserve else flight.final.as_array()[row]
            assignment[k], outcome[k] = part.target, flight.outcome[row]
        stitched_targets = {}
        for attack in self.attacks():
            stitched_targets[attack.target] = self._target_flight(attack, outcome, scalars)
        return FlightResult(
            t_s=t_s,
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

    def _samples(self, part: _Part, until_s: float, last: bool) -> tuple[np.ndarray, float]:
        """The (6, m) samples of ``part`` from its start up to (excluding) ``until_s``, and the
        path it flew until then; a reserve flies on straight past its wave's window."""
        flight, row = part.flight, part.row
        stop = round((until_s - part.start_s) / SAMPLE_S) + (1 if last else 0)
        columns = (
            flight.x_m,
            flight.y_m,
            flight.z_m,
            flight.speed_mps,
            flight.yaw_rad,
            flight.pitch_rad,
        )
        states = np.stack([c[row, :stop] for c in columns])
        if flight.outcome[row] == "reserve" and stop > states.shape[1]:
            extra_t = part.start_s + np.arange(states.shape[1], stop) * SAMPLE_S
            extra = np.stack([self._state_at_end(part, t) for t in extra_t], axis=1)
            states = np.concatenate((states, extra), axis=1)
        if last:
            if flight.outcome[row] == "reserve":
                return states, float(flight.path_m[row]) + self._beyond_m(part, until_s)
            return states, float(flight.path_m[row])
        # Left for a later wave at ``until_s``: the path up to the sample there.
        upto = np.stack([c[row, : stop + 1] for c in columns[:3]])
        if flight.outcome[row] == "reserve" and stop + 1 > upto.shape[1]:
            return states[:, :stop], float(flight.path_m[row]) + self._beyond_m(part, until_s)
        return states[:, :stop], float(np.sum(np.linalg.norm(np.diff(upto, axis=1), axis=0)))

    def _beyond_m(self, part: _Part, t_s: float) -> float:
        """Straight path a reserve flew past its wave's window, up to ``t_s``."""
        speed = float(part.flight.final.speed_mps[part.row])
        return speed * max(t_s - part.end_s, 0.0)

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
    first : the first decision (``netsim.runner.decide``).
    graph, spec : its communication graph at t = 0, and the topology spec.
    kills : UAV index -> kill time (s); cuts, jams : link faults (absolute times).
    decide : how a restrike wave decides (:data:`Decide`).
    rules : restrike rules; seed : the run's seed.
    planned : the targets of the method's reference decision (``netsim.outcome``).
    strike_rules : when a strike counts (default :class:`~netsim.outcome.StrikeRules`).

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
        kills,
        cuts,
        jams,
        decide,
        rules,
        seed,
        strike_rules,
    )
    for k in range(scenario.n_uavs):
        mission.env.process(uav_life(mission.env, k, mission))
    mission.env.run()
    flight = mission.stitched()
    attacks = [(a.target, a.members, mission.flown(a)) for a in mission.attacks()]
    live = [k for k, alive in enumerate(first.sim.alive) if alive]
    outcome = strike_outcome(
        engagement,
        flight,
        attacks,
        first.motion.reachable(first.sim.end_s, live),
        planned,
        np.array([u.speed_mps for u in scenario.uavs]),
        scenario.detonation_multiple,
        strike_rules,
    )
    return MissionResult(flight=flight, waves=tuple(mission.waves), outcome=outcome)
