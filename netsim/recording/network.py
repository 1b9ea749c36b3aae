"""The network at work: links and frames on the map, and the communication graph.

- ``/world/network/links``: the communication graph drawn between the UAVs while the
  network is in use (the decision phase; without a flight, to the end), every link an
  arc (:func:`arcs`) so that links along one line stay apart, redrawn where the links
  change and every :data:`LINK_REDRAW_S` as the UAVs fly; a killed UAV loses its links.
- ``/world/network/frames`` and ``senders``: every frame put on the air, as its link's
  arc from its sender to each receiver (cyan; red where the reception was lost, orange
  where it collided) and a ring around the sender. Frames flash from the instant they
  go on the air until the next frame does, at most :data:`FRAME_FLASH_S`: the
  transmission log has send times only (a reception completes one latency later), and
  instants are compared at the timeline's 1 ns.
- ``/graph``: the communication graph in a graph view, in a fixed layout
  (:func:`netsim.recording.graph_layout.graph_layout`; the view's own force layout is
  switched off, so the picture is the same on every load), nodes in the UAVs' state
  colours darkened (``GRAPH_SHADE``: the view writes a node's name in its colour on
  white) and sizes, edges gone with a killed UAV.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from netsim.recording.context import Context
from netsim.recording.history import kill_times
from netsim.recording.palette import (
    COLLIDED_COLOR,
    GRAPH_SHADE,
    LINK_COLOR,
    LOST_COLOR,
    RECEIVED_COLOR,
    SENDER_COLOR,
    state_style,
)
from netsim.recording.paths import FRAMES, GRAPH, LINKS, SENDERS
from netsim.recording.scene import LABEL_LIMIT, circle
from netsim.recording.stream import Recorder
from netsim.runner import RunResult

FRAME_FLASH_S = 0.01
"""Longest time (s) a frame stays drawn after it went on the air."""

LINK_REDRAW_S = 0.02
"""Links are redrawn where they change and every this many seconds as the UAVs move."""

ARC_POINTS = 5
"""Points per link arc (:func:`arcs`)."""

ARC_BOW = 0.3
"""How far a link's arc bows out of its chord, as a share of the chord's length."""


def arcs(start_m: np.ndarray, end_m: np.ndarray) -> np.ndarray:
    """The arcs that draw links from ``start_m`` to ``end_m`` (both ``(m, 3)``), ``(m, k, 3)``.

    Each is a parabola of :data:`ARC_POINTS` points on the ground's plane, bowed to the
    left of its direction by :data:`ARC_BOW` of its length: links between UAVs on one line
    (the paper's start) would lie on each other and under the UAVs; as arcs, a longer
    link bows further, and each can be seen (an arc diagram).
    """
    start_m = np.asarray(start_m, dtype=float).reshape(-1, 3)
    chord = np.asarray(end_m, dtype=float).reshape(-1, 3) - start_m
    left = np.column_stack((-chord[:, 1], chord[:, 0], np.zeros(len(chord))))
    s = np.linspace(0.0, 1.0, ARC_POINTS)
    return (
        start_m[:, None, :]
        + s[None, :, None] * chord[:, None, :]
        + (ARC_BOW * 4.0 * s * (1.0 - s))[None, :, None] * left[:, None, :]
    )


def log_links(rec: Recorder, ctx: Context) -> None:
    """Links between the UAVs while the network is in use: to the decision's end with a
    flight (the UAVs then fly apart), always without."""
    result, tracks, scene = ctx.result, ctx.tracks, ctx.scene
    clear_s = result.sim.end_s if ctx.flight is not None else None
    # Redrawn where the links change and, while the UAVs fly (with a flight, until
    # clear_s), on a coarse grid: a row per frame repeated every link hundreds of times,
    # most of a large swarm's file.
    link_t = link_times(result)
    if clear_s is not None:
        link_t = np.unique(np.append(link_t, np.arange(0.0, clear_s, LINK_REDRAW_S)))
        link_t = link_t[link_t < clear_s]
    pos = tracks.at(link_t)
    strips, lengths = [], []
    for row, chosen in enumerate(live_links(result, link_t)):
        strips.append(arcs(pos[row, chosen[:, 0]], pos[row, chosen[:, 1]]))
        lengths.append(len(chosen))
    if clear_s is not None:
        link_t = np.append(link_t, clear_s)
        lengths.append(0)
    rec.static_log(
        LINKS, rr.LineStrips3D.from_fields(radii=[0.6 * scene.line_radius_m], colors=[LINK_COLOR])
    )
    rec.temporal(
        LINKS,
        link_t,
        # A 3-D array takes the SDK's vectorised path (a list converts strip by strip).
        rr.LineStrips3D.columns(
            strips=np.concatenate(strips) if strips else np.zeros((0, ARC_POINTS, 3))
        ).partition(lengths=lengths),
    )


def log_frames(rec: Recorder, ctx: Context) -> None:
    """Every frame put on the air, as its link's arc from its sender to each receiver
    (cyan; red where lost, orange where it collided), and a ring around its sender; each
    drawn until the next frame goes out, at most FRAME_FLASH_S."""
    frame_t, batches = ctx.frames
    if not batches:
        return
    tracks, scene = ctx.tracks, ctx.scene
    # A flash ends at the next batch or after FRAME_FLASH_S, whichever comes first.
    next_t = np.append(frame_t[1:], math.inf)
    off_t = frame_t + FRAME_FLASH_S
    # Compared at the timeline's 1 ns: an "off" row on the next batch's instant would race it.
    gaps = off_t < next_t - 0.5e-9
    pos = tracks.at(frame_t)
    ring = circle(2.2 * scene.uav_radius_m, points=17)
    ends, colors, lengths, senders, sender_lengths = [], [], [], [], []
    times: list[float] = []
    for row, (t_s, batch) in enumerate(zip(frame_t, batches, strict=True)):
        count = 0
        for record in batch:
            for receivers, color in (
                (record.receivers, RECEIVED_COLOR),
                (record.lost, LOST_COLOR),
                (record.collided, COLLIDED_COLOR),
            ):
                for receiver in receivers:
                    ends.append((row, record.sender, receiver))
                    colors.append(color)
                    count += 1
        senders.extend(pos[row, sorted({r.sender for r in batch})][:, None, :] + ring)
        times.append(t_s)
        lengths.append(count)
        sender_lengths.append(len({r.sender for r in batch}))
        if gaps[row]:
            times.append(off_t[row])
            lengths.append(0)
            sender_lengths.append(0)
    # On its link's arc: the arc of the pair from the lower index to the higher.
    row, a, b = np.array(ends, dtype=np.int64).reshape(-1, 3).T
    low, high = np.minimum(a, b), np.maximum(a, b)
    rec.static_log(FRAMES, rr.LineStrips3D.from_fields(radii=[1.8 * scene.line_radius_m]))
    rec.temporal(
        FRAMES,
        np.array(times),
        rr.LineStrips3D.columns(
            strips=arcs(pos[row, low], pos[row, high]), colors=np.array(colors, dtype=np.uint8)
        ).partition(lengths=lengths),
    )
    rec.static_log(
        SENDERS,
        rr.LineStrips3D.from_fields(radii=[1.2 * scene.line_radius_m], colors=[SENDER_COLOR]),
    )
    rec.temporal(
        SENDERS,
        np.array(times),
        rr.LineStrips3D.columns(strips=np.array(senders).reshape(-1, len(ring), 3)).partition(
            lengths=sender_lengths
        ),
    )


def link_times(result: RunResult) -> np.ndarray:
    """Instants at which the live links change: 0, every link change, every kill."""
    sim = result.sim
    kills = [t for t in kill_times(sim.log, len(sim.alive)) if t is not None]
    return np.unique([0.0, *(c.t_s for c in sim.link_changes), *kills])


def live_links(result: RunResult, times_s: np.ndarray) -> list[np.ndarray]:
    """The links between live UAVs at each of the ascending ``times_s``: (m, 2) index pairs
    ``a < b``, sorted; the graph of t = 0 moved on by ``sim.link_changes``."""
    sim = result.sim
    dead_at = [math.inf if t is None else t for t in kill_times(sim.log, len(sim.alive))]
    current = {(min(a, b), max(a, b)) for a, b in result.graph.edges}
    changes = sim.link_changes
    out: list[np.ndarray] = []
    cached, key, i = np.zeros((0, 2), dtype=np.int64), None, 0
    for t_s in times_s:
        while i < len(changes) and changes[i].t_s <= t_s:
            change = changes[i]
            (current.add if change.up else current.discard)((change.a, change.b))
            i += 1
        dead = sum(d <= t_s for d in dead_at)
        if key != (i, dead):
            key = (i, dead)
            live = sorted(e for e in current if dead_at[e[0]] > t_s and dead_at[e[1]] > t_s)
            cached = np.array(live, dtype=np.int64).reshape(-1, 2)
        out.append(cached)
    return out


def log_graph(rec: Recorder, ctx: Context) -> None:
    """The communication graph as a 2-D graph view: nodes by state, edges until kills."""
    result, states, scene = ctx.result, ctx.states, ctx.scene
    ids = result.problem.uav_ids
    node_ids = [f"U{u}" for u in ids]
    rec.static_log(
        GRAPH,
        rr.GraphNodes(
            node_ids=node_ids,
            positions=scene.graph_xy,
            labels=node_ids,
            show_labels=len(ids) <= LABEL_LIMIT,
        ),
    )
    change_t = states.change_times()
    codes = states.all_at(change_t)
    colors, radii = state_style(codes, scene.palette, scene.graph_node)
    # The view draws a node's name in its colour on white: the same hues, darkened.
    colors[..., :3] = (colors[..., :3] * GRAPH_SHADE).astype(np.uint8)
    colors[..., 3] = 255
    rec.temporal(
        GRAPH,
        change_t,
        rr.GraphNodes.columns(
            node_ids=np.tile(node_ids, len(change_t)),
            colors=colors.reshape(-1, 4),
            radii=radii.ravel(),
        ).partition(lengths=[len(ids)] * len(change_t)),
    )
    edge_t = link_times(result)
    pairs, lengths = [], []
    for live in live_links(result, edge_t):
        pairs.extend((node_ids[a], node_ids[b]) for a, b in live.tolist())
        lengths.append(len(live))
    rec.static_log(GRAPH, rr.GraphEdges.from_fields(graph_type=rr.GraphType.Undirected))
    rec.temporal(
        GRAPH,
        edge_t,
        rr.GraphEdges.columns(edges=np.array(pairs, dtype=str).reshape(-1, 2)).partition(
            lengths=lengths
        ),
    )
