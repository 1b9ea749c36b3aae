"""The arc-tangent plan of Fig. 2 for one pair or every pair, and the feasibility A_ij.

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

The lengths and times it needs (Eq. 13, the pitch-over, phi_max) are the closed forms of
:mod:`netsim.flight.kinematics`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from netsim.flight.kinematics import (
    TWO_PI,
    PointMass,
    check_limits,
    check_multiple,
    full_acceleration_time_s,
    leg_requirements,
)
from scenarios.model import KinematicLimits, UAVState, Vec3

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


def check_uav(uav: UAVState, limits: KinematicLimits) -> None:
    """Refuse a UAV the arc-tangent plan cannot start from (``ValueError``): a speed outside
    the limits, flight that is not level, a position or yaw that is not finite."""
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
    check_multiple(detonation_multiple)
    for uav in uavs:
        check_uav(uav, limits)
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

    leg_acc, leg_dive = leg_requirements(v0, drop, limits, detonation_multiple)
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
