"""Eq. 8 point-mass kinematics: the model, its integrator, and the plan's closed forms.

The model
---------
A UAV is the point mass of the paper's Eq. 8, state ``(x, y, z, v, phi, gamma)`` in an
east-north-up frame::

    x' = v cos(gamma) cos(phi)     phi'   = omega,  |omega| <= max_turn_rate_radps
    y' = v cos(gamma) sin(phi)     gamma' = mu,     |mu|    <= max_pitch_rate_radps
    z' = v sin(gamma)              v'     = a,      a in [accel_min_mps2, accel_max_mps2]

with the speed kept in ``[v_min_mps, v_max_mps]``, the pitch (flight-path angle) in
``[-pi/2, pi/2]`` and the yaw wrapped to ``[0, 2 pi)``.

Integrator. :func:`step` holds the controls constant over a step (zero-order hold, as a
digital autopilot does) and applies classical RK4. Under a zero-order hold Eq. 8 is a
cascade: ``v``, ``phi`` and ``gamma`` are exactly linear in time and the position is the
integral of a known velocity, so RK4 collapses to Simpson's rule on the velocity: three
velocity evaluations per step, exact in the angles and speed, O(dt^5) per step in the
position (about 1e-10 m per step at dt = 0.01 s). A semi-implicit Euler step would be
O(dt) globally (centimetres over a flight); RK4 makes the integrator error negligible, so
a miss in a test is the guidance's, never the numerics'. Control bounds are enforced by
:func:`clamp_controls` before integration; the speed and pitch ranges are enforced by
clamping the control so the state lands on the bound at the end of the step, which is
exact because ``v`` and ``gamma`` are linear within a step.

phi_max (Eq. 14-16) versus the direct check
--------------------------------------------
Both criteria reduce to one number, the horizontal straight leg ``l`` that the plan needs
(:func:`required_leg_m`: Eq. 13 distance, pitch-over and dive). :func:`phi_max_rad` solves
the paper's triangle O-A-B (Eq. 14-15, with the chord ``|OA| = 2 r sin(theta/2)``; the
paper prints ``2 r sin(theta)``) for the turn angle by Brent's method (netsim.flight.roots)
and returns the bearing offset at which the leg is exactly ``l``. For a target at horizontal
distance ``D`` and bearing offset ``psi`` the horizontal leg is ``sqrt(D^2 - 2 D r |sin psi|)``,
which is symmetric about ``|psi| = pi/2``. Hence the direct check accepts ``|psi| <= phi_max``
*and* the mirror lobe ``|psi| >= pi - phi_max``: a target behind at moderate range is reached by
turning more than half a circle, after which the leg is long enough. The paper's Eq. 16
keeps only the forward lobe. The two agree everywhere in the forward half-plane (the tests
check thousands of random geometries); in the rear they legitimately differ, and A_ij is
the direct check, because that is what can be flown. Targets inside the turning circle lie
strictly between the lobes, so both reject them. ``phi_max_rad`` returns ``pi`` when every
bearing works and ``-inf`` when none does (even dead ahead the target is too close, or
``b v0 > v_max``).

The plan built on these (Fig. 2) is :mod:`netsim.flight.plan`, the guidance that flies it
:mod:`netsim.flight.guidance`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from netsim.flight.roots import bracketed_root
from scenarios.model import KinematicLimits, UAVState

TWO_PI = 2.0 * math.pi


def check_limits(limits: KinematicLimits) -> None:
    """Raise ``ValueError`` naming the first field of ``limits`` that makes the model undefined."""
    positive = (
        "max_turn_rate_radps",
        "max_pitch_rate_radps",
        "accel_max_mps2",
        "v_min_mps",
    )
    for name in positive:
        if not getattr(limits, name) > 0:
            raise ValueError(f"limits.{name} must be > 0, got {getattr(limits, name)}")
    if not limits.accel_min_mps2 <= 0:
        raise ValueError(f"limits.accel_min_mps2 must be <= 0, got {limits.accel_min_mps2}")
    if not limits.v_max_mps >= limits.v_min_mps:
        raise ValueError(
            f"limits.v_max_mps ({limits.v_max_mps}) must be >= v_min_mps ({limits.v_min_mps})"
        )
    if not 0 < limits.max_dive_rad <= math.pi / 2:
        raise ValueError(f"limits.max_dive_rad must be in (0, pi/2], got {limits.max_dive_rad}")


def check_multiple(detonation_multiple: float) -> None:
    """Refuse a detonation multiple b of Eq. 4 below 1 (``ValueError``)."""
    if not detonation_multiple >= 1:
        raise ValueError(f"detonation_multiple (b) must be >= 1, got {detonation_multiple}")


# --------------------------------------------------------------------------- Eq. 8


@dataclass(frozen=True, eq=False)
class PointMass:
    """States of ``n`` UAVs, each field an array of shape ``(n,)``.

    Fields: ``x_m``, ``y_m``, ``z_m`` position (m); ``speed_mps`` (m/s); ``yaw_rad`` heading
    phi counter-clockwise from east in ``[0, 2 pi)``; ``pitch_rad`` flight-path angle gamma
    (negative = descending).
    """

    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    speed_mps: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray

    @classmethod
    def from_uavs(cls, uavs: Sequence[UAVState]) -> PointMass:
        """Stack the decision-time states of ``uavs`` (in order)."""
        pos = np.array([u.position_m for u in uavs], dtype=float).reshape(-1, 3)
        return cls(
            x_m=pos[:, 0],
            y_m=pos[:, 1],
            z_m=pos[:, 2],
            speed_mps=np.array([u.speed_mps for u in uavs], dtype=float),
            yaw_rad=np.mod(np.array([u.yaw_rad for u in uavs], dtype=float), TWO_PI),
            pitch_rad=np.array([u.pitch_rad for u in uavs], dtype=float),
        )

    def columns(self) -> tuple[np.ndarray, ...]:
        """The six state arrays in field order: x, y, z, speed, yaw, pitch."""
        return (self.x_m, self.y_m, self.z_m, self.speed_mps, self.yaw_rad, self.pitch_rad)

    def as_array(self) -> np.ndarray:
        """The states as one ``(n, 6)`` array, columns in field order."""
        return np.stack(self.columns(), axis=1)

    def take(self, index: ArrayLike) -> PointMass:
        """The sub-swarm selected by ``index`` (an index array or boolean mask)."""
        return PointMass(*(col[index] for col in self.columns()))

    def velocity_mps(self) -> np.ndarray:
        """Eq. 8 velocity, shape ``(n, 3)`` in m/s."""
        horizontal = self.speed_mps * np.cos(self.pitch_rad)
        return np.column_stack(
            (
                horizontal * np.cos(self.yaw_rad),
                horizontal * np.sin(self.yaw_rad),
                self.speed_mps * np.sin(self.pitch_rad),
            )
        )


def clamp_controls(
    state: PointMass,
    pitch_rate_radps: ArrayLike,
    turn_rate_radps: ArrayLike,
    accel_mps2: ArrayLike,
    limits: KinematicLimits,
    dt_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip commanded controls to Eq. 8's bounds for one step of ``dt_s`` seconds.

    Parameters
    ----------
    state : current states (arrays of shape ``(n,)``).
    pitch_rate_radps, turn_rate_radps : commanded mu and omega (rad/s), scalars or ``(n,)``.
    accel_mps2 : commanded acceleration a (m/s^2).
    limits : the bounds.
    dt_s : step length (s); the acceleration is further limited so that the speed ends the
        step inside ``[v_min_mps, v_max_mps]`` and the pitch rate so the pitch ends inside
        ``[-pi/2, pi/2]`` (when the state is already outside, the control pushes back as
        hard as its bound allows).

    Returns
    -------
    ``(mu, omega, a)``, each an array of shape ``(n,)``, what :func:`step` integrates.
    """
    shape = state.speed_mps.shape
    v = state.speed_mps
    a_min, a_max = limits.accel_min_mps2, limits.accel_max_mps2
    # Outer min/max: an out-of-range speed still moves toward the range as fast as allowed.
    a_lo = np.minimum(np.maximum(a_min, (limits.v_min_mps - v) / dt_s), a_max)
    a_hi = np.maximum(np.minimum(a_max, (limits.v_max_mps - v) / dt_s), a_min)
    a = np.clip(accel_mps2, a_lo, a_hi)

    mu_max = limits.max_pitch_rate_radps
    g = state.pitch_rad
    mu_lo = np.minimum(np.maximum(-mu_max, (-math.pi / 2 - g) / dt_s), mu_max)
    mu_hi = np.maximum(np.minimum(mu_max, (math.pi / 2 - g) / dt_s), -mu_max)
    mu = np.clip(pitch_rate_radps, mu_lo, mu_hi)

    w_max = limits.max_turn_rate_radps
    omega = np.clip(np.broadcast_to(np.asarray(turn_rate_radps, dtype=float), shape), -w_max, w_max)
    return mu, omega, a


def advance(
    state: PointMass, mu: np.ndarray, omega: np.ndarray, a: np.ndarray, dt_s: float
) -> PointMass:
    """Integrate Eq. 8 over ``dt_s`` seconds with the controls held, *without* clamping them.

    RK4 under a zero-order hold, i.e. Simpson's rule on the exact v(t), phi(t), gamma(t).
    Callers pass controls already clamped by :func:`clamp_controls` for a step of at least
    ``dt_s`` (a control clamped for a step stays inside the bounds for any shorter part of
    it, which is how a final partial step to an arrival or a kill is integrated);
    :func:`step` does both.

    Parameters
    ----------
    state : current states (arrays of shape ``(n,)``).
    mu, omega, a : pitch rate (rad/s), turn rate (rad/s), acceleration (m/s^2), ``(n,)``.
    dt_s : time to integrate (s, >= 0).

    Returns
    -------
    The states ``dt_s`` seconds later.
    """

    def velocity(frac: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tau = frac * dt_s
        v = state.speed_mps + a * tau
        phi = state.yaw_rad + omega * tau
        gamma = state.pitch_rad + mu * tau
        horizontal = v * np.cos(gamma)
        return horizontal * np.cos(phi), horizontal * np.sin(phi), v * np.sin(gamma)

    start, mid, end = velocity(0.0), velocity(0.5), velocity(1.0)
    dx, dy, dz = (dt_s / 6.0 * (s + 4.0 * m + e) for s, m, e in zip(start, mid, end, strict=True))
    return PointMass(
        x_m=state.x_m + dx,
        y_m=state.y_m + dy,
        z_m=state.z_m + dz,
        speed_mps=state.speed_mps + a * dt_s,
        yaw_rad=np.mod(state.yaw_rad + omega * dt_s, TWO_PI),
        pitch_rad=state.pitch_rad + mu * dt_s,
    )


def step(
    state: PointMass,
    pitch_rate_radps: ArrayLike,
    turn_rate_radps: ArrayLike,
    accel_mps2: ArrayLike,
    limits: KinematicLimits,
    dt_s: float,
) -> PointMass:
    """Advance every UAV by one fixed step of Eq. 8.

    Parameters
    ----------
    state : current states (arrays of shape ``(n,)``).
    pitch_rate_radps, turn_rate_radps, accel_mps2 : commanded mu (rad/s), omega (rad/s) and
        a (m/s^2), scalars or ``(n,)``; clipped by :func:`clamp_controls` and held constant
        over the step.
    limits : the Eq. 8 bounds.
    dt_s : step length in seconds (> 0).

    Returns
    -------
    The states ``dt_s`` seconds later.
    """
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    mu, omega, a = clamp_controls(
        state, pitch_rate_radps, turn_rate_radps, accel_mps2, limits, dt_s
    )
    return advance(state, mu, omega, a, dt_s)


# --------------------------------------------------------------- closed forms


def turning_radius_m(speed_mps: ArrayLike, limits: KinematicLimits) -> np.ndarray:
    """Minimum horizontal turning radius ``r = v / omega_max`` (m) at ``speed_mps`` (m/s)."""
    return np.asarray(speed_mps, dtype=float) / limits.max_turn_rate_radps


def acceleration_distance_m(
    speed_mps: ArrayLike, detonation_multiple: float, accel_max_mps2: float
) -> np.ndarray:
    """Corrected Eq. 13: distance (m) to accelerate from ``v`` to ``b v`` at ``a_p``.

    Parameters
    ----------
    speed_mps : initial speed v (m/s).
    detonation_multiple : b of Eq. 4 (>= 1).
    accel_max_mps2 : a_p (m/s^2, > 0).

    Returns
    -------
    ``(b^2 - 1) v^2 / (2 a_p)``.
    """
    v = np.asarray(speed_mps, dtype=float)
    return (detonation_multiple**2 - 1.0) * v**2 / (2.0 * accel_max_mps2)


def full_acceleration_time_s(
    speed_mps: ArrayLike, length_m: ArrayLike, limits: KinematicLimits
) -> np.ndarray:
    """Time (s) to fly ``length_m`` accelerating at ``a_p`` from ``speed_mps``, capped at v_max.

    Parameters
    ----------
    speed_mps : initial speed (m/s, at most ``v_max_mps``).
    length_m : path length (m, >= 0).
    limits : kinematic limits (``accel_max_mps2`` and ``v_max_mps`` are used).

    Returns
    -------
    The time of the fastest flight along the path, element-wise (broadcast).
    """
    v = np.asarray(speed_mps, dtype=float)
    length = np.asarray(length_m, dtype=float)
    a_p, v_max = limits.accel_max_mps2, limits.v_max_mps
    dist_to_vmax = (v_max**2 - v**2) / (2.0 * a_p)
    return np.where(
        length <= dist_to_vmax,
        (np.sqrt(v**2 + 2.0 * a_p * np.maximum(length, 0.0)) - v) / a_p,
        (v_max - v) / a_p + (length - dist_to_vmax) / v_max,
    )


def leg_requirements(
    speed_mps: ArrayLike, drop_m: ArrayLike, limits: KinematicLimits, detonation_multiple: float
) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal straight legs (m) needed by Eq. 13 and by the dive with its pitch-over."""
    v = np.asarray(speed_mps, dtype=float)
    h = np.abs(np.asarray(drop_m, dtype=float))
    s_acc = acceleration_distance_m(v, detonation_multiple, limits.accel_max_mps2)
    leg_acc = np.sqrt(np.maximum(s_acc**2 - h**2, 0.0))
    dive = limits.max_dive_rad
    mu_max = limits.max_pitch_rate_radps
    v_po = np.minimum(limits.v_max_mps, v + limits.accel_max_mps2 * dive / mu_max)
    radius = v_po / mu_max
    shallow = h < radius * (1.0 - math.cos(dive))
    leg_dive = np.where(
        shallow,
        np.sqrt(np.maximum(2.0 * radius * h - h**2, 0.0)),
        h / math.tan(dive) + radius * math.tan(dive / 2.0),
    )
    return leg_acc, leg_dive


def required_leg_m(
    speed_mps: ArrayLike, drop_m: ArrayLike, limits: KinematicLimits, detonation_multiple: float
) -> np.ndarray:
    """Shortest horizontal straight leg (m) after the tangent point that makes a strike feasible.

    Parameters
    ----------
    speed_mps : speed v0 at the tangent point (the turn is flown at constant speed), m/s.
    drop_m : height of the UAV above the target (m); its sign does not matter.
    limits : kinematic limits.
    detonation_multiple : b of Eq. 4.

    Returns
    -------
    The larger of the leg whose 3-D length equals the Eq. 13 distance and the leg that lets
    the UAV pitch over at ``max_pitch_rate_radps`` and dive onto the target no steeper than
    ``max_dive_rad`` (see the module docstring).
    """
    return np.maximum(*leg_requirements(speed_mps, drop_m, limits, detonation_multiple))


def bearing_offset_rad(uav: UAVState, target_m: Sequence[float]) -> float:
    """Horizontal bearing of the target relative to the UAV's heading, phi_ij of Eq. 16.

    Parameters
    ----------
    uav : the UAV (position in m, yaw in rad).
    target_m : target position (x, y[, z]) in m.

    Returns
    -------
    The angle in ``(-pi, pi]`` from the heading to the line of sight, positive when the target
    is to the left (counter-clockwise).
    """
    dx = target_m[0] - uav.position_m[0]
    dy = target_m[1] - uav.position_m[1]
    c, s = math.cos(uav.yaw_rad), math.sin(uav.yaw_rad)
    return math.atan2(-dx * s + dy * c, dx * c + dy * s)


def phi_max_rad(
    distance_m: float,
    speed_mps: float,
    limits: KinematicLimits,
    detonation_multiple: float,
    drop_m: float = 0.0,
) -> float:
    """Largest bearing offset |phi_ij| of the forward feasibility lobe (Eq. 14-16, corrected).

    Solves the triangle O (UAV), A (tangent point), B (target) of Fig. 2: with turn angle
    theta, ``|OA| = 2 r sin(theta/2)``, ``angle OAB = pi - theta/2`` and ``|AB|`` the required
    horizontal leg, the cosine law gives ``D^2 = 4 r^2 sin^2(theta/2) + |AB|^2 + 2 r |AB|
    sin(theta)``, whose root theta is found by Brent's method; then ``phi_max = angle AOB +
    theta/2`` (Eq. 15 gets angle AOB from the cosine law; we use the law of sines, which
    is the same angle without round-off near 0).

    Parameters
    ----------
    distance_m : horizontal distance D from UAV to target (m).
    speed_mps : UAV speed v0 (m/s).
    limits : kinematic limits.
    detonation_multiple : b of Eq. 4.
    drop_m : height of the UAV above the target (m); 0 gives the paper's planar construction.

    Returns
    -------
    phi_max in ``[0, pi]`` (rad): ``pi`` if every bearing is feasible, ``-inf`` if none is.
    The feasible bearings are ``|phi| <= phi_max`` and the mirror lobe ``|phi| >= pi -
    phi_max`` (see the module docstring).
    """
    check_limits(limits)
    check_multiple(detonation_multiple)
    if detonation_multiple * speed_mps > limits.v_max_mps:
        return -math.inf
    r = float(turning_radius_m(speed_mps, limits))
    leg = float(required_leg_m(speed_mps, drop_m, limits, detonation_multiple))
    d = float(distance_m)
    if d < leg:
        return -math.inf
    if d >= r + math.hypot(r, leg):
        return math.pi

    def excess(theta: float) -> float:
        half = theta / 2.0
        return 4 * r**2 * math.sin(half) ** 2 + leg**2 + 2 * r * leg * math.sin(theta) - d**2

    theta_peak = math.pi - math.atan2(leg, r)
    theta = bracketed_root(excess, 0.0, theta_peak, xtol=1e-14)
    # angle OAB = pi - theta/2 is obtuse (theta < pi), so angle AOB is acute and the law of
    # sines gives it without the round-off of acos near 0.
    return math.asin(min(leg * math.sin(theta / 2.0) / d, 1.0)) + theta / 2.0


# --------------------------------------------------------------------- plan


# ------------------------------------------------------------------ guidance
