"""The exact optimum: MILP against brute force, determinism, speed, and what it ignores."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.objective import global_benefit, violations
from analysis.optimum import brute_force_optimum, optimal_assignment
from protocol.problem import AllocationProblem

NAN = math.nan


def problem_from_lengths(value, required, length_m, cost_per_m):
    """Gains a_ij = V_j/N_j - c L_ij from path lengths (NaN = infeasible), via from_gains."""
    v = np.asarray(value, dtype=float)
    n = np.asarray(required, dtype=int)
    gain = v / n - cost_per_m * np.asarray(length_m, dtype=float)
    return AllocationProblem.from_gains(gain, v, n, cost_per_m=cost_per_m)


@st.composite
def small_problems(draw):
    """Up to 5 UAVs x 3 targets; integer lengths and few values so that ties are common."""
    n_u = draw(st.integers(1, 5))
    n_t = draw(st.integers(1, 3))
    value = draw(st.lists(st.sampled_from([100, 200]), min_size=n_t, max_size=n_t))
    required = draw(st.lists(st.integers(1, 3), min_size=n_t, max_size=n_t))
    cell = st.one_of(st.just(NAN), st.integers(0, 150).map(float))
    length = draw(st.lists(st.lists(cell, min_size=n_t, max_size=n_t), min_size=n_u, max_size=n_u))
    cost = draw(st.sampled_from([0.0, 0.5, 1.0, 2.0]))
    return problem_from_lengths(value, required, length, cost)


def random_problem(rng, n_u, n_t, max_required=4, p_feasible=0.6, min_required=1):
    """A paper-like instance: V in {100, 200}, N_j in min..max_required, L in 300..3000 m."""
    value = rng.choice([100.0, 200.0], n_t)
    required = rng.integers(min_required, max_required + 1, n_t)
    feasible = rng.random((n_u, n_t)) < p_feasible
    length = np.where(feasible, rng.uniform(300.0, 3000.0, (n_u, n_t)), NAN)
    return problem_from_lengths(value, required, length, cost_per_m=0.02)


def assert_matches_brute_force(problem):
    opt = optimal_assignment(problem)
    _, g_brute = brute_force_optimum(problem)
    assert opt.status == "optimal"
    assert abs(opt.G - g_brute) <= 1e-9
    assert violations(problem, opt.assignment, priority=False) == []


@settings(max_examples=150, deadline=None)
@given(small_problems())
def test_milp_equals_brute_force(problem):
    assert_matches_brute_force(problem)


@pytest.mark.parametrize("seed", range(25))
def test_milp_equals_brute_force_when_scarce(seed):
    rng = np.random.default_rng(seed)
    # sum N_j >= 6 > 5 UAVs
    problem = random_problem(rng, 5, 3, max_required=3, p_feasible=0.7, min_required=2)
    assert problem.scarce
    assert_matches_brute_force(problem)


def test_optimum_by_hand_and_it_may_break_priority():
    """V = (200, 100), N = (2, 1), c = 1; UAV 1: L = (50, 0), UAV 2: L = (99, -).

    Candidates: UAV 1 on target 2 -> 100; both on target 1 -> 200 - 149 = 51;
    UAV 1 on 2 and UAV 2 on 1 -> 100 - 99 = 1; all in reserve -> 0. The optimum takes
    100 by leaving the high-value target unstruck: Eq. 7 is not imposed.
    """
    problem = problem_from_lengths([200, 100], [2, 1], [[50, 0], [99, NAN]], cost_per_m=1.0)
    opt = optimal_assignment(problem)
    assert opt.assignment == (1, None)
    assert abs(opt.G - 100.0) <= 1e-9
    assert brute_force_optimum(problem) == ((1, None), pytest.approx(100.0, abs=1e-9))
    assert violations(problem, opt.assignment, priority=False) == []
    (broken,) = violations(problem, opt.assignment)
    assert "Eq. 7" in broken


def test_tie_sends_exactly_one_of_two_equal_uavs():
    # Two identical UAVs, one target needing one: either is optimal, G = 100 - 10.
    problem = problem_from_lengths([100], [1], [[10], [10]], cost_per_m=1.0)
    opt = optimal_assignment(problem)
    assert abs(opt.G - 90.0) <= 1e-9
    assert opt.assignment in {(0, None), (None, 0)}


def test_no_feasible_pair_gives_all_reserve():
    problem = problem_from_lengths([100, 200], [1, 1], [[NAN, NAN]] * 3, cost_per_m=1.0)
    opt = optimal_assignment(problem)
    assert opt.assignment == (None, None, None)
    assert opt.G == 0.0


def test_unreachable_requirement_is_left_alone():
    # Target 1 needs 3 UAVs but only 2 can reach it; target 2 is worth striking.
    problem = problem_from_lengths([200, 100], [3, 1], [[0, 20], [0, NAN]], cost_per_m=1.0)
    opt = optimal_assignment(problem)
    assert opt.assignment == (1, None)
    assert abs(opt.G - 80.0) <= 1e-9


def test_optimum_is_deterministic():
    problem = random_problem(np.random.default_rng(7), 50, 15)
    first = optimal_assignment(problem)
    again = optimal_assignment(problem)
    rebuilt = optimal_assignment(random_problem(np.random.default_rng(7), 50, 15))
    assert first.assignment == again.assignment == rebuilt.assignment
    assert global_benefit(problem, first.assignment) == first.G


@pytest.mark.parametrize(("n_u", "n_t", "max_required"), [(50, 15, 4), (50, 15, 8), (200, 20, 4)])
@pytest.mark.parametrize("seed", range(3))
def test_large_random_instances_are_valid_and_cannot_drop_a_target(n_u, n_t, max_required, seed):
    # How fast HiGHS solves them is a benchmark (docs/model.md, "Exact optimum"), not a test.
    problem = random_problem(np.random.default_rng(seed), n_u, n_t, max_required)
    opt = optimal_assignment(problem)
    assert violations(problem, opt.assignment, priority=False) == []
    # Dropping any struck target frees its UAVs and must not raise G (else not optimal).
    for j in {j for j in opt.assignment if j is not None}:
        fewer = tuple(None if k == j else k for k in opt.assignment)
        assert global_benefit(problem, fewer) <= opt.G + 1e-9


def test_negative_costs_are_refused():
    problem = problem_from_lengths([100], [1], [[10]], cost_per_m=1.0)
    negative = AllocationProblem.from_gains(problem.gain, problem.value, problem.required, -1.0)
    with pytest.raises(ValueError, match="cost_per_m"):
        optimal_assignment(negative)
    # A gain above V_j / N_j implies a negative path length.
    too_good = AllocationProblem.from_gains([[150.0]], [100.0], [1], cost_per_m=1.0)
    with pytest.raises(ValueError, match="path_length_m"):
        optimal_assignment(too_good)


def test_brute_force_refuses_large_instances():
    problem = problem_from_lengths([100] * 3, [1] * 3, np.zeros((10, 3)), cost_per_m=1.0)
    with pytest.raises(ValueError, match="1048576 assignments"):
        brute_force_optimum(problem)
