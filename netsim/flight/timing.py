"""The time-consistent arrival: when each team can strike together, and how each UAV is on time.

Before the flight, :func:`plan_schedule` gives every assigned UAV its start step, its
re-planned arc, its target's time T_j and any loiter; during it, :func:`arrival_control`
is the straight leg's speed controller that lands the UAV on T_j. The closed forms both
use (:func:`slowest_time_s`, :func:`dive_path_m`, :func:`arrival_margin_s`,
:func:`earliest_common_time_s`) are public for the tests. The flight that uses them is
:func:`netsim.flight.flying.fly_decision`.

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
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from netsim.flight import kinematics as kin
from netsim.flight.plan import plan_table
from protocol.problem import Assignment
from scenarios.model import KinematicLimits, Scenario, UAVState

# A time this close above a step boundary is round-off of the boundary itself.
TICK_EPS = 1e-9


# The start step of a UAV with no target: beyond any flight window.
_NEVER_TICK = np.iinfo(np.int64).max // 4


# ----------------------------------------------------------------- closed forms


def profile_time_s(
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
    return profile_time_s(v0, cruise, v_end, length, limits)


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


# ------------------------------------------------------------------- planning


@dataclass(frozen=True, eq=False)
class Schedule:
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


def plan_schedule(
    scenario: Scenario,
    assignment: Assignment,
    commit_s: np.ndarray,
    dt_s: float,
) -> Schedule:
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
        tick = math.ceil(commit_s[k] / dt_s - TICK_EPS)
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
    return Schedule(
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


# ------------------------------------------------------- the straight leg, flown


def arrival_control(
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
    on_time = profile_time_s(v, v, aim_mps, after, limits) >= time_left
    accel = np.where(late, limits.accel_max_mps2, np.where(on_time, 0.0, limits.accel_min_mps2))
    floor = np.sqrt(np.maximum(aim_mps**2 - 2.0 * limits.accel_max_mps2 * after, 0.0))
    return np.maximum(accel, (floor - v) / dt_s)
