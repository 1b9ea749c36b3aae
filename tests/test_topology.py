"""Topologies: the paper's Eq. 19 graphs, generated families, spec errors, summaries."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netsim.errors import UserError
from netsim.radio.topology import TopologyError, build_topology, describe_network, range_edges

SETTINGS = settings(max_examples=40, deadline=None)


def _positions(n: int, seed: int = 0, spread_m: float = 1000.0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, spread_m, size=(n, 3))


def _edges(graph: nx.Graph) -> set[tuple[int, int]]:
    return {tuple(sorted(e)) for e in graph.edges}


def _from_matrix(rows: list[str]) -> set[tuple[int, int]]:
    """Edges of an adjacency matrix typed row by row, diagonal ignored."""
    return {
        (i, j)
        for i, row in enumerate(rows)
        for j, bit in enumerate(row.split())
        if bit == "1" and i < j
    }


# Eq. 19 exactly as the paper prints it (B_22 = 0 included).
EQ19_A = ["1 1 0 0 0 0", "1 1 1 1 0 0", "0 1 1 1 1 0", "0 1 1 1 0 1", "0 0 1 0 1 0", "0 0 0 1 0 1"]
EQ19_B = ["1 0 0 0 0 0", "0 0 1 0 0 0", "0 1 1 0 1 0", "0 0 0 1 0 1", "0 0 1 0 1 0", "0 0 0 1 0 1"]


def test_swarm_a_has_the_eq19_edges_and_is_connected() -> None:
    graph = build_topology("swarmA", _positions(6), np.random.default_rng(0))
    assert sorted(graph.nodes) == list(range(6))
    assert _edges(graph) == _from_matrix(EQ19_A)
    summary = describe_network(graph)
    assert summary.connected
    assert summary.components == ((0, 1, 2, 3, 4, 5),)
    # UAV 1 to UAV 5 (or 6) is 1-2-3-5: three hops, the longest in Figure 4.
    assert summary.diameter == 3


def test_swarm_b_is_the_three_eq19_components() -> None:
    graph = build_topology("swarmB", _positions(6), np.random.default_rng(0))
    assert _edges(graph) == _from_matrix(EQ19_B)
    assert not any(graph.has_edge(v, v) for v in graph)
    summary = describe_network(graph)
    one_based = [[v + 1 for v in c] for c in summary.components]
    assert one_based == [[1], [2, 3, 5], [4, 6]]
    assert not summary.connected
    assert summary.diameter is None


@pytest.mark.parametrize("spec", ["swarmA", "swarmB"])
def test_swarms_need_six_uavs(spec: str) -> None:
    with pytest.raises(TopologyError, match="6 UAVs"):
        build_topology(spec, _positions(5), np.random.default_rng(0))


@given(n=st.integers(1, 40))
@SETTINGS
def test_complete_line_ring_sizes_and_diameters(n: int) -> None:
    rng = np.random.default_rng(0)
    positions = _positions(n)
    complete = describe_network(build_topology("complete", positions, rng))
    line = describe_network(build_topology("line", positions, rng))
    ring = describe_network(build_topology("ring", positions, rng))
    assert complete.edges == n * (n - 1) // 2
    assert line.edges == n - 1
    assert ring.edges == (n if n > 2 else n - 1)
    assert complete.diameter == (1 if n > 1 else 0)
    assert line.diameter == n - 1
    assert ring.diameter == n // 2
    assert complete.connected and line.connected and ring.connected


@given(n=st.integers(1, 60))
@SETTINGS
def test_grid_links_exactly_lattice_neighbours(n: int) -> None:
    graph = build_topology("grid", _positions(n), np.random.default_rng(0))
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    assert rows <= cols <= rows + 1  # near-square
    cell = {k: divmod(k, cols) for k in range(n)}
    expected = {
        (a, b)
        for a in range(n)
        for b in range(a + 1, n)
        if abs(cell[a][0] - cell[b][0]) + abs(cell[a][1] - cell[b][1]) == 1
    }
    assert _edges(graph) == expected
    assert nx.is_connected(graph)


def test_erdos_renyi_extremes_and_density() -> None:
    rng = np.random.default_rng(1)
    assert build_topology("er:0", _positions(10), rng).number_of_edges() == 0
    assert build_topology("er:1", _positions(10), rng).number_of_edges() == 45
    n, p = 200, 0.1
    pairs = n * (n - 1) // 2
    edges = build_topology(f"er:{p}", _positions(n), rng).number_of_edges()
    assert abs(edges - p * pairs) < 5 * math.sqrt(pairs * p * (1 - p))


def test_erdos_renyi_is_reproducible_from_the_generator() -> None:
    positions = _positions(30)

    def edges(seed: int) -> set[tuple[int, int]]:
        return _edges(build_topology("er:0.3", positions, np.random.default_rng(seed)))

    assert edges(7) == edges(7)
    assert edges(7) != edges(8)


@given(n=st.integers(2, 30), k=st.integers(1, 35), seed=st.integers(0, 10**6))
@SETTINGS
def test_knn_links_each_node_to_its_k_nearest_and_nothing_else(n: int, k: int, seed: int) -> None:
    positions = _positions(n, seed)
    graph = build_topology(f"knn:{k}", positions, np.random.default_rng(0))
    k_eff = min(k, n - 1)

    def nearest(i: int) -> set[int]:
        # Brute force with the same tie rule: by distance, then by index.
        others = sorted(
            (float(np.linalg.norm(positions[i] - positions[j])), j) for j in range(n) if j != i
        )
        return {j for _, j in others[:k_eff]}

    chosen = {i: nearest(i) for i in range(n)}
    expected = {tuple(sorted((i, j))) for i in range(n) for j in chosen[i]}
    assert _edges(graph) == expected
    assert min(d for _, d in graph.degree) >= k_eff


@given(n=st.integers(1, 30), radius_m=st.floats(1.0, 2000.0), seed=st.integers(0, 10**6))
@SETTINGS
def test_disk_links_pairs_within_range(n: int, radius_m: float, seed: int) -> None:
    positions = _positions(n, seed)
    graph = build_topology(f"disk:{radius_m!r}", positions, np.random.default_rng(0))
    expected = {
        (i, j)
        for i in range(n)
        for j in range(i + 1, n)
        if math.dist(positions[i], positions[j]) <= radius_m
    }
    assert _edges(graph) == expected
    assert graph.number_of_nodes() == n


@pytest.mark.parametrize("spec", ["disk:48", "disk:5", "knn:4"])
def test_range_links_are_those_of_numpys_norm_bit_for_bit(spec: str) -> None:
    """The moving-graph grid's fast distances give exactly the links of
    ``np.linalg.norm``, including pairs at exactly the range (3-4-5 apart)."""
    positions = _positions(400, seed=3, spread_m=500.0)
    positions[:2] = [[100.0, 100.0, 100.0], [103.0, 104.0, 100.0]]  # exactly 5 m apart
    distances = np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=-1)
    name, _, param = spec.partition(":")
    if name == "disk":
        expected = {
            (i, j) for i, j in zip(*np.nonzero(distances <= float(param)), strict=True) if i < j
        }
    else:
        np.fill_diagonal(distances, np.inf)
        nearest = np.argsort(distances, axis=1, kind="stable")[:, : int(param)]
        expected = {tuple(sorted((i, int(j)))) for i in range(400) for j in nearest[i]}
    edges = range_edges(spec, positions)
    assert edges == sorted(expected)  # (a, b) with a < b, in order
    assert spec != "disk:5" or (0, 1) in edges  # exactly at range: linked


@pytest.mark.parametrize(
    "spec",
    ["nosuch", "er:1.5", "knn:0", "disk:-3", "er:abc", "knn:2.5", "disk:0", "er", "ring:3", ""],
)
def test_bad_specs_name_the_valid_forms(spec: str) -> None:
    with pytest.raises(TopologyError) as info:
        build_topology(spec, _positions(6), np.random.default_rng(0))
    message = str(info.value)
    assert "\n" not in message
    assert repr(spec) in message
    for form in ("swarmA", "complete", "er:P", "knn:K", "disk:R"):
        assert form in message
    assert isinstance(info.value, ValueError) and isinstance(info.value, UserError)


@pytest.mark.parametrize("shape", [(6,), (6, 2), (0, 3)])
def test_positions_must_be_n_by_3(shape: tuple[int, ...]) -> None:
    with pytest.raises(TopologyError, match="positions_m"):
        build_topology("complete", np.zeros(shape), np.random.default_rng(0))


def test_describe_network_orders_components_by_first_node() -> None:
    graph = nx.Graph()
    graph.add_nodes_from(range(7))
    graph.add_edges_from([(6, 3), (5, 1), (1, 2)])
    summary = describe_network(graph)
    assert summary.components == ((0,), (1, 2, 5), (3, 6), (4,))
    assert (summary.nodes, summary.edges, summary.connected, summary.diameter) == (
        7,
        3,
        False,
        None,
    )
