"""World description: frozen value types for UAVs, targets, limits and a scenario.

Every parameter the paper leaves open is a named field here, with its unit in the
name and its default in one place, so a scenario file can override any of them.
Coordinates are metres in an east-north-up frame (x east, y north, z up); a yaw of
pi/2 rad heads north. Ids are 1-based, as in the paper; array code uses the index
``k`` of a UAV or target in its scenario tuple (UAV number order == index order).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]

# Bounds a scenario must keep (file or built-in), each with its reason. Beyond them the
# arrays, the MILP or the geometry stop being meaningful long before Python fails.
MAX_UAVS = 5000
"""UAVs per scenario: the engagement holds N_u x N_t pairs, the simulator N_u agents."""
MAX_TARGETS = 1000
"""Targets per scenario (the same arrays; the MILP has a column per feasible pair)."""
MAX_COORDINATE_M = 1.0e6
"""|x|, |y|, |z| in metres: 1000 km, far beyond any swarm, far inside float precision."""
MAX_VALUE = 1.0e9
"""A target's damage income V_j: larger values swamp the MILP's tolerances."""
MAX_COST_PER_M = 1.0e6
"""The cost c per metre of path, likewise."""


@dataclass(frozen=True)
class UAVState:
    """One UAV at decision time (paper Table 2 gives speed, yaw and pitch).

    Parameters
    ----------
    id : int
        1-based UAV number; lower numbers win ties (paper section 4.2, point 2).
    position_m : (x, y, z) in metres.
    speed_mps : ground speed v_0 in m/s.
    yaw_rad : heading phi, counter-clockwise from east.
    pitch_rad : flight-path angle gamma (0 = level, negative = diving).
    """

    id: int
    position_m: Vec3
    speed_mps: float = 10.0
    yaw_rad: float = math.pi / 2
    pitch_rad: float = 0.0


@dataclass(frozen=True)
class KinematicLimits:
    """Bounds of the Eq. 8 point-mass model, shared by every UAV of a scenario.

    Table 2 gives the turn rate (1.1 rad/s) and the acceleration range "(5, 10)",
    read as (a_n, a_p) = (-5, +10) m/s^2 because Eq. 9 requires |a_n| < |a_p|.
    The paper gives no pitch-rate, dive-angle or speed limits; the defaults are ours.
    """

    max_turn_rate_radps: float = 1.1
    max_pitch_rate_radps: float = 1.0
    accel_min_mps2: float = -5.0
    accel_max_mps2: float = 10.0
    max_dive_rad: float = math.pi / 4
    v_min_mps: float = 5.0
    v_max_mps: float = 30.0


@dataclass(frozen=True)
class Target:
    """A ground target (paper Table 1).

    Parameters
    ----------
    id : 1-based target number.
    position_m : (x, y, z) in metres (z = 0 for ground targets).
    kind : "A" (high value) or "B" (low value); informative only.
    value : damage income V_j earned only if at least ``required`` UAVs strike it.
    required : N_j, UAVs needed to destroy the target (Eq. 3).
    """

    id: int
    position_m: Vec3
    kind: str
    value: float
    required: int


@dataclass(frozen=True)
class Scenario:
    """A complete world: UAVs, targets, limits, and the open parameters of the model.

    Parameters
    ----------
    name : short identifier (``paper``, ``swarmA``, a file stem ...).
    uavs, targets : tuples ordered by id.
    limits : kinematic limits of every UAV.
    detonation_multiple : b of Eq. 4; impact speed must be >= b * v_0.
    cost_per_m : c, the cost of one metre of planned path in the gain
        a_ij = V_j / N_j - c * L_ij (same unit as the target values).
    topology : default communication topology spec for ``netsim run``.
    description : one line for ``netsim scenarios``.
    """

    name: str
    uavs: tuple[UAVState, ...]
    targets: tuple[Target, ...]
    limits: KinematicLimits = field(default_factory=KinematicLimits)
    detonation_multiple: float = 2.0
    cost_per_m: float = 0.1
    topology: str = "complete"
    description: str = ""

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    @property
    def n_targets(self) -> int:
        return len(self.targets)

    @property
    def scarce(self) -> bool:
        """True when sum N_j exceeds the number of UAVs (Eq. 7 applies)."""
        return sum(t.required for t in self.targets) > len(self.uavs)
