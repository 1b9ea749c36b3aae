"""Where the 3-D view's eye goes: the closest camera from which the world fills the view.

The viewer opens the world view on the eye the blueprint gives it; :func:`fit_camera`
places that eye so that the ground and every flown point fill the view (less a margin),
whatever the scenario's extent and shape.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from netsim.flight.roots import bracketed_root
from netsim.recording.window import VIEW_FOV_Y_DEG

CAMERA_ELEVATIONS_DEG = (45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0)
"""Elevations (degrees below the horizontal) at which the 3-D camera may look north:
:func:`fit_camera` takes the one whose picture of the area fills most of the view (a
square area in a portrait view wants a steep look, a long one a shallower look). Below
45 the far targets shrink; above 75 the dives flatten out."""

CAMERA_MARGIN = 0.05
"""Share of the 3-D view's half-width and half-height left free around the area."""


@dataclass(frozen=True)
class Camera:
    """A 3-D eye (up is +z) and how much of its view the points it was fitted to fill.

    Attributes
    ----------
    eye_m, look_m : eye position and look target, metres, shape ``(3,)``.
    elevation_deg : how far below the horizontal it looks (north, from the south).
    fill : share of the view covered by the rectangle around the points' picture.
    """

    eye_m: np.ndarray
    look_m: np.ndarray
    elevation_deg: float
    fill: float


def fit_camera(points_m: np.ndarray, aspect: float) -> Camera:
    """The camera from which ``points_m`` (shape ``(n, 3)``) fill a view best.

    For each of :data:`CAMERA_ELEVATIONS_DEG`, the eye looks north at that elevation with
    the viewer's field of view (:data:`VIEW_FOV_Y_DEG`) on a view ``aspect`` (width /
    height) wide, as close as it can with every point inside the view less
    :data:`CAMERA_MARGIN` and the points' picture centred (perspective makes the near
    side the widest, so the points' centre is not their picture's; :func:`aim` solves
    for that eye exactly). The elevation whose picture fills most of the view wins.

    The camera depends on the points only through their convex hull: a point inside the
    hull can be dropped, or added, without changing it. So the fit first keeps only the
    points that can bound a picture (:func:`outline_mask`): a few dozen of the tens of
    thousands of flown samples of a large swarm.
    """
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
    outline = points_m[outline_mask(points_m, CAMERA_ELEVATIONS_DEG)]
    return max(
        (aim(outline, elevation, aspect) for elevation in CAMERA_ELEVATIONS_DEG),
        key=lambda camera: camera.fill,
    )


def view_axes(elevation_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors right, up and forward of an eye looking north ``elevation_deg`` down."""
    elevation = math.radians(elevation_deg)
    forward = np.array([0.0, math.cos(elevation), -math.sin(elevation)])
    right = np.array([1.0, 0.0, 0.0])
    return right, np.cross(right, forward), forward


def aim(points_m: np.ndarray, elevation_deg: float, aspect: float) -> Camera:
    """The closest centred camera at ``elevation_deg`` that sees every point (fit_camera).

    A point p is in the view of an eye e when ``|(p - e) . right| <= tan_x (p - e) .
    forward``, and the same with ``up`` and ``tan_y``: four linear conditions on e, one
    per side of the view, each ``e . n <= min over p of p . n``. Adding the two of a
    direction bounds ``e . forward``, how close the eye may come; the bound is reached
    with the eye centred between those two sides. So the tighter pair sets the distance
    and the eye's offset in its direction. In the other direction the picture is
    narrower than the view, and centring it means finding the half-width ``t <= tan`` at
    which both of its sides touch points again: the root of a concave function of t,
    negative at 0 and not at ``tan``, hence one root.
    """
    right, up, forward = view_axes(elevation_deg)
    tan_y = math.tan(math.radians(VIEW_FOV_Y_DEG) / 2.0) * (1.0 - CAMERA_MARGIN)
    sides = ((right, tan_y * aspect), (up, tan_y))

    def touching(axis: np.ndarray, t: float) -> tuple[float, float]:
        """``min p . n`` of the two sides of half-width tangent t across ``axis``."""
        low = float(np.min(points_m @ (t * forward - axis)))
        return low, float(np.min(points_m @ (t * forward + axis)))

    # How far along the view axis the eye may come (e . forward), the tighter pair's bound.
    ahead = min(sum(touching(axis, tan)) / (2.0 * tan) for axis, tan in sides)
    offsets, shares = [], []
    for axis, tan in sides:

        def gap(t: float, axis: np.ndarray = axis) -> float:
            return sum(touching(axis, t)) - 2.0 * t * ahead

        t = tan if gap(tan) <= 0.0 else bracketed_root(gap, 0.0, tan)
        low, high = touching(axis, t)
        offsets.append(0.5 * (high - low))
        shares.append(t / tan)
    eye = offsets[0] * right + offsets[1] * up + ahead * forward
    # Look at the middle of the points' box, or rather at the point of the view axis as
    # deep as it: where the viewer's camera orbits from.
    middle = 0.5 * (points_m.min(axis=0) + points_m.max(axis=0))
    look = eye + float((middle - eye) @ forward) * forward
    fill = shares[0] * shares[1] * (1.0 - CAMERA_MARGIN) ** 2
    return Camera(eye, look, elevation_deg, fill)


def outline_mask(points_m: np.ndarray, elevations_deg: Iterable[float]) -> np.ndarray:
    """Which of ``points_m`` (shape ``(n, 3)``) can bound a picture of :func:`aim`.

    Everything :func:`aim` takes from the points is the smallest or largest value, over
    the points, of a linear function of the point: ``p . (t forward -+ right)`` and ``p .
    (t forward -+ up)`` for the sides of the view, and the bounding box (east, north, up)
    for the look target. The gradients of these functions lie in a few planes: the
    north-up plane (it holds ``up`` and ``forward`` of every elevation) and, for each
    elevation, the plane of ``right`` and ``forward``. A linear function whose gradient
    lies in a plane depends only on the points' projection onto that plane, and its
    extremes over them are taken at corners of the projection's convex hull. A point that
    is no such corner in any of these planes is never needed; dropping it changes no
    extreme (the few found within 1e-12 of the extent of a hull edge, the level flight on
    the top of the north-up picture, say, change it only in the last digits).

    Parameters
    ----------
    points_m : the points, metres.
    elevations_deg : the elevations of the cameras (:data:`CAMERA_ELEVATIONS_DEG`).

    Returns
    -------
    A boolean mask of shape ``(n,)``, True for the points to keep.
    """
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
    planes = [(points_m[:, 1], points_m[:, 2])]
    for elevation in elevations_deg:
        right, _, forward = view_axes(elevation)
        planes.append((points_m @ right, points_m @ forward))
    keep = np.zeros(len(points_m), dtype=bool)
    if len(points_m) == 0:
        return keep
    for u, v in planes:
        # A coarse polygon drops most points cheaply, a fine one on the rest drops the
        # points near the hull's edges; a hull corner survives both.
        near = np.flatnonzero(~_within_extremes(u, v, 8))
        near = near[~_within_extremes(u[near], v[near], 64)]
        keep[near] = True
    return keep


def _within_extremes(u: np.ndarray, v: np.ndarray, directions: int) -> np.ndarray:
    """Which points (u, v) no linear function in the plane needs (outline_mask).

    The polygon through the extreme points in ``directions`` evenly spread directions
    (in angular order, so counter-clockwise) lies inside the points' convex hull. A point
    strictly inside it is strictly inside the hull, and a point on one of its edges is
    a convex combination of the edge's ends: neither is ever the only maximum of a linear
    function. Near-flat pictures (fewer than three distinct extremes) drop nothing.
    """
    # Column by column, not as (n, directions) arrays: numpy reduces those along the
    # short axis several times slower.
    angles = np.linspace(0.0, 2.0 * math.pi, directions, endpoint=False)
    corners = np.array([np.argmax(math.cos(a) * u + math.sin(a) * v) for a in angles])
    cu, cv = u[corners], v[corners]
    # One point is the extreme of several neighbouring directions (and two points may
    # coincide): each corner once, so that no edge has zero length.
    distinct = (cu != np.roll(cu, 1)) | (cv != np.roll(cv, 1))
    corners, cu, cv = corners[distinct], cu[distinct], cv[distinct]
    if len(corners) < 3:
        return np.zeros(len(u), dtype=bool)
    eu, ev = np.roll(cu, -1) - cu, np.roll(cv, -1) - cv
    within = np.ones(len(u), dtype=bool)
    for k in range(len(corners)):  # strictly left of every edge
        within &= eu[k] * v - ev[k] * u > eu[k] * cv[k] - ev[k] * cu[k]
    # The others may lie on an edge: close to its line and strictly between its ends
    # (where along it: 0 and 1 at the ends, exactly).
    rest = np.flatnonzero(~within)
    du, dv = u[rest, None] - cu, v[rest, None] - cv
    inside = (eu * dv - ev * du) / np.hypot(eu, ev)
    along = (eu * du + ev * dv) / (eu * eu + ev * ev)
    slack = 1e-12 * max(float(np.ptp(u)), float(np.ptp(v)))
    on_edge = (np.abs(inside) <= slack) & (along > 0.0) & (along < 1.0)
    within[rest] = np.any(on_edge, axis=1)
    within[corners] = False
    return within
