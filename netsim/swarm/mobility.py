"""The swarm moves while it talks: where every UAV is, which links that gives, what it knows.

Before this layer a decision happened at t = 0 and took no room: gains were those of the
starting positions and the graph never changed, however long the swarm talked. Here the
UAVs fly while they decide, and three things follow from where they are.

Motion (:class:`SwarmMotion`)
-----------------------------
- A UAV that has not committed flies straight and level at its speed v0 and heading, as
  :mod:`netsim.flight.flying` has it fly before its commit.
- A team's strike is flown (:func:`netsim.flight.flying.fly_decision`, the same integrator and
  the same rule as the flight after the decision) from the instant the team becomes
  complete, that is when the last of its N_j members commits; from then on its members
  are wherever that flight has them (linear between its 10 ms samples). The flight is
  integrated only as far as the graph needs it (:data:`TEAM_HORIZON_S` ahead, then to
  its end if the swarm still talks): its positions matter only until the decision ends.
  Each member's flight starts at its own commit, as in the flight after the decision, so a
  member that committed before the last one was, in the graph, still flying straight for
  those few milliseconds while its flight has it turning: the one place where the graph
  lags the flight. A team released after it became complete (DCSDM, a member found absent after
  the CONFIRM round) keeps its flight in the graph until the decision ends.
- A killed UAV has no links (the network silences it), so where it is no longer matters.

Links (:class:`MovingLinks`)
----------------------------
Range topologies (``disk:R``, ``knn:K``) are recomputed from the positions on a fixed
grid of :data:`LINK_STEP_S` (10 ms): at every grid instant the links are those of the
spec at that instant's positions, less the links cut then (``--cut``). The run loop
applies a grid instant before any event after it; it schedules no event of its own, so
an idle network stays idle (and a stalled run still stalls). A frame's receivers are
the sender's neighbours when it goes on the air; receptions already on their way when a
link breaks still arrive (the frame was in the air while the link held). Fixed
topologies (swarmA/B, line, ring, grid, complete, er:P) never move; cuts apply to them
all the same. ``--static-topology`` keeps the graph of t = 0 for a range topology too. Cost: one
recomputation of the range links per 10 ms of simulated time while the swarm decides
(0.1 ms at 20 UAVs to a few ms at 200, for ``knn:K``'s sort), idle stretches included: a
decision waiting out long timers pays for them.

Jamming (:class:`Jam`) is a reception filter, not a link change: a reception whose
receiver is inside a jammed circle while the jammer is on is lost (counted as
``jammed``, apart from the channel's losses).

Information (:meth:`SwarmMotion.gain_row`)
------------------------------------------
A UAV computes what it publishes from where it is when it publishes, as the paper's
information update does: its gain row at time t is ``V_j / N_j - c L_kj(t)``, with the
arc-tangent plan from its position at t (straight-line flight from t = 0), NaN where the
plan is infeasible *now*: a target that slipped inside the turning circle or too close to
dive while the swarm talked drops out of what the UAV bids for. Fresh information only
takes pairs away: a pair infeasible at t = 0 stays out, so that the decision stays inside
the t = 0 problem, against which G/G* and the judge's structural checks are made (a pair
can also become feasible as a UAV flies on; that opportunity is not taken).
``--stale-information`` gives every UAV its t = 0 row throughout. DCSDM reads fresh
rows; CBAA bids with those of t = 0 in any case, since its consensus needs scores
that do not move (``protocol.cbaa``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from netsim.errors import UserError
from netsim.flight.engagement import Engagement, compute_engagement
from netsim.flight.flying import fly_decision
from netsim.flight.plan import plan_table
from netsim.radio.network import Jammed
from netsim.radio.topology import RANGE_TOPOLOGIES, range_edges
from scenarios.model import Scenario

LINK_STEP_S = 0.01
"""Grid of link updates of a moving range topology, seconds (the issue's bound: 10 ms)."""

FLIGHT_SAMPLE_S = 0.01
"""Sampling of a team's flight for its positions in the graph, seconds (the integrator's step)."""

Edge = tuple[int, int]


@dataclass(frozen=True)
class Cut:
    """The link between UAV indices ``a < b`` is down from ``start_s`` to ``end_s`` (inf: for
    good)."""

    a: int
    b: int
    start_s: float
    end_s: float = math.inf

    def active(self, t_s: float) -> bool:
        """True while the link is cut (start included, end excluded)."""
        return self.start_s <= t_s < self.end_s


@dataclass(frozen=True)
class Jam:
    """Receptions inside the circle of ``radius_m`` about (``x_m``, ``y_m``) are lost
    from ``start_s`` to ``end_s`` (inf: for good)."""

    x_m: float
    y_m: float
    radius_m: float
    start_s: float
    end_s: float = math.inf

    def active(self, t_s: float) -> bool:
        """True while the jammer is on (start included, end excluded)."""
        return self.start_s <= t_s < self.end_s


def _interval(text: str, option: str, form: str) -> tuple[float, float]:
    """Parse ``T1`` or ``T1:T2`` (seconds, 0 <= T1 < T2) for ``option``."""
    first, sep, second = text.partition(":")
    try:
        start_s = float(first)
        end_s = float(second) if sep else math.inf
    except ValueError:
        raise UserError(f"{option} expects {form}, got a time {text!r}") from None
    if not (math.isfinite(start_s) and start_s >= 0) or math.isnan(end_s) or end_s <= start_s:
        raise UserError(f"{option}: times must satisfy 0 <= T1 < T2, got {text!r}")
    return start_s, end_s


def parse_cut(text: str, scenario: Scenario) -> Cut:
    """Parse ``A-B@T1[:T2]`` (1-based UAV ids of the scenario, seconds) into a :class:`Cut`."""
    form = "A-B@T1[:T2], e.g. 2-3@0.1:0.5"
    pair, sep, when = text.partition("@")
    a_text, dash, b_text = pair.partition("-")
    if not (sep and dash):
        raise UserError(f"--cut expects {form}, got {text!r}")
    try:
        a_id, b_id = int(a_text), int(b_text)
    except ValueError:
        raise UserError(f"--cut expects {form}, got {text!r}") from None
    index = {u.id: k for k, u in enumerate(scenario.uavs)}
    for uav_id in (a_id, b_id):
        if uav_id not in index:
            raise UserError(f"--cut {text}: scenario {scenario.name!r} has no UAV {uav_id}")
    if a_id == b_id:
        raise UserError(f"--cut {text}: a link joins two different UAVs")
    start_s, end_s = _interval(when, "--cut", form)
    a, b = sorted((index[a_id], index[b_id]))
    return Cut(a, b, start_s, end_s)


def parse_jam(text: str) -> Jam:
    """Parse ``X,Y,R@T1[:T2]`` (metres, seconds) into a :class:`Jam`."""
    form = "X,Y,R@T1[:T2] (metres, seconds), e.g. 0,120,50@0.2"
    where, sep, when = text.partition("@")
    parts = where.split(",")
    try:
        x_m, y_m, radius_m = (float(p) for p in parts)
    except ValueError:
        raise UserError(f"--jam expects {form}, got {text!r}") from None
    if not sep:
        raise UserError(f"--jam expects {form}, got {text!r}")
    if not (math.isfinite(x_m) and math.isfinite(y_m)):
        raise UserError(f"--jam {text}: the centre must be finite")
    if not (math.isfinite(radius_m) and radius_m > 0):
        raise UserError(f"--jam {text}: the radius must be a finite distance > 0 m")
    start_s, end_s = _interval(when, "--jam", form)
    return Jam(x_m, y_m, radius_m, start_s, end_s)


class SwarmMotion:
    """Where every UAV of ``scenario`` is while the swarm decides (module docstring).

    Parameters
    ----------
    scenario : the world at t = 0.
    engagement : ``compute_engagement(scenario)``, the t = 0 gains.
    fresh_information : gain rows from the current position (False: the t = 0 rows).
    """

    def __init__(
        self, scenario: Scenario, engagement: Engagement, *, fresh_information: bool = True
    ) -> None:
        self._scenario = scenario
        self._engagement = engagement
        self._fresh = fresh_information
        uavs = scenario.uavs
        self._start_m = np.array([u.position_m for u in uavs], dtype=float).reshape(-1, 3)
        speed = np.array([u.speed_mps for u in uavs], dtype=float)
        yaw = np.array([u.yaw_rad for u in uavs], dtype=float)
        self._velocity_mps = np.stack(
            (speed * np.cos(yaw), speed * np.sin(yaw), np.zeros_like(speed)), axis=1
        )
        self._targets_m = np.array([t.position_m for t in scenario.targets], dtype=float)
        self._targets_m = self._targets_m.reshape(-1, 3)
        self._required = self._engagement.required
        self._committed: dict[int, dict[int, float]] = {}
        self._flown: set[int] = set()
        self._tracks: dict[int, _Team] = {}  # UAV index -> its team, once complete
        self.teams_flown: list[tuple[float, int, tuple[int, ...]]] = []
        """(time, target index, members) of every team flown while deciding."""

    @property
    def n_uavs(self) -> int:
        return self._scenario.n_uavs

    def positions_m(self, t_s: float, uavs: Sequence[int] | None = None) -> np.ndarray:
        """Positions at ``t_s`` (straight flight, or the team's flight once flown) of every
        UAV, shape (n, 3), or of the UAV indices ``uavs``, shape (len(uavs), 3)."""
        index = np.arange(self.n_uavs) if uavs is None else np.asarray(uavs, dtype=int)
        positions = self._start_m[index] + self._velocity_mps[index] * t_s
        tracks = self._tracks
        if tracks:
            for row, k in enumerate(index.tolist()):
                team = tracks.get(k)
                if team is not None:
                    flown = team.position_m(self._scenario, k, t_s)
                    if flown is not None:
                        positions[row] = flown
        return positions

    def gain_row(self, k: int, t_s: float) -> np.ndarray:
        """UAV ``k``'s net gains for every target from where it is at ``t_s`` (docstring)."""
        row0 = self._engagement.gain[k]
        if not self._fresh or t_s <= 0.0:
            return row0.copy()
        uav = self._scenario.uavs[k]
        x, y, z = self._start_m[k] + self._velocity_mps[k] * t_s
        moved = dataclasses.replace(uav, position_m=(float(x), float(y), float(z)))
        scenario = self._scenario
        plans = plan_table([moved], self._targets_m, scenario.limits, scenario.detonation_multiple)
        path_m = np.where(plans.feasible[0], plans.path_length_m[0], np.nan)
        row = self._engagement.value / self._required - scenario.cost_per_m * path_m
        return np.where(np.isfinite(row0), row, np.nan)

    def reachable(self, t_s: float, uavs: Sequence[int]) -> np.ndarray:
        """(N_t,) int: how many of ``uavs`` could strike each target (feasible, gain > 0)
        from their straight-flight positions at ``t_s`` (and could at t = 0)."""
        scenario = self._scenario
        if not uavs:
            return np.zeros(scenario.n_targets, dtype=int)
        where = self._start_m[list(uavs)] + self._velocity_mps[list(uavs)] * t_s
        moved = [
            dataclasses.replace(scenario.uavs[k], position_m=tuple(float(c) for c in p))
            for k, p in zip(uavs, where, strict=True)
        ]
        plans = plan_table(moved, self._targets_m, scenario.limits, scenario.detonation_multiple)
        gain = self._engagement.value / self._required - scenario.cost_per_m * np.where(
            plans.feasible, plans.path_length_m, np.nan
        )
        row0 = self._engagement.gain[list(uavs)]
        ok = np.isfinite(row0) & (np.nan_to_num(row0) > 0) & (np.nan_to_num(gain) > 0)
        return ok.sum(axis=0)

    def decided(self, k: int, target: int | None, t_s: float) -> None:
        """UAV ``k`` took ``target`` (None: none) at ``t_s``; fly its team once it is complete."""
        for members in self._committed.values():
            members.pop(k, None)
        if target is None:
            return
        members = self._committed.setdefault(target, {})
        members[k] = t_s
        if target in self._flown or len(members) < self._required[target]:
            return
        self._flown.add(target)
        team = _Team(target, dict(members))
        self.teams_flown.append((t_s, target, team.order))
        for member in team.order:
            self._tracks[member] = team
        team.fly(self._scenario, t_s + TEAM_HORIZON_S)


TEAM_HORIZON_S = 1.0
"""A team's flight is integrated this far past its completion, and to its end only if the
swarm is still talking then: its positions matter to the graph only until the decision
ends, and most decisions end within a second of their last commit."""


class _Team:
    """A complete team's flight, integrated as far as the graph has needed it."""

    def __init__(self, target: int, commits: dict[int, float]) -> None:
        self.target = target
        self.order = tuple(sorted(commits))
        self._commits = commits
        self.until_s = -math.inf
        self.complete = False
        self._tracks: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def fly(self, scenario: Scenario, until_s: float) -> None:
        """(Re-)integrate the team's flight up to ``until_s`` (or its end)."""
        # Straight flight until the first commit is known in closed form: start there (on
        # the step grid, so that every step falls where it would from t = 0).
        first_s = min(self._commits.values())
        t0 = math.floor(first_s / FLIGHT_SAMPLE_S) * FLIGHT_SAMPLE_S
        if t0 > first_s:  # 0.35 / 0.01 rounds to 35, and 35 * 0.01 > 0.35: a step back
            t0 -= FLIGHT_SAMPLE_S
        uavs = []
        for k in self.order:
            uav = scenario.uavs[k]
            x, y, z = uav.position_m
            run = uav.speed_mps * t0
            moved = (x + run * math.cos(uav.yaw_rad), y + run * math.sin(uav.yaw_rad), z)
            uavs.append(dataclasses.replace(uav, position_m=moved))
        at_t0 = dataclasses.replace(
            scenario,
            uavs=tuple(scenario.uavs[k] for k in self.order),
            targets=(scenario.targets[self.target],),
        )
        flight = fly_decision(
            dataclasses.replace(at_t0, uavs=tuple(uavs)),
            # The pair check is that of t = 0 (the flight overflies a pair infeasible now).
            compute_engagement(at_t0),
            [0] * len(self.order),
            [self._commits[k] - t0 for k in self.order],
            dt_s=FLIGHT_SAMPLE_S,
            sample_dt_s=FLIGHT_SAMPLE_S,
            horizon_s=until_s - t0,
        )
        self.until_s = t0 + float(flight.t_s[-1])
        # The window closed before the horizon: the whole flight is in (after it, each
        # member stays where its flight ended, as the mission's flight has it).
        self.complete = self.until_s < until_s - 0.5 * FLIGHT_SAMPLE_S
        final = flight.final.as_array()
        for row, k in enumerate(self.order):
            start_s = float(flight.start_time_s[row])
            keep = (flight.t_s >= start_s - FLIGHT_SAMPLE_S) & np.isfinite(flight.x_m[row])
            times = t0 + np.append(flight.t_s[keep], flight.end_time_s[row])
            xyz = np.stack((flight.x_m[row], flight.y_m[row], flight.z_m[row]), axis=1)[keep]
            self._tracks[k] = (times, np.vstack((xyz, final[row, :3])))

    def position_m(self, scenario: Scenario, k: int, t_s: float) -> np.ndarray | None:
        """Member ``k``'s position at ``t_s`` once its flight has started, else None."""
        if t_s > self.until_s and not self.complete:
            self.fly(scenario, math.inf)  # still talking: fly it to its end, once
        times, track = self._tracks[k]
        if t_s < times[0]:
            return None
        return np.array([np.interp(t_s, times, track[:, c]) for c in range(3)])


class MovingLinks:
    """The links of a topology spec over time (module docstring, "Links").

    Parameters
    ----------
    spec : the run's topology spec.
    motion : the swarm's motion (positions of range topologies).
    graph_edges : the links at t = 0 (of the run's graph), ``(a, b)`` with ``a < b``: fixed
        topologies keep them.
    static : keep the t = 0 links of a range topology.
    cuts : links down for a while.
    """

    def __init__(
        self,
        spec: str,
        motion: SwarmMotion,
        graph_edges: set[Edge],
        *,
        static: bool = False,
        cuts: tuple[Cut, ...] = (),
    ) -> None:
        self._spec = spec
        self._motion = motion
        self._base = frozenset(graph_edges)
        self.moving = not static and spec.partition(":")[0] in RANGE_TOPOLOGIES
        self._cuts = cuts
        self.step_s = LINK_STEP_S

    @property
    def changes_over_time(self) -> bool:
        """False when the links never change (a fixed graph without cuts): no grid needed."""
        return self.moving or bool(self._cuts)

    def edges_at(self, t_s: float) -> frozenset[Edge]:
        """The links at ``t_s``: the spec's at the positions then (or the t = 0 ones), less cuts."""
        if self.moving:
            edges = frozenset(range_edges(self._spec, self._motion.positions_m(t_s)))
        else:
            edges = self._base
        down = {(c.a, c.b) for c in self._cuts if c.active(t_s)}
        return edges - down if down else edges


def jam_filter(jams: Sequence[Jam], motion: SwarmMotion) -> Jammed:
    """The network's reception filter for ``jams``: receivers inside an active circle."""

    def jammed(t_s: float, receivers: tuple[int, ...]) -> tuple[int, ...]:
        active = [jam for jam in jams if jam.active(t_s)]
        if not active:
            return ()
        where = motion.positions_m(t_s, receivers)
        inside = np.zeros(len(receivers), dtype=bool)
        for jam in active:
            inside |= np.hypot(where[:, 0] - jam.x_m, where[:, 1] - jam.y_m) <= jam.radius_m
        return tuple(r for r, hit in zip(receivers, inside.tolist(), strict=True) if hit)

    return jammed
