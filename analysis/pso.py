"""Centralised particle-swarm baselines: PSO (paper Table 4) and VPSO (Table 5).

The paper compares DCSDM with "the standard PSO algorithm" and with an improved PSO
("VPSO", its reference [23]) whose only stated difference is an inertia weight damped by
0.98 per iteration. Both are centralised: one solver sees the whole
:class:`~protocol.problem.AllocationProblem`. The paper gives only the five (six) numbers
of Tables 4-5 and says that decisions are scored by Eq. 18; everything else is ours and
is stated here. There are two ways to handle the constraints, and both are offered,
because they answer different questions:

- **penalty** (``repair=False``, the default; ``pso``/``vpso`` in ``netsim compare``):
  the standard PSO of the paper. A particle is decoded as it is and scored by the
  paper's objective minus a static penalty for every broken constraint; nothing in the
  search knows the structure of the problem, and the result may break constraints.
- **repair** (``repair=True``; ``pso-repaired``/``vpso-repaired``): this project's
  problem-specific decoder makes every particle a valid assignment (steps below) and
  scores it by the global benefit G. It is a stronger baseline than the paper's, and
  it is ours.

Encoding (both)
    A particle is a point ``x`` in the box ``[0, N_t + 1]^{N_u}``: one continuous
    coordinate per UAV. UAV ``i`` is decoded to bin ``k = min(floor(x_i), N_t)``;
    bins ``0 .. N_t - 1`` mean "strike target k", bin ``N_t`` means "stay in reserve".
    Every bin is one unit wide, so the uniform initial swarm gives each target and the
    reserve the same prior share of UAVs. (The closed upper edge ``x_i = N_t + 1``
    belongs to the reserve bin, so clipping to the box never creates a new bin.) Eq. 5
    (one target per UAV) holds by construction.

Penalised fitness (``repair=False``)
    ``F = Eq18 - w * u`` with ``Eq18 = sum_i a_ij [x_i in bin j] A_ij`` (infeasible pairs
    add 0, as Eq. 18 says) and ``u`` the number of violation units, over the constraints
    that :func:`analysis.objective.violations` checks but counted per unit (the checker
    lists a badly filled target once): one per UAV on a target it cannot strike
    (``A_ij = 0``), ``|n_j - N_j|`` per attacked target that is under- or over-filled
    (``n_j`` counts every UAV on ``j``), and one per target whose priority is broken
    (Eq. 7, only when ``sum_j N_j > N_u`` and ``priority``). The default weight is
    ``w = max_j V_j`` per unit (:func:`default_penalty_weight`): one unit costs at least
    as much as any target is worth, so dropping a surplus member, releasing a partly
    filled team (its Eq. 18 credit is below ``V_j``) or removing an infeasible pair
    raises F unless the UAV it frees creates an Eq. 7 breach, which weighs as much as
    the unit removed (then the penalty may prefer an over-filled target to a priority
    breach). At a valid assignment ``Eq18 = G`` and ``F = G``. The
    returned decision is the raw decoding of the best position: it may break
    constraints (its G is then NaN when a pair is infeasible), and those breaches are
    what the comparison counts.

Repair (``repair=True``: decoded bins -> valid assignment), a pure function of the bins
    1. An infeasible pair (``A_ij`` false) is sent to reserve: it has no path and no gain.
    2. An over-filled target (more than ``N_j`` members) keeps the ``N_j`` members with
       the shortest planned path ``L_ij`` (ties: lower UAV index, the paper's priority
       rule) and sends the rest to reserve. Members beyond ``N_j`` add only cost, and of
       all ``N_j``-subsets the shortest paths cost least, so this is the best choice for
       G; when the gains are ``a_ij = V_j / N_j - c L_ij`` it is exactly "drop the
       members with the worst gain".
    3. A partly filled target (``0 < n_j < N_j``) is released: all its members go to
       reserve, because such a target earns nothing and its members only add cost
       (DESIGN: never attack a partly filled target).
    4. Priority (Eq. 7), only when UAVs are scarce (``sum_j N_j > N_u``): targets are
       visited in decreasing value (ties: lower index). An unstruck target ``j`` that
       its *available* UAVs -- eligible for ``j`` (feasible, ``a_ij > 0``) and in
       reserve or on a target worth less than ``V_j`` -- could fill is filled with
       ``N_j`` of them: reserve UAVs first (taking them costs no other target), then
       UAVs from lower-value targets, shortest path first in each group; a target that
       lost a member is released as in step 3. This is the rule
       :func:`analysis.objective.violations` checks, made constructive: a later (lower
       or equal value) step only ever shrinks the available set of a target already
       visited, so after one pass no unstruck target can be filled by free or
       lower-value UAVs and every decoded assignment satisfies Eq. 7.
    Steps 1-3 never lower G below that of the raw decoding (with infeasible pairs
    dropped); step 4 may, because Eq. 7 is a constraint and not part of G (the exact
    optimum in ``analysis.optimum`` does not impose it, so ``G <= G*`` still holds).
    Every repaired assignment has only feasible pairs, exactly 0 or ``N_j`` UAVs per
    target, and no priority breach; repair is idempotent (a repaired assignment written
    back as bin centres decodes to itself). Apart from the constructive Eq. 7 step, UAVs
    freed by repair are not re-placed on other targets: a greedy re-placement would make
    the baseline a hybrid rather than the paper's PSO.

    Repair is *Baldwinian*: a particle is scored by its repaired decoding, but its
    position is not overwritten. Because repair is deterministic, a stored personal or
    global best position always decodes to the assignment it was scored for, and the
    swarm keeps the diversity of raw positions.

Dynamics (global-best PSO, synchronous update)
    ``v <- w v + c1 r1 (pbest - x) + c2 r2 (gbest - x)``, ``x <- x + v``, with fresh
    ``r1, r2 ~ U(0, 1)`` per particle, per coordinate and per iteration, ``c1`` the
    cognitive and ``c2`` the social weight, and after each iteration ``w <- d w``
    (``d = 1`` for PSO, ``0.98`` for VPSO). With Table 4's ``w = 1.1 > 1`` the undamped
    swarm does not contract, so a velocity clamp is essential:
    ``|v| <= v_max = max_velocity_fraction * (N_t + 1)`` per coordinate (default 0.2,
    i.e. at most about a fifth of the bins per step, the customary 10-50 % of the range).
    Position bounds are absorbing walls: a coordinate that leaves the box is clipped to
    it and its velocity set to zero, so no particle wastes evaluations outside the box.
    Initial positions are uniform in the box, initial velocities uniform in
    ``[-v_max, v_max]``. A personal best is replaced only by a strictly better fitness,
    and the global best is the first particle holding the highest personal best, so ties
    resolve reproducibly toward lower particle numbers.

Every random draw comes from the caller's ``numpy.random.Generator``, in a fixed order
(initial positions, initial velocities, then ``r1`` and ``r2`` per iteration), so a run
of ``k`` iterations is the first ``k`` iterations of any longer run with the same seed.
The whole swarm is updated and scored with array operations; the only Python loops run
over iterations and, for the Eq. 7 step, over targets, never over particles or UAVs.
With the Table 4 parameters a 50 x 15 problem takes about 2-3 s of CPU with repair, and a
scarce one (where the Eq. 7 step runs) about 10 s; the penalised fitness is cheaper.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from analysis.objective import global_benefit
from protocol.problem import AllocationProblem, Assignment

VPSO_INERTIA_DAMPING = 0.98
"""Table 5: VPSO multiplies the inertia weight by this factor after every iteration."""


@dataclass(frozen=True)
class PSOResult:
    """Outcome of one PSO/VPSO run.

    Parameters
    ----------
    assignment : the decoding of the global best position (one target index or
        ``None`` per UAV): repaired, hence valid, with ``repair=True``; raw, and possibly
        breaking constraints, with the penalty.
    G : its global benefit (same unit as the target values); NaN when the assignment
        puts a UAV on a target it cannot strike (see :func:`~analysis.objective.global_benefit`).
    fitness : the fitness it was chosen by: ``G`` with repair, the penalised Eq. 18
        value without (equal to ``G`` when the assignment is valid).
    wall_s : wall-clock run time in seconds (not reproducible, unlike everything else).
    history : ``history[k]`` is the best fitness found after ``k`` iterations,
        ``k = 0 .. iterations`` (entry 0 is the initial swarm); non-decreasing.
    """

    assignment: Assignment
    G: float
    fitness: float
    wall_s: float
    history: tuple[float, ...]


def default_penalty_weight(problem: AllocationProblem) -> float:
    """The penalty per violation unit: the highest target value ``max_j V_j``.

    Parameters
    ----------
    problem : the allocation problem.

    Returns
    -------
    ``w`` of the penalised fitness (module docstring); 1 if there is no positive value.
    """
    return float(max(problem.value.max(initial=0.0), 1.0))


class _Swarm:
    """What both fitness functions need, built once per problem: decoding and counting.

    Columns are "extended" with the reserve appended as bin ``N_t`` (always feasible,
    zero path and gain, value ``-inf``), so looking a UAV's bin up is fancy indexing.
    """

    def __init__(self, problem: AllocationProblem, priority: bool) -> None:
        n_u, n_t = problem.n_uavs, problem.n_targets
        self.n_uavs = n_u
        self.n_targets = n_t
        self.required = problem.required.astype(np.int64)
        self.value = problem.value.astype(float)
        self.cost_per_m = float(problem.cost_per_m)
        reserve = np.ones((n_u, 1), dtype=bool)
        self.feasible = np.hstack([problem.feasible, reserve])
        self.eligible = problem.eligible
        length = np.where(problem.feasible, problem.path_length_m, 0.0)
        self.length_m = np.hstack([length, np.zeros((n_u, 1))])
        # Bin capacity; the reserve column never limits membership.
        self.capacity = np.append(self.required, n_u)
        self.bin_value = np.append(self.value, -np.inf)
        # Eq. 7 applies only when UAVs are scarce; targets by value, then index.
        serve = priority and problem.scarce
        self.priority_order = np.argsort(-self.value, kind="stable")[: n_t if serve else 0]

    def decode(self, positions: np.ndarray) -> np.ndarray:
        """Raw bins of a swarm, shape (P, N_u), values in 0..N_t (N_t = reserve).

        Parameters
        ----------
        positions : (P, N_u) particle positions inside the box ``[0, N_t + 1]``.
        """
        return np.minimum(np.floor(positions).astype(np.int64), self.n_targets)

    def members(self, bins: np.ndarray) -> np.ndarray:
        """Members per bin, shape (P, N_t + 1), by one bincount over offset bins."""
        n_p, width = bins.shape[0], self.n_targets + 1
        offset = bins + width * np.arange(n_p)[:, None]
        return np.bincount(offset.ravel(), minlength=n_p * width).reshape(n_p, width)

    def assignment(self, bins_row: np.ndarray) -> Assignment:
        """One particle's bins as an :data:`Assignment`."""
        return tuple(None if k == self.n_targets else int(k) for k in bins_row)


class _RepairedSwarm(_Swarm):
    """Decode, repair (module docstring, steps 1-4) and score by G a whole swarm at once.

    The repair order of every UAV inside every target (rank by path length, then index)
    is built once, so repair is one sort per swarm plus a short loop over the targets
    for the priority step.
    """

    def __init__(self, problem: AllocationProblem, priority: bool) -> None:
        super().__init__(problem, priority)
        n_u, n_t = problem.n_uavs, problem.n_targets
        # rank[i, j]: place of UAV i in target j's repair order (shortest path first;
        # lexsort is stable, so equal lengths keep the lower UAV index first).
        sort_key = np.where(problem.feasible, problem.path_length_m, np.inf)
        self.rank = np.zeros((n_u, n_t + 1), dtype=np.int64)
        for j in range(n_t):
            order = np.lexsort((np.arange(n_u), sort_key[:, j]))
            self.rank[order, j] = np.arange(n_u)
        self.rank[:, n_t] = np.arange(n_u)

    def bins(self, positions: np.ndarray) -> np.ndarray:
        """Repaired bins of a swarm, shape (P, N_u), values in 0..N_t (N_t = reserve).

        Parameters
        ----------
        positions : (P, N_u) particle positions inside the box ``[0, N_t + 1]``.
        """
        n_u, n_t = self.n_uavs, self.n_targets
        uav = np.arange(n_u)
        raw = self.decode(positions)
        raw = np.where(self.feasible[uav, raw], raw, n_t)
        # Sort every particle's UAVs by (bin, repair rank): members of one target become
        # a contiguous run, best first, and a member's place in its run decides whether
        # it fits within N_j.
        key = raw * n_u + self.rank[uav, raw]
        order = np.argsort(key, axis=1)
        sorted_bins = np.take_along_axis(raw, order, axis=1)
        run_start = np.ones(raw.shape, dtype=bool)
        run_start[:, 1:] = sorted_bins[:, 1:] != sorted_bins[:, :-1]
        first = np.maximum.accumulate(np.where(run_start, uav, 0), axis=1)
        place = np.empty_like(raw)
        np.put_along_axis(place, order, uav - first, axis=1)
        trimmed = np.where(place < self.capacity[raw], raw, n_t)
        return self._prioritise(self._release_partly_filled(trimmed))

    def _release_partly_filled(self, bins: np.ndarray) -> np.ndarray:
        """Send every member of a target with 0 < n_j < N_j to reserve."""
        members = self.members(bins)
        partly = (members > 0) & (members < self.capacity)
        partly[:, self.n_targets] = False
        return np.where(np.take_along_axis(partly, bins, axis=1), self.n_targets, bins)

    def _prioritise(self, bins: np.ndarray) -> np.ndarray:
        """Eq. 7 step: fill each unstruck target that the free or lower-value UAVs can fill.

        ``bins`` must hold only full or empty targets; so does the result.
        """
        reserve = self.n_targets
        for j in self.priority_order:
            # A UAV is available for j when eligible for it and in reserve or on a target
            # worth less than j (every UAV is on one bin, so its bin value is its top value).
            available = self.eligible[:, j] & (self.bin_value[bins] < self.value[j])
            empty = self.members(bins)[:, j] == 0
            rows = np.flatnonzero(empty & (available.sum(axis=1) >= self.required[j]))
            if rows.size == 0:
                continue
            sub = bins[rows]
            # Reserve UAVs first (taking them costs no other target), then UAVs taken
            # from lower-value targets; shortest path first within each group.
            key = np.where(
                available[rows],
                (sub != reserve) * self.n_uavs + self.rank[:, j],
                2 * self.n_uavs,
            )
            chosen = np.argsort(key, axis=1)[:, : self.required[j]]
            np.put_along_axis(sub, chosen, j, axis=1)
            bins[rows] = self._release_partly_filled(sub)
        return bins

    def fitness(self, bins: np.ndarray) -> np.ndarray:
        """Global benefit G of repaired bins, shape (P,)."""
        members = self.members(bins)[:, : self.n_targets]
        earned = (members >= self.required) @ self.value
        path_m = self.length_m[np.arange(self.n_uavs), bins].sum(axis=1)
        return earned - self.cost_per_m * path_m


class _PenalisedSwarm(_Swarm):
    """Score raw decodings by Eq. 18 minus ``w`` per violation unit (module docstring)."""

    def __init__(self, problem: AllocationProblem, priority: bool, penalty_weight: float) -> None:
        super().__init__(problem, priority)
        gain = np.where(problem.feasible, problem.gain, 0.0)
        self.gain = np.hstack([gain, np.zeros((problem.n_uavs, 1))])
        self.penalty_weight = penalty_weight

    def bins(self, positions: np.ndarray) -> np.ndarray:
        """Raw bins: the penalty method repairs nothing."""
        return self.decode(positions)

    def violation_units(self, bins: np.ndarray) -> np.ndarray:
        """Violation units ``u`` of raw bins, shape (P,), as the checker counts them."""
        uav = np.arange(self.n_uavs)
        infeasible = (~self.feasible[uav, bins]).sum(axis=1)
        members = self.members(bins)[:, : self.n_targets]
        misfilled = np.where(members > 0, np.abs(members - self.required), 0).sum(axis=1)
        return infeasible + misfilled + self._priority_breaches(bins, members)

    def _priority_breaches(self, bins: np.ndarray, members: np.ndarray) -> np.ndarray:
        """Targets per particle whose Eq. 7 priority is broken (the checker's rule).

        An unstruck target breaks it when the UAVs eligible for it that are free or on
        lower-value targets number at least N_j and one of them is on a struck
        lower-value target.
        """
        n_p = bins.shape[0]
        breaches = np.zeros(n_p, dtype=np.int64)
        struck = np.hstack([members >= self.required, np.zeros((n_p, 1), dtype=bool)])
        on_struck = np.take_along_axis(struck, bins, axis=1)
        # One target per UAV, so its bin's value is the highest value it is committed to.
        committed_value = self.bin_value[bins]
        for j in self.priority_order:
            available = self.eligible[:, j] & (committed_value < self.value[j])
            poached = (available & on_struck).any(axis=1)
            enough = available.sum(axis=1) >= self.required[j]
            breaches += ~struck[:, j] & enough & poached
        return breaches

    def fitness(self, bins: np.ndarray) -> np.ndarray:
        """Penalised fitness ``Eq18 - w u`` of raw bins, shape (P,)."""
        eq18 = self.gain[np.arange(self.n_uavs), bins].sum(axis=1)
        return eq18 - self.penalty_weight * self.violation_units(bins)


def penalised_fitness(
    problem: AllocationProblem,
    assignment: Assignment,
    *,
    priority: bool = True,
    penalty_weight: float | None = None,
) -> float:
    """The fitness the paper-faithful PSO/VPSO maximise, for one assignment.

    Parameters
    ----------
    problem : the allocation problem.
    assignment : target index or ``None`` per UAV (any assignment, valid or not).
    priority : count Eq. 7 breaches (when ``sum_j N_j > N_u``).
    penalty_weight : ``w`` per violation unit; None = :func:`default_penalty_weight`.

    Returns
    -------
    ``Eq18 - w u`` (module docstring): equal to ``G`` when the assignment is valid.
    """
    weight = default_penalty_weight(problem) if penalty_weight is None else penalty_weight
    swarm = _PenalisedSwarm(problem, priority, weight)
    bins = np.array([[swarm.n_targets if j is None else j for j in assignment]], dtype=np.int64)
    return float(swarm.fitness(bins)[0])


def _check_options(
    particles: int,
    iterations: int,
    inertia: float,
    social: float,
    cognitive: float,
    inertia_damping: float,
    max_velocity_fraction: float,
    penalty_weight: float | None,
) -> None:
    """Raise ValueError naming the first bad option."""
    for name, value in (("particles", particles), ("iterations", iterations)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer):
            raise ValueError(f"{name} must be an integer, got {value!r}")
    if particles < 1:
        raise ValueError(f"particles must be >= 1, got {particles}")
    if iterations < 0:
        raise ValueError(f"iterations must be >= 0, got {iterations}")
    for name, value in (("inertia", inertia), ("social", social), ("cognitive", cognitive)):
        if not math.isfinite(value) or value < 0:
            raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    if not 0 < inertia_damping <= 1:
        raise ValueError(f"inertia_damping must be in (0, 1], got {inertia_damping!r}")
    if not 0 < max_velocity_fraction <= 1:
        raise ValueError(f"max_velocity_fraction must be in (0, 1], got {max_velocity_fraction!r}")
    if penalty_weight is not None and not (math.isfinite(penalty_weight) and penalty_weight > 0):
        raise ValueError(f"penalty_weight must be a finite number > 0, got {penalty_weight!r}")


def pso(
    problem: AllocationProblem,
    rng: np.random.Generator,
    particles: int = 500,
    iterations: int = 1000,
    inertia: float = 1.1,
    social: float = 1.5,
    cognitive: float = 1.5,
    inertia_damping: float = 1.0,
    max_velocity_fraction: float = 0.2,
    priority: bool = True,
    repair: bool = False,
    penalty_weight: float | None = None,
) -> PSOResult:
    """Global-best PSO on the strike decision (defaults: paper Table 4, penalty fitness).

    Parameters
    ----------
    problem : the allocation problem (gains, feasibility, path lengths in m).
    rng : source of every random draw; the same seed gives the same result.
    particles : swarm size (Table 4: 500).
    iterations : number of velocity/position updates (Table 4: 1000).
    inertia : initial inertia weight w (Table 4: 1.1).
    social : weight c2 of the pull toward the global best (Table 4: 1.5).
    cognitive : weight c1 of the pull toward a particle's own best (Table 4: 1.5).
    inertia_damping : factor d applied after every iteration, ``w <- d w``
        (1 = plain PSO; 0.98 = VPSO, Table 5).
    max_velocity_fraction : velocity clamp per coordinate, as a fraction of the box
        width ``N_t + 1`` (in bins per iteration).
    priority : impose Eq. 7 when UAVs are scarce: as a penalty, or with ``repair`` as
        the constructive repair step; ``False`` leaves it out, so that, like the exact
        optimum, a high-value target may go unstruck.
    repair : False (default): the paper's PSO, raw decoding scored by the penalised
        Eq. 18 value; True: this project's repair, every particle made valid and
        scored by G (see the module docstring).
    penalty_weight : ``w`` per violation unit without repair; None =
        :func:`default_penalty_weight`. Ignored with ``repair``.

    Returns
    -------
    PSOResult with the best assignment found, its G and fitness, the wall time in s and
    the best-fitness history.
    """
    _check_options(
        particles,
        iterations,
        inertia,
        social,
        cognitive,
        inertia_damping,
        max_velocity_fraction,
        penalty_weight,
    )
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    started = time.perf_counter()
    swarm: _RepairedSwarm | _PenalisedSwarm
    if repair:
        swarm = _RepairedSwarm(problem, priority)
    else:
        weight = default_penalty_weight(problem) if penalty_weight is None else penalty_weight
        swarm = _PenalisedSwarm(problem, priority, weight)
    upper = float(problem.n_targets + 1)
    v_max = max_velocity_fraction * upper
    shape = (particles, problem.n_uavs)

    x = rng.uniform(0.0, upper, size=shape)
    v = rng.uniform(-v_max, v_max, size=shape)
    best_x = x.copy()
    best_f = swarm.fitness(swarm.bins(x))
    leader = int(np.argmax(best_f))
    history = [float(best_f[leader])]
    w = inertia
    for _ in range(iterations):
        r_own = rng.random(shape)
        r_swarm = rng.random(shape)
        v = w * v + cognitive * r_own * (best_x - x) + social * r_swarm * (best_x[leader] - x)
        np.clip(v, -v_max, v_max, out=v)
        x = x + v
        outside = (x < 0.0) | (x > upper)
        np.clip(x, 0.0, upper, out=x)
        v[outside] = 0.0
        f = swarm.fitness(swarm.bins(x))
        improved = f > best_f
        best_x[improved] = x[improved]
        best_f[improved] = f[improved]
        leader = int(np.argmax(best_f))
        history.append(float(best_f[leader]))
        w *= inertia_damping

    assignment = swarm.assignment(swarm.bins(best_x[leader : leader + 1])[0])
    return PSOResult(
        assignment=assignment,
        G=global_benefit(problem, assignment),
        fitness=float(best_f[leader]),
        wall_s=time.perf_counter() - started,
        history=tuple(history),
    )


def vpso(problem: AllocationProblem, rng: np.random.Generator, **options: Any) -> PSOResult:
    """PSO with damped inertia, ``w <- 0.98 w`` per iteration (paper Table 5).

    Parameters
    ----------
    problem, rng : as for :func:`pso`.
    **options : any keyword of :func:`pso` (``repair`` among them); ``inertia_damping``
        defaults to :data:`VPSO_INERTIA_DAMPING` instead of 1.

    Returns
    -------
    PSOResult, as for :func:`pso`.
    """
    options.setdefault("inertia_damping", VPSO_INERTIA_DAMPING)
    return pso(problem, rng, **options)
