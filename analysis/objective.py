"""The global benefit of a strike decision and the check of its constraints.

Every method (DCSDM over a lossy network, the auction, PSO, the exact optimum) ends
with an assignment; this module says what that assignment is worth and what it
breaks, in the same way for all of them.

The objective
-------------
The benefit we report and optimise (DESIGN section 2) is

    G = sum_j V_j [n_j >= N_j]  -  c * sum_{i assigned} L_ij

with ``n_j`` the number of UAVs striking target ``j``. A target pays its damage income
``V_j`` only when at least ``N_j`` UAVs strike it (Eq. 3); every UAV that flies pays
for its path whether or not its target is destroyed, so a partly filled target is
pure loss and UAVs beyond ``N_j`` are waste. A UAV held in reserve costs nothing.
If any assigned pair is kinematically infeasible (``A_ij = 0``) the assignment has no
meaning and ``G`` is NaN, never a number that could be mistaken for a result.

Beside it we report the paper-literal Eq. 18 value ``sum_ij a_ij f_ij A_ij`` with the
per-pair net gain ``a_ij = V_j / N_j - c L_ij``. The two agree on every assignment that
fills each attacked target exactly; Eq. 18 credits ``V_j / N_j`` per UAV even on a
partly filled target and over-rewards over-filling, which is why ``G`` is the yardstick
and Eq. 18 is only the number to set beside the paper's tables. Infeasible pairs add
0 to Eq. 18, as ``A_ij = 0`` says.

The constraints
---------------
:func:`violations` lists, in words and with the scenario's 1-based ids, every UAV on
two or more targets (Eq. 5 read as ``<= 1``: a reserve UAV is allowed), every
infeasible pair (Eq. 16-18), every target attacked but under-filled (``0 < n_j < N_j``,
Eq. 3) or over-filled (``n_j > N_j``), and every breach of the priority rule (Eq. 7).

Eq. 7 as printed orders attack *times* by target value when UAVs are scarce
(``sum_j N_j > N_u``); what it means for a one-shot decision is that scarce UAVs go to
higher-value targets first. We check it only when the problem is scarce, and say
that an unstruck target ``j`` (``n_j < N_j``) breaks priority when

1. the UAVs *eligible* for ``j`` (feasible with a positive net gain ``a_ij > 0``, see
   :attr:`~protocol.problem.AllocationProblem.eligible`) that are unassigned or
   assigned only to targets of value ``< V_j`` number at least ``N_j``, and
2. at least one of them sits on a *struck* target of value ``< V_j``.

That is: lower-value targets took UAVs that, with the free ones, could have filled
``j``. UAVs on targets of equal value, or on ``j`` itself, are not counted as
available (a partial fill of ``j`` is already reported as under-filled), and a UAV
on a lower-value target that is not struck is counted as available but is not by
itself a breach: the breach is that a lower-value target was *served*.

Assignments are accepted in two forms everywhere: an
:data:`~protocol.problem.Assignment` tuple (target index or ``None`` per UAV) or an
``(N_u, N_t)`` 0/1 array. Only the array can put one UAV on two targets; that is what
the "two or more targets" check is for (rival methods such as PSO produce arrays).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from protocol.problem import AllocationProblem

AssignmentLike = Sequence[int | None] | np.ndarray
"""An :data:`~protocol.problem.Assignment` (or any sequence like it) or a 0/1 matrix."""


def assignment_matrix(problem: AllocationProblem, assignment: Sequence[int | None]) -> np.ndarray:
    """Turn an assignment tuple into the decision matrix ``f``.

    Parameters
    ----------
    problem : the allocation problem the assignment belongs to.
    assignment : one entry per UAV, the target index (0-based) it strikes or ``None``.

    Returns
    -------
    ``(N_u, N_t)`` int array with ``f[i, j] = 1`` iff UAV ``i`` strikes target ``j``.

    Raises
    ------
    ValueError : wrong length, or an entry that is neither ``None`` nor a target index.
    """
    if len(assignment) != problem.n_uavs:
        raise ValueError(
            f"assignment has {len(assignment)} entries, expected one per UAV ({problem.n_uavs})"
        )
    f = np.zeros((problem.n_uavs, problem.n_targets), dtype=int)
    for i, j in enumerate(assignment):
        if j is None:
            continue
        # bool is an int subclass; True as a target index is a bug, not target 1.
        if isinstance(j, bool) or not isinstance(j, int | np.integer):
            raise ValueError(f"assignment[{i}] = {j!r} is neither None nor a target index")
        if not 0 <= j < problem.n_targets:
            raise ValueError(
                f"assignment[{i}] = {j} is not a target index (0..{problem.n_targets - 1})"
            )
        f[i, j] = 1
    return f


def _decision_matrix(problem: AllocationProblem, f: AssignmentLike) -> np.ndarray:
    """Return ``f`` as a validated ``(N_u, N_t)`` int 0/1 array, whichever form it came in."""
    if not isinstance(f, np.ndarray):
        return assignment_matrix(problem, f)
    shape = (problem.n_uavs, problem.n_targets)
    if f.shape != shape:
        raise ValueError(f"decision matrix f has shape {f.shape}, expected {shape}")
    if not np.all((f == 0) | (f == 1)):
        raise ValueError("decision matrix f must contain only 0 and 1")
    return f.astype(int)


def global_benefit(problem: AllocationProblem, f: AssignmentLike) -> float:
    """Global benefit ``G = sum_j V_j [n_j >= N_j] - c sum_{assigned i} L_ij``.

    Parameters
    ----------
    problem : the allocation problem.
    f : an assignment tuple or an ``(N_u, N_t)`` 0/1 decision matrix.

    Returns
    -------
    ``G`` in units of damage income; NaN when any assigned pair is infeasible.
    """
    m = _decision_matrix(problem, f).astype(bool)
    if np.any(m & ~problem.feasible):
        return math.nan
    struck = m.sum(axis=0) >= problem.required
    path_m = float(problem.path_length_m[m].sum())
    return float(problem.value[struck].sum()) - problem.cost_per_m * path_m


def realised_benefit(
    value: np.ndarray, struck: Sequence[int], cost_per_m: float, flown_path_m: float
) -> float:
    """G as flown: ``sum_{j struck} V_j - c * (path the strikers flew)``.

    The same arithmetic as :func:`global_benefit`, on what happened instead of the plan:
    a target pays its ``V_j`` only if its strike counted (``netsim.flight.outcome`` decides
    that from the flight), and every striker pays for the path it really flew, from
    t = 0 (the straight flight while the swarm decided, any loiter, an aborted strike).

    Parameters
    ----------
    value : (N_t,) damage incomes V_j.
    struck : indices of the struck targets.
    cost_per_m : c.
    flown_path_m : total path of every UAV that was sent at a target, metres.

    Returns
    -------
    The realised benefit.
    """
    return float(sum(float(value[j]) for j in struck)) - cost_per_m * flown_path_m


def eq18_value(problem: AllocationProblem, f: AssignmentLike) -> float:
    """The paper-literal Eq. 18 objective ``sum_ij a_ij f_ij A_ij``.

    Parameters
    ----------
    problem : the allocation problem.
    f : an assignment tuple or an ``(N_u, N_t)`` 0/1 decision matrix.

    Returns
    -------
    The sum of net gains ``a_ij`` over assigned feasible pairs (infeasible pairs add 0).
    """
    m = _decision_matrix(problem, f).astype(bool) & problem.feasible
    return float(problem.gain[m].sum())


def violations(
    problem: AllocationProblem,
    f: AssignmentLike,
    *,
    priority: bool = True,
    lost: Iterable[int] = (),
) -> list[str]:
    """Every constraint the assignment breaks, one sentence each, with 1-based scenario ids.

    Parameters
    ----------
    problem : the allocation problem.
    f : an assignment tuple or an ``(N_u, N_t)`` 0/1 decision matrix.
    priority : also check Eq. 7 (see the module docstring for the precise rule); pass
        ``False`` to check only the structural constraints, e.g. for the exact optimum,
        which maximises ``G`` and does not impose Eq. 7.
    lost : indices of UAVs that could take no target (killed before they committed):
        Eq. 7 does not count them among the UAVs a higher-value target could have had.

    Returns
    -------
    A list of messages, empty when the assignment is valid. Order: UAVs on several
    targets, infeasible pairs (both by UAV), then filling and priority (by target).
    """
    m = _decision_matrix(problem, f).astype(bool)
    uav, tgt = problem.uav_ids, problem.target_ids
    found: list[str] = []
    for i in np.flatnonzero(m.sum(axis=1) >= 2):
        names = ", ".join(f"target {tgt[j]}" for j in np.flatnonzero(m[i]))
        found.append(f"UAV {uav[i]} is assigned to {int(m[i].sum())} targets ({names})")
    for i, j in np.argwhere(m & ~problem.feasible):
        found.append(f"UAV {uav[i]} is assigned to target {tgt[j]}, which it cannot strike")
    counts = m.sum(axis=0)
    for j, (n, need) in enumerate(zip(counts, problem.required, strict=True)):
        if 0 < n < need:
            found.append(f"target {tgt[j]} attacked but under-filled: {n} of {need} UAVs")
        elif n > need:
            found.append(f"target {tgt[j]} over-filled: {n} UAVs, {need} required")
    if priority and problem.scarce:
        found.extend(_priority_violations(problem, m, counts, sorted(lost)))
    return found


def _priority_violations(
    problem: AllocationProblem, m: np.ndarray, counts: np.ndarray, lost: list[int]
) -> list[str]:
    """Eq. 7 breaches of decision matrix ``m`` (bool) by the rule of the module docstring;
    UAVs in ``lost`` are available to no target."""
    value, required = problem.value, problem.required
    ids_u, ids_t = problem.uav_ids, problem.target_ids
    struck = counts >= required
    # Highest value a UAV is committed to (-inf in reserve): a UAV counts as available
    # for j only if everything it is on is worth less than j.
    top_value = np.where(m, value, -np.inf).max(axis=1, initial=-np.inf)
    top_value[lost] = np.inf
    found: list[str] = []
    for j in np.flatnonzero(~struck):
        lower_struck = struck & (value < value[j])
        available = problem.eligible[:, j] & (top_value < value[j])
        poached = available & (m & lower_struck).any(axis=1)
        if available.sum() < required[j] or not poached.any():
            continue
        uavs = ", ".join(str(ids_u[i]) for i in np.flatnonzero(poached))
        victims = np.flatnonzero((m[poached] & lower_struck).any(axis=0))
        targets = ", ".join(f"{ids_t[k]} (V={value[k]:g})" for k in victims)
        found.append(
            f"priority (Eq. 7) broken: target {ids_t[j]} (V={value[j]:g}) is not struck "
            f"although {int(available.sum())} UAVs eligible for it are free or on "
            f"lower-value targets (it needs {required[j]}), among them UAV {uavs} "
            f"on struck target {targets}"
        )
    return found


@dataclass(frozen=True)
class Evaluation:
    """What a decision is worth and what it breaks.

    Attributes
    ----------
    G : global benefit (NaN if an assigned pair is infeasible).
    eq18 : the paper-literal Eq. 18 value.
    G_opt : the exact optimum ``G*`` it is compared with, if given.
    ratio : ``G / G*``; ``None`` when ``G*`` is not given or ``G* <= 0`` (``G* = 0``
        means no target is worth striking, so there is nothing to be a fraction of;
        ``G*`` is never negative because the all-reserve decision has ``G = 0``).
        NaN when ``G`` is NaN.
    violations : every broken constraint, see :func:`violations` (Eq. 7 included).
    counts : number of UAVs on each target, in target index order.
    struck_target_ids : 1-based ids of targets with ``n_j >= N_j``.
    unassigned_uav_ids : 1-based ids of UAVs kept in reserve.
    """

    G: float
    eq18: float
    G_opt: float | None
    ratio: float | None
    violations: tuple[str, ...]
    counts: tuple[int, ...]
    struck_target_ids: tuple[int, ...]
    unassigned_uav_ids: tuple[int, ...]

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready dict; non-finite numbers become ``None`` (JSON has no NaN)."""

        def finite(x: float | None) -> float | None:
            return x if x is not None and math.isfinite(x) else None

        return {
            "benefit": {
                "G": finite(self.G),
                "G_opt": finite(self.G_opt),
                "ratio": finite(self.ratio),
                "eq18": finite(self.eq18),
            },
            "violations": list(self.violations),
            "counts": list(self.counts),
            "struck_target_ids": list(self.struck_target_ids),
            "unassigned_uav_ids": list(self.unassigned_uav_ids),
        }


def evaluate(
    problem: AllocationProblem,
    f: AssignmentLike,
    g_opt: float | None = None,
    lost: Iterable[int] = (),
) -> Evaluation:
    """Score a decision and check every constraint, Eq. 7 included.

    Parameters
    ----------
    problem : the allocation problem.
    f : an assignment tuple or an ``(N_u, N_t)`` 0/1 decision matrix.
    g_opt : the exact optimum ``G*`` of the same problem (see ``analysis.optimum``), or
        ``None`` if not computed.
    lost : UAVs killed before they committed (see :func:`violations`).

    Returns
    -------
    An :class:`Evaluation`; its ``ratio`` is ``None`` unless ``g_opt`` is positive.
    """
    m = _decision_matrix(problem, f)
    g = global_benefit(problem, m)
    counts = m.sum(axis=0)
    struck = counts >= problem.required
    return Evaluation(
        G=g,
        eq18=eq18_value(problem, m),
        G_opt=g_opt,
        ratio=g / g_opt if g_opt is not None and g_opt > 0 else None,
        violations=tuple(violations(problem, m, lost=lost)),
        counts=tuple(int(n) for n in counts),
        struck_target_ids=tuple(problem.target_ids[j] for j in np.flatnonzero(struck)),
        unassigned_uav_ids=tuple(problem.uav_ids[i] for i in np.flatnonzero(m.sum(axis=1) == 0)),
    )
