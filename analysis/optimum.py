"""The exact optimum of the global benefit: the yardstick for every decision method.

We maximise ``G = sum_j V_j [n_j >= N_j] - c sum_{assigned i} L_ij`` (see
``analysis.objective``) exactly, as a small mixed-integer linear program solved by
HiGHS through :func:`scipy.optimize.milp`:

    maximise    sum_j V_j y_j  -  c * sum_{(i,j) feasible} L_ij f_ij
    subject to  sum_j f_ij <= 1            for every UAV i   (Eq. 5 read as <= 1)
                sum_i f_ij  = N_j y_j      for every target j (Eq. 3, filled exactly)
                f_ij, y_j in {0, 1}

with a variable ``f_ij`` only for feasible pairs (``A_ij = 1``), so an infeasible pair
cannot be chosen at all. ``y_j = 1`` means target ``j`` is struck. Requiring exactly
``N_j`` UAVs on a struck target and none on an unstruck one loses nothing: with
``c >= 0`` and ``L_ij >= 0`` a UAV beyond ``N_j`` or on a partly filled target only
adds cost. So this optimum is the maximum of ``G`` over *all* assignments, which the
brute-force test checks.

Eq. 7 (priority to high-value targets when UAVs are scarce) is **not** imposed: the
optimum maximises ``G`` and may leave a high-value target unstruck when its UAVs are
worth more on cheaper, lower-value ones. ``G*`` is therefore an upper bound on the
benefit of every method, and in particular of every method that respects the
constraints (Eq. 7 included); ``G / G*`` is reported per run.

Exactness: HiGHS stops by default at a relative MIP gap of 1e-4, so we set
``mip_rel_gap = 0``; what remains is HiGHS's absolute gap (1e-6) and its integrality
tolerance, far below any difference of benefit that matters. The benefit of the
returned assignment is recomputed with :func:`~analysis.objective.global_benefit`,
not read from the solver, so the optimum and every other method are scored by the
same arithmetic. HiGHS is deterministic for a given model, and the model is built in
a fixed (row-major) order, so the same problem gives the same assignment.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from analysis.objective import global_benefit
from protocol.problem import AllocationProblem, Assignment

BRUTE_FORCE_LIMIT = 1_000_000
"""Most assignments :func:`brute_force_optimum` will enumerate before refusing."""


@dataclass(frozen=True)
class Optimum:
    """An optimal decision.

    Attributes
    ----------
    assignment : target index or ``None`` per UAV.
    G : its global benefit ``G*``.
    wall_s : wall-clock time to build and solve the model, in seconds.
    status : ``"optimal"`` (any other solver outcome raises, see
        :func:`optimal_assignment`).
    """

    assignment: Assignment
    G: float
    wall_s: float
    status: str


def _check_costs(problem: AllocationProblem) -> None:
    """Refuse negative costs: the exact-filling model is only exact when costs are >= 0."""
    if problem.cost_per_m < 0:
        raise ValueError(f"cost_per_m must be >= 0, got {problem.cost_per_m}")
    if np.any(problem.path_length_m[problem.feasible] < 0):
        raise ValueError("path_length_m must be >= 0 on every feasible pair")


def optimal_assignment(problem: AllocationProblem) -> Optimum:
    """Maximise the global benefit ``G`` exactly (MILP, HiGHS); Eq. 7 is not imposed.

    Parameters
    ----------
    problem : the allocation problem; ``cost_per_m`` and feasible ``path_length_m``
        must be non-negative.

    Returns
    -------
    An :class:`Optimum` whose ``G`` is the maximum of ``G`` over all assignments.

    Raises
    ------
    ValueError : negative cost or path length.
    RuntimeError : HiGHS did not prove optimality (it always should: the all-reserve
        decision is feasible and ``G`` is bounded).
    """
    _check_costs(problem)
    start = time.perf_counter()
    n_u, n_t = problem.n_uavs, problem.n_targets
    pairs = np.argwhere(problem.feasible)
    if len(pairs) == 0:
        assignment: Assignment = (None,) * n_u
        return Optimum(assignment, 0.0, time.perf_counter() - start, "optimal")
    uav, tgt = pairs[:, 0], pairs[:, 1]
    n_f = len(pairs)
    # Columns: f for each feasible pair (row-major), then y for each target.
    cost = problem.cost_per_m * problem.path_length_m[uav, tgt]
    # scipy only where used, so that `netsim --help` does not pay for it.
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_array

    objective = np.concatenate([cost, -problem.value.astype(float)])  # milp minimises
    f_cols = np.arange(n_f)
    per_uav = coo_array((np.ones(n_f), (uav, f_cols)), shape=(n_u, n_f + n_t))
    per_target = coo_array(
        (
            np.concatenate([np.ones(n_f), -problem.required.astype(float)]),
            (np.concatenate([tgt, np.arange(n_t)]), np.concatenate([f_cols, n_f + np.arange(n_t)])),
        ),
        shape=(n_t, n_f + n_t),
    )
    result = milp(
        objective,
        integrality=np.ones(n_f + n_t),
        bounds=Bounds(0.0, 1.0),
        constraints=[
            LinearConstraint(per_uav.tocsr(), -np.inf, 1.0),
            LinearConstraint(per_target.tocsr(), 0.0, 0.0),
        ],
        options={"mip_rel_gap": 0.0},
    )
    if result.status != 0 or result.x is None:
        raise RuntimeError(f"HiGHS did not find the optimum: {result.message}")
    chosen: list[int | None] = [None] * n_u
    for i, j in pairs[result.x[:n_f] > 0.5]:
        chosen[int(i)] = int(j)
    assignment = tuple(chosen)
    wall_s = time.perf_counter() - start
    return Optimum(assignment, global_benefit(problem, assignment), wall_s, "optimal")


def brute_force_optimum(problem: AllocationProblem) -> tuple[Assignment, float]:
    """Maximise ``G`` by enumerating every assignment (for tests of the MILP).

    Each UAV ranges over reserve and its feasible targets: the other
    ``(N_t + 1)^N_u`` assignments include an infeasible pair, have ``G = NaN`` and
    cannot be the optimum.

    Parameters
    ----------
    problem : the allocation problem.

    Returns
    -------
    ``(assignment, G)``: the first maximiser in enumeration order (reserve first,
    then targets by index, last UAV varying fastest) and its benefit.

    Raises
    ------
    ValueError : more than :data:`BRUTE_FORCE_LIMIT` assignments to enumerate.
    """
    options = [(None, *(int(j) for j in np.flatnonzero(row))) for row in problem.feasible]
    size = math.prod(len(o) for o in options)
    if size > BRUTE_FORCE_LIMIT:
        raise ValueError(
            f"brute force would enumerate {size} assignments "
            f"({problem.n_uavs} UAVs x {problem.n_targets} targets); "
            f"the limit is {BRUTE_FORCE_LIMIT}"
        )
    best: Assignment = (None,) * problem.n_uavs
    best_g = global_benefit(problem, best)
    for candidate in itertools.product(*options):
        g = global_benefit(problem, candidate)
        if g > best_g:
            best, best_g = candidate, g
    return best, best_g
