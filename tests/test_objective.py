"""The objective G, the Eq. 18 value and the constraint checker, on hand-computed cases."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.objective import (
    assignment_matrix,
    eq18_value,
    evaluate,
    global_benefit,
    violations,
)
from protocol.problem import AllocationProblem

NAN = math.nan


def make_problem(value, required, length_m, cost_per_m, uav_ids=None, target_ids=None):
    """A problem from path lengths (NaN = infeasible), gains by a_ij = V_j/N_j - c L_ij."""
    problem = AllocationProblem.from_lengths(length_m, value, required, cost_per_m)
    if uav_ids is None and target_ids is None:
        return problem
    return dataclasses.replace(
        problem,
        uav_ids=uav_ids or problem.uav_ids,
        target_ids=target_ids or problem.target_ids,
    )


@pytest.fixture
def three_by_two() -> AllocationProblem:
    """V = (200, 100), N = (2, 1), c = 0.5; gains a = [[95, 90], [85, -], [80, 70]].

    Ids are not 1..n so that messages are seen to use the scenario's ids.
    """
    return make_problem(
        value=[200, 100],
        required=[2, 1],
        length_m=[[10, 20], [30, NAN], [40, 60]],
        cost_per_m=0.5,
        uav_ids=(11, 12, 13),
        target_ids=(7, 8),
    )


@pytest.fixture
def scarce_two_by_two() -> AllocationProblem:
    """V = (200, 100), N = (2, 1), two UAVs (scarce: 3 > 2), c = 1.

    UAV 1: L = (50, 0) -> a = (50, 100); UAV 2: L = (99, -) -> a = (1, -).
    Striking target 2 with UAV 1 (G = 100) beats filling target 1 (G = 200 - 149 = 51),
    but it takes a UAV that, with the free UAV 2, could fill the higher-value target 1.
    """
    return make_problem(
        value=[200, 100], required=[2, 1], length_m=[[50, 0], [99, NAN]], cost_per_m=1.0
    )


def test_assignment_matrix_marks_one_cell_per_assigned_uav(three_by_two):
    f = assignment_matrix(three_by_two, (1, None, 0))
    assert f.tolist() == [[0, 1], [0, 0], [1, 0]]


@pytest.mark.parametrize(
    ("assignment", "message"),
    [
        ((0, 0), "2 entries, expected one per UAV"),
        ((0, 0, 2), r"assignment\[2\] = 2"),
        ((0, -1, 0), r"assignment\[1\] = -1"),
        ((True, 0, 0), r"assignment\[0\] = True"),
        ((0, "1", 0), r"assignment\[1\]"),
    ],
)
def test_bad_assignment_tuples_are_refused_by_field(three_by_two, assignment, message):
    with pytest.raises(ValueError, match=message):
        global_benefit(three_by_two, assignment)


@pytest.mark.parametrize(
    ("f", "message"),
    [(np.zeros((2, 2)), "shape"), (np.array([[2, 0], [0, 0], [0, 0]]), "only 0 and 1")],
)
def test_bad_decision_matrices_are_refused(three_by_two, f, message):
    with pytest.raises(ValueError, match=message):
        violations(three_by_two, f)


@pytest.mark.parametrize(
    ("assignment", "g", "eq18"),
    [
        # Both targets filled exactly: 200 + 100 - 0.5 (10 + 30 + 60); a: 95 + 85 + 70.
        ((0, 0, 1), 250.0, 250.0),
        # Target 7 under-filled earns nothing but UAV 11 still pays: 100 - 0.5 (10 + 60).
        ((0, None, 1), 65.0, 165.0),
        # Target 7 over-filled: 200 - 0.5 (10 + 30 + 40); Eq. 18 rewards all three.
        ((0, 0, 0), 160.0, 260.0),
        # Nobody flies.
        ((None, None, None), 0.0, 0.0),
    ],
)
def test_benefit_and_eq18_by_hand(three_by_two, assignment, g, eq18):
    assert global_benefit(three_by_two, assignment) == pytest.approx(g, abs=1e-12)
    assert eq18_value(three_by_two, assignment) == pytest.approx(eq18, abs=1e-12)
    f = assignment_matrix(three_by_two, assignment)
    assert global_benefit(three_by_two, f) == pytest.approx(g, abs=1e-12)


def test_infeasible_pair_gives_nan_benefit_and_zero_eq18(three_by_two):
    assert math.isnan(global_benefit(three_by_two, (None, 1, None)))
    assert eq18_value(three_by_two, (None, 1, None)) == 0.0
    # One infeasible pair poisons G; Eq. 18 still counts the feasible ones (95).
    assert math.isnan(global_benefit(three_by_two, (0, 1, None)))
    assert eq18_value(three_by_two, (0, 1, None)) == pytest.approx(95.0)


def test_uav_on_two_targets_in_a_matrix(three_by_two):
    f = np.array([[1, 1], [1, 0], [0, 0]])
    # Both targets reach their count: 300 - 0.5 (10 + 20 + 30); a: 95 + 90 + 85.
    assert global_benefit(three_by_two, f) == pytest.approx(270.0)
    assert eq18_value(three_by_two, f) == pytest.approx(270.0)
    assert violations(three_by_two, f) == ["UAV 11 is assigned to 2 targets (target 7, target 8)"]


def test_valid_assignment_has_no_violation(three_by_two):
    assert violations(three_by_two, (0, 0, 1)) == []
    assert violations(three_by_two, (None, None, 1)) == []


def test_each_structural_violation_is_caught_with_scenario_ids(three_by_two):
    assert violations(three_by_two, (None, 1, None)) == [
        "UAV 12 is assigned to target 8, which it cannot strike"
    ]
    assert violations(three_by_two, (0, None, 1)) == [
        "target 7 attacked but under-filled: 1 of 2 UAVs"
    ]
    assert violations(three_by_two, (1, None, 1)) == ["target 8 over-filled: 2 UAVs, 1 required"]


def test_several_violations_are_all_reported(three_by_two):
    f = np.array([[1, 1], [0, 1], [0, 1]])
    found = violations(three_by_two, f)
    assert len(found) == 4
    assert found[0].startswith("UAV 11 is assigned to 2 targets")
    assert found[1] == "UAV 12 is assigned to target 8, which it cannot strike"
    assert found[2] == "target 7 attacked but under-filled: 1 of 2 UAVs"
    assert found[3] == "target 8 over-filled: 3 UAVs, 1 required"


def test_priority_broken_when_lower_value_target_takes_needed_uav(scarce_two_by_two):
    assert scarce_two_by_two.scarce
    found = violations(scarce_two_by_two, (1, None))
    assert len(found) == 1
    assert found[0].startswith("priority (Eq. 7) broken: target 1 (V=200)")
    assert "UAV 1 on struck target 2 (V=100)" in found[0]
    assert violations(scarce_two_by_two, (1, None), priority=False) == []
    # Serving the high-value target keeps priority, whatever it costs.
    assert violations(scarce_two_by_two, (0, 0)) == []


def test_priority_needs_enough_eligible_uavs():
    # As scarce_two_by_two but UAV 2's gain on target 1 is 100 - 101 < 0: not eligible,
    # so target 1 could not be filled anyway.
    p = make_problem([200, 100], [2, 1], [[50, 0], [101, NAN]], cost_per_m=1.0)
    assert violations(p, (1, None)) == []


def test_priority_is_not_checked_when_uavs_suffice():
    # A third UAV (infeasible everywhere) makes sum N_j = N_u: not scarce, no Eq. 7.
    p = make_problem([200, 100], [2, 1], [[50, 0], [99, NAN], [NAN, NAN]], cost_per_m=1.0)
    assert not p.scarce
    assert violations(p, (1, None, None)) == []


def test_priority_ignores_equal_value_and_unused_reserve():
    # Equal values: serving target 2 instead of target 1 is no priority inversion.
    equal = make_problem([200, 200], [2, 1], [[50, 0], [99, NAN]], cost_per_m=1.0)
    assert violations(equal, (1, None)) == []
    # UAV 1 on an equal-value target is not available for target 1, so UAV 2 (taken
    # by the lower-value target 3) alone could not have filled it: no breach.
    mixed = make_problem([200, 200, 100], [2, 1, 1], [[10, 0, NAN], [10, NAN, 0]], 1.0)
    assert mixed.scarce
    assert violations(mixed, (1, 2)) == []
    # With a third free eligible UAV it could have: target 3 took a UAV target 1 needed.
    freed = make_problem(
        [200, 200, 100], [2, 1, 1], [[10, 0, NAN], [10, NAN, 0], [10, NAN, NAN]], 1.0
    )
    (broken,) = violations(freed, (1, 2, None))
    assert broken.startswith("priority (Eq. 7) broken: target 1")
    # UAV 1 on target 2 is not eligible for target 1 (gain -1); UAVs 2 and 3 could fill
    # target 1 but idle in reserve: a waste of G, not a lower-value target taking UAVs.
    idle = make_problem(
        [200, 100, 100],
        [2, 1, 2],
        [[101, 0, NAN], [10, NAN, NAN], [10, NAN, NAN]],
        cost_per_m=1.0,
    )
    assert idle.scarce
    assert violations(idle, (1, None, None)) == []


def test_evaluate_collects_everything(scarce_two_by_two):
    e = evaluate(scarce_two_by_two, (1, None), g_opt=100.0)
    assert e.G == 100.0  # 100 - 1 * 0, exact
    assert e.eq18 == pytest.approx(100.0)
    assert e.ratio == pytest.approx(1.0)
    assert e.counts == (0, 1)
    assert e.struck_target_ids == (2,)
    assert e.unassigned_uav_ids == (2,)
    assert len(e.violations) == 1 and "Eq. 7" in e.violations[0]
    e51 = evaluate(scarce_two_by_two, (0, 0), g_opt=100.0)
    assert e51.ratio == pytest.approx(0.51)
    assert e51.violations == ()


@pytest.mark.parametrize("g_opt", [None, 0.0, -5.0])
def test_ratio_is_none_without_positive_optimum(scarce_two_by_two, g_opt):
    assert evaluate(scarce_two_by_two, (0, 0), g_opt=g_opt).ratio is None


def test_evaluation_dict_is_strict_json(three_by_two):
    e = evaluate(three_by_two, (None, 1, None), g_opt=250.0)
    assert math.isnan(e.G) and math.isnan(e.ratio)
    d = json.loads(json.dumps(e.as_dict(), allow_nan=False))
    assert d["benefit"] == {"G": None, "G_opt": 250.0, "ratio": None, "eq18": 0.0}
    assert d["violations"] == ["UAV 12 is assigned to target 8, which it cannot strike"]
    assert d["counts"] == [0, 1]
    assert d["unassigned_uav_ids"] == [11, 13]


@st.composite
def problem_and_matrix(draw):
    """A random problem (NaN-infeasible pairs) and a random 0/1 matrix on its feasible pairs."""
    n_u = draw(st.integers(1, 5))
    n_t = draw(st.integers(1, 4))
    value = draw(st.lists(st.sampled_from([100.0, 150.0, 200.0]), min_size=n_t, max_size=n_t))
    required = draw(st.lists(st.integers(1, 3), min_size=n_t, max_size=n_t))
    cells = st.one_of(st.just(NAN), st.floats(0.0, 500.0))
    length = draw(st.lists(st.lists(cells, min_size=n_t, max_size=n_t), min_size=n_u, max_size=n_u))
    problem = make_problem(value, required, length, draw(st.sampled_from([0.0, 0.1, 1.0])))
    bits = draw(st.lists(st.booleans(), min_size=n_u * n_t, max_size=n_u * n_t))
    f = np.array(bits, dtype=int).reshape(n_u, n_t) * problem.feasible
    return problem, f


@settings(max_examples=200, deadline=None)
@given(problem_and_matrix())
def test_eq18_exceeds_benefit_by_the_unearned_shares(case):
    """Summing a_ij = V_j/N_j - c L_ij over f gives sum_j n_j V_j/N_j - c sum L, so
    Eq. 18 - G = sum_j V_j (n_j/N_j - [n_j >= N_j]): zero exactly when every attacked
    target is filled exactly."""
    problem, f = case
    n = f.sum(axis=0)
    unearned = problem.value * (n / problem.required - (n >= problem.required))
    gap = eq18_value(problem, f) - global_benefit(problem, f)
    assert gap == pytest.approx(unearned.sum(), abs=1e-9)
    exact = bool(np.all((n == 0) | (n == problem.required)) and np.all(f.sum(axis=1) <= 1))
    assert (violations(problem, f, priority=False) == []) == exact


def test_eq7_does_not_count_lost_uavs_as_available(scarce_two_by_two):
    """A UAV killed before it committed could have filled no target: with UAV 2 lost,
    UAV 1 alone cannot fill target 1, so striking target 2 breaks no priority."""
    assignment = (1, None)
    assert any("priority (Eq. 7)" in v for v in violations(scarce_two_by_two, assignment))
    assert violations(scarce_two_by_two, assignment, lost=[1]) == []
    assert evaluate(scarce_two_by_two, assignment, lost=[1]).violations == ()
