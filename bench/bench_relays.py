"""What would a relay subset save DCSDM at scale? An upper bound, before building one.

DCSDM's records cross the swarm by flooding: every UAV forwards what it learns
(``protocol.dcsdm_agent``), so each record reaches each UAV from about every
neighbour that forwards it, and at 1000 UAVs the decision's CPU is receptions times a
flat cost per reception (docs/benchmarks.md, "where a large decision's time goes"). The remedy
usually proposed is a relay subset such as OLSR's multipoint relays (MPR, RFC 3626,
section 8.3.1): each UAV picks a few neighbours that together reach all of its
two-hop neighbours, and a UAV forwards a flood only when its first copy came from a
UAV that picked it. On a static, lossless graph such a flood still reaches everyone.

This script measures, on the range graphs of the ``random:NxT`` worlds (the scale
benchmark's), what share of UAVs forward one MPR flood and how many copies each UAV
hears, against a flood that every UAV forwards. The ratio of copies is an upper
bound on the saving in receptions of records (loss, which the relay subset makes
costlier since fewer copies arrive, and the frames that carry no records only lower
it), so it says whether a relay subset alone can reach a given speed-up.

Run: ``python bench/bench_relays.py [--sizes 100x10,300x30,1000x100,2000x200]
[--sources 20]``.
"""

from __future__ import annotations

import argparse

import networkx as nx
import numpy as np

from netsim.radio.topology import build_topology
from scenarios.builtin import random_scenario


def multipoint_relays(graph: nx.Graph, node: int) -> frozenset[int]:
    """The MPR set of ``node`` by RFC 3626's heuristic (section 8.3.1).

    First every neighbour that is the only one to reach some two-hop neighbour, then,
    while some two-hop neighbour is unreached, the neighbour that reaches most of them
    (ties to the lowest index, so the result is deterministic).

    Parameters
    ----------
    graph : the communication graph (undirected).
    node : the selecting UAV.

    Returns
    -------
    The chosen neighbours; every strict two-hop neighbour of ``node`` is adjacent to
    one of them.
    """
    one_hop = set(graph.adj[node])
    two_hop = {w for u in one_hop for w in graph.adj[u]} - one_hop - {node}
    chosen: set[int] = set()
    for w in two_hop:
        reachers = [u for u in one_hop if w in graph.adj[u]]
        if len(reachers) == 1:
            chosen.add(reachers[0])
    unreached = two_hop - {w for u in chosen for w in graph.adj[u]}
    while unreached:
        best = min(one_hop - chosen, key=lambda u: (-len(unreached & graph.adj[u].keys()), u))
        chosen.add(best)
        unreached -= graph.adj[best].keys()
    return frozenset(chosen)


def flood(
    graph: nx.Graph, source: int, relays: dict[int, frozenset[int]] | None
) -> tuple[int, np.ndarray]:
    """One flood from ``source``, in hops (breadth first).

    Parameters
    ----------
    graph : the communication graph.
    source : the originating UAV (it always transmits).
    relays : each UAV's MPR set; a UAV forwards only if its first copy came from a UAV
        that picked it. None: every UAV forwards its first copy.

    Returns
    -------
    ``(forwarders, copies)``: how many UAVs transmitted (the source included), and per
    UAV how many copies it heard.
    """
    copies = np.zeros(graph.number_of_nodes(), dtype=np.int64)
    reached = {source}
    frontier, forwarders = [source], 1
    while frontier:
        following = []
        for u in frontier:
            for w in graph.adj[u]:
                copies[w] += 1
                if w in reached:
                    continue
                reached.add(w)
                if relays is None or w in relays[u]:
                    following.append(w)
        forwarders += len(following)
        frontier = following
    return forwarders, copies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], allow_abbrev=False)
    parser.add_argument("--sizes", default="100x10,300x30,1000x100,2000x200")
    parser.add_argument("--sources", type=int, default=20, help="floods per world")
    args = parser.parse_args()
    print("world          degree  MPR forwarders  copies heard per UAV  upper bound on saving")
    print("                       (share of UAVs)   (MPR / all forward)   (receptions of records)")
    for size in args.sizes.split(","):
        n_uavs, n_targets = (int(x) for x in size.split("x"))
        scenario = random_scenario(n_uavs, n_targets, 0)
        positions = np.array([u.position_m for u in scenario.uavs])
        graph = build_topology(scenario.topology, positions, np.random.default_rng(0))
        if not nx.is_connected(graph):
            print(f"{size}: range graph not connected, skipped")
            continue
        relays = {v: multipoint_relays(graph, v) for v in graph}
        sources = range(0, n_uavs, max(1, n_uavs // args.sources))
        share, mpr_copies, all_copies = [], [], []
        for source in sources:
            forwarders, copies = flood(graph, source, relays)
            share.append(forwarders / n_uavs)
            mpr_copies.append(copies.mean())
            all_copies.append(flood(graph, source, None)[1].mean())
        degree = 2 * graph.number_of_edges() / n_uavs
        mpr, full = float(np.mean(mpr_copies)), float(np.mean(all_copies))
        print(
            f"{size:<14} {degree:6.1f}  {np.mean(share):14.2f}  {mpr:9.1f} / {full:<9.1f}  "
            f"{full / mpr:10.2f}x"
        )


if __name__ == "__main__":
    main()
