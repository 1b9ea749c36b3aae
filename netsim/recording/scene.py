"""The 3-D scene's geometry: extent, sizes, camera, graph positions, where names go.

:func:`build_scene` derives once, from the run and its flown tracks, everything the
writers need to place things: the area, the sizes of targets, UAVs and lines (from the
area's span), the camera (:func:`netsim.recording.camera.fit_camera`), the graph view's
node positions (:func:`netsim.recording.graph_layout.graph_layout`), and, through
:meth:`Scene.screen` and :meth:`Scene.label_half_m`, where a drawn name lands on the
screen, so that names can be kept off each other (:func:`target_label_anchors`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from netsim.recording.camera import Camera, fit_camera
from netsim.recording.graph_layout import graph_layout, mean_edge
from netsim.recording.history import Tracks
from netsim.recording.palette import target_colors
from netsim.recording.window import (
    CHROME_PX,
    LABEL_CHAR_PX,
    LABEL_HEIGHT_PX,
    LABEL_PAD_PX,
    VIEW_FOV_Y_DEG,
    WINDOW_PX,
    world_view_aspect,
)
from netsim.runner import RunResult

LABEL_LIMIT = 20
"""Most names drawn in a view: the graph view names its nodes in swarms up to this size,
the 3-D view names the UAVs that hold a target or die if there are at most this many of
them. Beyond, names cover each other and what they name; hovering still names it."""

TARGET_NAME_LIMIT = 10
"""Up to this many targets, the 3-D view draws a target's full name (``T1 A V=200 N=2``);
beyond, its id only (``T12``): 20 long names cover each other, and the hover still
shows the full name."""

GRAPH_EDGE_UNITS = 60.0
"""Mean edge length in the graph view's units: about three node names wide."""

RING_SHARE = 1.7
"""Impact ring radius, as a multiple of its target's sphere radius."""

# Boxes closer than this share of their half sizes overlap: touching is free, up to rounding.
_TOUCH = 0.999


@dataclass(frozen=True)
class Scene:
    """Colours, sizes (m) and extent of the 3-D world; node positions of the graph view.

    ``graph_xy`` is :func:`graph_layout` in the graph view's frame: y down the screen (so
    north is up), scaled so that the mean edge is :data:`GRAPH_EDGE_UNITS` long (the view
    draws node names at a fixed size in its own units, so the spacing must be set against
    them, whatever the swarm's size in metres). ``graph_node`` is a striker node's
    radius in those units.
    """

    palette: np.ndarray
    target_radius_m: np.ndarray
    uav_radius_m: float
    line_radius_m: float
    low_m: np.ndarray
    high_m: np.ndarray
    graph_xy: np.ndarray
    graph_node: float
    camera: Camera

    @property
    def centre_m(self) -> np.ndarray:
        return 0.5 * (self.low_m + self.high_m)

    @property
    def pixel_m(self) -> float:
        """Metres per pixel of the 3-D view at its look target (in a WINDOW_PX window)."""
        depth = float(np.linalg.norm(self.camera.look_m - self.camera.eye_m))
        tan_y = math.tan(math.radians(VIEW_FOV_Y_DEG) / 2.0)
        return 2.0 * tan_y * depth / (WINDOW_PX[1] - CHROME_PX)

    def screen(self, points_m: np.ndarray) -> np.ndarray:
        """Where ``points_m`` (shape ``(..., 3)``) are drawn, as metres across and up the
        3-D view at its look target (perspective left out): enough to keep labels apart."""
        elevation = math.radians(self.camera.elevation_deg)
        points_m = np.asarray(points_m, dtype=float)
        up = points_m[..., 1] * math.sin(elevation) + points_m[..., 2] * math.cos(elevation)
        return np.stack((points_m[..., 0], up), axis=-1)

    def label_half_m(
        self, chars: np.ndarray | int, at_m: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Half width and half height (m on the view, :meth:`screen`) of a drawn label of
        ``chars`` characters at ``at_m`` (shape ``(..., 3)``; default the look target): a
        label keeps its size in pixels, so it spans more metres the farther it is."""
        chars = np.asarray(chars, dtype=float)
        scale = self.pixel_m
        if at_m is not None:
            forward = self.camera.look_m - self.camera.eye_m
            depth = (np.asarray(at_m, dtype=float) - self.camera.eye_m) @ forward
            scale = scale * depth / float(forward @ forward)
        half_w = 0.5 * (chars * LABEL_CHAR_PX + LABEL_PAD_PX) * scale
        return half_w, 0.5 * LABEL_HEIGHT_PX * np.broadcast_to(scale, np.shape(half_w))


def build_scene(result: RunResult, tracks: Tracks) -> Scene:
    """The scene of a run: its area (every start, target and flown point, 4 % margin),
    sizes from the area's span, target colours, graph layout and camera.

    Parameters
    ----------
    result : the run.
    tracks : its flown positions.

    Returns
    -------
    The :class:`Scene`.
    """
    targets = result.scenario.targets
    target_m = np.array([t.position_m for t in targets], dtype=float).reshape(-1, 3)
    low, high = tracks.bounds()
    low = np.minimum(low, target_m.min(axis=0, initial=np.inf))
    high = np.maximum(high, target_m.max(axis=0, initial=-np.inf))
    margin = 0.04 * max(float(np.max(high[:2] - low[:2])), 20.0)
    low = np.array([low[0] - margin, low[1] - margin, 0.0])
    high = np.array([high[0] + margin, high[1] + margin, max(high[2], 1.0)])
    span = float(max(high[0] - low[0], high[1] - low[1]))
    value = np.array([t.value for t in targets], dtype=float)
    top = float(value.max(initial=1.0)) or 1.0
    start = np.array([u.position_m[:2] for u in result.scenario.uavs], dtype=float)
    # What the 3-D view must show: the ground and every flown point (not the empty air
    # above the far targets, which a box around it all would add). fit_camera keeps only
    # the few of them that can bound its pictures.
    ground = np.array([[x, y, 0.0] for x in (low[0], high[0]) for y in (low[1], high[1])])
    seen = np.vstack((ground, *tracks.points))
    layout_m = graph_layout(result.graph, start)
    ends = np.array(result.graph.edges, dtype=np.int64).reshape(-1, 2)
    edge_m = (mean_edge(layout_m, ends) if len(ends) else 0.0) or 1.0
    return Scene(
        palette=target_colors(len(targets)),
        target_radius_m=0.016 * span * np.sqrt(np.clip(value, 0.0, None) / top) + 0.003 * span,
        uav_radius_m=0.009 * span,
        line_radius_m=0.0015 * span,
        low_m=low,
        high_m=high,
        graph_xy=layout_m * (GRAPH_EDGE_UNITS / edge_m) * np.array([1.0, -1.0]),
        graph_node=0.2 * GRAPH_EDGE_UNITS,
        camera=fit_camera(seen, world_view_aspect()),
    )


def target_names(result: RunResult) -> list[str]:
    """The targets' drawn names: ``T1 A V=200 N=2``, or ``T12`` beyond TARGET_NAME_LIMIT."""
    targets = result.scenario.targets
    if len(targets) > TARGET_NAME_LIMIT:
        return [f"T{t.id}" for t in targets]
    return [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]


def target_label_anchors(
    target_m: np.ndarray, chars: Sequence[int], scene: Scene
) -> tuple[np.ndarray, np.ndarray]:
    """Where each target's name is drawn, and whether it is drawn at all.

    Each name goes just south of its target's impact ring, or else north, east or west
    of it, the first of these where it covers no name placed before it (targets in
    order) and no target's ring (:meth:`Scene.screen` boxes); a name with no free place
    is left out (hovering the target still names it). So 20 targets' names do not pile
    up, and the rings stay free.

    Parameters
    ----------
    target_m : ``(n, 3)`` target positions, metres.
    chars : the length of each name.
    scene : the 3-D scene (its camera and the targets' radii).

    Returns
    -------
    ``(n, 3)`` anchors (m) and an ``(n,)`` boolean mask of the names drawn.
    """
    target_m = np.asarray(target_m, dtype=float).reshape(-1, 3)
    half_w, half_h = scene.label_half_m(np.asarray(chars), target_m)
    ring_m = RING_SHARE * scene.target_radius_m + scene.line_radius_m
    elevation = math.radians(scene.camera.elevation_deg)
    centre = scene.screen(target_m)
    # Boxes (centre, half sizes) that a name must not cover: every ring, then the names.
    boxes = [(centre[j], ring_m[j], ring_m[j] * math.sin(elevation)) for j in range(len(centre))]
    anchors = target_m.copy()
    shown = np.zeros(len(target_m), dtype=bool)
    for j in range(len(target_m)):
        # South, north, east, west of the ring, on the ground (metres).
        north = (ring_m[j] * math.sin(elevation) + half_h[j]) / math.sin(elevation)
        east = ring_m[j] + half_w[j]
        for offset in ((0.0, -north), (0.0, north), (east, 0.0), (-east, 0.0)):
            at = target_m[j] + np.array([offset[0], offset[1], 0.0])
            xy = scene.screen(at)
            # (Touching is free: the south place touches its own ring, up to rounding.)
            if all(
                abs(xy[0] - c[0]) >= _TOUCH * (half_w[j] + w)
                or abs(xy[1] - c[1]) >= _TOUCH * (half_h[j] + h)
                for c, w, h in boxes
            ):
                anchors[j], shown[j] = at, True
                boxes.append((xy, half_w[j], half_h[j]))
                break
    return anchors, shown


def target_name_places(result: RunResult, scene: Scene) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The targets' drawn names (:func:`target_names`), where they go and whether they
    are drawn (:func:`target_label_anchors`): what the other names must keep clear of."""
    target_m = np.array([t.position_m for t in result.scenario.targets], dtype=float)
    drawn = target_names(result)
    anchors, shown = target_label_anchors(target_m, [len(name) for name in drawn], scene)
    return drawn, anchors, shown


def circle(radius_m: float, points: int = 33) -> np.ndarray:
    """A closed horizontal circle of ``radius_m`` around the origin, shape ``(points, 3)``."""
    angle = np.linspace(0.0, 2.0 * math.pi, points)
    return radius_m * np.column_stack((np.cos(angle), np.sin(angle), np.zeros(points)))
