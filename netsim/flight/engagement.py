"""The engagement table: what every UAV could do to every target, and what it is worth.

For each (UAV i, target j) pair the arc-tangent plan (:mod:`netsim.flight.kinematics`) gives the
feasibility A_ij (Eq. 16-17 made precise), the planned path length L_ij and the minimum
arrival time t_min_ij; the per-pair net gain is

    a_ij = V_j / N_j - c * L_ij

(DESIGN section 2: the target's income shared among the N_j UAVs it needs, minus the cost
of the planned path). Where a pair is infeasible, the path length, the time and the gain
are NaN rather than a number, so no solver can pick the pair and get a value for it; the
plan's geometry (and why it fails) stays available in :attr:`Engagement.plans`.

Everything is computed with one vectorised call over the ``(N_u, N_t)`` grid; a random
200 x 20 engagement takes milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from netsim.flight.plan import REASONS, ArcTangentPlan, PlanTable, plan_table
from protocol.problem import AllocationProblem
from scenarios.model import Scenario


@dataclass(frozen=True, eq=False)
class Engagement:
    """Feasibility, path lengths, times and gains of every (UAV, target) pair.

    Fields
    ------
    uav_ids, target_ids : the scenario's 1-based ids (rows and columns, in index order).
    value : (N_t,) damage income V_j.
    required : (N_t,) int, N_j.
    cost_per_m : c, the cost of one metre of planned path.
    plans : the full arc-tangent plans (geometry and reasons, also for infeasible pairs).
    feasible : (N_u, N_t) bool, A_ij.
    path_length_m : (N_u, N_t) planned path length L_ij (m); NaN where infeasible.
    t_min_s : (N_u, N_t) minimum arrival time (s) at maximal acceleration; NaN where
        infeasible.
    gain : (N_u, N_t) net gain a_ij = V_j / N_j - c L_ij; NaN where infeasible.
    """

    uav_ids: tuple[int, ...]
    target_ids: tuple[int, ...]
    value: np.ndarray
    required: np.ndarray
    cost_per_m: float
    plans: PlanTable
    feasible: np.ndarray
    path_length_m: np.ndarray
    t_min_s: np.ndarray
    gain: np.ndarray

    @cached_property
    def problem(self) -> AllocationProblem:
        """The allocation problem the decision methods solve (arrays shared, not copied)."""
        return AllocationProblem(
            value=self.value,
            required=self.required,
            feasible=self.feasible,
            path_length_m=self.path_length_m,
            gain=self.gain,
            cost_per_m=self.cost_per_m,
            uav_ids=self.uav_ids,
            target_ids=self.target_ids,
        )

    def plan(self, i: int, j: int) -> ArcTangentPlan:
        """The arc-tangent plan of UAV index ``i`` for target index ``j``."""
        return self.plans.plan(i, j)

    def reason(self, i: int, j: int) -> str:
        """Why UAV index ``i`` cannot strike target index ``j`` ("" if it can)."""
        return REASONS[int(self.plans.reason_code[i, j])]

    def rows(self) -> list[dict[str, int | bool | float]]:
        """One dict per pair, UAV-major, for ``engagement.csv``.

        Keys: ``uav``, ``target`` (1-based ids), ``feasible``, ``path_length_m``, ``t_min_s``,
        ``gain`` (floats are NaN where infeasible). Values are plain Python scalars.
        """
        return [
            {
                "uav": uav_id,
                "target": target_id,
                "feasible": bool(self.feasible[i, j]),
                "path_length_m": float(self.path_length_m[i, j]),
                "t_min_s": float(self.t_min_s[i, j]),
                "gain": float(self.gain[i, j]),
            }
            for i, uav_id in enumerate(self.uav_ids)
            for j, target_id in enumerate(self.target_ids)
        ]


def compute_engagement(scenario: Scenario) -> Engagement:
    """Plan every (UAV, target) pair of ``scenario`` and price it.

    Parameters
    ----------
    scenario : UAVs (level flight, speeds within the limits), targets, kinematic limits,
        detonation multiple b and path cost c (per metre).

    Returns
    -------
    The :class:`Engagement`, shape ``(scenario.n_uavs, scenario.n_targets)``.

    Raises
    ------
    ValueError
        naming the offending field, if a UAV state or a limit makes the plan undefined.
    """
    for target in scenario.targets:
        if target.required < 1:
            raise ValueError(f"target {target.id}: required must be >= 1, got {target.required}")
    targets_m = np.array([t.position_m for t in scenario.targets], dtype=float).reshape(-1, 3)
    plans = plan_table(scenario.uavs, targets_m, scenario.limits, scenario.detonation_multiple)
    value = np.array([t.value for t in scenario.targets], dtype=float)
    required = np.array([t.required for t in scenario.targets], dtype=int)
    feasible = plans.feasible
    path_length = np.where(feasible, plans.path_length_m, np.nan)
    return Engagement(
        uav_ids=tuple(u.id for u in scenario.uavs),
        target_ids=tuple(t.id for t in scenario.targets),
        value=value,
        required=required,
        cost_per_m=scenario.cost_per_m,
        plans=plans,
        feasible=feasible,
        path_length_m=path_length,
        t_min_s=np.where(feasible, plans.t_min_s, np.nan),
        gain=value / required - scenario.cost_per_m * path_length,
    )
