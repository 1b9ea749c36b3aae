"""What one decision is worth: every score of the comparison (the package docstring), and
the paper's Table 3 as a decision to score."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from analysis.objective import eq18_value, global_benefit, violations
from analysis.optimum import Optimum
from protocol.problem import AllocationProblem, Assignment


@dataclass(frozen=True)
class Score:
    """What one decision is worth, by every score of the comparison (module docstring).

    Attributes
    ----------
    G : global benefit, a UAV on a target it cannot strike counted as not striking.
    eq18 : the paper's Eq. 18 value.
    excess_cost : (G* - G) / (c sum L*); None when the optimum flies no path.
    struck_share : targets struck (by feasible members) / N_t.
    violations : number of broken constraints, Eq. 7 included.
    """

    G: float
    eq18: float
    excess_cost: float | None
    struck_share: float
    violations: int


PAPER_TABLE_3: Mapping[int, tuple[int, ...]] = MappingProxyType(
    {1: (5, 7, 14), 2: (1, 15), 3: (18,), 4: (9, 20), 5: (2, 8)}
)
"""The paper's Table 3 (section 5.1): target number -> the numbers of the UAVs on it."""


def paper_table3(problem: AllocationProblem) -> Assignment:
    """The paper's Table 3 decision as an assignment of ``problem``.

    Parameters
    ----------
    problem : the ``paper`` scenario's problem (its UAV and target ids are the paper's
        numbers; the start layout is ours, Fig. 8 not being in the text, so the same
        numbers stand for other positions: docs/model.md).

    Returns
    -------
    UAV k's target index, or None for the ten UAVs Table 3 leaves in reserve.

    Raises
    ------
    ValueError : ``problem`` lacks one of Table 3's UAV or target numbers.
    """
    uav_index = {u: k for k, u in enumerate(problem.uav_ids)}
    target_index = {t: j for j, t in enumerate(problem.target_ids)}
    assignment: list[int | None] = [None] * problem.n_uavs
    for target, uavs in PAPER_TABLE_3.items():
        for uav in uavs:
            if uav not in uav_index or target not in target_index:
                raise ValueError(f"Table 3's UAV {uav} on T{target} is not in this problem")
            assignment[uav_index[uav]] = target_index[target]
    return tuple(assignment)


def _strikable(problem: AllocationProblem, assignment: Assignment) -> Assignment:
    """The assignment with every UAV on a target it cannot strike sent to reserve."""
    return tuple(
        j if j is not None and problem.feasible[i, j] else None for i, j in enumerate(assignment)
    )


def score(problem: AllocationProblem, assignment: Assignment, optimum: Optimum) -> Score:
    """Score one decision against the exact optimum of the same problem.

    Parameters
    ----------
    problem : the allocation problem.
    assignment : the decision (target index or ``None`` per UAV), valid or not.
    optimum : :func:`~analysis.optimum.optimal_assignment` of ``problem``.

    Returns
    -------
    The :class:`Score`; its violations are those of ``assignment`` as decided.
    """
    flown = _strikable(problem, assignment)
    g = global_benefit(problem, flown)
    chosen = [(i, j) for i, j in enumerate(optimum.assignment) if j is not None]
    path_cost = problem.cost_per_m * sum(float(problem.path_length_m[i, j]) for i, j in chosen)
    counts = np.bincount([j for j in flown if j is not None], minlength=problem.n_targets)
    return Score(
        G=g,
        eq18=eq18_value(problem, assignment),
        excess_cost=(optimum.G - g) / path_cost if path_cost > 0 else None,
        struck_share=float(np.mean(counts >= problem.required)),
        violations=len(violations(problem, assignment)),
    )
