"""Built-in scenarios: the paper's section 5.1 world, the six-UAV swarms of Eq. 19, random trials.

Every built-in is named by a string, so a run, a sweep row or a recording can say
which world it used and anyone can rebuild it: ``paper``, ``swarmA``, ``swarmB``, and
the seeded families ``random:NUxNT[:SEED]`` (section 5.2's trials),
``scarce:NUxNT[:SEED]`` and ``constrained:NUxNT[:SEED]`` (worlds where Eq. 7 or the
attack constraints bind). :func:`get_scenario` also accepts the path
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
    every one of the 100 pairs is feasible (measured with ``netsim.flight.engagement``).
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
       Measured with ``netsim.flight.engagement`` over seeds 0-19: 95 % of pairs feasible
       at 20x10 (worst seed 88 %), 96 % at 30x10, 98 % at 50x15, 99 % at 200x20, and
       every target feasible for some UAV. (With the field 60 m further north, as in
       Table 1, every pair was feasible and A_ij played no part.)

    Positions are rounded to 0.1 m so that ``netsim scenarios show`` prints readable
    files; that is far below every length of the model. Default topology
    ``disk:R`` with R = ceil(sqrt(UAV_AREA_M2 * (ln NU + 11) / pi)) m, i.e. about
    ln NU + 11 neighbours on average. Measured with ``netsim.radio.topology`` over seeds
    0-199: the start graph is connected in 97-99 % of draws for NU = 6, 20, 30, 50,
    200 (R = 41-46 m), with a mean diameter of 2, 3, 4, 5 and 10 hops. A plain Penrose
    threshold (ln NU + c with small c) under-connects these small swarms because of
    boundary effects; the constant 11 is fitted, and is the one knob to tune.

``scarce:NUxNT[:SEED]`` (UAVs too few: Eq. 7 binds)
    The layout of ``random`` (same field, same block, same radius rule), but the
    targets ask for more UAVs than there are: sum N_j = max(NT, ceil(``SCARCE_DEMAND``
    * NU)) = 1.5 NU, so every draw has sum N_j > NU and a third of the demand at
    least goes unserved, and which targets to serve (Eq. 7) decides the benefit.
    Targets are drawn, not typed, so the benefit they pay per UAV differs from target
    to target: see "Drawn targets" below.

``constrained:NUxNT[:SEED]`` (the attack constraints bind)
    The swarm is already over the target area: the field of ``random`` (same side) is
    centred on the UAV block instead of north of it, so targets lie ahead of, among
    and behind the UAVs, and the attack constraints A_ij (Eq. 16-17: turning circle,
    Eq. 13 leg, and the dive from 50 m) rule out every pair whose target is within
    about 60 m. Measured with ``netsim.flight.engagement`` over seeds 0-49 (the seeds of
    ``netsim compare``): 35 % of the pairs infeasible at 20x10 (per seed 17-61 %), 34 %
    at 30x10 (20-55 %), 23 % at 50x15 (13-33 %), and 14 % at 200x20, where the block
    outgrows the ~60 m zone; the stated band at the study's sizes is a mean of 20-40 %
    and 10-65 % for every seed (tested on seeds 0-49). 96 % of the infeasible pairs
    fail the dive (Eq. 17), the rest the turning circle; 2 % of the targets at 20x10
    are out of every UAV's reach (none at the larger sizes). Demand is
    sum N_j = max(NT, ceil(``CONSTRAINED_DEMAND`` * NU))
    = 0.75 NU (not scarce, so only the constraints bind), with drawn targets.

    Why not a low altitude, as one might expect: at Table 2's 10 m/s the Eq. 13
    acceleration distance is only 15 m, and lowering the UAVs relaxes the dive (Eq. 17)
    much faster than it lets Eq. 13 bind. The same layout at ``altitude_m = 5`` (where
    Eq. 13, not the dive, is the binding leg) leaves only 3-4 % of the pairs
    infeasible (seeds 0-39 at 20x10, 30x10, 50x15), about two thirds of them by Eq. 13
    and the rest inside the turning circle (:func:`constrained_scenario` takes the
    altitude, so this can be checked).

Drawn targets (``scarce``, ``constrained``)
    In draw order: the demands N_j = 1 + a multinomial split of the remaining
    sum N_j - NT over the targets (equal odds), then a per-UAV share ``s_j`` uniform in
    ``SHARE_RANGE`` = [50, 150] (Table 1's 100 in the middle) and ``V_j = round(N_j
    s_j)``; so V_j / N_j differs from target to target (in Table 1 it is 100 for every
    target, and then which team to form is only a matter of path length). Then the
    target positions and the UAV positions, as for ``random``. ``kind`` is ``"drawn"``.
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
SCARCE_DEMAND = 1.5
"""sum N_j / N_u aimed at by ``scarce`` (any value above 1 makes Eq. 7 bind)."""
CONSTRAINED_DEMAND = 0.75
"""sum N_j / N_u aimed at by ``constrained``: enough UAVs, so only A_ij binds."""
SHARE_RANGE = (50.0, 150.0)
"""Range of the drawn per-UAV share V_j / N_j (Table 1: 100 for every target)."""

# Table 1's target types as (kind, damage income V_j, required N_j).
TYPE_A = ("A", 200.0, 2)
TYPE_B = ("B", 100.0, 1)


def _uav(uav_id: int, x_m: float, y_m: float, altitude_m: float = ALTITUDE_M) -> UAVState:
    """A UAV at the common altitude with Table 2's speed, yaw and pitch (model defaults)."""
    return UAVState(id=uav_id, position_m=(float(x_m), float(y_m), altitude_m))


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


def _check_family_args(family: str, n_uavs: int, n_targets: int, seed: int) -> None:
    """Refuse a non-integer or too small size or seed, and sizes beyond the model's bounds."""
    for field, value, low in (
        ("n_uavs", n_uavs, 1),
        ("n_targets", n_targets, 1),
        ("seed", seed, 0),
    ):
        if not isinstance(value, int | np.integer) or isinstance(value, bool) or value < low:
            raise ScenarioError(
                f"{family} scenario {field}: must be an integer >= {low}, got {value!r}"
            )
    check_size(n_uavs, n_targets, f"{family}:{n_uavs}x{n_targets}")


def _positions(
    rng: np.random.Generator, n_uavs: int, n_targets: int, *, field_on_swarm: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Target and UAV positions (x, y) in metres, rounded to 0.1 m, in that draw order.

    Parameters
    ----------
    rng : the scenario's generator.
    n_uavs, n_targets : N_u and N_t.
    field_on_swarm : False: the target field lies north of the UAV block (``random``,
        ``scarce``); True: it is centred on the block (``constrained``).

    Returns
    -------
    ``(t_xy, u_xy)``, shapes ``(N_t, 2)`` and ``(N_u, 2)``.
    """
    side_m = TARGET_SPACING_M * math.sqrt(n_targets)
    block_m = math.sqrt(n_uavs * UAV_AREA_M2)
    # The block is centred on the field's x range and its north edge is y = 0, so its
    # centre is at y = -block / 2; the centred field is shifted down onto it.
    south_m = -(block_m + side_m) / 2 if field_on_swarm else 0.0
    t_xy = rng.uniform((0.0, south_m), (side_m, south_m + side_m), size=(n_targets, 2))
    west_m = (side_m - block_m) / 2
    u_xy = rng.uniform((west_m, -block_m), (west_m + block_m, 0.0), size=(n_uavs, 2))
    return np.round(t_xy, 1), np.round(u_xy, 1)


def _build(
    name: str,
    description: str,
    targets: tuple[Target, ...],
    u_xy: np.ndarray,
    altitude_m: float = ALTITUDE_M,
) -> Scenario:
    """A seeded family member: UAVs at ``u_xy`` (Table 2's state), the disk:R topology."""
    uavs = tuple(_uav(i, x, y, altitude_m) for i, (x, y) in enumerate(u_xy, start=1))
    return Scenario(
        name=name,
        uavs=uavs,
        targets=targets,
        topology=f"disk:{disk_radius_m(len(uavs)):g}",
        description=description,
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
    _check_family_args("random", n_uavs, n_targets, seed)
    rng = np.random.default_rng(seed)
    is_type_a = rng.permutation(n_targets) < math.ceil(n_targets / 2)
    t_xy, u_xy = _positions(rng, n_uavs, n_targets, field_on_swarm=False)
    targets = tuple(
        _target(j, x, y, TYPE_A if a else TYPE_B)
        for j, ((x, y), a) in enumerate(zip(t_xy, is_type_a, strict=True), start=1)
    )
    return _build(
        f"random:{n_uavs}x{n_targets}:{seed}",
        f"random {n_uavs}x{n_targets} trial (paper 5.2), seed {seed}",
        targets,
        u_xy,
    )


def drawn_demands(
    rng: np.random.Generator, n_uavs: int, n_targets: int, demand_ratio: float
) -> tuple[np.ndarray, np.ndarray]:
    """Draw the targets' N_j and V_j with unequal V_j / N_j ("Drawn targets" above).

    Parameters
    ----------
    rng : the scenario's generator (two draws: the split of N_j, then the shares).
    n_uavs, n_targets : N_u and N_t.
    demand_ratio : sum N_j / N_u to aim at; the sum is
        ``max(N_t, ceil(demand_ratio * N_u))`` (every target needs at least one UAV).

    Returns
    -------
    ``(required, value)``: int N_j >= 1 and whole-number V_j >= 1, one per target.
    """
    total = max(n_targets, math.ceil(demand_ratio * n_uavs))
    required = 1 + rng.multinomial(total - n_targets, np.full(n_targets, 1.0 / n_targets))
    share = rng.uniform(*SHARE_RANGE, size=n_targets)
    value = np.maximum(1.0, np.round(required * share))
    return required, value


def _drawn_family(
    family: str,
    n_uavs: int,
    n_targets: int,
    seed: int,
    *,
    demand_ratio: float,
    field_on_swarm: bool,
    altitude_m: float,
    what: str,
) -> Scenario:
    """A ``scarce`` or ``constrained`` world: drawn targets, then the layout."""
    _check_family_args(family, n_uavs, n_targets, seed)
    rng = np.random.default_rng(seed)
    required, value = drawn_demands(rng, n_uavs, n_targets, demand_ratio)
    t_xy, u_xy = _positions(rng, n_uavs, n_targets, field_on_swarm=field_on_swarm)
    targets = tuple(
        Target(
            id=j,
            position_m=(float(x), float(y), 0.0),
            kind="drawn",
            value=float(v),
            required=int(n),
        )
        for j, ((x, y), v, n) in enumerate(zip(t_xy, value, required, strict=True), start=1)
    )
    return _build(
        f"{family}:{n_uavs}x{n_targets}:{seed}",
        f"{family} {n_uavs}x{n_targets} world ({what}), seed {seed}",
        targets,
        u_xy,
        altitude_m,
    )


def scarce_scenario(n_uavs: int, n_targets: int, seed: int = 0) -> Scenario:
    """A world with too few UAVs (sum N_j > N_u, Eq. 7 binds) and unequal V_j / N_j.

    Parameters
    ----------
    n_uavs, n_targets : N_u >= 1 and N_t >= 1.
    seed : non-negative integer seed of ``numpy.random.default_rng``.

    Returns
    -------
    The scenario ``scarce:{n_uavs}x{n_targets}:{seed}`` (module docstring); its sum N_j
    is ``max(N_t, ceil(1.5 N_u)) > N_u`` for every size and seed.
    """
    return _drawn_family(
        "scarce",
        n_uavs,
        n_targets,
        seed,
        demand_ratio=SCARCE_DEMAND,
        field_on_swarm=False,
        altitude_m=ALTITUDE_M,
        what="sum N_j > N_u",
    )


def constrained_scenario(
    n_uavs: int, n_targets: int, seed: int = 0, altitude_m: float = ALTITUDE_M
) -> Scenario:
    """A world where the attack constraints rule out a sizeable share of the pairs.

    Parameters
    ----------
    n_uavs, n_targets : N_u >= 1 and N_t >= 1.
    seed : non-negative integer seed of ``numpy.random.default_rng``.
    altitude_m : the UAVs' common altitude, m (the built-in name always uses
        ``ALTITUDE_M``; other values exist to measure why a low altitude does not
        make a constrained world, see the module docstring).

    Returns
    -------
    The scenario ``constrained:{n_uavs}x{n_targets}:{seed}``: the target field centred on
    the swarm, sum N_j = ``max(N_t, ceil(0.75 N_u))``, drawn targets.
    """
    return _drawn_family(
        "constrained",
        n_uavs,
        n_targets,
        seed,
        demand_ratio=CONSTRAINED_DEMAND,
        field_on_swarm=True,
        altitude_m=altitude_m,
        what="targets among and behind the UAVs",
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


_FAMILY_PARAMS = re.compile(r"(\d+)x(\d+)(?::(\d+))?")


def _family(
    family: str,
    factory: Callable[[int, int, int], Scenario],
    description: str,
    sizes: tuple[str, ...] = ("20x10", "30x10", "50x15"),
) -> BuiltinScenario:
    """A seeded family ``FAMILY:NUxNT[:SEED]``; ``netsim scenarios`` lists ``sizes``."""

    def build(params: str | None) -> Scenario:
        match = _FAMILY_PARAMS.fullmatch(params or "")
        if match is None:
            raise ScenarioError(
                f"scenario '{family}:{params or ''}': expected {family}:NUxNT or "
                f"{family}:NUxNT:SEED (e.g. {family}:20x10:3)"
            )
        n_uavs, n_targets, seed = match.groups()
        return factory(int(n_uavs), int(n_targets), int(seed or 0))

    return BuiltinScenario(
        family,
        f"{family}:NUxNT[:SEED]",
        description,
        tuple(f"{family}:{size}" for size in sizes),
        build,
    )


def _registry() -> Mapping[str, BuiltinScenario]:
    entries = [
        _fixed(paper_scenario),
        _fixed(lambda: swarm_scenario("A")),
        _fixed(lambda: swarm_scenario("B")),
        _family(
            "random",
            random_scenario,
            "seeded trial like paper 5.2 (any NUxNT; SEED defaults to 0)",
            ("20x10", "30x10", "50x15", "200x20"),
        ),
        _family("scarce", scarce_scenario, "random's layout, sum N_j = 1.5 N_u, unequal V_j/N_j"),
        _family(
            "constrained",
            constrained_scenario,
            "targets among/behind the UAVs, 23-35 % of pairs infeasible",
        ),
    ]
    return MappingProxyType({e.name: e for e in entries})


BUILTINS: Mapping[str, BuiltinScenario] = _registry()


def list_builtin() -> list[BuiltinScenario]:
    """The built-in registry entries, in listing order.

    Returns
    -------
    One :class:`BuiltinScenario` per name (``paper``, ``swarmA``, ``swarmB``, ``random``,
    ``scarce``, ``constrained``).
    """
    return list(BUILTINS.values())


def get_scenario(name: str) -> Scenario:
    """Resolve a scenario name: a built-in (with parameters) or the path of a TOML file.

    Parameters
    ----------
    name : ``paper``, ``swarmA``, ``swarmB``, ``random:NUxNT[:SEED]``,
        ``scarce:NUxNT[:SEED]``, ``constrained:NUxNT[:SEED]``, or a path. A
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
    if path.suffix == ".toml" or len(path.parts) > 1 or _exists(path):
        return load_scenario(path)
    usages = ", ".join(e.usage for e in BUILTINS.values())
    raise ScenarioError(
        f"unknown scenario {name!r} (built-ins: {usages}; or the path of a .toml file)"
    )


def _exists(path: Path) -> bool:
    """Whether ``path`` names something; a name the system refuses (too long, say) does not."""
    try:
        return path.exists()
    except OSError:
        return False
