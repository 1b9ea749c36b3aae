"""The guidance that flies the arc-tangent plan on Eq. 8 (:func:`fly`), vectorised.

Guidance (:func:`fly`)
----------------------
Many UAVs are flown at once (vectorised over arrays of shape ``(n,)``). Phase 1 turns at
the maximum rate in the planned direction at constant speed until the heading reaches the
line of sight, the last step at the partial rate that lands on it. Phase 2 is pursuit: yaw
and pitch rates command the heading and flight-path angle onto the line of sight within one
step, clipped to their bounds (so the pitch-over is at the maximum rate, as the feasibility
argument assumes), and the acceleration comes from a pluggable :class:`SpeedSchedule`
(default: ``a_p`` up to ``v_max``). A UAV stops at ground contact (reaching the target's
altitude) or at the closest approach, whichever comes first; the final partial step is
integrated to that instant exactly, so the last sample is off the fixed time grid.

The pieces of that loop are public so that :mod:`netsim.flight.flying` flies the same guidance
with its own phases (waiting for the decision, loitering) and speed law:
:func:`guidance_controls` (one step's clamped controls),
:func:`~netsim.flight.kinematics.advance` (Eq. 8 with the controls held) and
:func:`step_arrivals` (who strikes within a step, and when).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from netsim.flight.kinematics import TWO_PI, PointMass, advance, check_limits, clamp_controls
from netsim.flight.plan import ArcTangentPlan, check_uav
from netsim.flight.roots import bracketed_root
from scenarios.model import KinematicLimits, UAVState, Vec3


class SpeedSchedule(Protocol):
    """Acceleration command on the straight leg, for every UAV of a :func:`fly` call.

    Called once per step with the simulated time ``t_s`` (s), the speeds (m/s, shape
    ``(n,)``) and the 3-D ranges to the targets (m, shape ``(n,)``) of all UAVs in the
    order given to :func:`fly`; returns the commanded accelerations (m/s^2, shape ``(n,)``).
    Entries of UAVs still turning or already arrived are ignored, and every command is
    clipped to the Eq. 8 bounds, so a schedule may ask for more than is possible. A schedule
    with per-UAV parameters (arrival times, say) holds arrays in that same order.
    """

    def __call__(self, t_s: float, speed_mps: np.ndarray, range_m: np.ndarray) -> np.ndarray:
        """Commanded accelerations (m/s^2) for all UAVs."""
        ...


@dataclass(frozen=True)
class ConstantAcceleration:
    """The speed schedule ``a = accel_mps2`` (the default in :func:`fly` is ``a_p``)."""

    accel_mps2: float

    def __call__(self, t_s: float, speed_mps: np.ndarray, range_m: np.ndarray) -> np.ndarray:
        """``accel_mps2`` for every UAV; the speed bounds cap it (at ``v_max`` by default)."""
        return np.full(np.shape(speed_mps), self.accel_mps2)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """One flown trajectory, sampled on a fixed grid plus the final (arrival) instant.

    Fields
    ------
    t_s, x_m, y_m, z_m, speed_mps, yaw_rad, pitch_rad : arrays of equal length.
    target_m : the target aimed at.
    end : "ground" (reached the target's altitude), "closest approach", or "time limit".
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    speed_mps: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    target_m: Vec3
    end: str

    @property
    def positions_m(self) -> np.ndarray:
        """Positions, shape ``(len(t_s), 3)`` in m."""
        return np.column_stack((self.x_m, self.y_m, self.z_m))

    @property
    def miss_m(self) -> float:
        """Distance (m) from the last sample to the target."""
        return float(np.linalg.norm(self.positions_m[-1] - np.asarray(self.target_m)))

    @property
    def arrival_time_s(self) -> float:
        """Time (s) of the last sample."""
        return float(self.t_s[-1])

    @property
    def impact_speed_mps(self) -> float:
        """Speed (m/s) at the last sample."""
        return float(self.speed_mps[-1])


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angle wrapped to ``[-pi, pi)``."""
    return np.mod(angle + math.pi, TWO_PI) - math.pi


def _range_rate(state: PointMass, target: np.ndarray) -> np.ndarray:
    """d|p - target|/dt times |p - target| (its sign is all that matters)."""
    rel = np.stack((state.x_m, state.y_m, state.z_m), axis=1) - target
    return np.sum(rel * state.velocity_mps(), axis=1)


def guidance_controls(
    state: PointMass,
    target: np.ndarray,
    direction: np.ndarray,
    turning: np.ndarray,
    accel_mps2: np.ndarray,
    dt_s: float,
    limits: KinematicLimits,
) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """Clamped controls of one step of the arc-tangent guidance, and the heading still to turn.

    Turning UAVs turn at the maximum rate in their planned direction (the last step at the
    rate that lands on the line of sight), level and at constant speed; the others steer
    heading and flight-path angle onto the line of sight within one step (clipped to the
    rate bounds) and take ``accel_mps2`` from the speed schedule.

    Parameters
    ----------
    state : current states (arrays of shape ``(n,)``).
    target : target positions, shape ``(n, 3)`` in m.
    direction : planned turn direction, +1 left / -1 right, ``(n,)``.
    turning : ``(n,)`` bool, True while a UAV is still on its arc.
    accel_mps2 : commanded straight-leg acceleration (m/s^2, ``(n,)``).
    dt_s : step length (s).
    limits : kinematic limits.

    Returns
    -------
    ``((mu, omega, a), to_turn)``: the clamped controls for
    :func:`~netsim.flight.kinematics.advance`, and the heading change (rad, ``(n,)``) still
    to go in the planned direction before the line of sight;
    a UAV leaves its arc after the step in which ``to_turn <= max_turn_rate * dt_s``.
    """
    rel_x, rel_y, rel_z = (target[:, k] - col for k, col in enumerate(state.columns()[:3]))
    los_yaw = np.arctan2(rel_y, rel_x)
    los_pitch = np.arctan2(rel_z, np.hypot(rel_x, rel_y))
    to_turn = np.mod(direction * (los_yaw - state.yaw_rad), TWO_PI)
    w_max = limits.max_turn_rate_radps
    omega = np.where(
        turning,
        direction * np.minimum(w_max, to_turn / dt_s),
        _wrap(los_yaw - state.yaw_rad) / dt_s,
    )
    mu = np.where(turning, -state.pitch_rad, los_pitch - state.pitch_rad) / dt_s
    accel = np.where(turning, 0.0, accel_mps2)
    return clamp_controls(state, mu, omega, accel, limits, dt_s), to_turn


def _arrival(
    state: PointMass,
    controls: tuple[np.ndarray, np.ndarray, np.ndarray],
    target: np.ndarray,
    dt_s: float,
) -> tuple[float, str]:
    """Time into a step (s) of ground contact or closest approach, whichever is first."""

    def at(tau: float) -> PointMass:
        return advance(state, *controls, tau)

    def height(tau: float) -> float:
        return float(at(tau).z_m[0] - target[0, 2])

    def closing(tau: float) -> float:
        return float(_range_rate(at(tau), target)[0])

    events = []
    if height(0.0) > 0.0 >= height(dt_s):
        events.append((bracketed_root(height, 0.0, dt_s), "ground"))
    if closing(dt_s) >= 0.0:
        tau = 0.0 if closing(0.0) >= 0.0 else bracketed_root(closing, 0.0, dt_s)
        events.append((tau, "closest approach"))
    return min(events)


def step_arrivals(
    state: PointMass,
    new: PointMass,
    controls: tuple[np.ndarray, np.ndarray, np.ndarray],
    target: np.ndarray,
    straight: np.ndarray,
    dt_s: float,
) -> dict[int, tuple[float, PointMass, str]]:
    """The UAVs on their straight leg that strike within one step, with the exact instant.

    A strike is ground contact (reaching the target's altitude) or the closest approach,
    whichever comes first; its instant is found by root finding on the step's exact
    zero-order-hold motion.

    Parameters
    ----------
    state, new : the states at the start and at the end of the step.
    controls : the clamped controls ``(mu, omega, a)`` that took ``state`` to ``new``.
    target : target positions, shape ``(n, 3)`` in m.
    straight : ``(n,)`` bool, the UAVs on their straight leg (only they can strike).
    dt_s : step length (s).

    Returns
    -------
    ``{index: (tau_s, final, how)}``: the time into the step (s), the one-UAV
    :class:`~netsim.flight.kinematics.PointMass` at that instant, and ``"ground"`` or
    ``"closest approach"``.
    """
    lands = (state.z_m > target[:, 2]) & (new.z_m <= target[:, 2])
    done = straight & (lands | (_range_rate(new, target) >= 0.0))
    strikes = {}
    for i in np.flatnonzero(done):
        one, own = state.take([i]), tuple(c[[i]] for c in controls)
        tau, how = _arrival(one, own, target[[i]], dt_s)
        strikes[int(i)] = (tau, advance(one, *own, tau), how)
    return strikes


def fly(
    uavs: Sequence[UAVState],
    plans: Sequence[ArcTangentPlan],
    limits: KinematicLimits,
    schedule: SpeedSchedule | None = None,
    dt_s: float = 0.01,
    t_max_s: float | None = None,
    sample_every: int = 1,
) -> tuple[Trajectory, ...]:
    """Fly every UAV along its plan through the Eq. 8 integrator (all at once).

    Parameters
    ----------
    uavs : the UAVs at decision time.
    plans : one feasible plan per UAV (same order), e.g. from
        :func:`~netsim.flight.plan.plan_arc_tangent`.
    limits : kinematic limits.
    schedule : acceleration on the straight leg; default ``ConstantAcceleration(a_p)``
        (accelerate to ``v_max`` and hold it). The turn is always flown at constant speed,
        so the planned turning radius holds.
    dt_s : integration step (s).
    t_max_s : give up after this much simulated time (s); default: 10 s plus the longest
        planned arc time plus straight leg at ``v_min_mps``, enough for any schedule that
        does not loiter.
    sample_every : keep every k-th integration step in the output (the arrival is always
        kept).

    Returns
    -------
    One :class:`Trajectory` per UAV, ending at ground contact or closest approach.
    """
    if len(uavs) != len(plans):
        raise ValueError(f"got {len(uavs)} uavs but {len(plans)} plans")
    for uav, plan in zip(uavs, plans, strict=True):
        check_uav(uav, limits)
        if not plan.feasible:
            raise ValueError(f"UAV {uav.id}: plan is infeasible ({plan.reason})")
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    if sample_every < 1:
        raise ValueError(f"sample_every must be >= 1, got {sample_every}")
    check_limits(limits)
    if schedule is None:
        schedule = ConstantAcceleration(limits.accel_max_mps2)
    if t_max_s is None:
        t_max_s = 10.0 + max(
            (
                p.turn_angle_rad / limits.max_turn_rate_radps
                + p.straight_length_m / limits.v_min_mps
                for p in plans
            ),
            default=0.0,
        )

    n = len(uavs)
    state = PointMass.from_uavs(uavs)
    target = np.array([p.target_m for p in plans], dtype=float).reshape(n, 3)
    direction = np.array([p.turn_direction for p in plans], dtype=float)
    turning = np.array([p.turn_angle_rad > 0.0 for p in plans], dtype=bool)
    active = np.ones(n, dtype=bool)
    history = [state.columns()]
    arrivals: dict[int, tuple[int, float, np.ndarray, str]] = {}

    for k in range(math.ceil(t_max_s / dt_s)):
        if not active.any():
            break
        t_s = k * dt_s
        range_m = np.linalg.norm(target - state.as_array()[:, :3], axis=1)
        accel = schedule(t_s, state.speed_mps, range_m)
        controls, to_turn = guidance_controls(
            state, target, direction, turning, accel, dt_s, limits
        )
        new = advance(state, *controls, dt_s)
        for i, (tau, final, how) in step_arrivals(
            state, new, controls, target, active & ~turning, dt_s
        ).items():
            arrivals[i] = (k, t_s + tau, final.as_array()[0], how)
            active[i] = False
        turning &= to_turn > limits.max_turn_rate_radps * dt_s
        history.append(new.columns())
        state = new

    rows = np.array(history).transpose(0, 2, 1)  # (step, uav, column)
    trajectories = []
    for i, plan in enumerate(plans):
        if i in arrivals:
            last_step, t_end, final, how = arrivals[i]
        else:
            last_step = len(history) - 1
            t_end, final, how = last_step * dt_s, rows[last_step, i], "time limit"
        keep = np.arange(0, last_step + 1, sample_every)
        if i not in arrivals and keep[-1] == last_step:
            keep = keep[:-1]
        samples = np.vstack((rows[keep, i], final))
        times = np.append(keep * dt_s, t_end)
        trajectories.append(Trajectory(times, *samples.T, target_m=plan.target_m, end=how))
    return tuple(trajectories)
