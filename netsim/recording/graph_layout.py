"""A fixed layout of the communication graph, for the graph view.

The graph view's own force layout moves on every load and piles a line of UAVs onto
itself; :func:`graph_layout` draws hops as distances instead, turned and placed like
the UAVs on the map, the same in every recording of a run.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

LAYOUT_NODE_LIMIT = 300
"""A connected component of the graph up to this many UAVs is laid out by
:func:`stress_layout` (O(n^2) memory and time per step: 0.02 s for 100 UAVs, 0.2 s for
300 on a range graph, where networkx's Kamada-Kawai took 0.4 and 1 s); a larger one is
drawn at the UAVs' start positions."""

LAYOUT_TOLERANCE = 1e-7
""":func:`stress_layout` stops when a step lowers the energy by less than this share."""

LAYOUT_MAX_STEPS = 1000
""":func:`stress_layout` stops after this many steps (a line of 20 UAVs needs about 470)."""


def graph_layout(graph: nx.Graph, start_m: np.ndarray) -> np.ndarray:
    """Fixed 2-D positions of the communication graph's nodes, shape ``(n, 2)``.

    Each connected component is laid out by :func:`stress_layout` (Kamada-Kawai's
    energy: straight-line distances track hop counts, which spreads the nodes evenly: a
    chain of UAVs on a line becomes a readable curve), then rotated or mirrored onto its
    UAVs' start positions (least squares), scaled so that its mean edge has its mean
    geometric length, and centred on its UAVs. So the picture keeps the map's
    orientation, and the components of a partitioned swarm sit where they are. A single
    UAV, and every UAV of a component larger than :data:`LAYOUT_NODE_LIMIT`, sits at its
    start position. Deterministic: the layout starts from a circle, never from a random
    draw.

    Parameters
    ----------
    graph : nodes ``0 .. n-1``.
    start_m : ``(n, 2)`` start positions, metres.
    """
    start_m = np.asarray(start_m, dtype=float)
    out = start_m.copy()
    for members in nx.connected_components(graph):
        nodes = sorted(members)
        if len(nodes) < 2 or len(nodes) > LAYOUT_NODE_LIMIT:
            continue
        # A copy, not a view: shortest paths on a subgraph view filter every neighbour
        # lookup (20 s for a 200-UAV range graph, a second on the copy).
        component = graph.subgraph(nodes).copy()
        layout = stress_layout(component)
        target = start_m[nodes]
        index = {v: i for i, v in enumerate(nodes)}
        ends = np.array([(index[a], index[b]) for a, b in component.edges])
        centred = layout - layout.mean(axis=0)
        # Orthogonal Procrustes: the rotation (or mirror) that best maps layout onto start.
        u, _, vt = np.linalg.svd(centred.T @ (target - target.mean(axis=0)))
        own = mean_edge(layout, ends)
        # Coincident UAVs have no geometric edge length: keep the layout's own.
        scale = (mean_edge(target, ends) or own) / own
        out[nodes] = scale * centred @ (u @ vt) + target.mean(axis=0)
    return out


def stress_layout(graph: nx.Graph) -> np.ndarray:
    """2-D positions of a connected graph's nodes (in sorted order) by stress majorization.

    It minimises Kamada and Kawai's energy ``sum_{i<j} (|x_i - x_j| - d_ij)^2 / d_ij^2``
    (``d_ij`` the hop count) as networkx's ``kamada_kawai_layout`` does, but by the
    majorization of Gansner, Koren and North ("Graph drawing by stress majorization",
    2004) instead of scipy's quasi-Newton solver, so that recording a run needs no scipy
    (importing it costs about a third of a second, as much as a small run's work). Each
    step is the Guttman transform ``X <- L^+ B(X) X``, with ``L`` the Laplacian of the
    weights ``d_ij^-2`` and ``B(X)`` that of ``d_ij / |x_i - x_j|`` times the weights; it
    never raises the energy. It starts from the nodes on a circle, as networkx does
    (never from a random draw, so the picture is the same in every recording), and stops
    when a step gains less than :data:`LAYOUT_TOLERANCE` of the energy, or after
    :data:`LAYOUT_MAX_STEPS` steps.

    Parameters
    ----------
    graph : a connected graph of at least two nodes.

    Returns
    -------
    Positions, shape ``(n, 2)``, row k for the k-th node in sorted order; their scale is
    that of the hop counts (one hop, about one unit).
    """
    nodes = sorted(graph)
    n = len(nodes)
    index = {v: i for i, v in enumerate(nodes)}
    hops = np.zeros((n, n))
    for v, lengths in nx.all_pairs_shortest_path_length(graph):
        for u, length in lengths.items():
            hops[index[v], index[u]] = length
    off = ~np.eye(n, dtype=bool)
    weight = np.zeros((n, n))
    weight[off] = hops[off] ** -2.0
    laplacian = np.diag(weight.sum(axis=1)) - weight
    inverse = np.linalg.pinv(laplacian)
    angle = 2.0 * math.pi * np.arange(n) / n
    x = np.column_stack((np.cos(angle), np.sin(angle)))
    energy = math.inf
    for _ in range(LAYOUT_MAX_STEPS):
        squared = (x**2).sum(axis=1)
        span = np.sqrt(np.clip(squared[:, None] + squared[None, :] - 2.0 * x @ x.T, 0.0, None))
        now = float((weight * (span - hops) ** 2).sum()) / 2.0
        if energy - now <= LAYOUT_TOLERANCE * now:
            break
        energy = now
        with np.errstate(divide="ignore", invalid="ignore"):
            pull = np.where(span > 0.0, weight * hops / span, 0.0)
        np.fill_diagonal(pull, 0.0)
        x = inverse @ ((np.diag(pull.sum(axis=1)) - pull) @ x)
    return x


def mean_edge(points: np.ndarray, ends: np.ndarray) -> float:
    """Mean length of the edges ``ends`` (index pairs) between ``points``."""
    return float(np.linalg.norm(points[ends[:, 0]] - points[ends[:, 1]], axis=1).mean())
