"""The allocation problem every decision method solves, as plain arrays.

An :class:`AllocationProblem` is what the engagement model (``netsim.flight.engagement``)
hands to the protocols and to the solvers in ``analysis``: no geometry, no time,
only who can strike what and what it is worth. Rows are UAVs, columns are targets,
both by index (index order is UAV/target number order, so "lower index wins a tie"
is the paper's "smaller number has priority").

An assignment is a tuple with one entry per UAV: the target index it strikes, or
``None`` for a UAV kept in reserve.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

Assignment = tuple[int | None, ...]


@dataclass(frozen=True, eq=False)
class AllocationProblem:
    """Gains and constraints of one decision.

    Parameters
    ----------
    value : (N_t,) float, damage income V_j.
    required : (N_t,) int, N_j >= 1.
    feasible : (N_u, N_t) bool, A_ij of Eq. 18 (kinematically strikable pairs).
    path_length_m : (N_u, N_t) float, planned path length L_ij; NaN where infeasible.
    gain : (N_u, N_t) float, a_ij = V_j / N_j - c * L_ij; NaN where infeasible, so that
        no solver can silently pick an infeasible pair and get a number for it.
    cost_per_m : c.
    uav_ids, target_ids : the scenario's 1-based ids, for reporting.
    """

    value: np.ndarray
    required: np.ndarray
    feasible: np.ndarray
    path_length_m: np.ndarray
    gain: np.ndarray
    cost_per_m: float
    uav_ids: tuple[int, ...]
    target_ids: tuple[int, ...]

    def __post_init__(self) -> None:
        n_u, n_t = self.feasible.shape
        for name in ("path_length_m", "gain"):
            if getattr(self, name).shape != (n_u, n_t):
                raise ValueError(f"{name} must have shape {(n_u, n_t)}")
        if self.value.shape != (n_t,) or self.required.shape != (n_t,):
            raise ValueError("value and required must have one entry per target")
        if len(self.uav_ids) != n_u or len(self.target_ids) != n_t:
            raise ValueError("uav_ids/target_ids do not match the array shapes")
        if np.any(self.required < 1):
            raise ValueError("every target needs at least one UAV")
        if np.any(np.isfinite(self.gain) != self.feasible):
            raise ValueError("gain must be finite exactly where the pair is feasible")

    @property
    def n_uavs(self) -> int:
        return self.feasible.shape[0]

    @property
    def n_targets(self) -> int:
        return self.feasible.shape[1]

    @property
    def scarce(self) -> bool:
        """True when sum N_j > N_u: Eq. 7's priority rule applies."""
        return int(self.required.sum()) > self.n_uavs

    @property
    def eligible(self) -> np.ndarray:
        """(N_u, N_t) bool: feasible pairs with a positive net gain (worth striking)."""
        return self.feasible & (np.nan_to_num(self.gain, nan=0.0) > 0.0)

    @classmethod
    def from_gains(
        cls,
        gain: Sequence[Sequence[float]] | np.ndarray,
        value: Sequence[float],
        required: Sequence[int],
        cost_per_m: float = 0.0,
    ) -> AllocationProblem:
        """Build a problem straight from a gain table (NaN = infeasible), for tests.

        Path lengths are derived from ``a_ij = V_j/N_j - c L_ij`` when ``cost_per_m``
        is positive, and set to zero otherwise.
        """
        g = np.asarray(gain, dtype=float)
        v = np.asarray(value, dtype=float)
        n = np.asarray(required, dtype=int)
        feasible = np.isfinite(g)
        if cost_per_m > 0:
            length = np.where(feasible, (v / n - g) / cost_per_m, np.nan)
        else:
            length = np.where(feasible, 0.0, np.nan)
        return cls._numbered(v, n, feasible, length, g, cost_per_m)

    @classmethod
    def from_lengths(
        cls,
        path_length_m: Sequence[Sequence[float]] | np.ndarray,
        value: Sequence[float],
        required: Sequence[int],
        cost_per_m: float,
    ) -> AllocationProblem:
        """Build a problem from a path-length table (NaN = infeasible), for tests.

        Gains follow from ``a_ij = V_j/N_j - c L_ij``; either dimension may be 0.
        """
        length = np.asarray(path_length_m, dtype=float)
        v = np.asarray(value, dtype=float)
        n = np.asarray(required, dtype=int)
        feasible = np.isfinite(length)
        gain = np.where(feasible, v / n - cost_per_m * length, np.nan)
        return cls._numbered(v, n, feasible, length, gain, cost_per_m)

    @classmethod
    def _numbered(
        cls,
        value: np.ndarray,
        required: np.ndarray,
        feasible: np.ndarray,
        path_length_m: np.ndarray,
        gain: np.ndarray,
        cost_per_m: float,
    ) -> AllocationProblem:
        """The problem with UAVs and targets numbered 1, 2, ... in table order."""
        n_u, n_t = feasible.shape
        return cls(
            value=value,
            required=required,
            feasible=feasible,
            path_length_m=path_length_m,
            gain=gain,
            cost_per_m=cost_per_m,
            uav_ids=tuple(range(1, n_u + 1)),
            target_ids=tuple(range(1, n_t + 1)),
        )
