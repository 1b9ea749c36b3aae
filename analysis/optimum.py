"""The exact optimum of the global benefit: the yardstick for every decision method.

We maximise ``G = sum_j V_j [n_j >= N_j] - c sum_{assigned i} L_ij`` (see
``analysis.objective``) exactly. As a mixed-integer linear program:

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

Two exact solvers
-----------------
:func:`optimal_assignment` picks one by the number of targets ``N_t``:

- ``N_t <=`` :data:`SEARCH_MAX_TARGETS`: a branch and bound over the set ``S`` of
  struck targets, in numpy only (:func:`_search_assignment`). ``import
  scipy.optimize`` alone costs 0.3-0.7 s, a hundred times HiGHS's solve of the
  paper's 20 x 5 problem (~5 ms) and the main overhead of a ``netsim run``; the
  search solves that problem in ~0.2 ms and keeps scipy out of the process.
- otherwise, or when the search gives up (below), the MILP above, solved by HiGHS
  through :func:`scipy.optimize.milp`; scipy is imported there and nowhere else in
  this module.

The search. For a fixed ``S`` the best decision sends exactly ``N_j`` UAVs to each
``j`` in ``S`` at least cost: a transportation problem (UAVs of capacity 1, target
``j`` of demand ``N_j``, costs ``c L_ij``, infeasible pairs forbidden), and
``G(S) = V(S) - mincost(S)``. It is solved by successive shortest augmenting paths
with potentials (the Hungarian method in its Jonker-Volgenant form): one more UAV
for a target is one Dijkstra on reduced costs from that target to a free UAV, after
which the potentials ``u`` (targets) and ``v <= 0`` (UAVs) are updated so that the
reduced costs stay ``>= 0``; they certify that the filling is min-cost
(:class:`_Fill`). The search goes depth first over the targets worth striking,
sorted by ``p_j / N_j`` (``p_j`` below) best first, trying "strike ``j``" before
"leave ``j``". A child that strikes ``j`` copies its parent's filling and
potentials and adds ``N_j`` augmentations; if one finds no path, ``S + j`` cannot be
filled and neither can any superset, so the branch is cut.

The bound. Let undecided targets ``R`` join ``S``, and ``A_k`` be the UAVs that serve
``k`` in ``R``. The rest is an assignment of ``S`` that avoids them, which by the
dual feasibility of ``(u, v)`` costs at least ``mincost(S) - sum_{i in A_k} v_i``;
so ``mincost(S + R) >= mincost(S) + sum_k q_k`` with ``q_k`` the sum of the ``N_k``
smallest ``c L_ik - v_i``, and ``G(S + R) <= G(S) + sum_k (V_k - q_k)``. The targets
added also need ``sum_k N_k`` of the UAVs that ``S`` leaves free. A node is cut when
``G(S)`` plus the 0/1 knapsack of ``p_k = V_k - q_k`` into those free UAVs is no
better than the best ``G`` found. With ``v = 0`` (``q_k`` the cost of ``k``'s
``N_k`` cheapest feasible UAVs, valid at every node because ``v <= 0``) the knapsack
is tabulated once per depth and tried first; then with the node's own ``v``. A
target with ``p_k <= 0`` at ``v = 0`` (one of zero value, or one that fewer than
``N_k`` UAVs can reach: ``q_k = inf``) never raises ``G`` and is left out. The
search cuts only subtrees that cannot beat the best found, so it is exact.

Threshold and budget. The search is exponential in the number of targets worth
striking; HiGHS is not. Measured (10 seeds per world and size, best of 3): on the
worlds of ``netsim compare`` (``random``, ``scarce``, ``constrained``) at 20x10,
30x10, 50x15 and 50x20 the search took 0.5-20 ms and was 2 to 15 times faster than
HiGHS's solve (6-430 ms) on every seed, with the same ``G``; at 50x25 HiGHS was
faster on 3 of 10 ``scarce`` seeds, and on all of ``scarce`` 100x30. On random
instances built to be hard for it (equal values and demands, three path lengths, so
huge numbers of equally good target sets) the search was up to 4 times slower than
HiGHS at 10 targets (tens of ms), needed up to ~15000 augmentations at 12 and was
far slower from 15 on. So the search runs for ``N_t <=`` :data:`SEARCH_MAX_TARGETS`
(12), and in ``auto`` it gives up after :data:`SEARCH_MAX_AUGMENTATIONS` augmenting
paths (0.1-0.2 s; the ``compare`` worlds with ``N_t <= 12`` need at most ~150) and
the MILP solves the problem instead.

Exactness and determinism. HiGHS stops by default at a relative MIP gap of 1e-4, so
we set ``mip_rel_gap = 0``; what remains is HiGHS's absolute gap (1e-6) and its
integrality tolerance, far below any difference of benefit that matters. The search
is exact up to floating-point rounding of sums. Whichever solver ran, the benefit of
the returned assignment is recomputed with :func:`~analysis.objective.global_benefit`,
not read from the solver, so the optimum and every other method are scored by the
same arithmetic. Both solvers are deterministic: HiGHS for a given model (built in a
fixed, row-major order), the search because it breaks every tie by index (targets
by their rank then index, UAVs by index), so the same problem gives the same
assignment. Where several assignments are optimal the two solvers may pick
different ones; their ``G`` agree (the tests check it).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np

from analysis.objective import global_benefit
from protocol.problem import AllocationProblem, Assignment

BRUTE_FORCE_LIMIT = 1_000_000
"""Most assignments :func:`brute_force_optimum` will enumerate before refusing."""

SEARCH_MAX_TARGETS = 12
"""Most targets for which :func:`optimal_assignment` tries the scipy-free search first."""

SEARCH_MAX_AUGMENTATIONS = 2000
"""Augmenting paths the search may take (in ``auto``) before it hands over to the MILP."""

Method = Literal["auto", "search", "milp"]
"""Which exact solver :func:`optimal_assignment` runs (``auto``: by ``N_t``)."""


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


def optimal_assignment(problem: AllocationProblem, method: Method = "auto") -> Optimum:
    """Maximise the global benefit ``G`` exactly; Eq. 7 is not imposed.

    Parameters
    ----------
    problem : the allocation problem; ``cost_per_m`` and feasible ``path_length_m``
        must be non-negative.
    method : ``"auto"`` (the search when ``N_t <=`` :data:`SEARCH_MAX_TARGETS`, else
        the MILP; see the module docstring), ``"search"`` or ``"milp"`` to force one.

    Returns
    -------
    An :class:`Optimum` whose ``G`` is the maximum of ``G`` over all assignments.

    Raises
    ------
    ValueError : negative cost or path length, or an unknown ``method``.
    RuntimeError : HiGHS did not prove optimality (it always should: the all-reserve
        decision is feasible and ``G`` is bounded).
    """
    if method not in ("auto", "search", "milp"):
        raise ValueError(f"method must be 'auto', 'search' or 'milp', got {method!r}")
    _check_costs(problem)
    start = time.perf_counter()
    assignment: Assignment | None = None
    if method == "search":
        assignment = _search_assignment(problem)
    elif method == "auto" and problem.n_targets <= SEARCH_MAX_TARGETS:
        # None on a rare hard instance (over budget): HiGHS is faster there.
        assignment = _search_assignment(problem, SEARCH_MAX_AUGMENTATIONS)
    if assignment is None:
        assignment = _milp_assignment(problem)
    wall_s = time.perf_counter() - start
    return Optimum(assignment, global_benefit(problem, assignment), wall_s, "optimal")


class _Fill:
    """A min-cost filling of the struck targets, with its LP potentials, grown UAV by UAV.

    ``uav_target[i]`` is UAV ``i``'s target (-1: free); ``filled_j`` below counts the
    UAVs on ``j``. With ``r(j, i) = cost[j, i] - u[j] - v[i]`` the reduced cost, the
    invariants are ``r >= 0`` for every target ``j`` started so far (``inf`` on
    infeasible pairs), ``r = 0`` on every assigned pair, and ``v <= 0`` with ``v = 0``
    on every free UAV: dual feasibility and complementary slackness of the
    transportation LP ``min sum c f`` s.t. ``sum_i f_ij = filled_j``, ``sum_j f_ij <= 1``
    (the dual of ``<= 1`` is ``v_i <= 0``), so the filling is a min-cost one.
    """

    __slots__ = ("cost", "u", "uav_target", "v")

    def __init__(self, cost: np.ndarray) -> None:
        n_t, n_u = cost.shape
        self.cost = cost  # (N_t, N_u), inf where infeasible; shared, never written
        self.u = np.zeros(n_t)
        self.v = np.zeros(n_u)
        self.uav_target = np.full(n_u, -1, dtype=np.intp)

    def copy(self) -> _Fill:
        other = object.__new__(_Fill)
        other.cost = self.cost
        other.u = self.u.copy()
        other.v = self.v.copy()
        other.uav_target = self.uav_target.copy()
        return other

    def total_cost(self) -> float:
        busy = np.flatnonzero(self.uav_target >= 0)
        return float(self.cost[self.uav_target[busy], busy].sum())

    def add_uav(self, target: int) -> bool:
        """Give ``target`` one more UAV and re-optimise; False if none can be freed for it.

        One shortest augmenting path (Dijkstra on reduced costs) from ``target`` to a
        free UAV: target -> UAV on an unassigned pair, UAV -> its own target on an
        assigned one. A target is scanned once, when first reached; its UAVs are then
        settled with it (going on through them only returns to it), so a path takes at
        most one step per struck target. Ties go to the lowest UAV index. A target
        started here has ``u = 0``, which keeps ``r >= 0`` since cost ``>= 0`` and
        ``v <= 0``.
        """
        cost, u, v, uav_target = self.cost, self.u, self.v, self.uav_target
        n_u = v.shape[0]
        dist = np.full(n_u, np.inf)  # shortest reduced distance from `target` to each UAV
        came_from = np.full(n_u, -1, dtype=np.intp)  # target scanned just before the UAV
        done = np.zeros(n_u, dtype=bool)
        entered: dict[int, int] = {}  # scanned target -> UAV it was reached by (its own)
        scanned = [target]
        at, d = target, 0.0
        while True:
            own = uav_target == at
            dist[own] = d
            done |= own
            reach = (d - u[at]) + cost[at] - v
            better = (reach < dist) & ~done
            dist[better] = reach[better]
            came_from[better] = at
            open_dist = np.where(done, np.inf, dist)
            uav = int(open_dist.argmin())
            d = float(open_dist[uav])
            if d == math.inf:
                return False
            at = int(uav_target[uav])
            if at < 0:
                break
            entered[at] = uav
            scanned.append(at)
        # Potentials: every settled UAV and scanned target moves by (d - its distance);
        # reduced costs stay >= 0 and the whole path becomes tight. The free UAV that
        # ends the path is at distance d and keeps v = 0.
        settled = np.flatnonzero(done)
        v[settled] -= d - dist[settled]
        for j in scanned:
            u[j] += d - (0.0 if j == target else dist[entered[j]])
        # Augment: each UAV on the path moves to the target before it.
        while True:
            j = int(came_from[uav])
            uav_target[uav] = j
            if j == target:
                break
            uav = entered[j]
        return True


class _OverBudget(Exception):
    """The search needed more augmentations than it was allowed."""


def _search_assignment(
    problem: AllocationProblem, max_augmentations: int | None = None
) -> Assignment | None:
    """Exact optimum by branch and bound over struck targets (see the module docstring).

    Returns None, having given up, when it would need more than ``max_augmentations``
    augmenting paths (None: no limit).
    """
    n_u, n_t = problem.n_uavs, problem.n_targets
    none: Assignment = (None,) * n_u
    if n_u == 0 or n_t == 0:
        return none
    with np.errstate(invalid="ignore"):
        cost = np.where(problem.feasible, problem.cost_per_m * problem.path_length_m, np.inf).T
    cost = np.ascontiguousarray(cost, dtype=float)
    value = problem.value.astype(float)
    required = problem.required.astype(int)
    # p_j: the most target j can add to G (alone, on its cheapest feasible UAVs).
    cheapest = np.sort(cost, axis=1)
    worth: list[tuple[float, int, float]] = []
    for j in range(n_t):
        n = int(required[j])
        if n > n_u:
            continue
        p = float(value[j] - cheapest[j, :n].sum())
        if p > 0.0:  # also False for -inf (fewer than N_j UAVs can reach j) and NaN
            worth.append((-p / n, j, p))
    if not worth:
        return none
    worth.sort()
    order = [j for _, j, _ in worth]
    need = [int(required[j]) for j in order]
    depth_max = len(order)
    # bound[d][f]: most the targets order[d:] can add with f free UAVs (0/1 knapsack).
    bound = np.zeros((depth_max + 1, n_u + 1))
    for d in range(depth_max - 1, -1, -1):
        bound[d] = bound[d + 1]
        n, p = need[d], worth[d][2]
        bound[d, n:] = np.maximum(bound[d + 1, n:], bound[d + 1, : n_u + 1 - n] + p)
    bounds = bound.tolist()
    cost_ord = cost[order]
    value_ord = value[order]
    last = np.asarray(need) - 1

    def dual_bound(depth: int, v: np.ndarray, free: int) -> float:
        """The same knapsack with p_k(S) = V_k - (N_k smallest of cost_ik - v_i)."""
        fill = np.sort(cost_ord[depth:] - v, axis=1).cumsum(axis=1)
        gains = value_ord[depth:] - fill[np.arange(depth_max - depth), last[depth:]]
        most = np.zeros(free + 1)
        for p, n in zip(gains.tolist(), need[depth:], strict=True):
            if p > 0.0 and n <= free:
                most[n:] = np.maximum(most[n:], most[: free + 1 - n] + p)
        return float(most[free])

    best_g = 0.0  # all in reserve
    best: _Fill | None = None
    budget = math.inf if max_augmentations is None else max_augmentations

    def visit(depth: int, state: _Fill, free: int, struck_value: float, g: float) -> None:
        nonlocal best_g, best, budget
        if depth == depth_max or g + bounds[depth][free] <= best_g:
            return
        if depth > 0 and g + dual_bound(depth, state.v, free) <= best_g:
            return
        j, n = order[depth], need[depth]
        if n <= free:
            budget -= n
            if budget < 0:
                raise _OverBudget
            child = state.copy()
            if all(child.add_uav(j) for _ in range(n)):
                child_value = struck_value + float(value[j])
                child_g = child_value - child.total_cost()
                if child_g > best_g:
                    best_g, best = child_g, child
                visit(depth + 1, child, free - n, child_value, child_g)
        visit(depth + 1, state, free, struck_value, g)

    try:
        visit(0, _Fill(cost), n_u, 0.0, 0.0)
    except _OverBudget:
        return None
    if best is None:
        return none
    return tuple(None if j < 0 else int(j) for j in best.uav_target)


def _milp_assignment(problem: AllocationProblem) -> Assignment:
    """Exact optimum by the MILP of the module docstring, solved by HiGHS."""
    n_u, n_t = problem.n_uavs, problem.n_targets
    pairs = np.argwhere(problem.feasible)
    if len(pairs) == 0:
        return (None,) * n_u
    uav, tgt = pairs[:, 0], pairs[:, 1]
    n_f = len(pairs)
    # Columns: f for each feasible pair (row-major), then y for each target.
    cost = problem.cost_per_m * problem.path_length_m[uav, tgt]
    # scipy only here: importing scipy.optimize costs ~0.3 s (module docstring).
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
    return tuple(chosen)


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
