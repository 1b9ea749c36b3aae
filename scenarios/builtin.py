"""Built-in scenarios: the paper's section 5.1 world, the six-UAV swarms of Eq. 19, random trials.

Every built-in is named by a string, so a run, a sweep row or a recording can say
which world it used and anyone can rebuild it: ``paper``, ``swarmA``, ``swarmB``,
``random:NUxNT`` and ``random:NUxNT:SEED``. :func:`get_scenario` also accepts the path
of a scenario file (see :mod:`scenarios.loader`).

Common to all built-ins: UAVs fly at ``ALTITUDE_M`` = 50 m (the paper says only "the
same altitude"; from 50 m the dive to a ground target stays within the default 45 deg
limit once the target is about 57 m away horizontally, pitch-over included, so targets
tens of metres ahead are strikable), with Table 2's state: 10 m/s, yaw pi/2 (heading
north, +y), pitch 0 -- the defaults of :class:`~scenarios.model.UAVState`. Targets are
on the ground (z = 0). Limits, ``detonation_multiple`` and ``cost_per_m`` are the model's
defaults.

``paper`` (section 5.1)
    Table 1's five targets and Table 2's 20 UAVs. Fig. 8, the start layout, is not in
    the text; ours is a line abreast south of the targets: UAV i at
    x = 10 (i - 1) m, y = 0, so UAVs 1..20 span x = 0..190 m west to east, covering the
    targets' x range (23..160 m), and the nearest target (T2, y = 61 m) lies 61 m ahead;
    every one of the 100 pairs is feasible (measured with ``netsim.engagement``).
    Default topology ``disk:25``: with 10 m spacing each UAV hears the two nearest on
    either side, the graph is connected and its diameter is 10 hops, so the decision
    really is multi-hop. (25 m sits between the 20 m and 30 m spacings, so no link
    depends on a rounding.)

``swarmA``, ``swarmB`` (section 4.1, Eq. 19)
    Six UAVs facing Table 1's targets; sum N_j = 8 > 6, so Eq. 7's priority rule binds.
    Figs. 4-5 are not in the text; the layout is chosen so that the unit-disk graph of
    radius 32 m on it *is* Eq. 19's matrix A: a chain 1-2, then 2 linked to the pair
    3-4, and each of 3, 4 leading one more UAV (3-5, 4-6). Positions (x, y) in metres:
    1 (40, -50), 2 (70, -50), 3 (95, -35), 4 (95, -65), 5 (120, -20), 6 (120, -80);
    every link is 29-30 m long and every non-link at least 51 m. Both scenarios share
    this layout; ``swarmB`` differs only in its topology, Eq. 19's matrix B (a
    subgraph of A: the links 1-2, 2-4 and 3-4 lost, leaving {1}, {2, 3, 5}, {4, 6}), so
    the two isolate the effect of the partition on one geometry.

``random:NUxNT[:SEED]`` (section 5.2's trials)
    Drawn with ``numpy.random.default_rng(SEED)`` (SEED defaults to 0; the scenario's
    name always carries it: ``random:20x10:0``). In draw order:

    1. Kinds: ceil(NT / 2) type A (V = 200, N = 2) and the rest type B (V = 100,
       N = 1), in random order -- Table 1's mix (3 A, 2 B), and a fixed sum N_j for a
       given size so trials of one size are comparable.
    2. Target positions, uniform in a square field of side ``TARGET_SPACING_M`` *
       sqrt(NT) (60 m per target, Table 1's density: five targets in about 140 m x
       140 m): x and y in [0, side].
    3. UAV positions, uniform in a square block of area NU * ``UAV_AREA_M2`` (one
       UAV per 20 m x 20 m), centred on the field's x range, its north edge on the
       field's south edge (y = 0). So the swarm faces the targets as in Fig. 8, and
       what differs between pairs is mostly path length, hence gain; but the front
       UAVs find the nearest targets too close to dive on from 50 m (Eq. 17 needs a
       horizontal leg of about 57 m with the default limits), so A_ij is not trivial.
       Measured with ``netsim.engagement`` over seeds 0-19: 95 % of pairs feasible
       at 20x10 (worst seed 88 %), 96 % at 30x10, 98 % at 50x15, 99 % at 200x20, and
       every target feasible for some UAV. (With the field 60 m further north, as in
       Table 1, every pair was feasible and A_ij played no part.)

    Positions are rounded to 0.1 m so that ``netsim scenarios show`` prints readable
    files; that is far below every length of the model. Default topology
    ``disk:R`` with R = ceil(sqrt(UAV_AREA_M2 * (ln NU + 11) / pi)) m, i.e. about
    ln NU + 11 neighbours on average. Measured with ``netsim.topology`` over seeds
    0-199: the start graph is connected in 97-99 % of draws for NU = 6, 20, 30, 50,
    200 (R = 41-46 m), with a mean diameter of 2, 3, 4, 5 and 10 hops. A plain Penrose
    threshold (ln NU + c with small c) under-connects these small swarms because of
    boundary effects; the constant 11 is fitted, and is the one knob to tune.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from scenarios.loader import ScenarioError, check_size, load_scenario
from scenarios.model import Scenario, Target, UAVState

ALTITUDE_M = 50.0
TARGET_SPACING_M = 60.0
UAV_AREA_M2 = 400.0
_DISK_DEGREE_OFFSET = 11.0

# Table 1's target types as (kind, damage income V_j, required N_j).
TYPE_A = ("A", 200.0, 2)
TYPE_B = ("B", 100.0, 1)


def _uav(uav_id: int, x_m: float, y_m: float) -> UAVState:
    """A UAV at the common altitude with Table 2's speed, yaw and pitch (model defaults)."""
    return UAVState(id=uav_id, position_m=(float(x_m), float(y_m), ALTITUDE_M))


def _target(target_id: int, x_m: float, y_m: float, kind: tuple[str, float, int]) -> Target:
    name, value, required = kind
    return Target(
        id=target_id,
        position_m=(float(x_m), float(y_m), 0.0),
        kind=name,
        value=value,
        required=required,
    )


def table1_targets() -> tuple[Target, ...]:
    """The five targets of the paper's Table 1 (ids 1-5, ground level).

    Returns
    -------
    Targets 1-5 with their types, coordinates (m), damage income and N_j.
    """
    rows = [
        (70, 110, TYPE_A),
        (110, 61, TYPE_A),
        (160, 198, TYPE_B),
        (23, 177, TYPE_A),
        (139, 117, TYPE_B),
    ]
    return tuple(_target(j, x, y, kind) for j, (x, y, kind) in enumerate(rows, start=1))


def paper_scenario() -> Scenario:
    """Section 5.1's world: Table 1's targets, Table 2's 20 UAVs in a line abreast.

    Returns
    -------
    The ``paper`` scenario (layout and topology in the module docstring).
    """
    return Scenario(
        name="paper",
        uavs=tuple(_uav(i, 10.0 * (i - 1), 0.0) for i in range(1, 21)),
        targets=table1_targets(),
        topology="disk:25",
        description="paper 5.1: Table 1 targets, 20 UAVs line abreast 10 m apart",
    )


_SWARM_LAYOUT_M = ((40, -50), (70, -50), (95, -35), (95, -65), (120, -20), (120, -80))


def swarm_scenario(variant: str) -> Scenario:
    """One of the six-UAV swarms of Eq. 19, facing Table 1's targets.

    Parameters
    ----------
    variant : ``"A"`` (connected) or ``"B"`` (partitioned into {1}, {2,3,5}, {4,6}).

    Returns
    -------
    The ``swarmA`` or ``swarmB`` scenario; the topology spec names the Eq. 19 matrix.
    """
    if variant not in ("A", "B"):
        raise ScenarioError(f"swarm variant: must be 'A' or 'B', got {variant!r}")
    connected = "connected" if variant == "A" else "partitioned {1},{2,3,5},{4,6}"
    return Scenario(
        name=f"swarm{variant}",
        uavs=tuple(_uav(i, x, y) for i, (x, y) in enumerate(_SWARM_LAYOUT_M, start=1)),
        targets=table1_targets(),
        topology=f"swarm{variant}",
        description=f"Eq. 19 swarm {variant}: 6 UAVs ({connected}), Table 1 targets",
    )


def disk_radius_m(n_uavs: int) -> float:
    """Unit-disk radius that keeps a random block of ``n_uavs`` UAVs connected in ~98 % of draws.

    Parameters
    ----------
    n_uavs : swarm size N_u >= 1, at ``UAV_AREA_M2`` square metres per UAV.

    Returns
    -------
    R in metres, rounded up to a whole metre (see the module docstring for the fit).
    """
    return float(
        math.ceil(math.sqrt(UAV_AREA_M2 * (math.log(n_uavs) + _DISK_DEGREE_OFFSET) / math.pi))
    )


def random_scenario(n_uavs: int, n_targets: int, seed: int = 0) -> Scenario:
    """A section 5.2-style random trial, drawn with ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    n_uavs : N_u >= 1.
    n_targets : N_t >= 1.
    seed : non-negative integer seed; the same triple always gives the same scenario.

    Returns
    -------
    The scenario ``random:{n_uavs}x{n_targets}:{seed}`` (model in the module docstring).
    """
    for field, value, low in (
        ("n_uavs", n_uavs, 1),
        ("n_targets", n_targets, 1),
        ("seed", seed, 0),
    ):
        if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < low:
            raise ScenarioError(
                f"random scenario {field}: must be an integer >= {low}, got {value!r}"
            )
    check_size(n_uavs, n_targets, f"random:{n_uavs}x{n_targets}")
    rng = np.random.default_rng(seed)
    is_type_a = rng.permutation(n_targets) < math.ceil(n_targets / 2)
    side_m = TARGET_SPACING_M * math.sqrt(n_targets)
    t_xy = rng.uniform(0.0, side_m, size=(n_targets, 2))
    block_m = math.sqrt(n_uavs * UAV_AREA_M2)
    west_m = (side_m - block_m) / 2
    u_xy = rng.uniform((west_m, -block_m), (west_m + block_m, 0.0), size=(n_uavs, 2))
    t_xy, u_xy = np.round(t_xy, 1), np.round(u_xy, 1)
    targets = tuple(
        _target(j, x, y, TYPE_A if a else TYPE_B)
        for j, ((x, y), a) in enumerate(zip(t_xy, is_type_a, strict=True), start=1)
    )
    return Scenario(
        name=f"random:{n_uavs}x{n_targets}:{seed}",
        uavs=tuple(_uav(i, x, y) for i, (x, y) in enumerate(u_xy, start=1)),
        targets=targets,
        topology=f"disk:{disk_radius_m(n_uavs):g}",
        description=f"random {n_uavs}x{n_targets} trial (paper 5.2), seed {seed}",
    )


@dataclass(frozen=True)
class BuiltinScenario:
    """One entry of the built-in registry.

    Parameters
    ----------
    name : registry key, the part of a scenario name before any ``:``.
    usage : how to name it, e.g. ``random:NUxNT[:SEED]``.
    description : one line for ``netsim scenarios``.
    examples : full names that ``netsim scenarios`` lists as rows.
    build : makes the scenario from the text after the first ``:`` (``None`` if absent).
    """

    name: str
    usage: str
    description: str
    examples: tuple[str, ...]
    build: Callable[[str | None], Scenario]


def _fixed(factory: Callable[[], Scenario]) -> BuiltinScenario:
    """A parameterless entry; its name and description are the scenario's own."""
    scenario = factory()

    def build(params: str | None) -> Scenario:
        if params is not None:
            raise ScenarioError(
                f"scenario {scenario.name!r} takes no parameters, got {scenario.name}:{params}"
            )
        return factory()

    return BuiltinScenario(
        scenario.name, scenario.name, scenario.description, (scenario.name,), build
    )


_RANDOM_PARAMS = re.compile(r"(\d+)x(\d+)(?::(\d+))?")


def _build_random(params: str | None) -> Scenario:
    match = _RANDOM_PARAMS.fullmatch(params or "")
    if match is None:
        raise ScenarioError(
            f"scenario 'random:{params or ''}': expected random:NUxNT or random:NUxNT:SEED "
            "(e.g. random:20x10:3)"
        )
    n_uavs, n_targets, seed = match.groups()
    return random_scenario(int(n_uavs), int(n_targets), int(seed or 0))


def _registry() -> Mapping[str, BuiltinScenario]:
    entries = [
        _fixed(paper_scenario),
        _fixed(lambda: swarm_scenario("A")),
        _fixed(lambda: swarm_scenario("B")),
        BuiltinScenario(
            "random",
            "random:NUxNT[:SEED]",
            "seeded trial like paper 5.2 (any NUxNT; SEED defaults to 0)",
            ("random:20x10", "random:30x10", "random:50x15", "random:200x20"),
            _build_random,
        ),
    ]
    return MappingProxyType({e.name: e for e in entries})


BUILTINS: Mapping[str, BuiltinScenario] = _registry()


def list_builtin() -> list[BuiltinScenario]:
    """The built-in registry entries, in listing order.

    Returns
    -------
    One :class:`BuiltinScenario` per name (``paper``, ``swarmA``, ``swarmB``, ``random``).
    """
    return list(BUILTINS.values())


def get_scenario(name: str) -> Scenario:
    """Resolve a scenario name: a built-in (with parameters) or the path of a TOML file.

    Parameters
    ----------
    name : ``paper``, ``swarmA``, ``swarmB``, ``random:NUxNT[:SEED]``, or a path. A
        built-in name wins over a file of the same name in the working directory;
        write ``./paper`` to load such a file.

    Returns
    -------
    The scenario.

    Raises
    ------
    ScenarioError
        Unknown name (the message lists the built-ins), bad parameters, or a bad file.
    """
    base, sep, params = name.partition(":")
    entry = BUILTINS.get(base)
    if entry is not None:
        return entry.build(params if sep else None)
    path = Path(name)
    if path.suffix == ".toml" or len(path.parts) > 1 or path.exists():
        return load_scenario(path)
    usages = ", ".join(e.usage for e in BUILTINS.values())
    raise ScenarioError(
        f"unknown scenario {name!r} (built-ins: {usages}; or the path of a .toml file)"
    )
