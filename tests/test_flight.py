"""Tests of time-consistent flight.

Every check of the flight reads the flown trajectory (the integrator's samples and final
states), never the plan: arrivals on the target, arrival spread, impact speeds, and the
Eq. 8 bounds by finite differences. Closed forms are checked against brute force: the
slowest straight leg against a numerical integral of its speed envelope, the pitch-over
path against a stepped turn, the common target time against a scan of the time axis.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math

import numpy as np
import pytest

from analysis.optimum import optimal_assignment
from netsim.flight import kinematics as kin
from netsim.flight.engagement import compute_engagement
from netsim.flight.flying import TRAJECTORY_COLUMNS, fly_decision
from netsim.flight.guidance import fly
from netsim.flight.plan import plan_arc_tangent
from netsim.flight.timing import (
    arrival_margin_s,
    dive_path_m,
    earliest_common_time_s,
    slowest_time_s,
)
from scenarios.builtin import get_scenario
from scenarios.model import KinematicLimits, Scenario, Target, UAVState

LIMITS = KinematicLimits()
TOL = 1e-9


def scenario_of(uavs, targets, **kwargs) -> Scenario:
    return Scenario(name="test", uavs=tuple(uavs), targets=tuple(targets), **kwargs)


def target(j: int, x: float, y: float, required: int = 2) -> Target:
    return Target(id=j, position_m=(x, y, 0.0), kind="A", value=200.0, required=required)


def north(i: int, x: float, y: float, z: float = 50.0) -> UAVState:
    return UAVState(id=i, position_m=(x, y, z))


def per_uav_series(result, k):
    """Times and (x, y, z, v, yaw, pitch) of UAV index k, samples plus the exact end."""
    return all_series(result)[k]


@functools.cache
def all_series(result):
    """Every UAV's rows of ``trajectory_rows()`` as arrays, computed once per result."""
    rows = result.trajectory_rows()
    series = []
    for uav_id in result.uav_ids:
        own = [r for r in rows if r["uav"] == uav_id]
        cols = {c: np.array([r[c] for r in own]) for c in TRAJECTORY_COLUMNS[2:]}
        series.append((np.array([r["t_s"] for r in own]), cols))
    return series


def check_physics(scenario, result, tol=TOL):
    """Eq. 8 bounds by finite differences, and samples consistent with Eq. 8's velocity."""
    limits = scenario.limits
    # Controls change between steps: the velocity's derivative can jump by at most this
    # (m/s^2), and a jump J inside an interval makes the trapezoid err by at most J dt^2 / 8
    # (doubled here for the smooth part).
    jump = (
        limits.accel_max_mps2
        - limits.accel_min_mps2
        + 2.0 * limits.v_max_mps * (limits.max_turn_rate_radps + limits.max_pitch_rate_radps)
    )
    for k in range(scenario.n_uavs):
        t, c = per_uav_series(result, k)
        dt = np.diff(t)
        assert np.all(dt > 0)
        turn = np.diff(np.unwrap(c["yaw_rad"])) / dt
        pitch_rate = np.diff(c["pitch_rad"]) / dt
        accel = np.diff(c["speed_mps"]) / dt
        assert np.all(np.abs(turn) <= limits.max_turn_rate_radps + tol)
        assert np.all(np.abs(pitch_rate) <= limits.max_pitch_rate_radps + tol)
        assert np.all(
            (accel >= limits.accel_min_mps2 - tol) & (accel <= limits.accel_max_mps2 + tol)
        )
        assert np.all(c["speed_mps"] >= limits.v_min_mps - tol)
        assert np.all(c["speed_mps"] <= limits.v_max_mps + tol)
        assert np.all(-c["pitch_rad"] <= limits.max_dive_rad + tol)
        # Position increments match the trapezoid of the Eq. 8 velocity (no jumps).
        horizontal = c["speed_mps"] * np.cos(c["pitch_rad"])
        vel = np.column_stack(
            (
                horizontal * np.cos(c["yaw_rad"]),
                horizontal * np.sin(c["yaw_rad"]),
                c["speed_mps"] * np.sin(c["pitch_rad"]),
            )
        )
        pos = np.column_stack((c["x_m"], c["y_m"], c["z_m"]))
        step = np.diff(pos, axis=0) - 0.5 * (vel[1:] + vel[:-1]) * dt[:, None]
        assert np.all(np.abs(step) <= jump * dt[:, None] ** 2 / 4.0)


def check_strikes(scenario, result, max_arrival_error_s=0.02):
    b = scenario.detonation_multiple
    assert result.targets, "nothing was struck"
    for j, flight in result.targets.items():
        arrived = [k for k in flight.members if result.outcome[k] == "arrived"]
        assert arrived == list(flight.members)
        target_m = np.array(scenario.targets[j].position_m)
        for k in arrived:
            end = result.final.as_array()[k, :3]
            assert np.linalg.norm(end - target_m) < 1.0
            # The controller aims a_p dt above b v0 and its speed floor makes it hit that.
            aim = b * scenario.uavs[k].speed_mps + scenario.limits.accel_max_mps2 * 0.01
            assert result.impact_speed_mps[k] >= aim - 1e-3
            assert abs(result.arrival_time_s[k] - flight.arrival_time_s) < max_arrival_error_s
        times = result.arrival_time_s[list(arrived)]
        assert times.max() - times.min() < 0.1
        assert flight.arrival_spread_s == pytest.approx(times.max() - times.min())
        assert flight.max_miss_m < 1.0
        assert flight.min_impact_speed_mps >= flight.required_impact_speed_mps


# ------------------------------------------------------------------ closed forms


def test_slowest_time_is_the_integral_over_the_lowest_speed_envelope():
    rng = np.random.default_rng(11)
    for _ in range(40):
        v0 = rng.uniform(6, 14)
        impact = rng.uniform(v0, 30)
        need = (impact**2 - v0**2) / (2 * LIMITS.accel_max_mps2)
        length = need + rng.uniform(0, 200)
        s = np.linspace(0, length, 200_001)
        envelope = np.maximum.reduce(
            [
                np.full_like(s, LIMITS.v_min_mps),
                np.sqrt(np.maximum(v0**2 + 2 * LIMITS.accel_min_mps2 * s, 0)),
                np.sqrt(np.maximum(impact**2 - 2 * LIMITS.accel_max_mps2 * (length - s), 0)),
            ]
        )
        brute = np.trapezoid(1 / envelope, s)
        assert float(slowest_time_s(v0, length, impact, LIMITS)) == pytest.approx(brute, rel=1e-5)
        assert float(slowest_time_s(v0, length, impact, LIMITS)) >= float(
            kin.full_acceleration_time_s(v0, length, LIMITS)
        )


def test_slowest_time_without_braking_holds_the_speed():
    no_brake = dataclasses.replace(LIMITS, accel_min_mps2=0.0)
    # Hold 10 m/s for 100 - 15 m, then 1 s accelerating to 20 m/s over the last 15 m.
    assert float(slowest_time_s(10.0, 100.0, 20.0, no_brake)) == pytest.approx(8.5 + 1.0)


def test_dive_path_matches_a_stepped_turn():
    rng = np.random.default_rng(12)
    for _ in range(30):
        rng_m, eps, rho = rng.uniform(40, 150), rng.uniform(0, 0.9), rng.uniform(5, 30)
        if rng_m**2 - 2 * rho * rng_m * math.sin(eps) <= 0:
            continue
        goal = np.array([rng_m * math.cos(eps), rng_m * math.sin(eps)])
        # Points of the turn (left, centre at (0, rho)); the first whose heading reaches
        # the bearing to the target is where the straight line starts.
        heading = np.linspace(0.0, math.pi, 400_001)
        x, y = rho * np.sin(heading), rho * (1.0 - np.cos(heading))
        bearing = np.arctan2(goal[1] - y, goal[0] - x)
        i = np.argmax(bearing - heading <= 0.0)
        flown = rho * heading[i] + math.hypot(goal[0] - x[i], goal[1] - y[i])
        assert float(dive_path_m(rng_m, eps, rho)) == pytest.approx(flown, abs=1e-4)
    assert float(dive_path_m(80.0, 0.0, 20.0)) == pytest.approx(80.0, abs=1e-12)


def test_margin_bounds_the_flown_excess_of_full_acceleration():
    rng = np.random.default_rng(13)
    uavs, plans = [], []
    while len(plans) < 60:
        uav = UAVState(
            id=len(plans) + 1,
            position_m=(0.0, 0.0, rng.uniform(10, 80)),
            speed_mps=rng.uniform(6, 14),
            yaw_rad=rng.uniform(0, 2 * math.pi),
        )
        goal = (rng.uniform(-150, 150), rng.uniform(-150, 150), 0.0)
        plan = plan_arc_tangent(uav, goal, LIMITS, 2.0)
        if plan.feasible:
            uavs.append(uav)
            plans.append(plan)
    for uav, plan, traj in zip(uavs, plans, fly(uavs, plans, LIMITS), strict=True):
        margin = arrival_margin_s(
            uav.speed_mps, plan.straight_length_m, plan.dive_rad, LIMITS, 0.01
        )
        assert 0 <= traj.arrival_time_s - plan.t_min_s <= margin


def test_earliest_common_time_matches_a_scan():
    rng = np.random.default_rng(14)
    for _ in range(200):
        m = rng.integers(1, 5)
        lo = rng.uniform(0, 20, m)
        hi = lo + rng.uniform(0, 8, m)
        loiter = rng.uniform(1, 7)
        got = earliest_common_time_s(lo, hi, loiter)
        grid = np.arange(lo.max(), lo.max() + 40, 1e-3)
        fits = np.all((grid[:, None] <= hi) | (grid[:, None] >= lo + loiter), axis=1)
        assert got == pytest.approx(grid[np.argmax(fits)], abs=1.1e-3)
        assert np.all((got <= hi + 1e-12) | (got >= lo + loiter - 1e-12))


# ------------------------------------------------------------------- the flight


def random_world(seed: int, n_uavs: int = 24, n_targets: int = 6) -> tuple[Scenario, tuple]:
    rng = np.random.default_rng(seed)
    uavs = [
        UAVState(
            id=i + 1,
            position_m=(rng.uniform(0, 200), rng.uniform(-60, 0), rng.uniform(30, 70)),
            speed_mps=rng.uniform(8, 12),
            yaw_rad=rng.uniform(0, 2 * math.pi),
        )
        for i in range(n_uavs)
    ]
    targets = [target(j + 1, rng.uniform(0, 250), rng.uniform(60, 250)) for j in range(n_targets)]
    scenario = scenario_of(uavs, targets)
    feasible = compute_engagement(scenario).feasible
    assignment = tuple(
        int(rng.choice(np.flatnonzero(feasible[k])))
        if feasible[k].any() and rng.random() < 0.8
        else None
        for k in range(n_uavs)
    )
    return scenario, assignment


@pytest.fixture(scope="module")
def random_flight():
    scenario, assignment = random_world(21)
    commit = np.random.default_rng(22).uniform(0, 4, scenario.n_uavs)
    result = fly_decision(
        scenario, compute_engagement(scenario), assignment, commit, sample_dt_s=0.01
    )
    return scenario, assignment, commit, result


def test_random_decision_strikes_together(random_flight):
    scenario, _, _, result = random_flight
    assert max(len(f.members) for f in result.targets.values()) >= 3
    check_strikes(scenario, result)


def test_random_decision_respects_eq8_bounds(random_flight):
    check_physics(random_flight[0], random_flight[3])


def test_flights_start_at_the_commit_step(random_flight):
    scenario, assignment, commit, result = random_flight
    for k, j in enumerate(assignment):
        if j is None:
            continue
        assert commit[k] <= result.start_time_s[k]
        t, c = per_uav_series(result, k)
        before = t <= commit[k]
        # Straight and level at the decision-time state until the commit.
        assert np.allclose(c["yaw_rad"][before], np.mod(scenario.uavs[k].yaw_rad, 2 * math.pi))
        assert np.allclose(c["speed_mps"][before], scenario.uavs[k].speed_mps)


def test_paper_optimum_flies_time_consistently():
    scenario = get_scenario("paper")
    engagement = compute_engagement(scenario)
    assignment = optimal_assignment(engagement.problem).assignment
    commit = np.random.default_rng(5).uniform(0, 1.0, scenario.n_uavs)
    result = fly_decision(scenario, engagement, assignment, commit)
    check_strikes(scenario, result)
    check_physics(scenario, result)
    assert set(result.targets) == {j for j in assignment if j is not None}


def pair_world():
    uavs = [north(1, 0.0, 0.0), north(2, 40.0, 0.0), north(3, 200.0, 0.0)]
    return scenario_of(uavs, [target(1, 20.0, 150.0)])


def test_later_commit_moves_the_target_time():
    scenario = pair_world()
    engagement = compute_engagement(scenario)
    assignment = (0, 0, None)
    together = fly_decision(scenario, engagement, assignment, (0.0, 0.0, None))
    late = fly_decision(scenario, engagement, assignment, (0.0, 3.0, None))
    for result in (together, late):
        check_strikes(scenario, result)
        check_physics(scenario, result)
    # The late UAV starts 30 m further north; T_1 is its own t_min from there, plus margin.
    moved = north(2, 40.0, 30.0)
    t_min = plan_arc_tangent(moved, (20.0, 150.0, 0.0), LIMITS, 2.0).t_min_s
    t_late = late.targets[0].arrival_time_s
    assert 3.0 + t_min < t_late < 3.0 + t_min + 0.1
    assert t_late > together.targets[0].arrival_time_s + 0.5
    assert late.start_time_s[1] == pytest.approx(3.0)


def test_close_member_loiters_and_still_arrives_together():
    uavs = [north(1, 0.0, 220.0), north(2, 0.0, -400.0), north(3, 60.0, -400.0)]
    scenario = scenario_of(uavs, [target(1, 0.0, 300.0, required=3)])
    engagement = compute_engagement(scenario)
    result = fly_decision(scenario, engagement, (0, 0, 0), (0.0, 0.0, 0.0), sample_dt_s=0.01)
    check_strikes(scenario, result)
    check_physics(scenario, result)
    # Slowing to v_min on its 80 m leg cannot absorb the delay: the close UAV loiters.
    slowest = slowest_time_s(10.0, math.hypot(80.0, 50.0), 20.1, LIMITS)
    assert result.targets[0].arrival_time_s > slowest + 1.0
    assert result.loiter_s[0] >= 2 * math.pi / LIMITS.max_turn_rate_radps
    assert result.loiter_s[1] == result.loiter_s[2] == 0.0
    # The loiter is closed circles: back at the start, same heading, when it ends.
    t, c = per_uav_series(result, 0)
    back = np.argmin(np.abs(t - result.loiter_s[0]))
    assert math.hypot(c["x_m"][back], c["y_m"][back] - 220.0) < 1e-6
    assert math.cos(c["yaw_rad"][back] - math.pi / 2) == pytest.approx(1.0, abs=1e-9)
    loitering = t < result.loiter_s[0]
    assert np.max(np.hypot(c["x_m"][loitering], c["y_m"][loitering] - 220.0)) > 10.0


def test_killed_uav_stops_and_the_rest_still_strike():
    scenario = pair_world()
    engagement = compute_engagement(scenario)
    kwargs = {"sample_dt_s": 0.01}
    alive = fly_decision(scenario, engagement, (0, 0, None), (0.0, 0.0, None), **kwargs)
    dead = fly_decision(
        scenario, engagement, (0, 0, None), (0.0, 0.0, None), (None, 2.0, 1.234), **kwargs
    )
    assert dead.outcome == ("arrived", "killed", "killed")
    assert dead.end_time_s[1] == pytest.approx(2.0)
    assert dead.end_time_s[2] == pytest.approx(1.234)
    assert math.isnan(dead.arrival_time_s[1]) and math.isnan(dead.impact_speed_mps[1])
    assert np.all(np.isnan(dead.x_m[1][dead.t_s > 2.0 + 1e-9]))
    # Up to its death it flew exactly as it would have; it stopped where it was at 2 s.
    i = round(2.0 / 0.01)
    at_death = np.array([alive.x_m[1][i], alive.y_m[1][i], alive.z_m[1][i]])
    np.testing.assert_allclose(dead.final.as_array()[1, :3], at_death, atol=1e-9)
    assert np.linalg.norm(at_death - np.array([20.0, 150.0, 0.0])) > 10.0
    # The reserve UAV died mid-step on its straight line.
    np.testing.assert_allclose(dead.final.as_array()[2, :3], (200.0, 12.34, 50.0), atol=1e-9)
    flight = dead.targets[0]
    assert flight.members == (0, 1)
    assert flight.arrival_spread_s == 0.0
    assert dead.arrival_time_s[0] == pytest.approx(alive.arrival_time_s[0])
    rows = dead.trajectory_rows()
    assert max(r["t_s"] for r in rows if r["uav"] == 2) == pytest.approx(2.0)


def test_nobody_arrives_when_all_members_die():
    scenario = pair_world()
    result = fly_decision(
        scenario, compute_engagement(scenario), (0, 0, None), (0.0, 0.0, None), (0.0, 1.0, None)
    )
    metrics = result.metrics()["1"]
    assert metrics["arrival_spread_s"] is None and metrics["max_miss_m"] is None
    assert metrics["min_impact_speed_mps"] is None
    assert result.end_time_s[0] == 0.0
    json.dumps(result.metrics(), allow_nan=False)


def test_unassigned_uavs_keep_their_heading():
    scenario = pair_world()
    result = fly_decision(
        scenario, compute_engagement(scenario), (0, None, None), (0.5, None, None), tail_s=3.0
    )
    assert result.outcome[1:] == ("reserve", "reserve")
    assert result.t_s[-1] >= result.targets[0].arrival_time_s + 3.0
    for k in (1, 2):
        uav = scenario.uavs[k]
        t, c = per_uav_series(result, k)
        assert t[-1] == pytest.approx(result.t_s[-1])
        np.testing.assert_allclose(c["x_m"], uav.position_m[0], atol=1e-9)
        np.testing.assert_allclose(c["y_m"], uav.position_m[1] + uav.speed_mps * t, atol=1e-9)
        np.testing.assert_allclose(c["z_m"], uav.position_m[2], atol=1e-12)
        np.testing.assert_allclose(c["yaw_rad"], math.pi / 2, atol=1e-12)
        np.testing.assert_allclose(c["pitch_rad"], 0.0, atol=1e-12)
        np.testing.assert_allclose(c["speed_mps"], uav.speed_mps, atol=1e-12)
    assert math.isnan(result.miss_m[1]) and math.isnan(result.planned_arrival_s[1])


def test_late_commit_overflies_until_the_target_is_strikable_again():
    scenario = scenario_of([north(1, 0.0, 0.0)], [target(1, 0.0, 70.0, required=1)])
    engagement = compute_engagement(scenario)
    assert engagement.feasible[0, 0]
    result = fly_decision(scenario, engagement, (0,), (2.0,), sample_dt_s=0.01)
    start = result.start_time_s[0]
    assert start > 2.5

    def plan_after(t_s):
        return plan_arc_tangent(north(1, 0.0, 10.0 * t_s), (0.0, 70.0, 0.0), LIMITS, 2.0)

    assert plan_after(start).feasible and not plan_after(start - 0.01).feasible
    check_strikes(scenario, result)
    check_physics(scenario, result)
    _, c = per_uav_series(result, 0)
    assert np.max(c["y_m"]) > 70.0  # it flew past the target before turning back


def test_paper_pair_overflies_and_loiters_and_rides_the_speed_floor():
    # T2 lies 61 m ahead of UAVs 11 and 12 (x = 100, 110 m). UAV 11 commits at 1.548 s,
    # too close to dive: it overflies and comes back. UAV 12 commits at once and must wait
    # for it: a loiter, then braking to hold back, so its impact speed is set by the floor.
    scenario = get_scenario("paper")
    assignment = tuple(1 if k in (10, 11) else None for k in range(scenario.n_uavs))
    commit = tuple(1.548 if k == 10 else 0.348 if k == 11 else None for k in range(20))
    result = fly_decision(scenario, compute_engagement(scenario), assignment, commit)
    assert result.start_time_s[10] > commit[10] + 5.0
    assert result.loiter_s[11] > 2 * math.pi / LIMITS.max_turn_rate_radps
    check_strikes(scenario, result)
    check_physics(scenario, result)
    assert result.impact_speed_mps[11] < 20.2


def test_metrics_and_rows_have_the_documented_shape(random_flight):
    scenario, assignment, _, result = random_flight
    metrics = result.metrics()
    keys = {
        "members",
        "arrival_time_s",
        "arrival_spread_s",
        "min_impact_speed_mps",
        "required_impact_speed_mps",
        "max_miss_m",
    }
    assert set(metrics) == {str(scenario.targets[j].id) for j in result.targets}
    for tid, entry in metrics.items():
        assert set(entry) == keys
        j = int(tid) - 1
        assert entry["members"] == [k + 1 for k, a in enumerate(assignment) if a == j]
        assert entry["required_impact_speed_mps"] == pytest.approx(
            2.0 * max(scenario.uavs[k - 1].speed_mps for k in entry["members"])
        )
    json.dumps(metrics, allow_nan=False)
    rows = result.trajectory_rows()
    assert set(rows[0]) == set(TRAJECTORY_COLUMNS)
    for k, uav_id in enumerate(result.uav_ids):
        t = np.array([r["t_s"] for r in rows if r["uav"] == uav_id])
        assert t[0] == 0.0 and np.all(np.diff(t) <= 0.05 + 1e-9)
        assert t[-1] == pytest.approx(result.end_time_s[k])


def test_default_sampling_is_every_50_ms():
    scenario = pair_world()
    result = fly_decision(scenario, compute_engagement(scenario), (0, 0, None), (0.0, 0.0, None))
    np.testing.assert_allclose(np.diff(result.t_s), 0.05)
    assert result.x_m.shape == (3, len(result.t_s))
    check_strikes(scenario, result)
    check_physics(scenario, result)


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"assignment": (0, 0)}, "assignment has 2 entries"),
        ({"assignment": (0, 5, None)}, "assignment\\[1\\] .* not a target index"),
        ({"commit_time_s": (0.0, -1.0, None)}, "commit_time_s\\[1\\]"),
        ({"commit_time_s": (0.0, None, None)}, "commit_time_s\\[1\\]"),
        ({"kill_time_s": (None, -2.0, None)}, "kill_time_s\\[1\\]"),
        ({"kill_time_s": (None,)}, "kill_time_s has 1 entries"),
        ({"dt_s": 0.0}, "dt_s must be > 0"),
        ({"sample_dt_s": 0.033}, "sample_dt_s must be a positive multiple"),
        ({"tail_s": -1.0}, "tail_s"),
    ],
)
def test_bad_input_names_the_argument(change, needle):
    scenario = pair_world()
    kwargs = {
        "assignment": (0, 0, None),
        "commit_time_s": (0.0, 0.0, None),
        "kill_time_s": None,
    } | change
    with pytest.raises(ValueError, match=needle):
        fly_decision(scenario, compute_engagement(scenario), **kwargs)


def test_infeasible_pair_is_refused():
    scenario = scenario_of([north(1, 0.0, 0.0)], [target(1, 5.0, 0.0, required=1)])
    with pytest.raises(ValueError, match=r"UAV 1 cannot strike target 1 .*turning circle"):
        fly_decision(scenario, compute_engagement(scenario), (0,), (0.0,))
