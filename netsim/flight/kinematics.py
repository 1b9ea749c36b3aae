"""Eq. 8 point-mass kinematics, the arc-tangent plan of Fig. 2, and the guidance that flies it.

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

The arc-tangent plan (Fig. 2, Eq. 11-13)
----------------------------------------
At decision time the UAV flies level (Table 2: pitch 0). It turns at constant speed ``v0``
and the maximum turn rate, i.e. on a circle of the minimum radius ``r = v0 / omega_max``
(Eq. 8's own bound), until its heading points at the target (tangent point A, Eq. 12), then
flies a straight leg to the target accelerating at ``a_p``.

* Side. Eq. 11 is the centre of the left (counter-clockwise) circle; the right circle is its
  mirror image across the heading line. The UAV turns toward the side the target lies on;
  whenever the target is outside both circles this is also the shorter turn (the tests check
  it against the opposite turn by brute force). A target dead ahead needs no turn (turn angle
  0). Ties (dead ahead, dead behind) go to the left circle of Eq. 11. ``turn_direction`` is
  +1 for left, -1 for right.
* Inside the circle. A target inside (or on) the target-side circle has no tangent from it.
  The pair is infeasible ("target inside the turning circle"); we do not plan a loop the
  other way round, because the paper's method turns toward the target, and such targets are
  within ``2 r`` horizontally, far too close for the dive from any useful altitude.
* Straight leg. The UAVs fly at altitude and targets are on the ground, so the straight leg
  runs from A (at the UAV's altitude) down to the target at a constant flight-path angle
  ``dive_rad = atan(drop / horizontal leg)``; its 3-D length enters the path length
  ``L_ij = arc + straight`` and the time ``t_min_s``.
* Eq. 13 corrected. Accelerating from ``v`` to ``b v`` at ``a_p`` takes the distance
  ``(b^2 - 1) v^2 / (2 a_p)`` (the paper prints ``(b^2 - 1) v / (2 a_p)``, not a length).
* ``t_min_s`` = arc time ``theta / omega_max`` + straight time at maximal acceleration from
  ``v0``, capped at ``v_max``; ``impact_speed_mps`` is the speed reached that way.

Feasibility A_ij, and the pitch-over
------------------------------------
A pair is feasible when (checked in this order, the first failure is the ``reason``):
``b v0 <= v_max`` (else Eq. 4 cannot hold); the target is outside the turning circle; the
3-D straight leg is at least the Eq. 13 distance; and the dive respects ``max_dive_rad``
(Eq. 17) *including the pitch-over*.

The pitch-over is where we go beyond the paper. At A the UAV is level; with a bounded pitch
rate it cannot snap onto the dive line, so the guidance pitches down at the maximum rate
from A until its flight path points at the target, then flies that line. We make the flown
path end on the target *and* keep the flown dive within ``max_dive_rad`` by requiring the
horizontal leg to leave room for that pitch-over. During it the speed never exceeds
``v_po = min(v_max, v0 + a_p * max_dive / mu_max)`` (it lasts at most ``max_dive / mu_max``
seconds), so the flight path curves at least as tightly as a circle of radius
``R = v_po / mu_max``; a tighter curve meets the line of sight at a shallower angle, so it
suffices that the circle of radius ``R`` does: the horizontal leg must be at least
``drop / tan(max_dive) + R tan(max_dive / 2)`` (or ``sqrt(2 R drop - drop^2)``, the target
outside that circle, when the drop is less than ``R (1 - cos max_dive)``). The plan itself
stays the paper's arc + straight line: its ``dive_rad`` is the straight-line angle, always
``<= max_dive_rad`` for a feasible pair. The flown path is slightly longer than the plan (it
rounds the corner at A and then dives a little more steeply), so flown arrival times exceed
``t_min_s`` by a few hundredths of a second; the flown path being longer, the impact speed is
never below the plan's.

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
:func:`guidance_controls` (one step's clamped controls), :func:`advance` (Eq. 8 with the
controls held) and :func:`step_arrivals` (who strikes within a step, and when).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from netsim.flight.roots import bracketed_root
from scenarios.model import KinematicLimits, UAVState, Vec3

TWO_PI = 2.0 * math.pi

# A turn angle this close below 2 pi is round-off of a target dead ahead (true angle 0).
_TURN_SNAP_RAD = 1e-9

# Why a pair is infeasible; index 0 means feasible. Order = order of the checks.
REASONS: tuple[str, ...] = (
    "",
    "impact speed b*v0 exceeds v_max_mps (Eq. 4)",
    "target inside the turning circle",
    "straight leg shorter than the acceleration distance (Eq. 13)",
    "dive steeper than max_dive_rad after the pitch-over (Eq. 17)",
)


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


def _check_multiple(detonation_multiple: float) -> None:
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


def _leg_requirements(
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
    return np.maximum(*_leg_requirements(speed_mps, drop_m, limits, detonation_multiple))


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
    _check_multiple(detonation_multiple)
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


@dataclass(frozen=True)
class ArcTangentPlan:
    """The arc-tangent plan of one UAV for one target (Fig. 2).

    Fields
    ------
    target_m : target position (m).
    turn_direction : +1 left (counter-clockwise, Eq. 11's circle), -1 right.
    turn_angle_rad : heading change theta on the arc, in ``[0, 2 pi)``.
    centre_m : centre of the turning circle (at the UAV's altitude).
    tangent_point_m : A of Eq. 12, where the straight leg starts.
    arc_length_m : ``r * theta``.
    straight_length_m : 3-D length of the leg from A to the target.
    dive_rad : flight-path angle of that leg below the horizontal (positive = descending).
    impact_speed_mps : speed at the target under maximal acceleration, capped at v_max.
    t_min_s : arc time + straight time at maximal acceleration (capped at v_max).
    path_length_m : L_ij = arc + straight.
    feasible : A_ij.
    reason : why infeasible ("" when feasible).

    Geometry fields are NaN when undefined (target inside the turning circle).
    """

    target_m: Vec3
    turn_direction: int
    turn_angle_rad: float
    centre_m: Vec3
    tangent_point_m: Vec3
    arc_length_m: float
    straight_length_m: float
    dive_rad: float
    impact_speed_mps: float
    t_min_s: float
    path_length_m: float
    feasible: bool
    reason: str


@dataclass(frozen=True, eq=False)
class PlanTable:
    """Arc-tangent plans of every (UAV, target) pair as arrays of shape ``(n_u, n_t)``.

    Same fields as :class:`ArcTangentPlan` (point fields get a trailing axis of 3), with
    ``reason_code`` indexing :data:`REASONS`. ``target_m`` has shape ``(n_t, 3)``.
    """

    target_m: np.ndarray
    turn_direction: np.ndarray
    turn_angle_rad: np.ndarray
    centre_m: np.ndarray
    tangent_point_m: np.ndarray
    arc_length_m: np.ndarray
    straight_length_m: np.ndarray
    dive_rad: np.ndarray
    impact_speed_mps: np.ndarray
    t_min_s: np.ndarray
    path_length_m: np.ndarray
    feasible: np.ndarray
    reason_code: np.ndarray

    def plan(self, i: int, j: int) -> ArcTangentPlan:
        """The plan of UAV index ``i`` for target index ``j``."""

        def point(arr: np.ndarray) -> Vec3:
            x, y, z = (float(c) for c in arr)
            return (x, y, z)

        return ArcTangentPlan(
            target_m=point(self.target_m[j]),
            turn_direction=int(self.turn_direction[i, j]),
            turn_angle_rad=float(self.turn_angle_rad[i, j]),
            centre_m=point(self.centre_m[i, j]),
            tangent_point_m=point(self.tangent_point_m[i, j]),
            arc_length_m=float(self.arc_length_m[i, j]),
            straight_length_m=float(self.straight_length_m[i, j]),
            dive_rad=float(self.dive_rad[i, j]),
            impact_speed_mps=float(self.impact_speed_mps[i, j]),
            t_min_s=float(self.t_min_s[i, j]),
            path_length_m=float(self.path_length_m[i, j]),
            feasible=bool(self.feasible[i, j]),
            reason=REASONS[int(self.reason_code[i, j])],
        )


def _check_uav(uav: UAVState, limits: KinematicLimits) -> None:
    if not limits.v_min_mps <= uav.speed_mps <= limits.v_max_mps:
        raise ValueError(
            f"UAV {uav.id}: speed_mps {uav.speed_mps} outside "
            f"[v_min_mps, v_max_mps] = [{limits.v_min_mps}, {limits.v_max_mps}]"
        )
    if abs(uav.pitch_rad) > 1e-9:
        raise ValueError(
            f"UAV {uav.id}: pitch_rad must be 0 (the arc-tangent plan starts in level flight), "
            f"got {uav.pitch_rad}"
        )
    if not all(math.isfinite(c) for c in (*uav.position_m, uav.yaw_rad)):
        raise ValueError(f"UAV {uav.id}: position_m and yaw_rad must be finite")


def plan_table(
    uavs: Sequence[UAVState],
    targets_m: ArrayLike,
    limits: KinematicLimits,
    detonation_multiple: float,
) -> PlanTable:
    """Arc-tangent plans for every (UAV, target) pair, vectorised.

    Parameters
    ----------
    uavs : the UAVs (level flight, speed within the limits).
    targets_m : target positions, shape ``(n_t, 3)`` in m.
    limits : kinematic limits.
    detonation_multiple : b of Eq. 4 (>= 1).

    Returns
    -------
    A :class:`PlanTable` of shape ``(len(uavs), n_t)``.
    """
    check_limits(limits)
    _check_multiple(detonation_multiple)
    for uav in uavs:
        _check_uav(uav, limits)
    targets = np.asarray(targets_m, dtype=float).reshape(-1, 3)
    if not np.all(np.isfinite(targets)):
        raise ValueError("targets_m must be finite")
    start = PointMass.from_uavs(uavs)
    x0, y0, z0 = (c[:, None] for c in (start.x_m, start.y_m, start.z_m))
    v0, phi0 = start.speed_mps[:, None], start.yaw_rad[:, None]
    tx, ty, tz = (targets[None, :, k] for k in range(3))
    cos_phi, sin_phi = np.cos(phi0), np.sin(phi0)

    # Target in the heading frame (forward, left), mirrored so every turn is a left turn.
    dx, dy = tx - x0, ty - y0
    fwd = dx * cos_phi + dy * sin_phi
    lat = -dx * sin_phi + dy * cos_phi
    direction = np.where(lat >= 0.0, 1, -1).astype(np.int8)
    r = v0 / limits.max_turn_rate_radps
    rel_fwd, rel_left = fwd, np.abs(lat) - r  # target relative to the circle's centre
    centre_dist = np.hypot(rel_fwd, rel_left)
    outside = centre_dist > r
    with np.errstate(invalid="ignore", divide="ignore"):
        leg_h = np.where(outside, np.sqrt(np.maximum(centre_dist**2 - r**2, 0.0)), np.nan)
        # The tangent point sits acos(r/d) short of the target's angle around the centre;
        # the UAV starts at angle -pi/2.
        raw = np.arctan2(rel_left, rel_fwd) + math.pi / 2 - np.arccos(r / centre_dist)
    theta = np.mod(raw, TWO_PI)
    theta = np.where(theta > TWO_PI - _TURN_SNAP_RAD, 0.0, theta)
    theta = np.where(outside, theta, np.nan)

    along, side = r * np.sin(theta), direction * r * (1.0 - np.cos(theta))
    tangent = np.stack(
        (
            x0 + along * cos_phi - side * sin_phi,
            y0 + along * sin_phi + side * cos_phi,
            np.broadcast_to(z0, theta.shape),
        ),
        axis=-1,
    )
    centre = np.stack(
        np.broadcast_arrays(x0 - direction * r * sin_phi, y0 + direction * r * cos_phi, z0),
        axis=-1,
    )
    drop = z0 - tz
    straight = np.hypot(leg_h, drop)
    dive = np.arctan2(drop, leg_h)
    arc = r * theta

    impact = np.minimum(limits.v_max_mps, np.sqrt(v0**2 + 2.0 * limits.accel_max_mps2 * straight))
    t_min = theta / limits.max_turn_rate_radps + full_acceleration_time_s(v0, straight, limits)

    leg_acc, leg_dive = _leg_requirements(v0, drop, limits, detonation_multiple)
    too_fast = np.broadcast_to(detonation_multiple * v0 > limits.v_max_mps, theta.shape)
    with np.errstate(invalid="ignore"):
        code = np.select(
            [too_fast, ~outside, leg_h < leg_acc, leg_h < leg_dive],
            [1, 2, 3, 4],
            default=0,
        ).astype(np.int8)
    return PlanTable(
        target_m=targets,
        turn_direction=direction,
        turn_angle_rad=theta,
        centre_m=centre,
        tangent_point_m=tangent,
        arc_length_m=arc,
        straight_length_m=straight,
        dive_rad=dive,
        impact_speed_mps=impact,
        t_min_s=t_min,
        path_length_m=arc + straight,
        feasible=code == 0,
        reason_code=code,
    )


def plan_arc_tangent(
    uav: UAVState,
    target_m: Sequence[float],
    limits: KinematicLimits,
    detonation_multiple: float,
) -> ArcTangentPlan:
    """The arc-tangent plan of ``uav`` for the target at ``target_m`` (m).

    Parameters
    ----------
    uav : the UAV in level flight at decision time.
    target_m : target position (x, y, z) in m.
    limits : kinematic limits.
    detonation_multiple : b of Eq. 4 (>= 1).

    Returns
    -------
    The :class:`ArcTangentPlan`; ``feasible`` is A_ij and ``reason`` says why not.
    """
    return plan_table([uav], [target_m], limits, detonation_multiple).plan(0, 0)


# ------------------------------------------------------------------ guidance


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
    ``((mu, omega, a), to_turn)``: the clamped controls for :func:`advance`, and the heading
    change (rad, ``(n,)``) still to go in the planned direction before the line of sight;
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
    :class:`PointMass` at that instant, and ``"ground"`` or ``"closest approach"``.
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
    plans : one feasible plan per UAV (same order), e.g. from :func:`plan_arc_tangent`.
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
        _check_uav(uav, limits)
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
