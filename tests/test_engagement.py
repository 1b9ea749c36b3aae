"""Tests of the engagement table: feasibility, NaN gains, the gain formula, the problem."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netsim.flight.engagement import compute_engagement
from netsim.flight.plan import REASONS, plan_arc_tangent
from protocol.problem import AllocationProblem
from scenarios.model import Scenario, Target, UAVState


def scenario_of(uavs, targets, **kwargs) -> Scenario:
    return Scenario(name="test", uavs=tuple(uavs), targets=tuple(targets), **kwargs)


def random_scenario(seed: int, n_uavs: int, n_targets: int) -> Scenario:
    rng = np.random.default_rng(seed)
    uavs = [
        UAVState(
            id=i + 1,
            position_m=(rng.uniform(0, 200), rng.uniform(0, 60), 50.0),
            speed_mps=rng.uniform(8, 12),
            yaw_rad=rng.uniform(0, 2 * math.pi),
        )
        for i in range(n_uavs)
    ]
    targets = [
        Target(
            id=j + 1,
            position_m=(rng.uniform(0, 250), rng.uniform(0, 250), 0.0),
            kind="A" if j % 2 else "B",
            value=200.0 if j % 2 else 100.0,
            required=2 if j % 2 else 1,
        )
        for j in range(n_targets)
    ]
    return scenario_of(uavs, targets)


@pytest.fixture(scope="module")
def engagement():
    return compute_engagement(random_scenario(1, 30, 8))


def test_shapes_and_ids(engagement):
    for name in ("feasible", "path_length_m", "t_min_s", "gain"):
        assert getattr(engagement, name).shape == (30, 8)
    assert engagement.uav_ids == tuple(range(1, 31))
    assert engagement.target_ids == tuple(range(1, 9))


def test_both_feasible_and_infeasible_pairs_occur(engagement):
    assert 0 < engagement.feasible.sum() < engagement.feasible.size


def test_infeasible_pairs_have_nan_and_feasible_pairs_numbers(engagement):
    infeasible = ~engagement.feasible
    for name in ("path_length_m", "t_min_s", "gain"):
        values = getattr(engagement, name)
        assert np.all(np.isnan(values[infeasible]))
        assert np.all(np.isfinite(values[engagement.feasible]))


def test_gain_formula(engagement):
    scenario = random_scenario(1, 30, 8)
    for i, j in zip(*np.nonzero(engagement.feasible), strict=True):
        target = scenario.targets[j]
        expected = target.value / target.required - 0.1 * engagement.path_length_m[i, j]
        assert engagement.gain[i, j] == pytest.approx(expected)


def test_matches_the_single_pair_plans(engagement):
    scenario = random_scenario(1, 30, 8)
    for i, uav in enumerate(scenario.uavs):
        for j, target in enumerate(scenario.targets):
            plan = plan_arc_tangent(uav, target.position_m, scenario.limits, 2.0)
            assert plan.feasible == engagement.feasible[i, j]
            if plan.feasible:
                assert plan.path_length_m == pytest.approx(engagement.path_length_m[i, j])
                assert plan.t_min_s == pytest.approx(engagement.t_min_s[i, j])


def test_geometry_decides_feasibility():
    uav = UAVState(id=1, position_m=(0.0, 0.0, 50.0))  # heading north at 10 m/s
    spots = {
        "ahead": (0.0, 150.0, 0.0),
        "close ahead": (0.0, 30.0, 0.0),
        "close behind": (0.0, -30.0, 0.0),
        "right below": (0.0, 0.0, 0.0),
        "far behind": (0.0, -300.0, 0.0),
    }
    targets = [Target(j + 1, pos, "A", 200.0, 2) for j, pos in enumerate(spots.values())]
    eng = compute_engagement(scenario_of([uav], targets))
    feasible = dict(zip(spots, eng.feasible[0], strict=True))
    assert feasible == {
        "ahead": True,
        "close ahead": False,
        "close behind": False,
        "right below": False,
        "far behind": True,  # turn round (theta > pi), then the leg is long enough
    }
    assert eng.reason(0, 1) == REASONS[4]
    assert eng.reason(0, 0) == ""
    assert eng.plan(0, 4).turn_angle_rad > math.pi


def test_problem_is_the_allocation_problem(engagement):
    problem = engagement.problem
    assert isinstance(problem, AllocationProblem)
    assert problem.n_uavs == 30 and problem.n_targets == 8
    np.testing.assert_array_equal(problem.feasible, engagement.feasible)
    np.testing.assert_array_equal(problem.gain, engagement.gain)
    np.testing.assert_array_equal(problem.required, [1, 2] * 4)
    assert problem.cost_per_m == 0.1


def test_rows_for_the_csv(engagement):
    rows = engagement.rows()
    assert len(rows) == 30 * 8
    assert set(rows[0]) == {"uav", "target", "feasible", "path_length_m", "t_min_s", "gain"}
    assert [(r["uav"], r["target"]) for r in rows[:9]] == [(1, j) for j in range(1, 9)] + [(2, 1)]
    for r in rows:
        i, j = r["uav"] - 1, r["target"] - 1
        assert r["feasible"] is bool(engagement.feasible[i, j])
        assert math.isnan(r["gain"]) != r["feasible"]
        assert type(r["gain"]) is float


def test_random_200_by_20_is_the_single_pair_plans_at_scale():
    # Its speed (the reason it is planned as whole arrays) is benchmarked, not tested.
    scenario = random_scenario(2, 200, 20)
    eng = compute_engagement(scenario)
    assert eng.gain.shape == (200, 20)
    for i in range(0, 200, 37):
        for j, target in enumerate(scenario.targets):
            plan = plan_arc_tangent(scenario.uavs[i], target.position_m, scenario.limits, 2.0)
            assert plan.feasible == eng.feasible[i, j]
            if plan.feasible:
                assert plan.path_length_m == pytest.approx(eng.path_length_m[i, j])


def test_bad_required_count_names_the_target():
    targets = [Target(3, (0.0, 100.0, 0.0), "A", 200.0, 0)]
    with pytest.raises(ValueError, match="target 3: required"):
        compute_engagement(scenario_of([UAVState(1, (0.0, 0.0, 50.0))], targets))
