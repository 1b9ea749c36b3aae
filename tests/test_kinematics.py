"""Tests of the Eq. 8 integrator, the arc-tangent plan, phi_max and the guidance.

Physics is checked against closed-form solutions of Eq. 8 and by flying plans through the
integrator; geometry against brute force; phi_max against both its closed form and the
plan's direct feasibility check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from netsim.flight import kinematics as kin
from netsim.flight.guidance import ConstantAcceleration, fly
from netsim.flight.plan import REASONS, plan_arc_tangent, plan_table
from scenarios.model import KinematicLimits, UAVState

LIMITS = KinematicLimits()
B = 2.0


def swarm(n: int, **fields: np.ndarray) -> kin.PointMass:
    """A PointMass of n UAVs at the origin, level, 10 m/s, heading north, with overrides."""
    base = {
        "x_m": np.zeros(n),
        "y_m": np.zeros(n),
        "z_m": np.full(n, 50.0),
        "speed_mps": np.full(n, 10.0),
        "yaw_rad": np.full(n, math.pi / 2),
        "pitch_rad": np.zeros(n),
    }
    base.update(fields)
    return kin.PointMass(**base)


def integrate(state, controls, n_steps, dt_s=0.01, limits=LIMITS):
    for _ in range(n_steps):
        state = kin.step(state, *controls, limits, dt_s)
    return state


# ------------------------------------------------------------------ integrator


def test_constant_turn_follows_the_exact_circle():
    rng = np.random.default_rng(1)
    n = 50
    v = rng.uniform(5, 30, n)
    omega = rng.uniform(-1.1, 1.1, n)
    phi0 = rng.uniform(0, 2 * math.pi, n)
    start = swarm(n, speed_mps=v, yaw_rad=phi0)
    t = 3.0
    end = integrate(start, (0.0, omega, 0.0), 300)
    x = v / omega * (np.sin(phi0 + omega * t) - np.sin(phi0))
    y = -v / omega * (np.cos(phi0 + omega * t) - np.cos(phi0))
    np.testing.assert_allclose(end.x_m, x, atol=1e-8)
    np.testing.assert_allclose(end.y_m, y, atol=1e-8)
    np.testing.assert_allclose(end.z_m, 50.0, atol=1e-12)
    np.testing.assert_allclose(end.yaw_rad, np.mod(phi0 + omega * t, 2 * math.pi), atol=1e-9)


def test_constant_acceleration_reaches_v_max_exactly_and_holds_it():
    start = swarm(1, speed_mps=np.array([10.0]), yaw_rad=np.array([0.0]))
    end = integrate(start, (0.0, 0.0, 10.0), 300)  # 3 s; v_max = 30 is reached at 2 s
    assert end.speed_mps[0] == pytest.approx(30.0, abs=1e-12)
    # 2 s of acceleration (40 m) + 1 s at 30 m/s.
    assert end.x_m[0] == pytest.approx(10 * 2 + 0.5 * 10 * 4 + 30.0, abs=1e-9)


def test_constant_pitch_descends_along_a_line():
    gamma = np.array([-0.3, -0.7, 0.2])
    end = integrate(swarm(3, pitch_rad=gamma, yaw_rad=np.zeros(3)), (0.0, 0.0, 0.0), 200)
    np.testing.assert_allclose(end.z_m, 50.0 + 10 * 2.0 * np.sin(gamma), atol=1e-9)
    np.testing.assert_allclose(end.x_m, 10 * 2.0 * np.cos(gamma), atol=1e-9)


def test_pitch_ramp_matches_quadrature_of_eq8():
    # gamma(t) = mu t, so z(T) = integral v sin(mu t) dt = v (1 - cos(mu T)) / mu.
    mu = np.array([0.5, -1.0])
    end = integrate(swarm(2, yaw_rad=np.zeros(2)), (mu, 0.0, 0.0), 100)
    np.testing.assert_allclose(end.z_m, 50.0 + 10 * (1 - np.cos(mu * 1.0)) / mu, atol=1e-9)
    np.testing.assert_allclose(end.x_m, 10 * np.sin(mu * 1.0) / mu, atol=1e-9)


def test_controls_are_clamped_to_their_bounds():
    state = swarm(4, speed_mps=np.array([10.0, 29.95, 5.02, 10.0]))
    mu, omega, a = kin.clamp_controls(
        state,
        [5.0, -5.0, 0.3, 0.0],
        [3.0, -3.0, 0.5, 0.0],
        [50.0, 50.0, -50.0, -50.0],
        LIMITS,
        0.01,
    )
    np.testing.assert_allclose(mu, [1.0, -1.0, 0.3, 0.0])
    np.testing.assert_allclose(omega, [1.1, -1.1, 0.5, 0.0])
    # The second UAV may only gain 0.05 m/s, the third only lose 0.02 m/s in this step.
    np.testing.assert_allclose(a, [10.0, 5.0, -2.0, -5.0])
    after = kin.step(state, 0.0, 0.0, [50.0, 50.0, -50.0, -50.0], LIMITS, 0.01)
    assert after.speed_mps[1] == pytest.approx(30.0)
    assert after.speed_mps[2] == pytest.approx(5.0)


def test_out_of_range_speed_is_pushed_back():
    state = swarm(2, speed_mps=np.array([35.0, 3.0]))
    _, _, a = kin.clamp_controls(state, 0.0, 0.0, [0.0, 0.0], LIMITS, 0.01)
    np.testing.assert_allclose(a, [LIMITS.accel_min_mps2, LIMITS.accel_max_mps2])


def test_step_is_vectorised_over_200_uavs():
    rng = np.random.default_rng(2)
    state = swarm(200, yaw_rad=rng.uniform(0, 6, 200))
    after = kin.step(state, rng.normal(size=200), rng.normal(size=200), 5.0, LIMITS, 0.01)
    assert after.as_array().shape == (200, 6)


def test_step_rejects_nonpositive_dt():
    with pytest.raises(ValueError, match="dt_s"):
        kin.step(swarm(1), 0.0, 0.0, 0.0, LIMITS, 0.0)


# ------------------------------------------------------------------ Eq. 13


@pytest.mark.parametrize("v0", [5.0, 8.0, 10.0, 12.0, 15.0])
def test_corrected_eq13_matches_integrating_full_acceleration(v0):
    # Accelerating v0 -> 2 v0 at 10 m/s^2 takes v0 / 10 s, a whole number of 0.01 s steps.
    n_steps = round(v0 / 10.0 / 0.01)
    end = integrate(swarm(1, speed_mps=np.array([v0]), yaw_rad=np.zeros(1)), (0, 0, 10.0), n_steps)
    assert end.speed_mps[0] == pytest.approx(2 * v0)
    flown = end.x_m[0]
    assert flown == pytest.approx(float(kin.acceleration_distance_m(v0, 2.0, 10.0)), rel=1e-9)
    # The paper's printed (b^2 - 1) v / (2 a) is not this distance.
    assert abs(flown - 3 * v0 / 20) > 1.0


# ------------------------------------------------------------------ the plan


def random_uav(rng, uid=1, speed=(5.0, 15.0), altitude=(0.0, 80.0)):
    return UAVState(
        id=uid,
        position_m=(rng.uniform(-100, 100), rng.uniform(-100, 100), rng.uniform(*altitude)),
        speed_mps=rng.uniform(*speed),
        yaw_rad=rng.uniform(0, 2 * math.pi),
    )


def random_targets(rng, uav, n, reach_m=250.0):
    x, y, _ = uav.position_m
    return np.column_stack(
        (x + rng.uniform(-reach_m, reach_m, n), y + rng.uniform(-reach_m, reach_m, n), np.zeros(n))
    )


def test_plan_geometry_satisfies_eq11_eq12_and_tangency():
    rng = np.random.default_rng(3)
    checked = {1: 0, -1: 0}
    for k in range(40):
        uav = random_uav(rng, k + 1)
        x, y, z = uav.position_m
        phi, r = uav.yaw_rad, uav.speed_mps / LIMITS.max_turn_rate_radps
        for target in random_targets(rng, uav, 10):
            plan = plan_arc_tangent(uav, target, LIMITS, B)
            if plan.reason == REASONS[2]:
                continue
            d, theta = plan.turn_direction, plan.turn_angle_rad
            checked[d] += 1
            # Eq. 11 (left) and its mirror image.
            centre = (
                x + d * r * math.cos(phi + math.pi / 2),
                y + d * r * math.sin(phi + math.pi / 2),
            )
            np.testing.assert_allclose(plan.centre_m[:2], centre, atol=1e-9)
            # Eq. 12 (left) and its mirror image.
            tangent = (
                x + d * r * (math.sin(phi + d * theta) - math.sin(phi)),
                y - d * r * (math.cos(phi + d * theta) - math.cos(phi)),
                z,
            )
            np.testing.assert_allclose(plan.tangent_point_m, tangent, atol=1e-9)
            # The heading at A points straight at the target.
            heading = np.array([math.cos(phi + d * theta), math.sin(phi + d * theta)])
            to_target = np.asarray(target[:2]) - np.asarray(tangent[:2])
            assert abs(heading[0] * to_target[1] - heading[1] * to_target[0]) < 1e-6
            assert heading @ to_target > 0
            leg = np.hypot(*to_target)
            assert plan.straight_length_m == pytest.approx(math.hypot(leg, z - target[2]))
            assert plan.dive_rad == pytest.approx(math.atan2(z - target[2], leg))
            assert plan.arc_length_m == pytest.approx(r * theta)
            assert plan.path_length_m == pytest.approx(plan.arc_length_m + plan.straight_length_m)
    assert min(checked.values()) > 50


def brute_force_turn_angle(uav, target, direction, n_grid=40_001):
    """Smallest turn angle on the given circle after which the heading points at the target."""
    x, y, _ = uav.position_m
    phi, r = uav.yaw_rad, uav.speed_mps / LIMITS.max_turn_rate_radps
    theta = np.linspace(0.0, 2 * math.pi, n_grid)
    heading = phi + direction * theta
    ax = x + direction * r * (np.sin(heading) - math.sin(phi))
    ay = y - direction * r * (np.cos(heading) - math.cos(phi))
    dx, dy = target[0] - ax, target[1] - ay
    cross = np.cos(heading) * dy - np.sin(heading) * dx
    ahead = np.cos(heading) * dx + np.sin(heading) * dy > 0
    flips = np.flatnonzero((np.sign(cross[:-1]) != np.sign(cross[1:])) & ahead[1:])
    return theta[flips[0] + 1] if flips.size else math.nan


def test_turn_angle_and_side_match_brute_force():
    rng = np.random.default_rng(4)
    compared = 0
    for k in range(150):
        uav = random_uav(rng, k + 1)
        target = random_targets(rng, uav, 1, reach_m=60.0)[0]
        r = uav.speed_mps / LIMITS.max_turn_rate_radps
        plan = plan_arc_tangent(uav, target, LIMITS, B)
        x, y, _ = uav.position_m
        centres = [
            (
                x + d * r * math.cos(uav.yaw_rad + math.pi / 2),
                y + d * r * math.sin(uav.yaw_rad + math.pi / 2),
            )
            for d in (1, -1)
        ]
        if min(math.dist(c, target[:2]) for c in centres) <= r * 1.01:
            continue  # inside (or grazing) a circle: the brute force has no clean crossing
        own = brute_force_turn_angle(uav, target, plan.turn_direction)
        other = brute_force_turn_angle(uav, target, -plan.turn_direction)
        assert plan.turn_angle_rad == pytest.approx(own, abs=2e-4)
        assert plan.turn_angle_rad <= other + 2e-4, "the target side must be the shorter turn"
        compared += 1
    assert compared > 100


def test_dead_ahead_and_dead_behind_go_left():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0), yaw_rad=0.0)
    ahead = plan_arc_tangent(uav, (200.0, 0.0, 0.0), LIMITS, B)
    assert (ahead.turn_direction, ahead.turn_angle_rad, ahead.feasible) == (1, 0.0, True)
    assert ahead.tangent_point_m == pytest.approx((0.0, 0.0, 50.0))
    behind = plan_arc_tangent(uav, (-200.0, 0.0, 0.0), LIMITS, B)
    assert behind.turn_direction == 1
    assert behind.turn_angle_rad > math.pi


def test_infeasibility_reasons():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))  # heading north, 10 m/s, r = 9.09 m
    inside = plan_arc_tangent(uav, (-8.0, 2.0, 0.0), LIMITS, B)
    assert (inside.feasible, inside.reason) == (False, REASONS[2])
    assert math.isnan(inside.path_length_m)
    steep = plan_arc_tangent(uav, (0.0, 55.0, 0.0), LIMITS, B)
    assert (steep.feasible, steep.reason) == (False, REASONS[4])
    assert steep.dive_rad < LIMITS.max_dive_rad  # the straight line alone would pass Eq. 17
    low = UAVState(id=2, position_m=(0.0, 0.0, 0.0))  # level with the target: Eq. 13 binds
    short = plan_arc_tangent(low, (0.0, 14.0, 0.0), LIMITS, B)
    assert (short.feasible, short.reason) == (False, REASONS[3])
    assert plan_arc_tangent(low, (0.0, 16.0, 0.0), LIMITS, B).feasible
    fast = UAVState(id=3, position_m=(0.0, 0.0, 50.0), speed_mps=20.0)
    too_fast = plan_arc_tangent(fast, (0.0, 500.0, 0.0), LIMITS, B)
    assert (too_fast.feasible, too_fast.reason) == (False, REASONS[1])


def test_t_min_matches_kinematics_of_the_legs():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))
    plan = plan_arc_tangent(uav, (150.0, 120.0, 0.0), LIMITS, B)
    s = plan.straight_length_m
    t_to_vmax, d_to_vmax = 2.0, 10 * 2 + 0.5 * 10 * 4  # 10 -> 30 m/s at 10 m/s^2
    assert s > d_to_vmax
    expected = plan.turn_angle_rad / 1.1 + t_to_vmax + (s - d_to_vmax) / 30.0
    assert plan.t_min_s == pytest.approx(expected)
    assert plan.impact_speed_mps == 30.0


@pytest.mark.parametrize(
    ("field", "value", "needle"),
    [
        ("speed_mps", 40.0, "speed_mps"),
        ("pitch_rad", -0.2, "pitch_rad"),
    ],
)
def test_plan_rejects_bad_uav_state(field, value, needle):
    uav = UAVState(id=7, position_m=(0.0, 0.0, 50.0), **{field: value})
    with pytest.raises(ValueError, match=needle):
        plan_arc_tangent(uav, (0.0, 100.0, 0.0), LIMITS, B)


def test_plan_rejects_bad_parameters():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))
    with pytest.raises(ValueError, match="detonation_multiple"):
        plan_arc_tangent(uav, (0.0, 100.0, 0.0), LIMITS, 0.5)
    with pytest.raises(ValueError, match="max_turn_rate_radps"):
        plan_arc_tangent(uav, (0.0, 100.0, 0.0), KinematicLimits(max_turn_rate_radps=0.0), B)
    with pytest.raises(ValueError, match="max_dive_rad"):
        plan_arc_tangent(uav, (0.0, 100.0, 0.0), KinematicLimits(max_dive_rad=2.0), B)


# ------------------------------------------------------------------ phi_max


def test_phi_max_root_matches_closed_form():
    # Horizontal leg sqrt(D^2 - 2 D r sin(psi)) = l  <=>  sin(psi) = (D^2 - l^2) / (2 D r).
    rng = np.random.default_rng(5)
    solved = 0
    for _ in range(500):
        v, drop = rng.uniform(5, 15), rng.uniform(0, 80)
        r = v / LIMITS.max_turn_rate_radps
        leg = float(kin.required_leg_m(v, drop, LIMITS, B))
        d = rng.uniform(0.9 * leg, 1.1 * (r + math.hypot(r, leg)))  # around the bracket
        phi = kin.phi_max_rad(d, v, LIMITS, B, drop_m=drop)
        ratio = (d**2 - leg**2) / (2 * d * r) if d > 0 else -1.0
        if ratio < 0:
            assert phi == -math.inf
        elif ratio >= 1:
            assert phi == math.pi
        else:
            assert phi == pytest.approx(math.asin(ratio), abs=1e-9)
            solved += 1
    assert solved > 150


def test_phi_max_agrees_with_the_direct_path_check():
    """|phi| <= phi_max (forward lobe) or |phi| >= pi - phi_max (rear lobe) <=> plan feasible."""
    rng = np.random.default_rng(6)
    uavs = [random_uav(rng, k + 1, speed=(5.0, 18.0)) for k in range(70)]
    counts = {"front": 0, "rear_only": 0, "feasible": 0, "infeasible": 0}
    for uav in uavs:
        targets = random_targets(rng, uav, 60, reach_m=100.0)
        table = plan_table([uav], targets, LIMITS, B)
        for j, target in enumerate(targets):
            psi = abs(kin.bearing_offset_rad(uav, target))
            dist = math.dist(uav.position_m[:2], target[:2])
            phi_max = kin.phi_max_rad(dist, uav.speed_mps, LIMITS, B, drop_m=uav.position_m[2])
            if min(abs(psi - phi_max), abs(psi - (math.pi - phi_max))) < 1e-7:
                continue  # on a boundary: either answer is right
            front = psi <= phi_max
            rear = psi >= math.pi - phi_max
            feasible = bool(table.feasible[0, j])
            assert feasible == (front or rear), (uav, target, psi, phi_max, table.plan(0, j))
            if psi <= math.pi / 2:
                assert feasible == front  # the paper's Eq. 16 is exact in the forward half
            counts["front"] += front
            counts["rear_only"] += rear and not front
            counts["feasible" if feasible else "infeasible"] += 1
    assert counts["feasible"] > 300 and counts["infeasible"] > 300
    assert counts["rear_only"] > 20  # where Eq. 16 alone would wrongly say "infeasible"


def test_inside_the_turning_circle_both_criteria_reject():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 0.0), yaw_rad=0.0)
    target = (3.0, 10.0, 0.0)  # r = 9.09 m: inside the left circle
    assert plan_arc_tangent(uav, target, LIMITS, B).reason == REASONS[2]
    psi = kin.bearing_offset_rad(uav, target)
    phi_max = kin.phi_max_rad(math.hypot(3, 10), 10.0, LIMITS, B)
    assert phi_max < psi < math.pi - phi_max


def test_bearing_offset_sign_convention():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0), yaw_rad=math.pi / 2)
    assert kin.bearing_offset_rad(uav, (-10.0, 10.0, 0.0)) == pytest.approx(math.pi / 4)
    assert kin.bearing_offset_rad(uav, (10.0, 10.0, 0.0)) == pytest.approx(-math.pi / 4)


# ------------------------------------------------------------------ flight


def boundary_geometries(rng, n, margin):
    """UAVs whose target leaves a horizontal leg just `margin` times the required one."""
    uavs, plans = [], []
    while len(plans) < n:
        uav = random_uav(rng, len(plans) + 1, altitude=(20.0, 80.0))
        x, y, z = uav.position_m
        r = uav.speed_mps / LIMITS.max_turn_rate_radps
        leg = float(kin.required_leg_m(uav.speed_mps, z, LIMITS, B)) * margin
        psi = rng.uniform(-math.pi, math.pi)
        dist = r * abs(math.sin(psi)) + math.sqrt((r * math.sin(psi)) ** 2 + leg**2)
        bearing = uav.yaw_rad + psi
        target = (x + dist * math.cos(bearing), y + dist * math.sin(bearing), 0.0)
        plan = plan_arc_tangent(uav, target, LIMITS, B)
        assert plan.feasible, plan
        uavs.append(uav)
        plans.append(plan)
    return uavs, plans


def random_feasible(rng, n):
    uavs, plans = [], []
    while len(plans) < n:
        uav = random_uav(rng, len(plans) + 1, altitude=(0.0, 80.0))
        plan = plan_arc_tangent(uav, random_targets(rng, uav, 1)[0], LIMITS, B)
        if plan.feasible:
            uavs.append(uav)
            plans.append(plan)
    return uavs, plans


@pytest.fixture(scope="module")
def flown():
    rng = np.random.default_rng(7)
    uavs, plans = random_feasible(rng, 120)
    edge_uavs, edge_plans = boundary_geometries(rng, 60, margin=1.0005)
    uavs, plans = uavs + edge_uavs, plans + edge_plans
    return uavs, plans, fly(uavs, plans, LIMITS)


def test_flown_plans_end_on_the_target(flown):
    uavs, plans, trajectories = flown
    assert {p.turn_direction for p in plans} == {1, -1}
    for uav, plan, traj in zip(uavs, plans, trajectories, strict=True):
        assert traj.end in {"ground", "closest approach"}
        assert traj.miss_m < 0.5, (uav, plan, traj.miss_m)


def test_flown_rates_stay_inside_their_bounds(flown):
    tol = 1e-9
    for traj in flown[2]:
        dt = np.diff(traj.t_s)
        turn_rate = np.diff(np.unwrap(traj.yaw_rad)) / dt
        pitch_rate = np.diff(traj.pitch_rad) / dt
        accel = np.diff(traj.speed_mps) / dt
        assert np.all(np.abs(turn_rate) <= LIMITS.max_turn_rate_radps + tol)
        assert np.all(np.abs(pitch_rate) <= LIMITS.max_pitch_rate_radps + tol)
        assert np.all(accel >= LIMITS.accel_min_mps2 - tol)
        assert np.all(accel <= LIMITS.accel_max_mps2 + tol)
        assert np.all(
            (traj.speed_mps >= LIMITS.v_min_mps) & (traj.speed_mps <= LIMITS.v_max_mps + tol)
        )


def test_flown_strikes_detonate_and_respect_the_dive_limit(flown):
    for uav, plan, traj in zip(*flown, strict=True):
        assert traj.impact_speed_mps >= B * uav.speed_mps - 1e-9
        assert traj.impact_speed_mps >= plan.impact_speed_mps - 1e-9
        assert np.max(-traj.pitch_rad) <= LIMITS.max_dive_rad + 1e-9, (uav, plan)


def test_flown_path_follows_the_plan(flown):
    for uav, plan, traj in zip(*flown, strict=True):
        # The arc is flown at constant speed on the planned circle and ends at A.
        gap_to_a = np.min(np.linalg.norm(traj.positions_m - plan.tangent_point_m, axis=1))
        assert gap_to_a < uav.speed_mps * 0.01
        on_arc = traj.t_s < plan.turn_angle_rad / LIMITS.max_turn_rate_radps
        radius = np.hypot(traj.x_m[on_arc] - plan.centre_m[0], traj.y_m[on_arc] - plan.centre_m[1])
        np.testing.assert_allclose(radius, uav.speed_mps / LIMITS.max_turn_rate_radps, atol=1e-6)
        # Rounding the corner at A costs a little time, never saves any.
        assert plan.t_min_s - 1e-6 <= traj.arrival_time_s <= plan.t_min_s + 0.1


def test_speed_schedule_is_pluggable():
    rng = np.random.default_rng(8)
    uavs, plans = random_feasible(rng, 10)
    cruise = fly(uavs, plans, LIMITS, schedule=ConstantAcceleration(0.0))
    for uav, plan, traj in zip(uavs, plans, cruise, strict=True):
        np.testing.assert_allclose(traj.speed_mps, uav.speed_mps)
        assert traj.miss_m < 0.5
        assert traj.arrival_time_s >= plan.path_length_m / uav.speed_mps - 1e-6

    def brake_then_go(t_s, speed_mps, range_m):
        return np.where(range_m > 40.0, -100.0, 100.0)

    braked = fly(uavs, plans, LIMITS, schedule=brake_then_go)
    for traj in braked:
        accel = np.diff(traj.speed_mps) / np.diff(traj.t_s)
        assert np.all(accel >= LIMITS.accel_min_mps2 - 1e-9)
        assert np.all(accel <= LIMITS.accel_max_mps2 + 1e-9)
        assert traj.miss_m < 0.5


def test_fly_samples_every_kth_step_and_keeps_the_arrival():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))
    plan = plan_arc_tangent(uav, (80.0, 90.0, 0.0), LIMITS, B)
    (dense,) = fly([uav], [plan], LIMITS)
    (sparse,) = fly([uav], [plan], LIMITS, sample_every=10)
    np.testing.assert_allclose(sparse.t_s[:-1], dense.t_s[:-1:10])
    assert sparse.arrival_time_s == dense.arrival_time_s
    np.testing.assert_allclose(sparse.positions_m[-1], dense.positions_m[-1])


def test_fly_stops_at_the_time_limit():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))
    plan = plan_arc_tangent(uav, (80.0, 90.0, 0.0), LIMITS, B)
    (traj,) = fly([uav], [plan], LIMITS, t_max_s=1.0)
    assert traj.end == "time limit"
    assert traj.arrival_time_s == pytest.approx(1.0)


def test_fly_rejects_infeasible_plans():
    uav = UAVState(id=4, position_m=(0.0, 0.0, 50.0))
    plan = plan_arc_tangent(uav, (0.0, 20.0, 0.0), LIMITS, B)
    with pytest.raises(ValueError, match="UAV 4: plan is infeasible"):
        fly([uav], [plan], LIMITS)
