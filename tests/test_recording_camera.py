"""The 3-D camera fit of the recording: fit_camera and its point reduction (outline_mask).

fit_camera keeps only the points that can bound one of its pictures before fitting. The
reduction must be a pure speed-up: the camera fitted to the kept points is the camera
fitted to all points (the unreduced fit, ``_aim`` on every point, is the reference),
and the camera depends on the points only through their convex hull (scipy's Qhull is
the reference for the hull).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

import netsim.recording as recording
from netsim.recording import CAMERA_ELEVATIONS_DEG, fit_camera, outline_mask
from netsim.recording.camera import aim, view_axes
from netsim.recording.history import Tracks
from netsim.runner import RunConfig, run

ASPECTS = (0.6, 1.0, 16 / 10)


def unreduced(points: np.ndarray, aspect: float) -> recording.Camera:
    """fit_camera without the reduction: every elevation aimed at every point."""
    cameras = [aim(points, e, aspect) for e in CAMERA_ELEVATIONS_DEG]
    return max(cameras, key=lambda camera: camera.fill)


def assert_same_camera(got: recording.Camera, want: recording.Camera, size: float) -> None:
    assert got.elevation_deg == want.elevation_deg
    np.testing.assert_allclose(got.eye_m, want.eye_m, rtol=0, atol=1e-9 * size)
    np.testing.assert_allclose(got.look_m, want.look_m, rtol=0, atol=1e-9 * size)
    assert got.fill == pytest.approx(want.fill, rel=1e-9)


def extent(points: np.ndarray) -> float:
    return float(np.ptp(points, axis=0).max())


@pytest.fixture(scope="module", params=["paper", "swarmA"])
def flown(request) -> np.ndarray:
    """What _scene fits the camera to: the ground rectangle and every flown sample."""
    config = RunConfig() if request.param == "paper" else RunConfig(scenario="swarmA")
    result = run(config)
    tracks = Tracks(result, result.flight)
    low, high = tracks.bounds()
    ground = [[x, y, 0.0] for x in (low[0] - 9, high[0] + 9) for y in (low[1] - 9, high[1] + 9)]
    return np.vstack((ground, *tracks.points))


@pytest.mark.parametrize("aspect", ASPECTS)
def test_flown_points_give_the_camera_of_all_points_and_of_their_hull(flown, aspect):
    camera = fit_camera(flown, aspect)
    assert_same_camera(camera, unreduced(flown, aspect), extent(flown))
    hull = flown[ConvexHull(flown).vertices]
    assert_same_camera(camera, unreduced(hull, aspect), extent(flown))
    # What the recording fitted before: the corners of a joggled hull.
    joggled = flown[ConvexHull(flown, qhull_options="QJ").vertices]
    assert_same_camera(camera, fit_camera(joggled, aspect), extent(flown))


def test_flown_points_shrink_to_a_few_dozen(flown):
    keep = outline_mask(flown, CAMERA_ELEVATIONS_DEG)
    assert 4 <= keep.sum() <= 100 < len(flown)


def test_the_camera_sees_every_point_and_centres_the_picture(flown):
    aspect = 16 / 10
    camera = fit_camera(flown, aspect)
    right, up, forward = view_axes(camera.elevation_deg)
    np.testing.assert_allclose(
        camera.look_m - camera.eye_m,
        forward * np.linalg.norm(camera.look_m - camera.eye_m),
        atol=1e-9,
    )
    rel = flown - camera.eye_m
    depth = rel @ forward
    x, y = rel @ right / depth, rel @ up / depth
    tan_y = math.tan(math.radians(recording.VIEW_FOV_Y_DEG) / 2) * (1 - recording.CAMERA_MARGIN)
    tan_x = tan_y * aspect
    assert np.all(depth > 0)
    assert np.abs(x).max() <= tan_x * (1 + 1e-9) and np.abs(y).max() <= tan_y * (1 + 1e-9)
    # Closest: some point touches the view's edge; centred: the picture's middle is the axis.
    assert max(np.abs(x).max() / tan_x, np.abs(y).max() / tan_y) == pytest.approx(1.0, rel=1e-9)
    assert abs(x.max() + x.min()) <= 1e-7 and abs(y.max() + y.min()) <= 1e-7


# ------------------------------------------------------------ random point sets


def clouds():
    """Point sets like the recording's and harder: boxes, flat layers, duplicates, lines."""
    coordinate = st.floats(-1e3, 1e3, allow_nan=False)
    point = st.tuples(coordinate, coordinate, st.floats(0.0, 300.0))
    base = st.lists(point, min_size=1, max_size=60).map(lambda p: np.array(p, dtype=float))

    @st.composite
    def shaped(draw):
        points = draw(base)
        kind = draw(st.sampled_from(["free", "level", "ground", "duplicates", "line", "grid"]))
        if kind == "level":  # level flight: many points on the top face
            points[:, 2] = draw(st.floats(1.0, 300.0))
            points = np.vstack((points, points[:4] * [1, 1, 0]))
        elif kind == "ground":  # every point on the ground: a flat hull
            points[:, 2] = 0.0
        elif kind == "duplicates":
            points = np.vstack((points, points, points[::-1]))
        elif kind == "line":  # a straight dive, no area at all
            t = np.linspace(0.0, 1.0, len(points) + 2)[:, None]
            points = points[0] + t * (np.array(draw(point)) - points[0])
        elif kind == "grid":  # many exact ties in every direction
            n = draw(st.integers(2, 6))
            g = np.arange(n, dtype=float) * draw(st.floats(0.5, 100.0))
            points = np.array([[a, b, c] for a in g for b in g for c in g[:3]])
        return grounded(points) if draw(st.booleans()) else points

    return shaped()


def grounded(points: np.ndarray) -> np.ndarray:
    """The points and a ground rectangle 1 m around them (never a degenerate set)."""
    low, high = points.min(axis=0) - 1.0, points.max(axis=0) + 1.0
    ground = [[x, y, 0.0] for x in (low[0], high[0]) for y in (low[1], high[1])]
    return np.vstack((points, ground))


@settings(max_examples=150, deadline=None)
@given(points=clouds(), aspect=st.sampled_from(ASPECTS))
def test_the_reduction_does_not_change_the_camera(points, aspect):
    assert_same_camera(fit_camera(points, aspect), unreduced(points, aspect), extent(points) or 1.0)


@settings(max_examples=100, deadline=None)
@given(points=clouds(), seed=st.integers(0, 2**32 - 1), aspect=st.sampled_from(ASPECTS))
def test_points_inside_the_hull_change_nothing(points, seed, aspect):
    # Grounded: a single point, say, has no inside, and its camera sits on it.
    points = grounded(points)
    rng = np.random.default_rng(seed)
    weights = rng.dirichlet(np.ones(len(points)), size=200)
    more = np.vstack((points, weights @ points))
    rng.shuffle(more)
    size = extent(points) or 1.0
    assert_same_camera(fit_camera(more, aspect), fit_camera(points, aspect), size)


@settings(max_examples=150, deadline=None)
@given(points=clouds(), angles=st.lists(st.floats(0.0, 2 * math.pi), min_size=1, max_size=8))
def test_every_maximum_the_fit_takes_is_kept(points, angles):
    """Linear functions with gradients in the fit's planes peak at kept points."""
    keep = outline_mask(points, CAMERA_ELEVATIONS_DEG)
    size = extent(points) or 1.0
    planes = [(np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0]))]
    for elevation in CAMERA_ELEVATIONS_DEG:
        right, _, forward = view_axes(elevation)
        planes.append((right, forward))
    for first, second in planes:
        for angle in angles:
            values = points @ (math.cos(angle) * first + math.sin(angle) * second)
            assert values[keep].max() >= values.max() - 1e-11 * size


def test_the_reduction_keeps_everything_of_a_tiny_set():
    points = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    assert outline_mask(points, CAMERA_ELEVATIONS_DEG).all()
    assert outline_mask(np.zeros((0, 3)), CAMERA_ELEVATIONS_DEG).shape == (0,)
