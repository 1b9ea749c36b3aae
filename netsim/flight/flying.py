"""Time-consistent flight: fly a strike decision so that each target's strikers arrive together.

The decision (an assignment, and the instant each UAV committed to it) becomes flown
trajectories of the Eq. 8 point mass, integrated for every UAV at once with the guidance
of :mod:`netsim.flight.kinematics`. Nothing is drawn from the planned geometry: positions,
arrival times, impact speeds and misses are what the integrator produced.

The timeline of one UAV
-----------------------
1. **Before its commit** a UAV keeps its decision-time heading and speed, straight and
   level: a late decision is a strike that starts late, from further on. The autopilot
   runs at the integration rate, so the flight starts at the first step boundary at or
   after the commit time (at most ``dt_s`` later).
2. **Re-plan at the start.** The arc-tangent plan is recomputed from the state at that
   instant (same speed and heading, moved position), so ``t_min`` is that of the UAV's
   real starting point. A late decision can have carried the UAV into the zone where its
   target is not strikable (inside the turning circle, or too close to accelerate to
   ``b v0`` or to pitch over into the dive). The UAV then holds its heading until the first
   step at which the plan is feasible again. That always happens: once the horizontal
   distance reaches ``r + hypot(r, l)`` (``r`` the turning radius, ``l`` the required
   leg of :func:`netsim.flight.kinematics.required_leg_m`), every bearing is feasible, which
   bounds the search. The overflight is reported as the gap between ``commit_time_s`` and
   ``start_time_s``. (The engagement, computed at t = 0, only serves to refuse pairs that
   were never feasible.)
3. **Loiter** (only when the target time needs it, see below): ``n`` full level circles
   at constant speed and the constant turn rate ``2 pi n / L`` (at most ``omega_max``)
   in the plan's turn direction, which brings the UAV back to its starting state after
   exactly ``L`` seconds, so the plan and its feasibility still hold unchanged. ``n`` is
   the largest count whose rate stays within ``omega_max``, so the circles stay small
   (radius at most ``2 r``). A full circle takes at least ``2 pi / omega_max`` (5.7 s
   with Table 2's 1.1 rad/s): a loiter is either absent or at least that long.
4. **Arc** at constant speed and the maximum turn rate, exactly as in
   :func:`netsim.flight.guidance.fly` (the planned turning radius holds).
5. **Straight leg** with pursuit guidance and the *arrival-time controller* below, until
   ground contact or closest approach (the exact instant is found within the step).

A UAV with no target stays in phase 1 until the end of the flight window, the last
target time plus ``tail_s``. A killed UAV stops at its kill time (integrated to that
instant): its trajectory ends there and it never arrives.

The straight leg: hold, slow down, accelerate
---------------------------------------------
On a straight leg of length ``S`` entered at speed ``v0``, any arrival between two bounds
can be flown with an impact speed of at least ``V``:

* fastest: full acceleration ``a_p`` from the start, capped at ``v_max``
  (:func:`netsim.flight.kinematics.full_acceleration_time_s`; this is the plan's ``t_min``);
* slowest (:func:`slowest_time_s`): the time is the integral of ``ds / v(s)``, so the
  slowest profile is the pointwise lowest speed allowed, the largest of three bounds:
  ``v_min``, the deceleration curve ``v^2 = v0^2 - 2 |a_n| s`` (slowing at most at
  ``a_n``), and the curve ``v^2 = V^2 - 2 a_p (S - s)`` from which ``V`` can still be
  reached at the target. That is: brake at ``a_n`` to a speed ``u`` (``v_min``, or
  where the two curves cross), cruise, then accelerate at ``a_p`` as late as possible.

In between, the controller flies the family "brake to ``u``, hold ``u``, accelerate at
``a_p`` at the last moment that still arrives on time". It is a feedback law on the
time to go ``tau`` and the path to go ``L``, evaluated one step ahead (as if the UAV
held its speed for the step) so that a switch is never a step late:

* accelerate at ``a_p`` if even full acceleration from here arrives no earlier than
  ``tau`` (this is also the law of a member with no slack);
* else hold speed if holding it and accelerating late to exactly ``V`` arrives no
  earlier than ``tau``;
* else brake at ``a_n`` (arriving early otherwise);
* and never below the speed floor ``sqrt(V^2 - 2 a_p L)`` from which ``V`` is still
  reachable, which guarantees the impact speed.

Holding speed keeps "hold, then accelerate late" exactly on time (it ages at one second
per second), and full acceleration does so once it has started, so the switches happen
by themselves. The path to go is not the range: until the UAV has pitched over onto the
line of sight, it will fly an arc. We estimate the remaining path as the arc at the
current pitch-over radius ``v / mu_max`` plus the tangent to the target
(:func:`dive_path_m`); without that the strikers that must accelerate early arrive
systematically late by the pitch-over's excess (measured up to 0.04 s).

The controller aims at ``V = min(b v0 + a_p dt_s, plan impact speed)``. The floor is
enforced at step boundaries against an estimated path to go, so it can be missed by
round-off: aiming at ``b v0`` itself, impact speeds came out up to 1e-6 m/s short of it
(and up to 0.09 m/s short without the floor). The extra ``a_p dt_s`` (0.1 m/s by default,
one step of full acceleration) turns that into a margin; the cap keeps ``V`` reachable
when the plan's impact speed is itself barely above ``b v0``.

The target time T_j, and its margin
-----------------------------------
Every member ``k`` of target ``j`` can arrive within ``[lo_k, hi_k]`` without loitering,
and at any time from ``lo_k + L_min`` on with a loiter (``L_min`` = one full circle at
``omega_max``, rounded up to a step). ``hi_k`` = start + arc time + slowest straight leg
(never below ``lo_k``), and

    lo_k = start_k + t_min_k + m_k,    m_k = T_fast(v0, S + E_k) - T_fast(v0, S) + dt_s.

The margin ``m_k`` is the flown excess over ``t_min``, bounded as follows. At the
tangent point the UAV is level; it pitches down at ``mu_max`` until its velocity points
at the target, so its path curves at least as tightly as a circle of radius
``R = v_po / mu_max``, with ``v_po`` the largest speed during the pitch-over (the bound of
:mod:`netsim.flight.kinematics`). The arc-plus-tangent path is longer the larger its radius, so
the flown straight leg is at most ``S + E_k`` with ``E_k = dive_path_m(S, dive, R) - S``;
speed grows with distance along the path at full acceleration exactly as in the plan, so
the extra length costs ``T_fast(v0, S + E_k) - T_fast(v0, S)`` seconds. The arc's last
step is flown at a partial turn rate so that the heading lands on the line of sight at
a step boundary, which costs at most one more step. Measured over 400 random and
boundary geometries (default limits): the flown excess is 0 to 0.042 s and never
exceeds ``m_k`` (smallest gap 1e-5 s with the exact partial step, 2e-3 s with ``dt_s``).

``T_j`` is the earliest time that every member can make: the smallest ``T >= max_k lo_k``
lying in every member's set ``[lo_k, hi_k] u [lo_k + L_min, inf)``; in the paper's words,
the maximum of the members' ``t_min`` (from their own commit times), plus the margin. A
member with ``T_j <= hi_k`` absorbs the delay on its straight leg; the others loiter for
``L = max(L_min, T_j - (lo_k + hi_k) / 2)`` (rounded to a step), which leaves the rest of
the delay in the middle of the straight leg's range, as far as possible from both ends.
With the default limits and the built-ins' 50 m altitude every feasible straight leg is at
least 76 m long and its range ``hi_k - lo_k`` is at least 9.2 s, more than ``L_min`` =
5.72 s: every member's set is one interval and ``T_j = max_k lo_k``. A short leg (a UAV
flying low) can have a narrower range; then the gap between "no loiter" and "one circle"
can push ``T_j`` later, to the earliest loiter arrival that fits everyone.

Outputs
-------
Samples are taken every ``sample_dt_s`` on one grid ``t_s = 0, sample_dt_s, ...`` up to
the end of the window; a UAV's samples after its end (arrival, death) are NaN, and its
exact final state (off the grid) is kept separately (``final``) and appended as the last
row of :meth:`FlightResult.trajectory_rows`. The arrival spread of a target is over the
members that arrived (a killed member is missing from it, and from the impact and miss
figures); figures over no arrived member are NaN (``None`` in :meth:`~FlightResult.metrics`).

Cost: one vectorised Eq. 8 step for all UAVs per ``dt_s``, about 0.3 ms for 50 UAVs; 50
UAVs, all assigned, commits spread over 15 s and a 28 s window, fly in 0.9 s (0.5 s with
the optimum's 23 strikers). Flown arrivals land within 3 ms of ``T_j`` in every case we
measured (random 50 x 15 worlds, commits spread over up to 15 s, loiters and overflights).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from netsim.flight import kinematics as kin
from netsim.flight.engagement import Engagement
from netsim.flight.guidance import guidance_controls, step_arrivals
from netsim.flight.plan import plan_table
from protocol.problem import Assignment
from scenarios.model import KinematicLimits, Scenario, UAVState

# A time this close above a step boundary is round-off of the boundary itself.
_TICK_EPS = 1e-9

# The start step of a UAV with no target: beyond any flight window.
_NEVER_TICK = np.iinfo(np.int64).max // 4

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "t_s",
    "uav",
    "x_m",
    "y_m",
    "z_m",
    "speed_mps",
    "yaw_rad",
    "pitch_rad",
)

# ----------------------------------------------------------------- closed forms


def _profile_time_s(
    start_mps: ArrayLike,
    cruise_mps: ArrayLike,
    end_mps: ArrayLike,
    length_m: ArrayLike,
    limits: KinematicLimits,
) -> np.ndarray:
    """Time (s) of "brake at a_n to cruise, hold it, accelerate at a_p to end" over length_m.

    No braking when ``cruise >= start``; an ``end`` below the cruise speed is not braked
    to (the profile arrives at the cruise speed).
    """
    v0 = np.asarray(start_mps, dtype=float)
    u = np.asarray(cruise_mps, dtype=float)
    v_end = np.maximum(np.asarray(end_mps, dtype=float), u)
    # Without braking authority no profile brakes (callers then cruise at the start speed).
    brake = -limits.accel_min_mps2 if limits.accel_min_mps2 < 0 else math.inf
    slowing = np.maximum(v0 - u, 0.0)
    t_brake = slowing / brake
    d_brake = slowing * (v0 + u) / (2.0 * brake)
    a_p = limits.accel_max_mps2
    t_acc = (v_end - u) / a_p
    d_acc = (v_end**2 - u**2) / (2.0 * a_p)
    return t_brake + t_acc + (np.asarray(length_m, dtype=float) - d_brake - d_acc) / u


def slowest_time_s(
    speed_mps: ArrayLike,
    length_m: ArrayLike,
    impact_speed_mps: ArrayLike,
    limits: KinematicLimits,
) -> np.ndarray:
    """Longest time (s) to fly a straight leg and still hit at ``impact_speed_mps``.

    Parameters
    ----------
    speed_mps : speed v0 at the start of the leg (m/s, within the speed limits).
    length_m : leg length S (m); at least the distance to accelerate from v0 to the impact
        speed at ``a_p``.
    impact_speed_mps : required impact speed V (m/s, ``v0 <= V <= v_max``).
    limits : kinematic limits (``a_n``, ``a_p``, ``v_min`` are used).

    Returns
    -------
    The time of the pointwise slowest admissible profile (module docstring): brake at
    ``a_n`` to ``u = max(v_min, crossing speed)``, hold ``u``, accelerate at ``a_p`` to V at
    the target. Without braking authority (``a_n = 0``) ``u = v0``.
    """
    v0 = np.asarray(speed_mps, dtype=float)
    length = np.asarray(length_m, dtype=float)
    v_end = np.asarray(impact_speed_mps, dtype=float)
    brake, a_p = -limits.accel_min_mps2, limits.accel_max_mps2
    if brake == 0.0:
        cruise = v0
    else:
        # Where the braking curve from v0 meets the curve that still reaches V at the end.
        s_cross = (v0**2 - v_end**2 + 2.0 * a_p * length) / (2.0 * (brake + a_p))
        u_cross = np.sqrt(np.maximum(v0**2 - 2.0 * brake * s_cross, 0.0))
        cruise = np.clip(u_cross, limits.v_min_mps, v0)
    return _profile_time_s(v0, cruise, v_end, length, limits)


def dive_path_m(range_m: ArrayLike, off_axis_rad: ArrayLike, radius_m: ArrayLike) -> np.ndarray:
    """Length (m) of a circular arc that turns the velocity onto the target, plus the tangent.

    The UAV flies at the angle ``off_axis_rad`` to its line of sight at ``range_m`` from the
    target and turns toward it on a circle of ``radius_m`` until its velocity points at the
    target, then flies straight. In the plane of velocity and line of sight, with the
    target at ``(R cos e, R sin e)`` and the circle's centre at ``(0, rho)``, the tangent has
    length ``sqrt(R^2 - 2 rho R sin e)`` and the arc turns through
    ``atan2(R cos e, rho - R sin e) - acos(rho / |centre - target|)``.

    Parameters
    ----------
    range_m : distance to the target (m).
    off_axis_rad : angle between velocity and line of sight (rad, in ``[0, pi/2]``).
    radius_m : turn radius (m, >= 0).

    Returns
    -------
    The path length (m), ``range_m`` when already on the line of sight. A target inside the
    circle (no tangent) gets the arc to the closest point, as a finite stand-in.
    """
    rng = np.asarray(range_m, dtype=float)
    eps = np.asarray(off_axis_rad, dtype=float)
    rho = np.asarray(radius_m, dtype=float)
    along, across = rng * np.cos(eps), rng * np.sin(eps)
    to_centre = np.hypot(along, rho - across)
    ratio = np.divide(rho, to_centre, out=np.ones_like(to_centre), where=to_centre > rho)
    turn = np.maximum(np.arctan2(along, rho - across) - np.arccos(ratio), 0.0)
    tangent = np.sqrt(np.maximum(rng**2 - 2.0 * rho * across, 0.0))
    return rho * turn + tangent


def arrival_margin_s(
    speed_mps: ArrayLike,
    straight_m: ArrayLike,
    dive_rad: ArrayLike,
    limits: KinematicLimits,
    dt_s: float,
) -> np.ndarray:
    """Upper bound (s) on how much later than ``t_min`` a plan is flown at full acceleration.

    Parameters
    ----------
    speed_mps : v0 (m/s).
    straight_m : the plan's 3-D straight leg S (m).
    dive_rad : the plan's straight-leg dive angle (rad).
    limits : kinematic limits.
    dt_s : integration step (s): the arc's last, partial-rate step costs at most one step.

    Returns
    -------
    ``T_fast(v0, S + E) - T_fast(v0, S) + dt_s`` with ``E`` the pitch-over's excess length at
    the largest pitch-over radius (module docstring).
    """
    v0 = np.asarray(speed_mps, dtype=float)
    straight = np.asarray(straight_m, dtype=float)
    mu_max = limits.max_pitch_rate_radps
    v_po = np.minimum(limits.v_max_mps, v0 + limits.accel_max_mps2 * limits.max_dive_rad / mu_max)
    flown = dive_path_m(straight, dive_rad, v_po / mu_max)
    fast = kin.full_acceleration_time_s
    return fast(v0, flown, limits) - fast(v0, straight, limits) + dt_s


def earliest_common_time_s(
    earliest_s: ArrayLike, latest_s: ArrayLike, loiter_min_s: float
) -> float:
    """The earliest instant every member of a target can arrive at.

    Member ``k`` can arrive at any time in ``[earliest_s[k], latest_s[k]]`` by its straight
    leg alone, or at any time from ``earliest_s[k] + loiter_min_s`` on with a loiter.

    Parameters
    ----------
    earliest_s, latest_s : per-member bounds (s), ``latest >= earliest``, same length >= 1.
    loiter_min_s : the shortest loiter (s, > 0).

    Returns
    -------
    The smallest ``T >= max(earliest_s)`` in every member's set (it is one of the sets'
    left ends, so only those are tried).
    """
    lo = np.asarray(earliest_s, dtype=float)
    hi = np.asarray(latest_s, dtype=float)
    with_loiter = lo + loiter_min_s
    candidates = np.unique(np.concatenate((lo, with_loiter)))
    candidates = candidates[candidates >= lo.max()]
    fits = (candidates[:, None] <= hi) | (candidates[:, None] >= with_loiter)
    return float(candidates[np.argmax(fits.all(axis=1))])


# ------------------------------------------------------------------ the result


@dataclass(frozen=True)
class TargetFlight:
    """How the strike on one target was flown.

    Fields
    ------
    members : indices of the UAVs assigned to it, ascending.
    arrival_time_s : the planned common arrival time T_j (s).
    arrival_spread_s : latest minus earliest flown arrival among the members that arrived
        (s); NaN when none did.
    min_impact_speed_mps : lowest flown impact speed among those (m/s); NaN when none did.
    required_impact_speed_mps : Eq. 4's ``b v0``, the largest over the members (m/s).
    max_miss_m : largest distance from a flown end point to the target among the members
        that arrived (m); NaN when none did.
    """

    members: tuple[int, ...]
    arrival_time_s: float
    arrival_spread_s: float
    min_impact_speed_mps: float
    required_impact_speed_mps: float
    max_miss_m: float


@dataclass(frozen=True, eq=False)
class FlightResult:
    """Flown trajectories of every UAV for one decision, and what they achieved.

    Sampled trajectories (shape ``(n_uavs, len(t_s))``, NaN after a UAV's end)
    ---------------------------------------------------------------------------
    t_s : the common sample times (s), from 0 every ``sample_dt_s`` to the window's end.
    x_m, y_m, z_m, speed_mps, yaw_rad, pitch_rad : the Eq. 8 state at those times.

    Per UAV (index order, arrays of shape ``(n_uavs,)`` unless said otherwise)
    ---------------------------------------------------------------------------
    uav_ids, target_ids : the scenario's 1-based ids.
    assignment : target index or None per UAV, as flown.
    outcome : "arrived", "killed", "reserve" (no target, flew to the window's end) or
        "time limit" (assigned, neither arrived nor died within the window).
    commit_time_s : when the UAV committed (s); NaN for reserves.
    start_time_s : when it started its plan (s): the commit rounded up to a step, plus any
        overflight (module docstring); NaN for reserves.
    loiter_s : time spent loitering (s); 0 for reserves.
    planned_arrival_s : T_j of its target (s); NaN for reserves.
    end_time_s : time of its last state (arrival, death or window end), s.
    final : its state at ``end_time_s`` (a :class:`~netsim.flight.kinematics.PointMass`).
    arrival_time_s, impact_speed_mps : flown arrival (s) and impact speed (m/s); NaN
        unless it arrived.
    miss_m : distance from its last state to its target (m); NaN for reserves.
    path_m : length of the path it flew from t = 0 to ``end_time_s`` (m), summed over the
        integrator's steps (chords of 10 ms steps: exact to well below a millimetre).

    Per struck target
    -----------------
    targets : ``{target index: TargetFlight}``.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    speed_mps: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    uav_ids: tuple[int, ...]
    target_ids: tuple[int, ...]
    assignment: Assignment
    outcome: tuple[str, ...]
    commit_time_s: np.ndarray
    start_time_s: np.ndarray
    loiter_s: np.ndarray
    planned_arrival_s: np.ndarray
    end_time_s: np.ndarray
    final: kin.PointMass
    arrival_time_s: np.ndarray
    impact_speed_mps: np.ndarray
    miss_m: np.ndarray
    path_m: np.ndarray
    targets: Mapping[int, TargetFlight]

    def metrics(self) -> dict[str, dict[str, object]]:
        """Per struck target, keyed by its 1-based id as a string (for ``--json``).

        Keys: ``members`` (list of 1-based UAV ids), ``arrival_time_s``,
        ``arrival_spread_s``, ``min_impact_speed_mps``, ``required_impact_speed_mps``,
        ``max_miss_m``; plain floats, ``None`` where undefined (no member arrived).
        """

        def number(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        return {
            str(self.target_ids[j]): {
                "members": [self.uav_ids[k] for k in flight.members],
                "arrival_time_s": number(flight.arrival_time_s),
                "arrival_spread_s": number(flight.arrival_spread_s),
                "min_impact_speed_mps": number(flight.min_impact_speed_mps),
                "required_impact_speed_mps": number(flight.required_impact_speed_mps),
                "max_miss_m": number(flight.max_miss_m),
            }
            for j, flight in sorted(self.targets.items())
        }

    def trajectory_rows(self) -> list[dict[str, float | int]]:
        """The trajectories as rows for ``trajectories.csv``, UAV-major, in time order.

        Columns :data:`TRAJECTORY_COLUMNS`: ``t_s``, ``uav`` (1-based id), ``x_m``, ``y_m``,
        ``z_m``, ``speed_mps``, ``yaw_rad``, ``pitch_rad``. Each UAV has its samples on the
        common grid up to its end, then its exact final state when that falls off the grid
        (an arrival or a death between samples). Values are plain Python scalars.
        """
        series = (self.x_m, self.y_m, self.z_m, self.speed_mps, self.yaw_rad, self.pitch_rad)
        final = self.final.columns()
        rows: list[dict[str, float | int]] = []
        for k, uav_id in enumerate(self.uav_ids):
            alive = np.flatnonzero(~np.isnan(self.x_m[k]))
            values = [(float(self.t_s[i]), *(float(c[k, i]) for c in series)) for i in alive]
            end = float(self.end_time_s[k])
            if not alive.size or end > values[-1][0] + _TICK_EPS:
                values.append((end, *(float(c[k]) for c in final)))
            rows.extend(
                {"t_s": t, "uav": uav_id, **dict(zip(TRAJECTORY_COLUMNS[2:], state, strict=True))}
                for t, *state in values
            )
        return rows


# ------------------------------------------------------------------- planning


@dataclass(frozen=True, eq=False)
class _Schedule:
    """What every UAV will do, decided before the flight (arrays of shape ``(n,)``).

    Reserves have ``start_tick`` = ``guide_tick`` = ``_NEVER_TICK``.
    """

    start_tick: np.ndarray  # first step of the plan (after the commit and any overflight)
    guide_tick: np.ndarray  # first step of the arc (start + loiter)
    loiter_radps: np.ndarray  # signed loiter turn rate
    direction: np.ndarray  # planned turn direction, +1 / -1
    turning: np.ndarray  # the plan has an arc
    arrival_s: np.ndarray  # T_j of the UAV's target
    aim_mps: np.ndarray  # impact speed the controller aims at
    target_m: np.ndarray  # (n, 3) aim point (reserves: their start, unused)
    targets: dict[int, tuple[tuple[int, ...], float]]  # j -> (members, T_j)


def _moved(uav: UAVState, t_s: float) -> UAVState:
    """``uav`` after ``t_s`` seconds of straight and level flight at its speed."""
    x, y, z = uav.position_m
    run = uav.speed_mps * t_s
    return dataclasses.replace(
        uav, position_m=(x + run * math.cos(uav.yaw_rad), y + run * math.sin(uav.yaw_rad), z)
    )


def _first_feasible_tick(
    uav: UAVState, target_m: np.ndarray, tick: int, dt_s: float, scenario: Scenario
) -> int:
    """First step from ``tick`` on at which the held-heading UAV's plan is feasible."""
    limits = scenario.limits
    r = float(kin.turning_radius_m(uav.speed_mps, limits))
    drop = uav.position_m[2] - float(target_m[2])
    leg = float(kin.required_leg_m(uav.speed_mps, drop, limits, scenario.detonation_multiple))
    every_bearing_m = r + math.hypot(r, leg)
    # Horizontal distance |h + v t u| reaches every_bearing_m at the larger root in t.
    h = np.asarray(uav.position_m[:2], dtype=float) - target_m[:2]
    along = h[0] * math.cos(uav.yaw_rad) + h[1] * math.sin(uav.yaw_rad)
    root = -along + math.sqrt(max(along**2 - h @ h + every_bearing_m**2, 0.0))
    last = max(tick, math.ceil(root / uav.speed_mps / dt_s)) + 1
    # Usually the first tick is feasible: try it alone, then a second of steps at a time.
    first = tick
    while first <= last:
        ticks = np.arange(first, min(first + 100, last + 1)) if first > tick else np.array([tick])
        states = [_moved(uav, float(t) * dt_s) for t in ticks]
        table = plan_table(states, target_m[None, :], limits, scenario.detonation_multiple)
        feasible = np.flatnonzero(table.feasible[:, 0])
        if feasible.size:
            return int(ticks[feasible[0]])
        first = int(ticks[-1]) + 1
    raise RuntimeError(f"UAV {uav.id}: no feasible plan within the proven bound")


def _plan_schedule(
    scenario: Scenario,
    assignment: Assignment,
    commit_s: np.ndarray,
    dt_s: float,
) -> _Schedule:
    """Start steps, re-planned arcs, target times T_j and loiters of every assigned UAV."""
    limits = scenario.limits
    b = scenario.detonation_multiple
    n = scenario.n_uavs
    targets_m = np.array([t.position_m for t in scenario.targets], dtype=float).reshape(-1, 3)
    start_tick = np.full(n, _NEVER_TICK, dtype=np.int64)
    direction = np.ones(n)
    turning = np.zeros(n, dtype=bool)
    target_m = np.array([u.position_m for u in scenario.uavs], dtype=float).reshape(-1, 3)
    earliest = np.full(n, np.nan)
    latest = np.full(n, np.nan)
    aim = np.full(n, np.nan)

    chosen = {k: int(j) for k, j in enumerate(assignment) if j is not None}
    for k, j in chosen.items():
        tick = math.ceil(commit_s[k] / dt_s - _TICK_EPS)
        start_tick[k] = _first_feasible_tick(scenario.uavs[k], targets_m[j], tick, dt_s, scenario)
        target_m[k] = targets_m[j]
    starts = [_moved(scenario.uavs[k], float(start_tick[k]) * dt_s) for k in chosen]
    plans = plan_table(starts, targets_m, limits, b)
    for row, (k, j) in enumerate(chosen.items()):
        plan = plans.plan(row, j)
        v0 = scenario.uavs[k].speed_mps
        direction[k] = plan.turn_direction
        turning[k] = plan.turn_angle_rad > 0.0
        aim[k] = min(b * v0 + limits.accel_max_mps2 * dt_s, plan.impact_speed_mps)
        arc_end = start_tick[k] * dt_s + plan.turn_angle_rad / limits.max_turn_rate_radps
        fast = kin.full_acceleration_time_s(v0, plan.straight_length_m, limits)
        margin = arrival_margin_s(v0, plan.straight_length_m, plan.dive_rad, limits, dt_s)
        slow = slowest_time_s(v0, plan.straight_length_m, aim[k], limits)
        earliest[k] = arc_end + float(fast + margin)
        latest[k] = max(earliest[k], arc_end + float(slow))

    w_max = limits.max_turn_rate_radps
    loiter_min_steps = math.ceil(2.0 * math.pi / (w_max * dt_s))
    loiter_steps = np.zeros(n, dtype=np.int64)
    loiter_radps = np.zeros(n)
    arrival = np.full(n, np.nan)
    targets: dict[int, tuple[tuple[int, ...], float]] = {}
    for j in sorted(set(chosen.values())):
        members = tuple(k for k, own in chosen.items() if own == j)
        idx = list(members)
        t_j = earliest_common_time_s(earliest[idx], latest[idx], loiter_min_steps * dt_s)
        targets[j] = (members, t_j)
        arrival[idx] = t_j
        for k in members:
            if t_j > latest[k]:
                middle = 0.5 * (earliest[k] + latest[k])
                steps = max(loiter_min_steps, round((t_j - middle) / dt_s))
                loiter_s = steps * dt_s
                circles = max(1, math.floor(loiter_s * w_max / (2.0 * math.pi)))
                loiter_steps[k] = steps
                loiter_radps[k] = direction[k] * min(w_max, 2.0 * math.pi * circles / loiter_s)
    return _Schedule(
        start_tick=start_tick,
        guide_tick=start_tick + loiter_steps,
        loiter_radps=loiter_radps,
        direction=direction,
        turning=turning,
        arrival_s=arrival,
        aim_mps=aim,
        target_m=target_m,
        targets=targets,
    )


# ------------------------------------------------------------------- the flight


def _arrival_control(
    state: kin.PointMass,
    target_m: np.ndarray,
    arrival_s: np.ndarray,
    aim_mps: np.ndarray,
    t_next_s: float,
    limits: KinematicLimits,
    dt_s: float,
) -> np.ndarray:
    """Straight-leg acceleration (m/s^2) of the arrival-time controller (module docstring)."""
    rel = target_m - state.as_array()[:, :3]
    range_m = np.linalg.norm(rel, axis=1)
    v = state.speed_mps
    heading = state.velocity_mps() / v[:, None]
    along = np.sum(heading * rel, axis=1)
    # The across-track part from the vector difference: no cancellation at small angles.
    across = np.linalg.norm(rel - along[:, None] * heading, axis=1)
    off_axis = np.arctan2(across, along)
    to_go = dive_path_m(range_m, off_axis, v / limits.max_pitch_rate_radps)
    # One step ahead: where holding the speed for this step would leave the UAV.
    after = np.maximum(to_go - v * dt_s, 0.0)
    time_left = arrival_s - t_next_s
    late = kin.full_acceleration_time_s(v, after, limits) >= time_left
    on_time = _profile_time_s(v, v, aim_mps, after, limits) >= time_left
    accel = np.where(late, limits.accel_max_mps2, np.where(on_time, 0.0, limits.accel_min_mps2))
    floor = np.sqrt(np.maximum(aim_mps**2 - 2.0 * limits.accel_max_mps2 * after, 0.0))
    return np.maximum(accel, (floor - v) / dt_s)


def _check_inputs(
    scenario: Scenario,
    engagement: Engagement,
    assignment: Assignment,
    commit_time_s: Sequence[float | None],
    kill_time_s: Sequence[float | None] | None,
    dt_s: float,
    sample_dt_s: float,
    tail_s: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Validate; return commit and kill times as float arrays (NaN / inf when absent)."""
    n = scenario.n_uavs
    if engagement.feasible.shape != (n, scenario.n_targets):
        raise ValueError(
            f"engagement has shape {engagement.feasible.shape}, "
            f"scenario needs {(n, scenario.n_targets)}"
        )
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    every = round(sample_dt_s / dt_s)
    if not (sample_dt_s > 0 and every >= 1 and abs(every * dt_s - sample_dt_s) < 1e-9):
        raise ValueError(f"sample_dt_s must be a positive multiple of dt_s, got {sample_dt_s}")
    if not (tail_s >= 0 and math.isfinite(tail_s)):
        raise ValueError(f"tail_s must be a finite number >= 0, got {tail_s}")
    for name, values in (("assignment", assignment), ("commit_time_s", commit_time_s)):
        if len(values) != n:
            raise ValueError(f"{name} has {len(values)} entries, scenario has {n} UAVs")
    if kill_time_s is not None and len(kill_time_s) != n:
        raise ValueError(f"kill_time_s has {len(kill_time_s)} entries, scenario has {n} UAVs")
    commit = np.full(n, np.nan)
    for k, (j, uav) in enumerate(zip(assignment, scenario.uavs, strict=True)):
        if j is None:
            continue
        if not (isinstance(j, int | np.integer) and 0 <= j < scenario.n_targets):
            raise ValueError(f"assignment[{k}] (UAV {uav.id}) is not a target index: {j!r}")
        if not engagement.feasible[k, j]:
            raise ValueError(
                f"assignment[{k}]: UAV {uav.id} cannot strike target "
                f"{scenario.targets[j].id} ({engagement.reason(k, j)})"
            )
        when = commit_time_s[k]
        if when is None or not (math.isfinite(when) and when >= 0):
            raise ValueError(
                f"commit_time_s[{k}] (UAV {uav.id}) must be a finite time >= 0, got {when}"
            )
        commit[k] = when
    kill = np.full(n, np.inf)
    for k, when in enumerate(kill_time_s or ()):
        if when is None:
            continue
        if math.isnan(when) or when < 0:
            raise ValueError(f"kill_time_s[{k}] must be a time >= 0 or None, got {when}")
        kill[k] = when
    return commit, kill, every


def fly_decision(
    scenario: Scenario,
    engagement: Engagement,
    assignment: Assignment,
    commit_time_s: Sequence[float | None],
    kill_time_s: Sequence[float | None] | None = None,
    dt_s: float = 0.01,
    sample_dt_s: float = 0.05,
    tail_s: float = 2.0,
    horizon_s: float = math.inf,
) -> FlightResult:
    """Fly a decision through the Eq. 8 integrator with time-consistent arrivals (Eq. 6).

    Parameters
    ----------
    scenario : the world (UAVs at decision time t = 0, targets, limits, b).
    engagement : ``compute_engagement(scenario)``; every assigned pair must be feasible in it.
    assignment : target index or None per UAV (index order).
    commit_time_s : per UAV, the simulated time (s, >= 0) it committed its decision; it flies
        straight and level until then. Entries of unassigned UAVs are ignored (may be None).
    kill_time_s : per UAV, the time (s) it dies, or None (never); default: nobody dies.
    dt_s : integration step (s); also the autopilot's control period.
    sample_dt_s : sampling step of the output trajectories (s), a multiple of ``dt_s``.
    tail_s : how long the window runs past the last target time T_j (s).
    horizon_s : stop the window there (s) if it would end later: the first part of the
        same flight (``netsim.swarm.mobility`` needs a team's positions only while the swarm
        still talks); UAVs still flying then end as "time limit".

    Returns
    -------
    The :class:`FlightResult`.

    Raises
    ------
    ValueError
        naming the argument, for wrong lengths, bad times or steps, an assignment entry
        that is not a target index, or an assigned pair that is infeasible.
    """
    commit, kill, every = _check_inputs(
        scenario, engagement, assignment, commit_time_s, kill_time_s, dt_s, sample_dt_s, tail_s
    )
    limits = scenario.limits
    n = scenario.n_uavs
    plan = _plan_schedule(scenario, assignment, commit, dt_s)
    window_s = max((t_j for _, t_j in plan.targets.values()), default=0.0) + tail_s
    window_s = min(window_s, horizon_s)
    n_samples = math.ceil(window_s / sample_dt_s - _TICK_EPS) + 1
    n_steps = (n_samples - 1) * every

    samples = np.full((6, n, n_samples), np.nan)
    end_s = np.full(n, np.nan)
    final = np.full((n, 6), np.nan)
    outcome = ["reserve" if j is None else "time limit" for j in assignment]
    state = kin.PointMass.from_uavs(scenario.uavs)
    active = np.ones(n, dtype=bool)
    turning = plan.turning.copy()
    w_max = limits.max_turn_rate_radps

    path_m = np.zeros(n)

    def end(i: int, t_s: float, last: kin.PointMass, how: str) -> None:
        end_s[i], final[i], outcome[i] = t_s, last.as_array()[0], how
        path_m[i] += math.dist(final[i, :3], (state.x_m[i], state.y_m[i], state.z_m[i]))
        active[i] = False

    for k in range(n_steps):
        t_s = k * dt_s
        if k % every == 0:
            samples[:, active, k // every] = state.as_array()[active].T
        loitering = (k >= plan.start_tick) & (k < plan.guide_tick)
        guiding = active & (k >= plan.guide_tick)
        diving = guiding & ~turning
        accel = np.zeros(n)
        if diving.any():
            accel[diving] = _arrival_control(
                state.take(diving),
                plan.target_m[diving],
                plan.arrival_s[diving],
                plan.aim_mps[diving],
                t_s + dt_s,
                limits,
                dt_s,
            )
        (mu, omega, a), to_turn = guidance_controls(
            state, plan.target_m, plan.direction, turning, accel, dt_s, limits
        )
        # Waiting and loitering UAVs fly level at constant speed (pitch is 0, speed in range,
        # loiter rate <= omega_max), so their controls need no clamping.
        controls = (
            np.where(guiding, mu, 0.0),
            np.where(guiding, omega, np.where(loitering, plan.loiter_radps, 0.0)),
            np.where(guiding, a, 0.0),
        )
        new = kin.advance(state, *controls, dt_s)
        strikes = step_arrivals(state, new, controls, plan.target_m, diving, dt_s)
        deaths = np.flatnonzero(active & (kill < t_s + dt_s))
        for i in sorted(set(strikes) | set(deaths.tolist())):
            kill_tau = max(kill[i] - t_s, 0.0)
            if i in strikes and strikes[i][0] <= kill_tau:
                tau, last, _ = strikes[i]
                end(i, t_s + tau, last, "arrived")
            else:
                own = tuple(c[[i]] for c in controls)
                end(i, t_s + kill_tau, kin.advance(state.take([i]), *own, kill_tau), "killed")
        turning &= ~guiding | (to_turn > w_max * dt_s)
        step_m = np.sqrt(
            (new.x_m - state.x_m) ** 2 + (new.y_m - state.y_m) ** 2 + (new.z_m - state.z_m) ** 2
        )
        path_m[active] += step_m[active]
        state = new

    t_end = n_steps * dt_s
    samples[:, active, -1] = state.as_array()[active].T
    final[active] = state.as_array()[active]
    end_s[active] = t_end

    target_of = np.array([-1 if j is None else j for j in assignment])
    assigned = target_of >= 0
    aim_m = plan.target_m
    miss = np.where(assigned, np.linalg.norm(final[:, :3] - aim_m, axis=1), np.nan)
    arrived = np.array([o == "arrived" for o in outcome])
    arrival = np.where(arrived, end_s, np.nan)
    impact = np.where(arrived, final[:, 3], np.nan)
    b = scenario.detonation_multiple
    targets = {}
    for j, (members, t_j) in plan.targets.items():
        idx = np.array(members)
        hit = idx[arrived[idx]]
        targets[j] = TargetFlight(
            members=members,
            arrival_time_s=t_j,
            arrival_spread_s=float(np.ptp(arrival[hit])) if hit.size else math.nan,
            min_impact_speed_mps=float(impact[hit].min()) if hit.size else math.nan,
            required_impact_speed_mps=b * max(scenario.uavs[k].speed_mps for k in members),
            max_miss_m=float(miss[hit].max()) if hit.size else math.nan,
        )
    reserve = ~assigned
    return FlightResult(
        t_s=np.arange(n_samples) * sample_dt_s,
        x_m=samples[0],
        y_m=samples[1],
        z_m=samples[2],
        speed_mps=samples[3],
        yaw_rad=samples[4],
        pitch_rad=samples[5],
        uav_ids=tuple(u.id for u in scenario.uavs),
        target_ids=tuple(t.id for t in scenario.targets),
        assignment=tuple(assignment),
        outcome=tuple(outcome),
        commit_time_s=commit,
        start_time_s=np.where(reserve, np.nan, plan.start_tick * dt_s),
        loiter_s=(plan.guide_tick - plan.start_tick) * dt_s,
        planned_arrival_s=plan.arrival_s,
        end_time_s=end_s,
        final=kin.PointMass(*final.T),
        arrival_time_s=arrival,
        impact_speed_mps=impact,
        miss_m=miss,
        path_m=path_m,
        targets=targets,
    )
