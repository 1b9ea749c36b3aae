"""One run as a Rerun recording: the world, the network at work, the decision, the flight.

A recording is one ``.rrd`` file that ``rerun FILE.rrd`` (or ``netsim view FILE.rrd``)
opens on a ready-made layout (``docs/recording/README.md`` shows it).

Two timelines
-------------
``sim_time`` (a duration, in simulated seconds) holds everything. The decision phase and
the flight share it: the flight's t = 0 is the decision phase's t = 0, and a UAV starts
its strike when it commits (:mod:`netsim.flight`), so a slow decision shows as a late
strike. The decision phase is short next to the flight (0.1-1.2 s of 10-20 s), so
``decision_time`` holds the same rows again, but only those up to the end of the decision
phase: pick it in the time panel's timeline menu and the scrubber spans the decision
alone. Values on both timelines are the same instants.

The layout (fitted for a 16:10 window)
--------------------------------------
- **World** (left): the 3-D scene below, the camera placed so that the scenario's extent
  fills the view.
- **Decision phase** (middle), every plot zoomed to the decision phase: *commits* (one
  marker per UAV at the instant it commits, at the height of its target's id, in its
  target's colour), the UAVs holding each target, the share of UAVs decided and
  assigned, the traffic, and the communication graph.
- **Flight** (right), over the whole run (and a little past its end, so the time cursor
  and the last strike stay in view): the distance of every striker to its target, grouped
  by team (the strikers of one target reach 0 together: that is the synchronised
  arrival), the run's own document (what it was, the verdict first, then its problems and
  strikes; WARN rows are what went wrong), and the log of the run and of every protocol
  note.

What is recorded (entity paths are the module constants below)
---------------------------------------------------------------
``/world`` (3-D, metres, east-north-up: ``ViewCoordinates.RIGHT_HAND_Z_UP``)
    ``area``: the ground rectangle holding every start, target and flown point (4 %
    margin). ``targets``: static spheres on the ground; the radius grows with sqrt(V)
    (area ~ value); each target has its own colour (:func:`target_colors`), which every
    UAV on it wears. ``uavs/U07``: one entity per UAV (ids zero-padded so the tree
    sorts), its position on every flight sample, its colour and size by its state: small
    and light grey while undecided, large in its target's colour once it holds one,
    smaller still, grey and translucent as a reserve (finished without a target), purple
    once killed. A striker disappears when it hits. ``trails/U07``: the flown path, one
    segment per sample in the colour of the state at that time (reserves thin and
    translucent); the 3-D view shows every segment up to the time cursor (a per-entity
    visible time range), so trails grow as time runs. ``labels/targets`` and
    ``labels/uavs``: the drawn names, in dark text (the viewer draws a 3-D label in its
    point's colour on a light box, where light colours cannot be read). A target's
    (``T1 A V=200 N=2``, or ``T12`` beyond ``TARGET_NAME_LIMIT`` targets) sits just
    south of its impact ring, not on it, or north, east or west of it where that covers
    another name (:func:`target_label_anchors`; with no free place, hovering names it). A
    UAV's (``U7``, ``U7 killed``) sits just above it while it holds a target (until it
    hits) or once it is killed, except where it would cover a target's name; reserves are
    not named, so they do not bury the strikers' names on the start line, and beyond
    ``LABEL_LIMIT`` such UAVs nobody is. The full names (``U7>T2``) stay on the UAVs and
    targets themselves, for hovering. ``labels/verdict``: in dark red over the far edge of
    the ground, from the decision's end, ``DID NOT CONVERGE (...)`` and a medium whose
    receptions mostly collided. ``labels/problems``: in dark red on the far side of a
    target's ring from its name, from its strike, ``T5 OVER-STRUCK 2 of N=1`` (and
    UNDER-STRUCK, TOO SLOW, NOT STRUCK; without a flight, an over-filled target).
    ``assignments``: an arrow from each UAV that holds a target to that target, until it
    arrives. ``impacts``: a ring around
    each target once its last striker has arrived (red when the strike went wrong).
    ``network/links``: the communication graph drawn between the UAVs while the network
    is in use (the decision phase; without a flight, to the end), every link an arc
    (:func:`arcs`) so that links along one line stay apart, redrawn where the links change
    and every ``LINK_REDRAW_S`` as the UAVs fly; a killed UAV loses its links.
    ``network/frames`` and ``network/senders``: every frame put on the air, as its link's
    arc from its sender to each receiver (cyan; red where the reception was lost, orange
    where it collided) and a ring around the sender.
``/graph``
    The communication graph in a graph view, in a fixed layout (:func:`graph_layout`:
    hops drawn as distances, oriented and placed like the UAVs' start positions; the
    view's own force layout is switched off, so the picture is the same on every load),
    nodes in the UAVs' state colours darkened (``GRAPH_SHADE``: the view writes a node's
    name in its colour on white) and sizes, edges gone with a killed UAV.
``/events``
    ``uavs/U07``: one text-log row per protocol note of that UAV (bid, spokesperson,
    invite, accept, decline, commit, release, timeout, done) and its kill; ``timeout``
    and ``kill`` are WARN, every other kind INFO. ``run``: what the run was; how the
    decision phase ended (WARN when it did not converge or broke a constraint), then
    one WARN row per problem (an over-filled target, disagreeing views ...); every
    strike, one row per target, leading with its problem when it has one (WARN when
    over- or under-struck, not struck at all, or below the impact speed); every death
    in flight. A medium whose receptions mostly collided is a WARN problem row.
``/verdict``
    The rows of ``/events/run`` as one markdown document that wraps its lines, growing
    row by row; the verdict comes right after the run's first row, so it stays at the
    top of its view.
``/metrics`` (time series)
    ``traffic/frames``: cumulative frames put on the air, receptions, receptions lost
    and receptions collided; ``traffic/kilobytes``: cumulative kilobytes sent;
    ``decision``: the share of UAVs that are finished ("decided": their agent's last
    finish time has passed, a row at every finish) and that hold a target
    ("assigned"); ``targets``: the number of UAVs
    holding each target, one series per target in its colour (these four in steps, to
    the end of the run). ``commits/T01``: one point per UAV committed to target 1, at
    its commit time (:func:`netsim.runner.commit_times_s`), of value 1 (the target's
    id). ``range/T02/U07``: the distance (m) from striker 7 to its target 2 on every
    flown sample, from t = 0 to its arrival (about 0 there) or death, one subtree per
    team, in the team's colour.

Choices where nothing else decides
----------------------------------
- **Batched logging.** Every temporal entity is written by one ``send_columns`` call per
  timeline set (a UAV's positions, a UAV's trail, all frames ...), never one ``log`` per
  sample: a 50-UAV run with its flight records in well under a second. Only static data
  goes through ``log``. Every call is strict: a bad logging call raises instead of
  warning.
- **Between samples.** Positions at other instants (a frame's sender at its time, an
  arrow's tail, a label) are linear interpolations of the flown samples; before its
  first sample a UAV is at its first sample, after its last at its last. Without a
  flight, UAVs stay at their start positions.
- **Frames flash** from the instant they go on the air until the next frame does, at
  most ``FRAME_FLASH_S``: the transmission log has send times only (a reception
  completes one latency later), and instants are compared at the timeline's 1 ns.
- **Recording id.** By default a UUID derived from the run's configuration and whether a
  flight is included, so the same run recorded twice is the same recording to Rerun
  (which merges recordings by id) and a file's identity does not depend on the clock.
"""

from __future__ import annotations

import colorsys
import math
import time
import uuid
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import networkx as nx
import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from netsim.errors import UserError
from netsim.flight.flying import FlightResult
from netsim.flight.roots import bracketed_root
from netsim.radio.traffic import TransmissionRecord
from netsim.runner import RunResult
from netsim.runner.report import collision_warning
from netsim.swarm.simulation import LogEntry, commit_times_s

APP_ID = "uav-netsim"
TIMELINE = "sim_time"
DECISION_TIMELINE = "decision_time"

WORLD = "/world"
AREA = "/world/area"
TARGETS = "/world/targets"
UAVS = "/world/uavs"
TRAILS = "/world/trails"
TARGET_LABELS = "/world/labels/targets"
UAV_LABELS = "/world/labels/uavs"
VERDICT_LABEL = "/world/labels/verdict"
PROBLEM_LABELS = "/world/labels/problems"
ASSIGNMENTS = "/world/assignments"
IMPACTS = "/world/impacts"
LINKS = "/world/network/links"
FRAMES = "/world/network/frames"
SENDERS = "/world/network/senders"
GRAPH = "/graph"
EVENTS = "/events"
UAV_EVENTS = "/events/uavs"
RUN_EVENTS = "/events/run"
VERDICT = "/verdict"
FRAMES_SERIES = "/metrics/traffic/frames"
KILOBYTES_SERIES = "/metrics/traffic/kilobytes"
DECISION_SERIES = "/metrics/decision"
TARGET_SERIES = "/metrics/targets"
COMMITS = "/metrics/commits"
RANGES = "/metrics/range"

FRAMES_SERIES_NAMES = ("frames sent", "receptions", "receptions lost", "receptions collided")
"""The series of :data:`FRAMES_SERIES`, cumulative, in this order."""

LABEL_LIMIT = 20
"""Most names drawn in a view: the graph view names its nodes in swarms up to this size,
the 3-D view names the UAVs that hold a target or die if there are at most this many of
them. Beyond, names cover each other and what they name; hovering still names it."""

TARGET_NAME_LIMIT = 10
"""Up to this many targets, the 3-D view draws a target's full name (``T1 A V=200 N=2``);
beyond, its id only (``T12``): 20 long names cover each other, and the hover still
shows the full name."""

GRAPH_SHADE = 0.55
"""The graph view's node colours are the UAVs' state colours times this: it draws a
node's name in the node's colour on white, where the light grey of an undecided UAV and
a yellow target colour cannot be read (darkened, the undecided grey is 110 of 255)."""

GRAPH_EDGE_UNITS = 60.0
"""Mean edge length in the graph view's units: about three node names wide."""

FRAME_FLASH_S = 0.01
"""Longest time (s) a frame stays drawn after it went on the air."""

LINK_REDRAW_S = 0.02
"""Links are redrawn where they change and every this many seconds as the UAVs move."""

ARC_POINTS = 5
"""Points per link arc (:func:`arcs`)."""

ARC_BOW = 0.3
"""How far a link's arc bows out of its chord, as a share of the chord's length."""

WARN_KINDS = frozenset({"timeout", "kill"})
"""Note kinds logged at WARN level; every other kind is INFO."""

VIEW_FOV_Y_DEG = 55.0
"""Vertical field of view (degrees) of the viewer's 3-D camera: Rerun's default, which
the camera fit must match (checked on a screenshot: a known box lands where a 55 degree
pinhole puts it)."""

CAMERA_ELEVATIONS_DEG = (45.0, 50.0, 55.0, 60.0, 65.0, 70.0, 75.0)
"""Elevations (degrees below the horizontal) at which the 3-D camera may look north:
:func:`fit_camera` takes the one whose picture of the area fills most of the view (a
square area in a portrait view wants a steep look, a long one a shallower look). Below
45 the far targets shrink; above 75 the dives flatten out."""

CAMERA_MARGIN = 0.05
"""Share of the 3-D view's half-width and half-height left free around the area."""

LAYOUT_NODE_LIMIT = 300
"""A connected component of the graph up to this many UAVs is laid out by
:func:`stress_layout` (O(n^2) memory and time per step: 0.02 s for 100 UAVs, 0.2 s for
300 on a range graph, where networkx's Kamada-Kawai took 0.4 and 1 s); a larger one is
drawn at the UAVs' start positions."""

LAYOUT_TOLERANCE = 1e-7
""":func:`stress_layout` stops when a step lowers the energy by less than this share."""

LAYOUT_MAX_STEPS = 1000
""":func:`stress_layout` stops after this many steps (a line of 20 UAVs needs about 470)."""

_RING_SHARE = 1.7
"""Impact ring radius, as a multiple of its target's sphere radius."""

# State codes of a UAV besides a target index (>= 0).
_UNDECIDED, _RESERVE, _DEAD = -1, -2, -3

_UNDECIDED_COLOR = (200, 200, 200, 255)
# Translucent: 170 reserves must recede behind 30 strikers.
_RESERVE_COLOR = (140, 145, 155, 90)
_DEAD_COLOR = (165, 95, 215, 255)
# Size of a UAV in each state, as a share of a striker's.
_UNDECIDED_SIZE, _RESERVE_SIZE, _DEAD_SIZE = 0.65, 0.45, 0.8
_LABEL_TEXT_COLOR = (20, 20, 20, 255)
# What went wrong, on the map: dark red, readable on a label's light box.
_WARN_TEXT_COLOR = (165, 0, 0, 255)
_GROUND_COLOR = (44, 48, 56, 255)
_BACKGROUND_COLOR = (24, 26, 30)
_LINK_COLOR = (110, 160, 220, 110)
_RECEIVED_COLOR = (40, 200, 235, 230)
_LOST_COLOR = (255, 60, 60, 220)
_COLLIDED_COLOR = (255, 170, 0, 230)  # a shared medium's collisions, apart from losses
_SENDER_COLOR = (255, 255, 255, 255)
_IMPACT_COLOR = (255, 250, 230, 255)

_PALETTE = np.array(
    [
        (225, 45, 45),
        (0, 225, 0),
        (15, 90, 255),
        (15, 210, 195),
        (225, 195, 75),
        (255, 0, 195),
        (0, 165, 255),
        (255, 150, 195),
        (45, 135, 30),
        (195, 0, 255),
        (255, 135, 0),
        (120, 90, 180),
        (180, 105, 60),
        (210, 0, 105),
        (0, 225, 135),
        (165, 210, 0),
        (240, 135, 255),
        (120, 120, 30),
        (165, 210, 120),
        (180, 60, 150),
        (180, 75, 90),
        (0, 135, 90),
        (180, 30, 195),
        (0, 120, 240),
    ],
    dtype=np.uint8,
)
"""Target colours, best separated first. Picked greedily from the sRGB grid of step 15:
each the farthest (CIE76 distance in CIELAB) from all before it, among colours of
lightness 45-80 (readable on the dark ground and on a plot's white background) and
chroma >= 45 (never taken for the grey undecided and reserve UAVs), at least 18 from
the other state colours. Any two of the first 20 are at least 31 apart, of all 24 at
least 28 (2.3 is a just-noticeable difference)."""

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class RecordingStats:
    """What :func:`write_recording` wrote.

    Attributes
    ----------
    path : the ``.rrd`` file.
    bytes : its size in bytes.
    wall_s : wall-clock time the recording took, seconds.
    entity_paths : every entity path that holds data, sorted.
    rows : entity path -> number of temporal rows written to it (static data excluded;
        a row on both timelines counts once).
    static_entities : entity paths holding static data, sorted.
    """

    path: Path
    bytes: int
    wall_s: float
    entity_paths: tuple[str, ...]
    rows: Mapping[str, int]
    static_entities: tuple[str, ...]


def uav_path(root: str, uav_id: int, width: int) -> str:
    """Entity path of UAV ``uav_id`` under ``root``, its id zero-padded to ``width`` digits."""
    return f"{root}/U{uav_id:0{width}d}"


def target_path(root: str, target_id: int, width: int) -> str:
    """Entity path of target ``target_id`` under ``root``, zero-padded to ``width`` digits."""
    return f"{root}/T{target_id:0{width}d}"


def range_path(uav_ids: Sequence[int], target_ids: Sequence[int], k: int, j: int) -> str:
    """Entity path of striker ``k``'s distance to target ``j`` (indices): one subtree per
    team, ``/metrics/range/T03/U07``, so that a team can be picked in the viewer."""
    team = target_path(RANGES, target_ids[j], len(str(max(target_ids))))
    return uav_path(team, uav_ids[k], len(str(max(uav_ids))))


def target_colors(count: int) -> np.ndarray:
    """One colour per target, each far from the others and from the UAV state colours.

    Parameters
    ----------
    count : number of targets.

    Returns
    -------
    ``(count, 4)`` uint8 RGBA, opaque. The first 24 are :data:`_PALETTE` in order, so a
    target keeps its colour whatever the number of targets; beyond, a golden-ratio walk
    around the hue circle (each hue as far as possible from all before it), alternating
    in brightness. The type of a target is in its name, not its colour: types are few,
    and a family of hues per type cannot keep 20 targets apart.
    """
    colors = np.full((count, 4), 255, dtype=np.uint8)
    fixed = min(count, len(_PALETTE))
    colors[:fixed, :3] = _PALETTE[:fixed]
    for j in range(fixed, count):
        hue = ((j - fixed) * _GOLDEN) % 1.0
        rgb = colorsys.hsv_to_rgb(hue, 0.8, 0.95 if j % 2 else 0.7)
        colors[j, :3] = [round(255 * c) for c in rgb]
    return colors


def _state_style(
    states: np.ndarray, palette: np.ndarray, size: float
) -> tuple[np.ndarray, np.ndarray]:
    """RGBA (uint8) and radius of each of an array of state codes, a striker's radius ``size``."""
    colors = np.empty((*states.shape, 4), dtype=np.uint8)
    radii = np.full(states.shape, size, dtype=np.float32)
    for code, color, share in (
        (_UNDECIDED, _UNDECIDED_COLOR, _UNDECIDED_SIZE),
        (_RESERVE, _RESERVE_COLOR, _RESERVE_SIZE),
        (_DEAD, _DEAD_COLOR, _DEAD_SIZE),
    ):
        colors[states == code] = color
        radii[states == code] = share * size
    on_target = states >= 0
    colors[on_target] = palette[states[on_target]]
    return colors, radii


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
        component = graph.subgraph(nodes)
        layout = stress_layout(component)
        target = start_m[nodes]
        index = {v: i for i, v in enumerate(nodes)}
        ends = np.array([(index[a], index[b]) for a, b in component.edges])
        centred = layout - layout.mean(axis=0)
        # Orthogonal Procrustes: the rotation (or mirror) that best maps layout onto start.
        u, _, vt = np.linalg.svd(centred.T @ (target - target.mean(axis=0)))
        own = _mean_edge(layout, ends)
        # Coincident UAVs have no geometric edge length: keep the layout's own.
        scale = (_mean_edge(target, ends) or own) / own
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


def _mean_edge(points: np.ndarray, ends: np.ndarray) -> float:
    """Mean length of the edges ``ends`` (index pairs) between ``points``."""
    return float(np.linalg.norm(points[ends[:, 0]] - points[ends[:, 1]], axis=1).mean())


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
    side the widest, so the points' centre is not their picture's; :func:`_aim` solves
    for that eye exactly). The elevation whose picture fills most of the view wins.

    The camera depends on the points only through their convex hull: a point inside the
    hull can be dropped, or added, without changing it. So the fit first keeps only the
    points that can bound a picture (:func:`outline_mask`): a few dozen of the tens of
    thousands of flown samples of a large swarm.
    """
    points_m = np.asarray(points_m, dtype=float).reshape(-1, 3)
    outline = points_m[outline_mask(points_m, CAMERA_ELEVATIONS_DEG)]
    return max(
        (_aim(outline, elevation, aspect) for elevation in CAMERA_ELEVATIONS_DEG),
        key=lambda camera: camera.fill,
    )


def _view_axes(elevation_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit vectors right, up and forward of an eye looking north ``elevation_deg`` down."""
    elevation = math.radians(elevation_deg)
    forward = np.array([0.0, math.cos(elevation), -math.sin(elevation)])
    right = np.array([1.0, 0.0, 0.0])
    return right, np.cross(right, forward), forward


def _aim(points_m: np.ndarray, elevation_deg: float, aspect: float) -> Camera:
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
    right, up, forward = _view_axes(elevation_deg)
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
    """Which of ``points_m`` (shape ``(n, 3)``) can bound a picture of :func:`_aim`.

    Everything :func:`_aim` takes from the points is the smallest or largest value, over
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
        right, _, forward = _view_axes(elevation)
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


# ---------------------------------------------------------------- what happened


class _Tracks:
    """Flown positions per UAV, and positions at any instant by interpolation."""

    def __init__(self, result: RunResult, flight: FlightResult | None) -> None:
        start = np.array([u.position_m for u in result.scenario.uavs], dtype=float)
        self.times: list[np.ndarray] = []
        self.points: list[np.ndarray] = []
        self.arrived = [False] * len(start)
        if flight is None:
            for k in range(len(start)):
                self.times.append(np.zeros(1))
                self.points.append(start[k : k + 1])
            self.end_s = 0.0
            return
        final = np.column_stack(flight.final.columns()[:3])
        self.arrived = [outcome == "arrived" for outcome in flight.outcome]
        for k in range(len(start)):
            keep = ~np.isnan(flight.x_m[k])
            t = flight.t_s[keep]
            p = np.column_stack((flight.x_m[k, keep], flight.y_m[k, keep], flight.z_m[k, keep]))
            end = float(flight.end_time_s[k])
            # The exact end (an arrival or death between samples) is off the grid.
            if not t.size or end > t[-1] + 1e-9:
                t = np.append(t, end)
                p = np.vstack((p, final[k]))
            self.times.append(t)
            self.points.append(p)
        self.end_s = float(max(t[-1] for t in self.times))

    def at(self, times_s: np.ndarray) -> np.ndarray:
        """Positions (m) of every UAV at ``times_s``: shape ``(len(times_s), n, 3)``."""
        out = np.empty((len(times_s), len(self.times), 3))
        for k, (t, p) in enumerate(zip(self.times, self.points, strict=True)):
            for axis in range(3):
                out[:, k, axis] = np.interp(times_s, t, p[:, axis])
        return out

    def ends_s(self) -> np.ndarray:
        """Time (s) of every UAV's last position."""
        return np.array([t[-1] for t in self.times])

    def sample_times(self) -> np.ndarray:
        """Every instant at which some UAV has a flown position, sorted."""
        return np.unique(np.concatenate(self.times))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest flown coordinate (m) over every UAV and sample."""
        allp = np.vstack(self.points)
        return allp.min(axis=0), allp.max(axis=0)


class _States:
    """Piecewise-constant state of every UAV: undecided, a target, reserve, dead.

    Built from the decision changes, the agents' finish times (a UAV finished without a
    target is a reserve from then on), the kills of the decision phase and the deaths
    in flight. ``changes[k]`` is the time-ordered list of ``(t_s, state)``, starting
    with ``(0, undecided)``.
    """

    _DECISION, _FINISH, _KILL = 0, 1, 2  # same-instant events apply in this order

    def __init__(self, result: RunResult, flight: FlightResult | None) -> None:
        sim = result.sim
        n = len(sim.alive)
        events: list[list[tuple[float, int, int | None]]] = [[] for _ in range(n)]
        for change in sim.decision_changes:
            events[change.uav].append((change.t_s, self._DECISION, change.decision))
        for k, t_s in enumerate(sim.finish_times_s):
            if t_s is not None:
                events[k].append((t_s, self._FINISH, None))
        kill_s = _kill_times(sim.log, n)
        if flight is not None:
            for k, outcome in enumerate(flight.outcome):
                if outcome == "killed" and kill_s[k] is None:
                    kill_s[k] = float(flight.end_time_s[k])
        for k, t_s in enumerate(kill_s):
            if t_s is not None:
                events[k].append((t_s, self._KILL, None))
        self.changes: list[list[tuple[float, int]]] = []
        for k in range(n):
            decision: int | None = None
            finished = dead = False
            states = [(0.0, _UNDECIDED)]
            for t_s, what, value in sorted(events[k], key=lambda e: (e[0], e[1])):
                if what == self._DECISION:
                    decision = value
                elif what == self._FINISH:
                    finished = True
                else:
                    dead = True
                if dead:
                    state = _DEAD
                elif decision is not None:
                    state = decision
                else:
                    state = _RESERVE if finished else _UNDECIDED
                if state != states[-1][1]:
                    if states[-1][0] == t_s:
                        states[-1] = (t_s, state)
                    else:
                        states.append((t_s, state))
            self.changes.append(states)

    def at(self, k: int, times_s: np.ndarray) -> np.ndarray:
        """State codes of UAV ``k`` at ``times_s`` (int array, same shape)."""
        t = np.array([c[0] for c in self.changes[k]])
        s = np.array([c[1] for c in self.changes[k]], dtype=np.int64)
        return s[np.searchsorted(t, times_s, side="right") - 1]

    def all_at(self, times_s: np.ndarray) -> np.ndarray:
        """State codes of every UAV at ``times_s``: shape ``(len(times_s), n)``."""
        return np.column_stack([self.at(k, times_s) for k in range(len(self.changes))])

    def change_times(self) -> np.ndarray:
        """Every instant at which some UAV changes state, sorted, with 0."""
        return np.unique([t for states in self.changes for t, _ in states])


# ------------------------------------------------------------------ the writer


class _Rows:
    """Some rows of a component column, in the two methods ``send_columns`` reads."""

    def __init__(self, column: rr.ComponentColumn, keep: np.ndarray) -> None:
        self._descriptor = column.component_descriptor()
        array = column.as_arrow_array()
        rows = np.flatnonzero(keep)
        if rows[-1] - rows[0] + 1 == rows.size:
            # One run of rows, as time-ordered data splits at the decision's end: a slice,
            # which spares importing pyarrow's compute kernels (30 ms) for the filter.
            self._array = array.slice(int(rows[0]), int(rows.size))
        else:
            self._array = array.filter(pa.array(keep))

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._array


class _Recorder:
    """A strict recording stream that counts what it writes and puts every row on its
    timelines: ``sim_time`` always, ``decision_time`` too up to ``decision_end_s``."""

    def __init__(self, stream: rr.RecordingStream, decision_end_s: float) -> None:
        self.stream = stream
        # The timeline keeps whole nanoseconds: an instant equal to the end may round up.
        self.decision_end_s = decision_end_s + 0.5e-9
        self.rows: Counter[str] = Counter()
        self.static: set[str] = set()

    def temporal(
        self, path: str, times_s: np.ndarray, columns: Iterable[rr.ComponentColumn]
    ) -> None:
        """Send one batch of rows, one per entry of ``times_s`` (seconds)."""
        times_s = np.asarray(times_s, dtype=float)
        if not times_s.size:
            return
        columns = list(columns)
        in_decision = times_s <= self.decision_end_s
        for keep, timelines in (
            (in_decision, (TIMELINE, DECISION_TIMELINE)),
            (~in_decision, (TIMELINE,)),
        ):
            if not keep.any():
                continue
            rows = columns if keep.all() else [_Rows(c, keep) for c in columns]
            self.stream.send_columns(
                path,
                indexes=[rr.TimeColumn(name, duration=times_s[keep]) for name in timelines],
                columns=rows,  # type: ignore[arg-type]
                strict=True,
            )
        self.rows[path] += int(times_s.size)

    def static_log(self, path: str, *archetypes: rr.AsComponents) -> None:
        """Log static data (it holds at every time)."""
        self.stream.log(path, *archetypes, static=True, strict=True)
        self.static.add(path)


@dataclass(frozen=True)
class _Scene:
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
        return 2.0 * tan_y * depth / (WINDOW_PX[1] - _CHROME_PX)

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
        half_w = 0.5 * (chars * _LABEL_CHAR_PX + _LABEL_PAD_PX) * scale
        return half_w, 0.5 * _LABEL_HEIGHT_PX * np.broadcast_to(scale, np.shape(half_w))


def _scene(result: RunResult, tracks: _Tracks) -> _Scene:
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
    edge_m = (_mean_edge(layout_m, ends) if len(ends) else 0.0) or 1.0
    return _Scene(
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


def write_recording(
    result: RunResult,
    flight: FlightResult | None,
    path: str | Path,
    *,
    recording_id: str | None = None,
) -> RecordingStats:
    """Record a run (and optionally its flight) to a Rerun ``.rrd`` file.

    Parameters
    ----------
    result : the run, simulated with ``RunConfig(log_transmissions=True)`` so that its
        frames can be drawn.
    flight : the flown decision (:func:`netsim.flight.fly_decision`) or None to record
        the decision phase alone (UAVs then stay at their start positions).
    path : the ``.rrd`` file to write (its directory must exist; overwritten).
    recording_id : Rerun recording id; default derived from the run's configuration.

    Returns
    -------
    :class:`RecordingStats` of the file written. Raises :class:`UserError` when the file
    cannot be written and ValueError when ``result`` lacks its transmission log or
    ``flight`` is not a flight of ``result``'s UAVs.
    """
    start = time.perf_counter()
    path = Path(path)
    sim = result.sim
    if sim.counters.transmissions and not sim.transmissions:
        raise ValueError(
            "result.sim.transmissions is empty although frames were sent: "
            "run with RunConfig(log_transmissions=True) to record the traffic"
        )
    if flight is not None and tuple(flight.uav_ids) != tuple(result.problem.uav_ids):
        raise ValueError("flight.uav_ids do not match the run's UAVs")
    if not path.parent.is_dir():
        raise UserError(f"cannot write recording {path}: directory {path.parent} does not exist")
    if recording_id is None:
        key = f"{result.config!r}|flight={flight is not None}"
        recording_id = str(uuid.uuid5(uuid.NAMESPACE_URL, f"{APP_ID}:{key}"))

    tracks = _Tracks(result, flight)
    states = _States(result, flight)
    scene = _scene(result, tracks)
    frames = _frame_batches(sim.transmissions)
    end_s = max(tracks.end_s, sim.end_s)

    stream = rr.RecordingStream(APP_ID, recording_id=recording_id)
    try:
        stream.save(path, default_blueprint=_blueprint(result, scene, end_s))
    except RuntimeError as err:  # how the SDK reports a file it cannot create
        raise UserError(f"cannot write recording {path}: {err}") from None
    rec = _Recorder(stream, sim.end_s)
    _log_world(rec, result, scene)
    _log_uavs(rec, result, tracks, states, scene)
    _log_uav_labels(rec, result, tracks, states, scene)
    clear_s = sim.end_s if flight is not None else None
    _log_network(rec, result, frames, tracks, scene, clear_s)
    _log_graph(rec, result, states, scene)
    _log_events(rec, result, flight)
    _log_metrics(rec, result, frames, states, scene, end_s)
    _log_commits(rec, result, scene)
    _log_marks(rec, result, flight, scene)
    if flight is not None:
        _log_flight(rec, result, flight, tracks, states, scene)
        _log_ranges(rec, result, flight, tracks, scene)
    stream.flush()
    stream.disconnect()

    paths = set(rec.rows) | rec.static
    return RecordingStats(
        path=path,
        bytes=path.stat().st_size,
        wall_s=time.perf_counter() - start,
        entity_paths=tuple(sorted(paths)),
        rows=MappingProxyType(dict(sorted(rec.rows.items()))),
        static_entities=tuple(sorted(rec.static)),
    )


# ------------------------------------------------------------------- sections


def _log_world(rec: _Recorder, result: RunResult, scene: _Scene) -> None:
    """Frame, ground area, targets and their names (all static)."""
    rec.static_log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    half = 0.5 * (scene.high_m - scene.low_m)
    centre = scene.centre_m
    rec.static_log(
        AREA,
        rr.Boxes3D(
            centers=[[centre[0], centre[1], 0.0]],
            half_sizes=[[half[0], half[1], 0.0]],
            colors=[_GROUND_COLOR],
            fill_mode="solid",
        ),
    )
    targets = result.scenario.targets
    if not targets:
        return
    target_m = np.array([t.position_m for t in targets], dtype=float)
    names = [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]
    # Names stay on the spheres for hovering; the drawn ones are dark, below the rings.
    rec.static_log(
        TARGETS,
        rr.Points3D(
            target_m,
            radii=scene.target_radius_m,
            colors=scene.palette,
            labels=names,
            show_labels=False,
        ),
    )
    drawn = _target_names(result)
    anchors, shown = target_label_anchors(target_m, [len(name) for name in drawn], scene)
    rec.static_log(
        TARGET_LABELS,
        rr.Points3D(
            anchors[shown],
            radii=0.0,
            colors=[_LABEL_TEXT_COLOR],
            labels=[name for name, keep in zip(drawn, shown, strict=True) if keep],
            show_labels=True,
        ),
    )


def _target_names(result: RunResult) -> list[str]:
    """The targets' drawn names: ``T1 A V=200 N=2``, or ``T12`` beyond TARGET_NAME_LIMIT."""
    targets = result.scenario.targets
    if len(targets) > TARGET_NAME_LIMIT:
        return [f"T{t.id}" for t in targets]
    return [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]


def target_label_anchors(
    target_m: np.ndarray, chars: Sequence[int], scene: _Scene
) -> tuple[np.ndarray, np.ndarray]:
    """Where each target's name is drawn, and whether it is drawn at all.

    Each name goes just south of its target's impact ring, or else north, east or west
    of it, the first of these where it covers no name placed before it (targets in
    order) and no target's ring (:meth:`_Scene.screen` boxes); a name with no free place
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
    ring_m = _RING_SHARE * scene.target_radius_m + scene.line_radius_m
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


def _uav_label(uav_id: int, state: int, target_ids: Sequence[int] | None) -> str:
    """``U7>T2`` for UAV 7 holding target 2 (``U7`` without ``target_ids``), ``U7 killed``."""
    if state >= 0 and target_ids is not None:
        return f"U{uav_id}>T{target_ids[state]}"
    return f"U{uav_id} killed" if state == _DEAD else f"U{uav_id}"


def _log_uavs(
    rec: _Recorder, result: RunResult, tracks: _Tracks, states: _States, scene: _Scene
) -> None:
    """Per UAV: positions on its samples, state colour, size and name, growing trail."""
    ids = result.problem.uav_ids
    target_ids = result.problem.target_ids
    width = len(str(max(ids)))
    for k, uav_id in enumerate(ids):
        entity = uav_path(UAVS, uav_id, width)
        t, p = tracks.times[k], tracks.points[k]
        # The name is for hovering: the drawn names are UAV_LABELS'.
        rec.static_log(entity, rr.Points3D.from_fields(show_labels=False))
        if tracks.arrived[k]:
            # A striker is gone once it hits: its trail ends on the target.
            rec.temporal(
                entity,
                np.append(t, t[-1]),
                rr.Points3D.columns(positions=p).partition(lengths=[1] * len(t) + [0]),
            )
        else:
            rec.temporal(entity, t, rr.Points3D.columns(positions=p))
        change_t = np.array([c[0] for c in states.changes[k]])
        change_s = np.array([c[1] for c in states.changes[k]], dtype=np.int64)
        colors, radii = _state_style(change_s, scene.palette, scene.uav_radius_m)
        rec.temporal(
            entity,
            change_t,
            rr.Points3D.columns(
                colors=colors,
                radii=radii,
                labels=[_uav_label(uav_id, int(s), target_ids) for s in change_s],
            ),
        )
        if len(t) < 2:
            continue
        trail = uav_path(TRAILS, uav_id, width)
        segments = np.stack((p[:-1], p[1:]), axis=1)
        codes = states.at(k, t[1:])
        colors, radii = _state_style(codes, scene.palette, scene.line_radius_m)
        rec.temporal(
            trail,
            t[1:],
            rr.LineStrips3D.columns(strips=segments, colors=colors, radii=radii),
        )


def _log_uav_labels(
    rec: _Recorder, result: RunResult, tracks: _Tracks, states: _States, scene: _Scene
) -> None:
    """Dark names above the UAVs that hold a target (until they hit) or were killed.

    Nothing when more than :data:`LABEL_LIMIT` UAVs are ever named.
    """
    ids = result.problem.uav_ids
    times = np.unique(np.concatenate((tracks.sample_times(), states.change_times())))
    codes = states.all_at(times)
    hit = np.array(tracks.arrived)[None, :] & (times[:, None] >= tracks.ends_s()[None, :])
    named = ((codes >= 0) & ~hit) | (codes == _DEAD)
    if not 0 < named.any(axis=0).sum() <= LABEL_LIMIT:
        return
    # Above the UAV (a target's name is south of it, lower on the view), and left out
    # while it would cover a target's name: a striker over its target is named by colour.
    pos = tracks.at(times) + np.array([0.0, 0.0, 1.6 * scene.uav_radius_m])
    chars = np.array([len(f"U{u}") for u in ids])[None, :] + 7 * (codes == _DEAD)
    half_w, half_h = scene.label_half_m(chars, pos)
    xy = scene.screen(pos)
    target_m = np.array([t.position_m for t in result.scenario.targets], dtype=float)
    drawn = _target_names(result)
    anchors, shown = target_label_anchors(target_m, [len(n) for n in drawn], scene)
    for j in np.flatnonzero(shown):
        name_xy = scene.screen(anchors[j])
        name_w, name_h = scene.label_half_m(len(drawn[j]), anchors[j])
        named &= (np.abs(xy[..., 0] - name_xy[0]) >= half_w + name_w) | (
            np.abs(xy[..., 1] - name_xy[1]) >= half_h + name_h
        )
    rows, cols = np.nonzero(named)
    rec.static_log(
        UAV_LABELS,
        rr.Points3D.from_fields(radii=[0.0], colors=[_LABEL_TEXT_COLOR], show_labels=True),
    )
    rec.temporal(
        UAV_LABELS,
        times,
        rr.Points3D.columns(
            positions=pos[rows, cols],
            # The sphere's colour and arrow tell the target; a short name fits between
            # neighbours 10 m apart on a start line.
            labels=[
                _uav_label(ids[k], int(codes[r, k]), None) for r, k in zip(rows, cols, strict=True)
            ],
        ).partition(lengths=named.sum(axis=1)),
    )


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


def _circle(radius_m: float, points: int = 33) -> np.ndarray:
    """A closed horizontal circle of ``radius_m`` around the origin, shape ``(points, 3)``."""
    angle = np.linspace(0.0, 2.0 * math.pi, points)
    return radius_m * np.column_stack((np.cos(angle), np.sin(angle), np.zeros(points)))


_Batches = tuple[np.ndarray, list[list[TransmissionRecord]]]


def _frame_batches(records: Sequence[TransmissionRecord]) -> _Batches:
    """Frames grouped by the instant they went on the air (times ascending).

    Instants are compared at the timeline's resolution, 1 ns: sums of latencies that
    differ in the last bit (0.064 and 0.06399999999999999) are one instant.
    """
    groups: dict[int, list[TransmissionRecord]] = {}
    for record in records:
        groups.setdefault(round(record.t_s * 1e9), []).append(record)
    keys = sorted(groups)
    return np.array(keys, dtype=float) * 1e-9, [groups[key] for key in keys]


def _log_network(
    rec: _Recorder,
    result: RunResult,
    frames: _Batches,
    tracks: _Tracks,
    scene: _Scene,
    clear_s: float | None,
) -> None:
    """Links between the UAVs until ``clear_s`` (None: always), every frame as a flash."""
    frame_t, batches = frames
    # Redrawn where the links change and, while the UAVs fly (with a flight, until
    # clear_s), on a coarse grid: a row per frame repeated every link hundreds of times,
    # most of a large swarm's file.
    link_t = _link_times(result)
    if clear_s is not None:
        link_t = np.unique(np.append(link_t, np.arange(0.0, clear_s, LINK_REDRAW_S)))
        link_t = link_t[link_t < clear_s]
    pos = tracks.at(link_t)
    strips, lengths = [], []
    for row, chosen in enumerate(_live_links(result, link_t)):
        strips.append(arcs(pos[row, chosen[:, 0]], pos[row, chosen[:, 1]]))
        lengths.append(len(chosen))
    if clear_s is not None:
        link_t = np.append(link_t, clear_s)
        lengths.append(0)
    rec.static_log(
        LINKS, rr.LineStrips3D.from_fields(radii=[0.6 * scene.line_radius_m], colors=[_LINK_COLOR])
    )
    rec.temporal(
        LINKS,
        link_t,
        # A 3-D array takes the SDK's vectorised path (a list converts strip by strip).
        rr.LineStrips3D.columns(
            strips=np.concatenate(strips) if strips else np.zeros((0, ARC_POINTS, 3))
        ).partition(lengths=lengths),
    )
    if not batches:
        return
    # A flash ends at the next batch or after FRAME_FLASH_S, whichever comes first.
    next_t = np.append(frame_t[1:], math.inf)
    off_t = frame_t + FRAME_FLASH_S
    # Compared at the timeline's 1 ns: an "off" row on the next batch's instant would race it.
    gaps = off_t < next_t - 0.5e-9
    pos = tracks.at(frame_t)
    ring = _circle(2.2 * scene.uav_radius_m, points=17)
    ends, colors, lengths, senders, sender_lengths = [], [], [], [], []
    times: list[float] = []
    for row, (t_s, batch) in enumerate(zip(frame_t, batches, strict=True)):
        count = 0
        for record in batch:
            for receivers, color in (
                (record.receivers, _RECEIVED_COLOR),
                (record.lost, _LOST_COLOR),
                (record.collided, _COLLIDED_COLOR),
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
        rr.LineStrips3D.from_fields(radii=[1.2 * scene.line_radius_m], colors=[_SENDER_COLOR]),
    )
    rec.temporal(
        SENDERS,
        np.array(times),
        rr.LineStrips3D.columns(strips=np.array(senders).reshape(-1, len(ring), 3)).partition(
            lengths=sender_lengths
        ),
    )


def _link_times(result: RunResult) -> np.ndarray:
    """Instants at which the live links change: 0, every link change, every kill."""
    sim = result.sim
    kills = [t for t in _kill_times(sim.log, len(sim.alive)) if t is not None]
    return np.unique([0.0, *(c.t_s for c in sim.link_changes), *kills])


def _live_links(result: RunResult, times_s: np.ndarray) -> list[np.ndarray]:
    """The links between live UAVs at each of the ascending ``times_s``: (m, 2) index pairs
    ``a < b``, sorted; the graph of t = 0 moved on by ``sim.link_changes``."""
    sim = result.sim
    dead_at = [math.inf if t is None else t for t in _kill_times(sim.log, len(sim.alive))]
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


def _kill_times(log: Sequence[LogEntry], n: int) -> list[float | None]:
    """Kill time (s) of every UAV in the decision phase, None if it was not killed."""
    out: list[float | None] = [None] * n
    for entry in log:
        if entry.kind == "kill":
            out[entry.uav] = entry.t_s
    return out


def _log_graph(rec: _Recorder, result: RunResult, states: _States, scene: _Scene) -> None:
    """The communication graph as a 2-D graph view: nodes by state, edges until kills."""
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
    colors, radii = _state_style(codes, scene.palette, scene.graph_node)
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
    edge_t = _link_times(result)
    pairs, lengths = [], []
    for live in _live_links(result, edge_t):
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


_Event = tuple[float, str, str]
"""A run-log row: time (s), text, level."""


def _log_events(rec: _Recorder, result: RunResult, flight: FlightResult | None) -> None:
    """Protocol notes per UAV; what the run was, how its decision ended, and its strikes."""
    sim = result.sim
    ids = result.problem.uav_ids
    width = len(str(max(ids)))
    per_uav: dict[int, list] = {}
    for entry in sim.log:
        per_uav.setdefault(entry.uav, []).append(entry)
    for k, entries in sorted(per_uav.items()):
        rec.temporal(
            uav_path(UAV_EVENTS, ids[k], width),
            np.array([e.t_s for e in entries]),
            rr.TextLog.columns(
                text=[
                    f"[{e.kind}] {e.text}" if e.kind != "kill" else f"[kill] UAV {ids[k]} killed"
                    for e in entries
                ],
                level=["WARN" if e.kind in WARN_KINDS else "INFO" for e in entries],
            ),
        )
    events = _run_summary(result)
    if flight is not None:
        events += _flight_events(result, flight) + _mission_events(result)
    events.sort(key=lambda e: e[0])  # stable: same-instant rows keep their order
    rec.temporal(
        RUN_EVENTS,
        np.array([e[0] for e in events]),
        rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]),
    )
    _log_verdict(rec, events, result.sim.end_s)


def _log_verdict(rec: _Recorder, events: Sequence[_Event], decision_end_s: float) -> None:
    """The run log as one document that wraps its lines, growing row by row.

    In time order, the run comes first and the decision's verdict and problems next, so
    the verdict stays at the top of its view whatever follows (a text log's table cuts
    long rows and scrolls its early ones away). Before the decision ends it says so.
    """
    lines = [
        f"{'**WARN** ' if level == 'WARN' else ''}`{t_s:.3f} s` {text}"
        for t_s, text, level in events
    ]
    times = sorted({t for t, _, _ in events})
    documents = []
    for t_s in times:
        shown = [line for line, (t, _, _) in zip(lines, events, strict=True) if t <= t_s]
        if t_s < decision_end_s:
            shown.append("deciding ...")
        documents.append("\n\n".join(shown))
    rec.static_log(VERDICT, rr.TextDocument.from_fields(media_type=rr.MediaType.MARKDOWN))
    rec.temporal(VERDICT, np.array(times), rr.TextDocument.columns(text=documents))


def _run_summary(result: RunResult) -> list[_Event]:
    """What the run was (at 0); how the decision ended, then each problem (at its end)."""
    sim, config, scenario = result.sim, result.config, result.scenario
    net = sim.network
    diameter = "disconnected" if net.diameter is None else f"diameter {net.diameter}"
    opening = (
        f"{scenario.name}: {scenario.n_uavs} UAVs, {scenario.n_targets} targets; "
        f"{config.protocol} over {config.topology or scenario.topology} "
        f"({net.edges} links, {diameter}); latency {config.latency}, loss {config.loss}, "
        f"seed {config.seed}"
    )
    ev = result.evaluation
    assigned = sum(j is not None for j in result.assignment)
    ratio = "n/a" if ev.ratio is None or math.isnan(ev.ratio) else f"{ev.ratio:.3f}"
    # The run's verdict, not the simulator's: "converged" is a claim about the decision.
    how = "converged" if result.converged else f"DID NOT CONVERGE ({result.end_reason})"
    closing = (
        f"decision {how} at {sim.end_s:.3f} s: {assigned} of {len(result.assignment)} "
        f"UAVs assigned, G/G* = {ratio}, {sim.counters.transmissions} frames, "
        f"{len(sim.link_changes)} link changes"
    )
    # One row per problem: joined into the closing row they would be cut off.
    problems = list(dict.fromkeys([*result.verdict.problems, *ev.violations]))
    counters = sim.counters
    medium = collision_warning(counters.receptions, counters.collisions)
    if medium:
        problems.append(medium.removeprefix("WARN: "))
    return [
        (0.0, opening, "INFO"),
        (sim.end_s, closing, "INFO" if result.converged and not problems else "WARN"),
        *((sim.end_s, problem, "WARN") for problem in problems),
    ]


@dataclass(frozen=True)
class _Strike:
    """How one target of the flight was struck: ``problem`` is "" when as it should be."""

    target: int
    when_s: float
    arrived: tuple[int, ...]
    need: int
    problem: str


def _strikes(result: RunResult, flight: FlightResult) -> list[_Strike]:
    """One :class:`_Strike` per target of the flight, by target index.

    A target nobody reached is NOT STRUCK at its planned arrival; one reached by more or
    fewer strikers than it needs is OVER- or UNDER-STRUCK at its last arrival; one hit
    below the impact speed it needs is TOO SLOW.
    """
    out = []
    for j, tf in sorted(flight.targets.items()):
        arrived = tuple(k for k in tf.members if flight.outcome[k] == "arrived")
        need = int(result.scenario.targets[j].required)
        if not arrived:
            out.append(_Strike(j, tf.arrival_time_s, arrived, need, "NOT STRUCK"))
            continue
        problem = (
            "OVER-STRUCK"
            if len(arrived) > need
            else "UNDER-STRUCK"
            if len(arrived) < need
            else "TOO SLOW"
            if tf.min_impact_speed_mps < tf.required_impact_speed_mps
            else ""
        )
        when = float(max(flight.arrival_time_s[k] for k in arrived))
        out.append(_Strike(j, when, arrived, need, problem))
    return out


def _flight_events(result: RunResult, flight: FlightResult) -> list[_Event]:
    """Deaths in flight, and one row per target: how it was struck, its problem first."""
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    events: list[_Event] = []
    decision_kills = {e.uav for e in result.sim.log if e.kind == "kill"}
    for k, outcome in enumerate(flight.outcome):
        if outcome == "killed" and k not in decision_kills:
            events.append((float(flight.end_time_s[k]), f"UAV {ids[k]} killed in flight", "WARN"))
    for strike in _strikes(result, flight):
        tf = flight.targets[strike.target]
        name = f"T{target_ids[strike.target]}"
        if not strike.arrived:
            text = (
                f"{name} NOT STRUCK: 0 of N={strike.need} arrived (planned {strike.when_s:.2f} s)"
            )
            events.append((strike.when_s, text, "WARN"))
            continue
        who = ", ".join(f"U{ids[k]}" for k in strike.arrived)
        problem = f"{strike.problem}: " if strike.problem else ""
        text = (
            f"{name} {problem}hit by {len(strike.arrived)} of N={strike.need} ({who}) at "
            f"{strike.when_s:.2f} s, spread {1000 * tf.arrival_spread_s:.0f} ms, impact >= "
            f"{tf.min_impact_speed_mps:.1f} m/s (needs {tf.required_impact_speed_mps:.1f})"
        )
        events.append((strike.when_s, text, "WARN" if problem else "INFO"))
    return events


def _mission_events(result: RunResult) -> list[_Event]:
    """One row per restrike wave (at its start), and the outcome (at the last strike)."""
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    events: list[_Event] = []
    for wave in result.waves:
        teams: dict[int, list[int]] = {}
        for k, j in wave.assignment:
            teams.setdefault(j, []).append(ids[k])
        chosen = "; ".join(f"T{target_ids[j]}: {sorted(u)}" for j, u in sorted(teams.items()))
        text = (
            f"restrike wave {wave.index} ({wave.cause}): {len(wave.uavs)} UAVs over "
            f"{len(wave.targets)} targets, {wave.end_reason}; {chosen or 'nobody committed'}"
        )
        events.append((wave.start_s, text, "INFO" if wave.end_reason == "converged" else "WARN"))
    outcome = result.outcome
    if outcome is not None:
        lost = [t for t in outcome.targets if t.lost]
        when = outcome.mission_time_s if math.isfinite(outcome.mission_time_s) else 0.0
        text = (
            f"mission: {len(outcome.struck)} of {len(outcome.targets)} targets struck, "
            f"realised G = {outcome.realised_G:.2f}"
            + "".join(f"; T{target_ids[t.target]} lost ({t.reason})" for t in lost)
        )
        events.append((when, text, "WARN" if lost else "INFO"))
    return events


def _step_lines(**fields: object) -> rr.SeriesLines:
    """Series styling; every series here is a count that changes in steps, so draw steps."""
    return rr.SeriesLines(interpolation_mode="StepAfter", **fields)  # type: ignore[arg-type]


def _running_total(per_batch: Sequence[float]) -> np.ndarray:
    """0, then the running total after each batch, then that total again (at the end)."""
    total = np.concatenate(([0.0], np.cumsum(per_batch, dtype=float)))
    return np.append(total, total[-1])


def _log_metrics(
    rec: _Recorder,
    result: RunResult,
    frames: _Batches,
    states: _States,
    scene: _Scene,
    end_s: float,
) -> None:
    """Traffic, decision progress and per-target membership as time series."""
    sim = result.sim
    frame_t, batches = frames
    t = np.concatenate(([0.0], frame_t, [end_s]))
    sent = _running_total([len(b) for b in batches])
    received = _running_total([sum(len(r.receivers) for r in b) for b in batches])
    lost = _running_total([sum(len(r.lost) for r in b) for b in batches])
    collided = _running_total([sum(len(r.collided) for r in b) for b in batches])
    kb = _running_total([sum(r.size_bytes for r in b) / 1000.0 for b in batches])
    rec.static_log(
        FRAMES_SERIES,
        _step_lines(
            names=list(FRAMES_SERIES_NAMES),
            colors=[(140, 120, 235), _RECEIVED_COLOR[:3], _LOST_COLOR[:3], _COLLIDED_COLOR[:3]],
        ),
    )
    rec.temporal(
        FRAMES_SERIES,
        t,
        rr.Scalars.columns(
            scalars=np.column_stack((sent, received, lost, collided)).ravel()
        ).partition(lengths=[len(FRAMES_SERIES_NAMES)] * len(t)),
    )
    rec.static_log(KILOBYTES_SERIES, _step_lines(names=["kB sent"], colors=[(250, 200, 90)]))
    rec.temporal(KILOBYTES_SERIES, t, rr.Scalars.columns(scalars=kb))

    # A UAV that holds a target when it finishes changes no state: its finish is a row too.
    finish_t = [f for f in sim.finish_times_s if f is not None]
    change_t = np.unique(np.concatenate((states.change_times(), finish_t, [end_s])))
    codes = states.all_at(change_t)
    n = codes.shape[1]
    decided = (
        np.array([sum(f is not None and f <= t_s for f in sim.finish_times_s) for t_s in change_t])
        / n
    )
    assigned = (codes >= 0).sum(axis=1) / n
    rec.static_log(
        DECISION_SERIES,
        _step_lines(names=["decided", "assigned"], colors=[(140, 120, 235), (70, 190, 90)]),
    )
    rec.temporal(
        DECISION_SERIES,
        change_t,
        rr.Scalars.columns(scalars=np.column_stack((decided, assigned)).ravel()).partition(
            lengths=[2] * len(change_t)
        ),
    )
    targets = result.scenario.targets
    if not targets:
        return
    counts = np.stack([(codes == j).sum(axis=1) for j in range(len(targets))], axis=1)
    rec.static_log(
        TARGET_SERIES,
        _step_lines(
            names=[f"T{t.id} (N={t.required})" for t in targets], colors=scene.palette[:, :3]
        ),
    )
    rec.temporal(
        TARGET_SERIES,
        change_t,
        rr.Scalars.columns(scalars=counts.ravel().astype(float)).partition(
            lengths=[len(targets)] * len(change_t)
        ),
    )


def _log_commits(rec: _Recorder, result: RunResult, scene: _Scene) -> None:
    """One marker per committed UAV, at its commit time, at the height of its target's id."""
    commit_s = commit_times_s(result.sim)
    by_target: dict[int, list[float]] = {}
    for j, t_s in zip(result.sim.decisions, commit_s, strict=True):
        if j is not None and t_s is not None:
            by_target.setdefault(j, []).append(t_s)
    target_ids = result.problem.target_ids
    width = len(str(max(target_ids, default=0)))
    for j, times in sorted(by_target.items()):
        path = target_path(COMMITS, target_ids[j], width)
        rec.static_log(
            path,
            rr.SeriesPoints(
                colors=[scene.palette[j, :3]],
                names=[f"T{target_ids[j]} commits"],
                markers=["diamond"],
                marker_sizes=[5.0],
            ),
        )
        rec.temporal(
            path,
            np.sort(times),
            rr.Scalars.columns(scalars=np.full(len(times), float(target_ids[j]))),
        )


def _log_ranges(
    rec: _Recorder, result: RunResult, flight: FlightResult, tracks: _Tracks, scene: _Scene
) -> None:
    """Per striker, its distance (m) to its target on every flown sample, to its end."""
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    targets_m = np.array([t.position_m for t in result.scenario.targets], dtype=float)
    for k, j in enumerate(flight.assignment):
        if j is None:
            continue
        path = range_path(ids, target_ids, k, j)
        rec.static_log(
            path,
            rr.SeriesLines(
                colors=[scene.palette[j, :3]], names=[f"T{target_ids[j]}: U{ids[k]}"], widths=[2.0]
            ),
        )
        distance_m = np.linalg.norm(tracks.points[k] - targets_m[j], axis=1)
        rec.temporal(path, tracks.times[k], rr.Scalars.columns(scalars=distance_m))


def _log_flight(
    rec: _Recorder,
    result: RunResult,
    flight: FlightResult,
    tracks: _Tracks,
    states: _States,
    scene: _Scene,
) -> None:
    """Assignment arrows while the strikers fly, and a ring on each struck target."""
    targets_m = np.array([t.position_m for t in result.scenario.targets], dtype=float)
    grid = flight.t_s[:: max(1, math.ceil(len(flight.t_s) / 200))]
    end = tracks.ends_s()
    times = np.unique(np.concatenate((grid, states.change_times(), end)))
    pos = tracks.at(times)
    codes = states.all_at(times)
    origins, vectors, colors, lengths = [], [], [], []
    for row, t_s in enumerate(times):
        flying = (codes[row] >= 0) & (t_s < end)
        ks = np.flatnonzero(flying)
        origins.extend(pos[row, ks])
        vectors.extend(targets_m[codes[row, ks]] - pos[row, ks])
        colors.extend(scene.palette[codes[row, ks]])
        lengths.append(len(ks))
    rec.static_log(ASSIGNMENTS, rr.Arrows3D.from_fields(radii=[0.7 * scene.line_radius_m]))
    rec.temporal(
        ASSIGNMENTS,
        times,
        rr.Arrows3D.columns(
            origins=np.array(origins).reshape(-1, 3),
            vectors=np.array(vectors).reshape(-1, 3),
            colors=np.array(colors, dtype=np.uint8).reshape(-1, 4),
        ).partition(lengths=lengths),
    )
    struck = sorted(
        (strike for strike in _strikes(result, flight) if strike.arrived),
        key=lambda strike: strike.when_s,
    )
    if not struck:
        return
    ids = result.problem.uav_ids
    lift = np.array([0.0, 0.0, scene.line_radius_m])
    rings = [
        targets_m[x.target] + lift + _circle(_RING_SHARE * scene.target_radius_m[x.target])
        for x in struck
    ]
    labels = [
        f"T{result.problem.target_ids[x.target]} hit by "
        + ",".join(f"U{ids[k]}" for k in x.arrived)
        + f" at {x.when_s:.2f} s"
        for x in struck
    ]
    # A strike that went wrong (over- or under-struck, too slow) rings red.
    colors = [_LOST_COLOR if x.problem else _IMPACT_COLOR for x in struck]
    rec.static_log(
        IMPACTS,
        rr.LineStrips3D.from_fields(radii=[1.5 * scene.line_radius_m], show_labels=False),
    )
    # Each row holds every ring so far: a struck target stays marked.
    count = np.arange(1, len(rings) + 1)
    rec.temporal(
        IMPACTS,
        np.array([x.when_s for x in struck]),
        rr.LineStrips3D.columns(
            strips=[ring for c in count for ring in rings[:c]],
            labels=[label for c in count for label in labels[:c]],
            colors=np.array([color for c in count for color in colors[:c]], dtype=np.uint8),
        ).partition(lengths=count),
    )


def _log_marks(
    rec: _Recorder, result: RunResult, flight: FlightResult | None, scene: _Scene
) -> None:
    """Red words on the map for what went wrong: the verdict of a decision that did not
    converge (or whose frames mostly collided), over the far edge of the ground, from the
    decision's end; and the problem of each target, on the far side of its ring from its
    name, from its strike (with a flight) or the decision's end (without, an over-filled
    target only)."""
    sim = result.sim
    problem = collision_warning(sim.counters.receptions, sim.counters.collisions)
    words = [] if result.converged else [f"DID NOT CONVERGE ({result.end_reason})"]
    words += [problem.removeprefix("WARN: ").split(";")[0]] if problem else []
    if words:
        far = np.array([[scene.centre_m[0], scene.high_m[1], 0.0]])
        rec.static_log(VERDICT_LABEL, rr.Points3D.from_fields(radii=[0.0], show_labels=True))
        rec.temporal(
            VERDICT_LABEL,
            [sim.end_s],
            rr.Points3D.columns(
                positions=far, labels=["; ".join(words)], colors=[_WARN_TEXT_COLOR]
            ),
        )
    target_ids = result.problem.target_ids
    marks: list[tuple[float, int, str]] = []
    if flight is not None:
        for x in _strikes(result, flight):
            if x.problem:
                count = f"{len(x.arrived)} of N={x.need}"
                marks.append((x.when_s, x.target, f"T{target_ids[x.target]} {x.problem} {count}"))
    else:
        holders = Counter(j for j, alive in zip(sim.decisions, sim.alive, strict=True) if alive)
        for j, target in enumerate(result.scenario.targets):
            if holders.get(j, 0) > target.required:
                text = f"T{target.id} OVER-FILLED {holders[j]} for N={target.required}"
                marks.append((sim.end_s, j, text))
    if not marks:
        return
    marks.sort()
    target_m = np.array([t.position_m for t in result.scenario.targets], dtype=float)
    drawn = _target_names(result)
    anchors, shown = target_label_anchors(target_m, [len(n) for n in drawn], scene)
    # Opposite the name (north of a name-less target).
    away = np.where(shown[:, None], 2.0 * target_m - anchors, anchors)
    away[~shown, 1] += _RING_SHARE * scene.target_radius_m[~shown] + 2.0 * scene.label_half_m(1)[1]
    count = np.arange(1, len(marks) + 1)
    rec.static_log(PROBLEM_LABELS, rr.Points3D.from_fields(radii=[0.0], show_labels=True))
    rec.temporal(
        PROBLEM_LABELS,
        np.array([t for t, _, _ in marks]),
        rr.Points3D.columns(
            positions=[away[j] for c in count for _, j, _ in marks[:c]],
            labels=[text for c in count for _, _, text in marks[:c]],
            colors=[_WARN_TEXT_COLOR] * int(count.sum()),
        ).partition(lengths=count),
    )


# ------------------------------------------------------------------ blueprint

COLUMN_SHARES = (0.44, 0.28, 0.28)
"""Widths of the world view, the decision column and the flight column."""

DECISION_ROWS = (0.16, 0.21, 0.13, 0.2, 0.3)
"""Heights in the decision column: commits, UAVs holding each target, decided / assigned,
traffic (frames, with room for its legend, and kB side by side), communication graph."""

TRAFFIC_COLUMNS = (0.64, 0.36)
"""Widths of the frames and the kB plots in the traffic row."""

FLIGHT_ROWS = (0.38, 0.3, 0.32)
"""Heights in the flight column: distance to target, the run's document (verdict first),
the log of the run and of every protocol note."""

RANGE_TAIL = 0.06
"""The distance plot runs this share of the flight past the last end, so that the last
team's synchronised zero is not drawn on the plot's border."""

WINDOW_PX = (1600.0, 1000.0)
"""The window the layout is fitted for (the camera fit and the legends depend on it)."""

# A 3-D label in the viewer: width per character and padding, height (px), measured on
# the screenshots.
_LABEL_CHAR_PX, _LABEL_PAD_PX, _LABEL_HEIGHT_PX = 8.0, 10.0, 22.0
_TOUCH = 0.999
# The viewer's top bar, time panel and a view's title bar take this much height.
_CHROME_PX = 90.0
# One legend entry, and a plot's time axis and padding, in a 1600 x 1000 window.
_LEGEND_ROW_PX, _PLOT_FRAME_PX = 23.0, 64.0


def world_view_aspect() -> float:
    """Width / height of the 3-D view in a :data:`WINDOW_PX` window."""
    return COLUMN_SHARES[0] * WINDOW_PX[0] / (WINDOW_PX[1] - _CHROME_PX)


def _legend(series: int, row_share: float, corner: str) -> rrb.PlotLegend:
    """A legend in ``corner`` of a plot ``row_share`` of a column tall, if all ``series``
    entries fit in it; else none (a legend too long for its plot is cut off, and the
    series it cuts off cannot be told apart; hovering a line still names it)."""
    height_px = row_share * (WINDOW_PX[1] - _CHROME_PX)
    fits = 0 < series <= (height_px - _PLOT_FRAME_PX) / _LEGEND_ROW_PX
    return rrb.PlotLegend(corner=corner, visible=fits)


def _blueprint(result: RunResult, scene: _Scene, end_s: float) -> rrb.Blueprint:
    """World | decision phase | flight (module docstring), on the ``sim_time`` timeline;
    ``end_s`` is the run's last instant."""
    ids = result.problem.uav_ids
    width = len(str(max(ids)))
    n_targets = result.scenario.n_targets
    # Trails accumulate: show every segment from the start up to the time cursor.
    history = rrb.VisibleTimeRanges(
        [
            rrb.VisibleTimeRange(
                timeline,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            )
            for timeline in (TIMELINE, DECISION_TIMELINE)
        ]
    )
    camera = scene.camera
    world = rrb.Spatial3DView(
        origin=WORLD,
        name="World (m)",
        eye_controls=rrb.EyeControls3D(
            position=tuple(camera.eye_m), look_target=tuple(camera.look_m), eye_up=(0.0, 0.0, 1.0)
        ),
        background=rrb.Background(kind="SolidColor", color=_BACKGROUND_COLOR),
        line_grid=rrb.LineGrid3D(visible=False),
        overrides={uav_path(TRAILS, u, width): history for u in ids},
    )
    decision_end_s = max(result.sim.end_s, 1e-3)
    zoom = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=1.05 * decision_end_s),
        )
    )
    commits, holding, shares, traffic, _ = DECISION_ROWS

    def decision_plot(
        origin: str, name: str, row_share: float, series: int, **fields: object
    ) -> rrb.TimeSeriesView:
        # Counts rise from 0 late in the phase: the top left is where no line runs.
        return rrb.TimeSeriesView(
            origin=origin,
            name=name,
            axis_x=zoom,
            plot_legend=_legend(series, row_share, "LeftTop"),
            **fields,  # type: ignore[arg-type]
        )

    decision = rrb.Vertical(
        decision_plot(
            COMMITS,
            "Commits: one per UAV, at its target's id",
            commits,
            # The heights name the targets: no legend needed.
            series=0,
            axis_y=rrb.ScalarAxis(range=(0.5, n_targets + 0.5)),
        ),
        decision_plot(TARGET_SERIES, "UAVs holding each target", holding, n_targets),
        decision_plot(DECISION_SERIES, "Share of UAVs decided / assigned", shares, 2),
        rrb.Horizontal(
            decision_plot(FRAMES_SERIES, "Frames, cumulative", traffic, len(FRAMES_SERIES_NAMES)),
            decision_plot(KILOBYTES_SERIES, "kB sent", traffic, 1),
            column_shares=list(TRAFFIC_COLUMNS),
        ),
        rrb.GraphView(
            origin=GRAPH,
            name="Communication graph",
            visual_bounds=_graph_bounds(scene),
            # The layout is the recording's (graph_layout): no force may move it.
            force_link=rrb.archetypes.ForceLink(enabled=False),
            force_many_body=rrb.archetypes.ForceManyBody(enabled=False),
            force_position=rrb.archetypes.ForcePosition(enabled=False),
            force_collision_radius=rrb.archetypes.ForceCollisionRadius(enabled=False),
            force_center=rrb.archetypes.ForceCenter(enabled=False),
        ),
        row_shares=list(DECISION_ROWS),
        name=f"Decision phase (0-{decision_end_s:.2f} s)",
    )
    strikers = sum(j is not None for j in result.assignment)
    # Every text names its UAV, so the entity-path column would only take room.
    log_columns = rrb.TextLogColumns(text_log_columns=["LogLevel", "Body"])
    flight = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=RANGES,
            name="Distance to target per striker (m), by team",
            # Distances fall from the top left to 0: the top right stays clear.
            plot_legend=_legend(strikers, FLIGHT_ROWS[0], "RightTop"),
            axis_x=rrb.TimeAxis(
                view_range=rr.TimeRange(
                    start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                    end=rrb.TimeRangeBoundary.absolute(seconds=(1.0 + RANGE_TAIL) * end_s),
                )
            ),
        ),
        rrb.TextDocumentView(
            origin=VERDICT,
            name="Run: verdict, problems, strikes",
            format_options=rrb.archetypes.TextDocumentFormat(word_wrap=True),
        ),
        rrb.TextLogView(origin=EVENTS, name="Log: run and protocol notes", columns=log_columns),
        row_shares=list(FLIGHT_ROWS),
        name="Flight",
    )
    return rrb.Blueprint(
        rrb.Horizontal(world, decision, flight, column_shares=list(COLUMN_SHARES)),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def _graph_bounds(scene: _Scene) -> rrb.VisualBounds2D:
    """The graph view's visible range: the layout's box with room for the nodes' names."""
    margin = 0.6 * GRAPH_EDGE_UNITS
    low = scene.graph_xy.min(axis=0) - margin
    high = scene.graph_xy.max(axis=0) + margin
    return rrb.VisualBounds2D(x_range=(low[0], high[0]), y_range=(low[1], high[1]))
