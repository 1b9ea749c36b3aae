"""The scipy-free exact search of analysis.optimum: against the MILP and brute force."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis import optimum
from analysis.objective import global_benefit, violations
from analysis.optimum import brute_force_optimum, optimal_assignment
from netsim.flight.engagement import compute_engagement
from protocol.problem import AllocationProblem
from scenarios.builtin import get_scenario

NAN = math.nan
ROOT = Path(__file__).resolve().parents[1]


def make_problem(value, required, length_m, cost_per_m):
    """A problem from (N_u, N_t) path lengths (NaN = infeasible); N_u or N_t may be 0."""
    return AllocationProblem.from_lengths(length_m, value, required, cost_per_m)


@st.composite
def problems(draw, max_uavs, max_targets, min_uavs=0, min_targets=0, scarce=False):
    """Infeasible pairs, ties (few values, lengths on a coarse grid), zero values, zero
    cost, scarce UAVs (``scarce=True`` forces sum N_j > N_u)."""
    n_u = draw(st.integers(min_uavs, max_uavs))
    n_t = draw(st.integers(min_targets, max_targets))
    value = draw(st.lists(st.sampled_from([0, 100, 100, 200]), min_size=n_t, max_size=n_t))
    required = draw(st.lists(st.integers(1, 4), min_size=n_t, max_size=n_t))
    if scarce and sum(required) <= n_u:
        required[0] += n_u + 1 - sum(required)
    p_infeasible = draw(st.sampled_from([0.0, 0.3, 0.7, 1.0]))
    step = draw(st.sampled_from([1.0, 25.0, 100.0]))  # coarse steps: many ties
    cell = st.tuples(st.floats(0, 1), st.integers(0, 30)).map(
        lambda t: NAN if t[0] < p_infeasible else t[1] * step
    )
    length = draw(st.lists(st.lists(cell, min_size=n_t, max_size=n_t), min_size=n_u, max_size=n_u))
    cost = draw(st.sampled_from([0.0, 0.02, 0.5, 1.0]))
    return make_problem(value, required, np.reshape(length, (n_u, n_t)), cost)


def assert_valid_optimum(problem, opt):
    """Only feasible pairs, every target exactly filled or empty, G as recomputed."""
    assert opt.status == "optimal"
    assert len(opt.assignment) == problem.n_uavs
    assert violations(problem, opt.assignment, priority=False) == []
    counts = np.bincount([j for j in opt.assignment if j is not None], minlength=problem.n_targets)
    assert np.all((counts == 0) | (counts == problem.required))
    assert global_benefit(problem, opt.assignment) == opt.G


def assert_same_g(a, b):
    assert abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


@settings(max_examples=200, deadline=None)
@given(problems(max_uavs=5, max_targets=4))
def test_search_equals_brute_force(problem):
    opt = optimal_assignment(problem, method="search")
    assert_valid_optimum(problem, opt)
    assert_same_g(opt.G, brute_force_optimum(problem)[1])


@settings(max_examples=60, deadline=None)
@given(problems(max_uavs=5, max_targets=4, min_uavs=1, min_targets=1, scarce=True))
def test_search_equals_brute_force_when_scarce(problem):
    assert problem.scarce
    opt = optimal_assignment(problem, method="search")
    assert_valid_optimum(problem, opt)
    assert_same_g(opt.G, brute_force_optimum(problem)[1])


@settings(max_examples=200, deadline=None)
@given(problems(max_uavs=25, max_targets=9))
def test_search_equals_milp(problem):
    search = optimal_assignment(problem, method="search")
    milp = optimal_assignment(problem, method="milp")
    assert_valid_optimum(problem, search)
    assert_valid_optimum(problem, milp)
    assert_same_g(search.G, milp.G)


@settings(max_examples=80, deadline=None)
@given(problems(max_uavs=25, max_targets=9, min_uavs=1, min_targets=1, scarce=True))
def test_search_equals_milp_when_scarce(problem):
    search = optimal_assignment(problem, method="search")
    assert_valid_optimum(problem, search)
    assert_same_g(search.G, optimal_assignment(problem, method="milp").G)


@pytest.mark.parametrize("world", ["random", "scarce", "constrained"])
@pytest.mark.parametrize("size", ["20x10", "50x15"])
@pytest.mark.parametrize("seed", range(3))
def test_search_equals_milp_on_compare_worlds(world, size, seed):
    problem = compute_engagement(get_scenario(f"{world}:{size}:{seed}")).problem
    search = optimal_assignment(problem, method="search")
    assert_valid_optimum(problem, search)
    assert_same_g(search.G, optimal_assignment(problem, method="milp").G)


def test_paper_optimum():
    problem = compute_engagement(get_scenario("paper")).problem
    opt = optimal_assignment(problem)
    assert_valid_optimum(problem, opt)
    assert round(opt.G, 2) == 689.96
    assert_same_g(opt.G, optimal_assignment(problem, method="milp").G)


@pytest.mark.parametrize("method", ["search", "milp", "auto"])
def test_degenerate_problems(method):
    # No targets; no UAVs.
    none = optimal_assignment(make_problem([], [], np.zeros((3, 0)), 1.0), method=method)
    assert none.assignment == (None,) * 3
    assert none.G == 0.0
    nobody = optimal_assignment(make_problem([100], [1], np.zeros((0, 1)), 1.0), method=method)
    assert nobody.assignment == ()
    assert nobody.G == 0.0
    # No feasible pair.
    blocked = make_problem([100, 200], [1, 1], [[NAN, NAN]] * 3, 1.0)
    assert optimal_assignment(blocked, method=method).assignment == (None,) * 3
    # Zero values: nothing is worth a flight, even at zero cost.
    worthless = make_problem([0, 0], [1, 2], [[0, 0], [0, 0]], 0.0)
    assert optimal_assignment(worthless, method=method).G == 0.0
    # Target 1 needs 3 but only 2 UAVs reach it; target 2 needs more UAVs than exist.
    unreachable = make_problem([200, 300, 100], [3, 5, 1], [[0, 0, 20], [0, 0, NAN]], 1.0)
    opt = optimal_assignment(unreachable, method=method)
    assert opt.assignment == (2, None)
    assert opt.G == 80.0


def test_reassignment_through_a_chain():
    """Striking the second target must move UAV 0 off the first: the augmenting path.

    V = (100, 100), N = (1, 1), c = 1. UAV 0: L = (1, 2); UAV 1: L = (5, -).
    Alone, target 0 takes UAV 0 (cost 1); with both, UAV 0 goes to target 1 and
    UAV 1 to target 0: G = 200 - 7 = 193 (the other way is infeasible).
    """
    problem = make_problem([100, 100], [1, 1], [[1, 2], [5, NAN]], 1.0)
    opt = optimal_assignment(problem, method="search")
    assert opt.assignment == (1, 0)
    assert opt.G == 193.0


def test_search_is_deterministic():
    rng = np.random.default_rng(3)
    length = np.where(rng.random((30, 10)) < 0.6, rng.integers(0, 4, (30, 10)) * 100.0, NAN)
    build = lambda: make_problem([100.0] * 10, [3] * 10, length.copy(), 0.02)  # noqa: E731
    first = optimal_assignment(build(), method="search")
    assert optimal_assignment(build(), method="search").assignment == first.assignment
    assert optimal_assignment(build(), method="auto").assignment == first.assignment


def test_auto_picks_the_solver_by_size_and_budget(monkeypatch):
    calls = []
    real = optimum._milp_assignment
    monkeypatch.setattr(
        optimum, "_milp_assignment", lambda problem: calls.append(problem) or real(problem)
    )
    small = compute_engagement(get_scenario("random:20x10:0")).problem
    searched = optimal_assignment(small, method="search")
    assert optimal_assignment(small).assignment == searched.assignment
    assert calls == []  # searched
    monkeypatch.setattr(optimum, "SEARCH_MAX_AUGMENTATIONS", 1)
    assert_same_g(optimal_assignment(small).G, searched.G)
    assert calls == [small]  # gave up, the MILP solved it
    big = compute_engagement(get_scenario(f"random:30x{optimum.SEARCH_MAX_TARGETS + 1}:0"))
    optimal_assignment(big.problem)
    assert calls == [small, big.problem]


def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="method"):
        optimal_assignment(make_problem([100], [1], [[10]], 1.0), method="simplex")


def test_small_problem_imports_no_scipy():
    code = (
        "import sys\n"
        "from analysis.optimum import optimal_assignment\n"
        "from netsim.flight.engagement import compute_engagement\n"
        "from scenarios.builtin import get_scenario\n"
        "opt = optimal_assignment(compute_engagement(get_scenario('paper')).problem)\n"
        "assert round(opt.G, 2) == 689.96, opt.G\n"
        "loaded = [m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')]\n"
        "assert not loaded, loaded\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert done.returncode == 0, done.stderr
