"""PSO and VPSO: the paper's (penalty, no repair) and ours (repair); bounded, reproducible."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from analysis.objective import eq18_value, global_benefit, violations
from analysis.optimum import brute_force_optimum, optimal_assignment
from analysis.pso import (
    VPSO_INERTIA_DAMPING,
    PSOResult,
    _RepairedSwarm,
    default_penalty_weight,
    penalised_fitness,
    pso,
    vpso,
)
from protocol.problem import AllocationProblem

COST_PER_M = 0.1
FAST = {"particles": 40, "iterations": 40}
REPAIRED = {**FAST, "repair": True}


def make_problem(
    path_length_m: np.ndarray, feasible: np.ndarray, value: np.ndarray, required: np.ndarray
) -> AllocationProblem:
    """A problem whose gains are consistent with its paths: a_ij = V_j / N_j - c L_ij."""
    length = np.where(feasible, path_length_m, np.nan)
    gain = np.where(feasible, value / required - COST_PER_M * path_length_m, np.nan)
    n_u, n_t = feasible.shape
    return AllocationProblem(
        value=value.astype(float),
        required=required.astype(int),
        feasible=feasible,
        path_length_m=length,
        gain=gain,
        cost_per_m=COST_PER_M,
        uav_ids=tuple(range(1, n_u + 1)),
        target_ids=tuple(range(1, n_t + 1)),
    )


def random_problem(rng: np.random.Generator, n_u: int, n_t: int) -> AllocationProblem:
    """Paper-like values (200/100), N_j in 1..3, paths 50-600 m, 75 % of pairs feasible."""
    return make_problem(
        path_length_m=rng.uniform(50.0, 600.0, (n_u, n_t)),
        feasible=rng.random((n_u, n_t)) < 0.75,
        value=np.where(rng.random(n_t) < 0.5, 200.0, 100.0),
        required=rng.integers(1, 4, n_t),
    )


@st.composite
def tiny_problems(draw: st.DrawFn, max_uavs: int = 5, max_targets: int = 3) -> AllocationProblem:
    """Problems small enough to brute-force, with ties in path length allowed."""
    n_u = draw(st.integers(1, max_uavs))
    n_t = draw(st.integers(1, max_targets))
    lengths = draw(
        st.lists(
            st.sampled_from([0.0, 100.0, 250.0, 400.0, 900.0]),
            min_size=n_u * n_t,
            max_size=n_u * n_t,
        )
    )
    feasible = draw(st.lists(st.booleans(), min_size=n_u * n_t, max_size=n_u * n_t))
    value = draw(st.lists(st.sampled_from([50.0, 100.0, 200.0]), min_size=n_t, max_size=n_t))
    required = draw(st.lists(st.integers(1, 3), min_size=n_t, max_size=n_t))
    return make_problem(
        np.reshape(lengths, (n_u, n_t)),
        np.reshape(feasible, (n_u, n_t)),
        np.array(value),
        np.array(required),
    )


def check_result(
    problem: AllocationProblem, result: PSOResult, iterations: int, priority: bool = True
) -> None:
    """What every repaired PSO/VPSO result must satisfy, whatever the instance."""
    assert violations(problem, result.assignment, priority=priority) == []
    assert global_benefit(problem, result.assignment) == result.G
    assert result.fitness == pytest.approx(result.G, abs=1e-9)
    check_history(result, iterations)


def check_history(result: PSOResult, iterations: int) -> None:
    """The best fitness per iteration, from the initial swarm on, never falls."""
    history = np.array(result.history)
    assert len(history) == iterations + 1
    assert np.all(np.diff(history) >= 0.0)
    assert history[-1] == result.fitness
    assert result.wall_s > 0.0


# --- the repairing evaluator against analysis.objective -------------------------------------


@settings(max_examples=40, deadline=None)
@given(problem=tiny_problems(max_uavs=7, max_targets=4), seed=st.integers(0, 2**32 - 1))
def test_evaluator_agrees_with_global_benefit_and_repairs_to_valid(
    problem: AllocationProblem, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    positions = rng.uniform(0.0, problem.n_targets + 1, size=(15, problem.n_uavs))
    positions[0] = problem.n_targets + 1  # the closed upper edge of the box is reserve
    for priority in (True, False):
        swarm = _RepairedSwarm(problem, priority)
        bins = swarm.bins(positions)
        fitness = swarm.fitness(bins)
        for row, g in zip(bins, fitness, strict=True):
            assignment = swarm.assignment(row)
            assert violations(problem, assignment, priority=priority) == []
            assert g == pytest.approx(global_benefit(problem, assignment), abs=1e-9)
            # Repair is a projection: the repaired assignment at its bin centres is kept.
            again = swarm.bins((row + 0.5)[None, :])
            assert swarm.assignment(again[0]) == assignment
        if not (priority and problem.scarce):
            assert swarm.assignment(bins[0]) == (None,) * problem.n_uavs


@settings(max_examples=60, deadline=None)
@given(problem=tiny_problems(max_uavs=7, max_targets=4), seed=st.integers(0, 2**32 - 1))
def test_repair_never_lowers_the_benefit_of_the_raw_decoding(
    problem: AllocationProblem, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    n_t = problem.n_targets
    positions = rng.uniform(0.0, n_t + 1, size=(25, problem.n_uavs))
    swarm = _RepairedSwarm(problem, priority=False)
    repaired = swarm.fitness(swarm.bins(positions))
    for x, g in zip(positions, repaired, strict=True):
        # Raw floor decoding with only the infeasible pairs removed (those have no G).
        raw = tuple(
            int(k) if k < n_t and problem.feasible[i, int(k)] else None
            for i, k in enumerate(np.floor(x))
        )
        assert g >= global_benefit(problem, raw) - 1e-9


@settings(max_examples=40, deadline=None)
@given(problem=tiny_problems(max_uavs=6, max_targets=3))
def test_the_optimum_decodes_to_itself(problem: AllocationProblem) -> None:
    best, _ = brute_force_optimum(problem)
    # The bin centre of every UAV's choice (reserve = bin N_t).
    x = np.array([[(problem.n_targets if j is None else j) + 0.5 for j in best]])
    swarm = _RepairedSwarm(problem, priority=not violations(problem, best))
    assert swarm.assignment(swarm.bins(x)[0]) == best


def test_repair_keeps_the_shortest_paths_and_releases_partly_filled_targets() -> None:
    # Target 0 needs 2 UAVs and gets UAVs 0, 1, 2 (paths 300, 100, 100 m): the longest
    # path is dropped. Target 1 needs 2 and gets only UAV 3: released. UAV 4 asks for
    # target 1, which it cannot strike: reserve. UAV 5 asks for target 2 (needs 1): kept.
    problem = make_problem(
        path_length_m=np.array(
            [[300, 50, 50], [100, 50, 50], [100, 50, 50], [50, 50, 50], [50, 50, 50], [50, 50, 80]],
            dtype=float,
        ),
        feasible=np.array([[True, True, True]] * 4 + [[True, False, True], [True, True, True]]),
        value=np.array([200.0, 100.0, 100.0]),
        required=np.array([2, 2, 1]),
    )
    swarm = _RepairedSwarm(problem, priority=True)  # 5 required, 6 UAVs: not scarce
    bins = swarm.bins(np.array([[0.5, 0.2, 0.9, 1.5, 1.1, 2.7]]))
    assert swarm.assignment(bins[0]) == (None, 0, 0, None, None, 2)
    assert swarm.fitness(bins)[0] == pytest.approx(200 + 100 - COST_PER_M * (100 + 100 + 80))


def test_equal_paths_keep_the_lower_uav_numbers() -> None:
    problem = make_problem(
        np.full((4, 1), 200.0), np.ones((4, 1), dtype=bool), np.array([200.0]), np.array([2])
    )
    swarm = _RepairedSwarm(problem, priority=True)
    bins = swarm.bins(np.array([[0.9, 0.1, 0.5, 0.3]]))
    assert swarm.assignment(bins[0]) == (0, 0, None, None)


def test_scarce_uavs_are_moved_to_the_higher_value_target() -> None:
    # 3 UAVs, targets need 2 (V=200) and 2 (V=100): scarce. The raw decoding strikes only
    # the 100 target with UAVs 0 and 1 and keeps UAV 2 in reserve. UAV 2 (free) and the
    # two UAVs of the 100 target are available for the 200 target: Eq. 7 fills it with
    # the free UAV 2 first, then the shorter-path UAV 1, and releases the 100 target.
    problem = make_problem(
        path_length_m=np.array([[300.0, 100.0], [200.0, 100.0], [400.0, 100.0]]),
        feasible=np.ones((3, 2), dtype=bool),
        value=np.array([200.0, 100.0]),
        required=np.array([2, 2]),
    )
    x = np.array([[1.5, 1.5, 2.5]])
    plain = _RepairedSwarm(problem, priority=False)
    assert plain.assignment(plain.bins(x)[0]) == (1, 1, None)
    assert violations(problem, (1, 1, None)) != []  # the checker does call this a breach
    swarm = _RepairedSwarm(problem, priority=True)
    bins = swarm.bins(x)
    assert swarm.assignment(bins[0]) == (None, 0, 0)
    assert swarm.fitness(bins)[0] == pytest.approx(200 - COST_PER_M * (200 + 400))


# --- the paper's penalised fitness -----------------------------------------------------


def reference_fitness(problem: AllocationProblem, assignment, weight: float) -> float:
    """Eq. 18 minus ``weight`` per violation unit, built from analysis.objective alone."""
    counts = np.bincount([j for j in assignment if j is not None], minlength=problem.n_targets)
    infeasible = sum(j is not None and not problem.feasible[i, j] for i, j in enumerate(assignment))
    misfilled = sum(
        abs(n - need) for n, need in zip(counts, problem.required, strict=True) if n > 0
    )
    breaches = sum(m.startswith("priority") for m in violations(problem, assignment))
    return eq18_value(problem, assignment) - weight * (infeasible + misfilled + breaches)


@st.composite
def problems_and_assignments(draw: st.DrawFn) -> tuple[AllocationProblem, tuple]:
    """A tiny problem and any assignment of it, infeasible pairs and misfits included."""
    problem = draw(tiny_problems(max_uavs=7, max_targets=4))
    choice = st.one_of(st.none(), st.integers(0, problem.n_targets - 1))
    assignment = tuple(draw(st.lists(choice, min_size=problem.n_uavs, max_size=problem.n_uavs)))
    return problem, assignment


@settings(max_examples=150, deadline=None)
@given(case=problems_and_assignments(), weight=st.sampled_from([None, 1.0, 37.5]))
def test_penalised_fitness_is_eq18_minus_the_weighted_violations(case, weight) -> None:
    problem, assignment = case
    w = default_penalty_weight(problem) if weight is None else weight
    fitness = penalised_fitness(problem, assignment, penalty_weight=weight)
    assert fitness == pytest.approx(reference_fitness(problem, assignment, w), abs=1e-9)
    if not violations(problem, assignment):
        # At a valid assignment the paper's Eq. 18 and our G agree: nothing is penalised.
        assert fitness == pytest.approx(global_benefit(problem, assignment), abs=1e-9)
    else:
        assert fitness <= eq18_value(problem, assignment) - w
    # The default weight makes every breach cost more than it could earn, so no
    # assignment scores above the optimum (module docstring); a light one does not.
    if weight is None:
        assert fitness <= optimal_assignment(problem).G + 1e-9


def test_default_penalty_weight_is_the_highest_target_value() -> None:
    problem = random_problem(np.random.default_rng(0), n_u=5, n_t=4)
    assert default_penalty_weight(problem) == problem.value.max()


def test_the_penalty_counts_eq7_only_when_asked_and_uavs_are_scarce() -> None:
    # The priority example below: (1, 1, None) strikes the 100 target while the 200 one
    # could have been filled. One breach, nothing else.
    problem = make_problem(
        path_length_m=np.array([[300.0, 100.0], [200.0, 100.0], [400.0, 100.0]]),
        feasible=np.ones((3, 2), dtype=bool),
        value=np.array([200.0, 100.0]),
        required=np.array([2, 2]),
    )
    eq18 = eq18_value(problem, (1, 1, None))
    assert penalised_fitness(problem, (1, 1, None)) == pytest.approx(eq18 - 200.0)
    assert penalised_fitness(problem, (1, 1, None), priority=False) == pytest.approx(eq18)


def test_the_papers_pso_repairs_nothing() -> None:
    # A swarm of one particle that never moves: the decision is the raw decoding of its
    # start position, breaches and all, scored by the penalised fitness.
    problem = random_problem(np.random.default_rng(8), n_u=12, n_t=4)
    result = pso(problem, np.random.default_rng(3), particles=1, iterations=0)
    start = np.random.default_rng(3).uniform(0.0, problem.n_targets + 1, size=problem.n_uavs)
    raw = tuple(None if k == problem.n_targets else int(k) for k in np.floor(start))
    assert result.assignment == raw
    assert violations(problem, raw) != []
    assert result.fitness == pytest.approx(penalised_fitness(problem, raw), abs=1e-9)
    assert result.history == (result.fitness,)
    if any(j is not None and not problem.feasible[i, j] for i, j in enumerate(raw)):
        assert np.isnan(result.G)  # an infeasible pair has no benefit


@pytest.mark.parametrize("method", [pso, vpso])
@settings(max_examples=20, deadline=None)
@given(problem=tiny_problems(), seed=st.integers(0, 2**32 - 1))
def test_the_papers_pso_is_monotone_and_never_beats_the_optimum(
    method, problem: AllocationProblem, seed: int
) -> None:
    result = method(problem, np.random.default_rng(seed), **FAST)
    check_history(result, FAST["iterations"])
    assert result.fitness == pytest.approx(penalised_fitness(problem, result.assignment), abs=1e-9)
    g_star = optimal_assignment(problem).G
    assert result.fitness <= g_star + 1e-9
    if not violations(problem, result.assignment):
        assert result.fitness == pytest.approx(result.G, abs=1e-9)


def test_the_papers_pso_can_end_on_a_broken_decision_that_repair_avoids() -> None:
    # A scarce instance with many targets of several UAVs each: the penalised swarm is
    # not guided to exact teams, the repaired one is valid by construction.
    rng = np.random.default_rng(21)
    problem = make_problem(
        path_length_m=rng.uniform(50.0, 400.0, (10, 5)),
        feasible=rng.random((10, 5)) < 0.7,
        value=np.array([300.0, 250.0, 200.0, 150.0, 100.0]),
        required=np.array([3, 3, 2, 3, 2]),
    )
    tiny = {"particles": 10, "iterations": 10}
    broken = pso(problem, np.random.default_rng(0), **tiny)
    repaired = pso(problem, np.random.default_rng(0), repair=True, **tiny)
    assert violations(problem, broken.assignment) != []
    assert violations(problem, repaired.assignment) == []


# --- the optimiser ------------------------------------------------------------------------


@pytest.mark.parametrize("priority", [True, False])
@pytest.mark.parametrize("method", [pso, vpso])
@settings(max_examples=20, deadline=None)
@given(problem=tiny_problems(), seed=st.integers(0, 2**32 - 1))
def test_repaired_results_are_valid_monotone_and_never_beat_the_optimum(
    method, priority: bool, problem: AllocationProblem, seed: int
) -> None:
    result = method(problem, np.random.default_rng(seed), priority=priority, **REPAIRED)
    check_result(problem, result, FAST["iterations"], priority=priority)
    g = result.G
    _, g_star = brute_force_optimum(problem)
    assert g <= g_star + 1e-9
    assert g <= optimal_assignment(problem).G + 1e-9


@pytest.mark.parametrize("repair", [True, False])
@pytest.mark.parametrize("method", [pso, vpso])
def test_table_defaults_find_the_optimum_of_a_small_instance(method, repair: bool) -> None:
    problem = random_problem(np.random.default_rng(7), n_u=6, n_t=3)
    _, g_star = brute_force_optimum(problem)
    assert g_star > 0  # the instance is not trivially "all in reserve"
    result = method(problem, np.random.default_rng(1), repair=repair)
    check_result(problem, result, iterations=1000)
    assert g_star == pytest.approx(result.G, abs=1e-9)


@pytest.mark.parametrize("method", [pso, vpso])
@pytest.mark.parametrize("seed", range(4))
def test_small_swarm_finds_the_optimum_of_a_tiny_instance(method, seed: int) -> None:
    problem = random_problem(np.random.default_rng(100 + seed), n_u=4, n_t=2)
    _, g_star = brute_force_optimum(problem)
    result = method(problem, np.random.default_rng(seed), **REPAIRED)
    assert global_benefit(problem, result.assignment) == pytest.approx(g_star, abs=1e-9)


@pytest.mark.parametrize("repair", [True, False])
@pytest.mark.parametrize("method", [pso, vpso])
def test_the_swarm_improves_and_a_longer_run_extends_a_shorter_one(method, repair: bool) -> None:
    problem = random_problem(np.random.default_rng(3), n_u=12, n_t=5)
    g_star = optimal_assignment(problem).G
    long = method(problem, np.random.default_rng(0), particles=100, iterations=200, repair=repair)
    check_history(long, iterations=200)
    assert long.history[0] < long.fitness <= g_star + 1e-9
    # Draws are taken in the same order, so the first 50 iterations are the same run.
    short = method(problem, np.random.default_rng(0), particles=100, iterations=50, repair=repair)
    assert long.history[:51] == short.history


@pytest.mark.parametrize("repair", [True, False])
@pytest.mark.parametrize("method", [pso, vpso])
def test_same_seed_same_result_different_seeds_differ(method, repair: bool) -> None:
    problem = random_problem(np.random.default_rng(11), n_u=15, n_t=6)
    small = {"particles": 30, "iterations": 30, "repair": repair}
    runs = [method(problem, np.random.default_rng(s), **small) for s in (5, 5)]
    assert runs[0].assignment == runs[1].assignment
    assert runs[0].history == runs[1].history
    others = {method(problem, np.random.default_rng(s), **small).history for s in range(4)}
    assert len(others) > 1


def test_vpso_is_pso_with_table_5_damping() -> None:
    problem = random_problem(np.random.default_rng(2), n_u=10, n_t=4)
    damped = pso(problem, np.random.default_rng(9), inertia_damping=0.98, **FAST)
    assert VPSO_INERTIA_DAMPING == 0.98
    assert vpso(problem, np.random.default_rng(9), **FAST).history == damped.history
    assert pso(problem, np.random.default_rng(9), **FAST).history != damped.history


def test_zero_iterations_reports_the_initial_swarm() -> None:
    problem = random_problem(np.random.default_rng(4), n_u=5, n_t=2)
    result = pso(problem, np.random.default_rng(0), particles=10, iterations=0, repair=True)
    check_result(problem, result, iterations=0)


@pytest.mark.parametrize("repair", [True, False])
def test_no_feasible_pair_keeps_everyone_in_reserve(repair: bool) -> None:
    problem = make_problem(
        np.zeros((3, 2)), np.zeros((3, 2), dtype=bool), np.array([200.0, 100.0]), np.array([1, 1])
    )
    result = vpso(problem, np.random.default_rng(0), repair=repair, **FAST)
    assert result.assignment == (None, None, None)
    assert result.G == 0.0


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("particles", 0),
        ("particles", 2.5),
        ("iterations", -1),
        ("inertia", float("nan")),
        ("social", -1.0),
        ("cognitive", float("inf")),
        ("inertia_damping", 0.0),
        ("inertia_damping", 1.5),
        ("max_velocity_fraction", 0.0),
        ("penalty_weight", 0.0),
        ("penalty_weight", float("nan")),
    ],
)
def test_bad_options_name_the_option(option: str, value: float) -> None:
    problem = random_problem(np.random.default_rng(0), n_u=3, n_t=2)
    with pytest.raises(ValueError, match=option):
        pso(problem, np.random.default_rng(0), **{option: value})


def test_rng_must_be_a_generator() -> None:
    problem = random_problem(np.random.default_rng(0), n_u=3, n_t=2)
    with pytest.raises(ValueError, match="rng"):
        pso(problem, 42)  # type: ignore[arg-type]
