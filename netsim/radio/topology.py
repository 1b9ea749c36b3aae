"""Who can hear whom: communication topologies as undirected networkx graphs.

Paper section 4.1 describes the swarm as an undirected graph G = (V, E): a vertex
per UAV, an edge per communication link, cooperation having no direction. Every
graph built here has the nodes ``0 .. n-1`` (UAV index order, which is UAV number
order) and no self-loops; an edge means the two UAVs hear each other directly.

Specs (``build_topology``)
--------------------------
``swarmA``, ``swarmB``
    The two six-UAV clusters of Eq. 19 / Figs. 4-5. Their adjacency matrices print a
    1 on the diagonal except B_22 = 0; a UAV's link to itself carries nothing, so the
    diagonal is ignored. A is connected; B has the components {1}, {2, 3, 5}, {4, 6}
    (1-based UAV numbers). Only defined for n == 6.
``complete``, ``line``, ``ring``
    Everyone linked / the path 0-1-...-(n-1) / the path closed into a cycle (for
    n == 2 the "ring" is a single link, for n == 1 it has no link).
``grid``
    A near-square lattice filled in index order: ``cols = ceil(sqrt(n))``, node k sits
    at row ``k // cols`` and column ``k % cols`` and is linked to its right and lower
    neighbours (the last row may be partial).
``er:P``
    Erdos-Renyi G(n, P): each of the n(n-1)/2 pairs linked independently with
    probability P, drawn from the caller's generator (may be disconnected).
``knn:K``
    Each node linked to its K nearest others by Euclidean distance of the positions,
    then symmetrised (an edge if either end counts the other among its K nearest),
    so every degree is at least K. Distance ties go to the lower index; K >= n is
    read as n - 1 (everyone), so a sweep over sizes never fails on small swarms.
``disk:R``
    Unit-disk graph: an edge wherever two UAVs are at most R metres apart.

Positions are used only by ``knn`` and ``disk``, but always fix ``n`` and are always
validated, so a spec can be swapped without changing the call.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import networkx as nx
import numpy as np

from netsim.errors import UserError

VALID_FORMS = (
    "swarmA, swarmB (n = 6), complete, line, ring, grid, "
    "er:P (0 <= P <= 1), knn:K (integer K >= 1), disk:R (metres, R > 0)"
)

# Eq. 19, upper triangles in 1-based UAV numbers (the matrices are symmetric).
_SWARM_EDGES_1BASED = {
    "swarmA": ((1, 2), (2, 3), (2, 4), (3, 4), (3, 5), (4, 6)),
    "swarmB": ((2, 3), (3, 5), (4, 6)),
}


class TopologyError(UserError, ValueError):
    """A topology spec or its inputs are invalid (also a :class:`UserError` for the CLI)."""


@dataclass(frozen=True)
class NetworkSummary:
    """Shape of a communication graph, as reported with every run.

    Attributes
    ----------
    nodes, edges : counts.
    components : connected components, each a sorted tuple of node indices, ordered
        by their smallest node.
    diameter : longest shortest path in hops, or ``None`` when the graph is not
        connected (a bound on how far any information must travel).
    connected : True when there is exactly one component.
    """

    nodes: int
    edges: int
    components: tuple[tuple[int, ...], ...]
    diameter: int | None
    connected: bool


def build_topology(spec: str, positions_m: np.ndarray, rng: np.random.Generator) -> nx.Graph:
    """Build the communication graph named by ``spec``.

    Parameters
    ----------
    spec : one of the forms in the module docstring (``"ring"``, ``"disk:250"`` ...).
    positions_m : (n, 3) array of UAV positions in metres; n is the number of UAVs.
    rng : source of every random draw (only ``er:P`` draws).

    Returns
    -------
    An undirected graph with nodes ``0 .. n-1`` and no self-loops.

    Raises
    ------
    TopologyError : unknown spec, bad parameter, or positions not of shape (n, 3).
    """
    positions = _validated_positions(positions_m)
    n = positions.shape[0]
    name, has_param, param = spec.partition(":")
    if name in _SWARM_EDGES_1BASED:
        if has_param:
            raise _bad_spec(spec)
        if n != 6:
            raise TopologyError(f"topology {name} is defined for 6 UAVs (Eq. 19), got {n}")
        edges = [(a - 1, b - 1) for a, b in _SWARM_EDGES_1BASED[name]]
    elif name in _FIXED:
        if has_param:
            raise _bad_spec(spec)
        edges = _FIXED[name](n)
    elif name in _PARAMETRISED and has_param:
        parse, build = _PARAMETRISED[name]
        edges = build(parse(spec, param), positions, rng)
    else:
        raise _bad_spec(spec)
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from(edges)
    return graph


RANGE_TOPOLOGIES = ("disk", "knn")
"""Spec names whose links follow the UAVs' positions (``netsim.swarm.mobility`` moves them)."""


def range_edges(spec: str, positions_m: np.ndarray) -> list[tuple[int, int]]:
    """The links of a range topology spec (``disk:R``, ``knn:K``) at ``positions_m``.

    The same links as :func:`build_topology` (as ``(a, b)`` pairs with ``a < b``), without
    building a graph: the moving-graph grid calls it every 10 ms. Raises TopologyError for
    any other spec.
    """
    name, _, param = spec.partition(":")
    if name not in RANGE_TOPOLOGIES:
        raise _bad_spec(spec, "not a range topology")
    parse, build = _PARAMETRISED[name]
    edges = build(parse(spec, param), _validated_positions(positions_m), None)
    if name == "disk":
        return edges  # already (a, b) with a < b, in order
    return sorted({(min(a, b), max(a, b)) for a, b in edges})


def describe_network(graph: nx.Graph) -> NetworkSummary:
    """Summarise ``graph``: sizes, components, diameter (hops) and connectedness."""
    components = tuple(sorted(tuple(sorted(c)) for c in nx.connected_components(graph)))
    connected = len(components) == 1
    return NetworkSummary(
        nodes=graph.number_of_nodes(),
        edges=graph.number_of_edges(),
        components=components,
        diameter=nx.diameter(graph) if connected else None,
        connected=connected,
    )


def _validated_positions(positions_m: np.ndarray) -> np.ndarray:
    positions = np.asarray(positions_m, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3 or positions.shape[0] < 1:
        raise TopologyError(
            f"positions_m must have shape (n, 3) with n >= 1, got {positions.shape}"
        )
    if not np.all(np.isfinite(positions)):
        raise TopologyError("positions_m must be finite")
    return positions


def _bad_spec(spec: str, why: str = "") -> TopologyError:
    reason = f" ({why})" if why else ""
    return TopologyError(f"invalid topology {spec!r}{reason}; valid forms: {VALID_FORMS}")


def _complete(n: int) -> list[tuple[int, int]]:
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def _line(n: int) -> list[tuple[int, int]]:
    return [(i, i + 1) for i in range(n - 1)]


def _ring(n: int) -> list[tuple[int, int]]:
    return _line(n) + ([(n - 1, 0)] if n > 2 else [])


def _grid(n: int) -> list[tuple[int, int]]:
    cols = math.ceil(math.sqrt(n))
    right = [(k, k + 1) for k in range(n - 1) if (k + 1) % cols != 0]
    down = [(k, k + cols) for k in range(n - cols)]
    return right + down


def _probability(spec: str, text: str) -> float:
    try:
        p = float(text)
    except ValueError:
        raise _bad_spec(spec, f"P must be a number, got {text!r}") from None
    if not 0.0 <= p <= 1.0:
        raise _bad_spec(spec, f"P must be in [0, 1], got {text}")
    return p


def _neighbour_count(spec: str, text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise _bad_spec(spec, f"K must be an integer, got {text!r}") from None
    if k < 1:
        raise _bad_spec(spec, f"K must be >= 1, got {k}")
    return k


def _radius(spec: str, text: str) -> float:
    try:
        r = float(text)
    except ValueError:
        raise _bad_spec(spec, f"R must be a number of metres, got {text!r}") from None
    if not (math.isfinite(r) and r > 0.0):
        raise _bad_spec(spec, f"R must be a finite distance > 0 m, got {text}")
    return r


def _erdos_renyi(p: float, positions: np.ndarray, rng: np.random.Generator) -> list:
    n = positions.shape[0]
    i, j = np.triu_indices(n, k=1)
    linked = rng.random(i.size) < p
    return list(zip(i[linked].tolist(), j[linked].tolist(), strict=True))


def _distances_m(positions: np.ndarray) -> np.ndarray:
    # Coordinate by coordinate, summed in the order ``np.linalg.norm(..., axis=-1)`` sums
    # (so the distances are bit for bit the same), without its (N, N, 3) temporary: the
    # moving-graph grid calls this every 10 ms, and at 1,000 UAVs that is 7x faster.
    squared = np.zeros((positions.shape[0],) * 2)
    for column in positions.T:
        difference = column[:, None] - column[None, :]
        squared += difference * difference
    return np.sqrt(squared)


def _k_nearest(k: int, positions: np.ndarray, rng: np.random.Generator | None) -> list:
    n = positions.shape[0]
    k = min(k, n - 1)
    distances = _distances_m(positions)
    np.fill_diagonal(distances, np.inf)
    # A stable sort keeps equal distances in index order: ties go to the lower index.
    nearest = np.argsort(distances, axis=1, kind="stable")[:, :k]
    return [(i, int(j)) for i in range(n) for j in nearest[i]]


def _unit_disk(radius_m: float, positions: np.ndarray, rng: np.random.Generator | None) -> list:
    """Pairs ``(a, b)``, ``a < b``, at most ``radius_m`` apart, sorted."""
    i, j = np.nonzero(np.triu(_distances_m(positions) <= radius_m, k=1))
    return list(zip(i.tolist(), j.tolist(), strict=True))


_FIXED: dict[str, Callable[[int], list[tuple[int, int]]]] = {
    "complete": _complete,
    "line": _line,
    "ring": _ring,
    "grid": _grid,
}

_PARAMETRISED: dict[str, tuple[Callable, Callable]] = {
    "er": (_probability, _erdos_renyi),
    "knn": (_neighbour_count, _k_nearest),
    "disk": (_radius, _unit_disk),
}
