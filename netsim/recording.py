"""One run as a Rerun recording: the world, the network at work, the decision, the flight.

A recording is one ``.rrd`` file that ``rerun FILE.rrd`` (or ``netsim view FILE.rrd``)
opens on a ready-made layout: the 3-D world on the left, the time series in the middle,
the communication graph and the event log on the right. Everything lies on **one
timeline**, ``sim_time`` (a duration, in simulated seconds), shared by the decision
phase and the flight: the flight's t = 0 is the decision phase's t = 0, and a UAV
starts its strike when it commits (:mod:`netsim.flight`), so a slow decision shows as a
late strike. The viewer opens at the end of the run.

What is recorded (entity paths are the module constants below)
---------------------------------------------------------------
``/world`` (3-D, metres, east-north-up: ``ViewCoordinates.RIGHT_HAND_Z_UP``)
    ``area``: the ground rectangle holding every start, target and flown point (10 %
    margin). ``targets``: static spheres on the ground, labelled ``T1 A V=200 N=2``;
    the radius grows with sqrt(V) (area ~ value); the colour family gives the type
    (type A warm: magenta, red, orange, yellow; other types cool: green, cyan, blue) and
    each target has its own hue, so that a UAV can wear its target's colour.
    ``uavs/U07``: one entity per UAV (ids zero-padded so the tree sorts), its position
    on every flight sample, coloured by its state: light grey while undecided, its
    target's colour once it holds one (label ``U7>T2``), light blue as a reserve
    (finished without a target), purple once killed (label ``U7 killed``). A striker
    disappears when it hits. UAVs are labelled in swarms of up to ``LABEL_LIMIT``.
    ``trails/U07``: the flown path, one segment per sample in the colour of the state at
    that time (reserves thinner); the 3-D view shows every segment up to the time
    cursor (a per-entity visible time range), so trails grow as time runs.
    ``assignments``: an arrow from each UAV that holds a target to that target, until it
    arrives. ``impacts``: a ring around each target once its last striker has arrived.
    ``network/links``: the communication graph drawn between the UAVs while the network
    is in use (the decision phase; without a flight, to the end); a killed UAV loses its
    links. ``network/frames`` and ``network/senders``: every frame put on the air, as a
    line from its sender to each receiver (cyan; red where the reception was lost) and a
    ring around the sender.
``/graph``
    The same communication graph in a graph view, laid out by the view's force layout
    (topology: hops, clusters, partitions; the 3-D view shows the geometry), nodes in
    the UAVs' state colours, edges gone with a killed UAV.
``/events``
    ``uavs/U07``: one text-log row per protocol note of that UAV (bid, spokesperson,
    invite, accept, decline, commit, release, timeout, done) and its kill; ``timeout``
    and ``kill`` are WARN, every other kind INFO. ``run``: what the run was, how the
    decision phase ended (WARN when it did not converge or broke a constraint), every
    strike (WARN when short of N_j or below the impact speed) and every death in flight.
``/metrics`` (time series, drawn as steps)
    ``traffic/frames``: cumulative frames put on the air, receptions and lost
    receptions; ``traffic/kilobytes``: cumulative kilobytes sent; ``decision``: the
    share of UAVs that are finished ("decided": their agent's last finish time has
    passed) and that hold a target ("assigned"); ``targets``: the number of UAVs
    holding each target, one series per target in its colour. The views open zoomed to
    the decision phase, where all of this happens (it is short next to the flight).

Choices where nothing else decides
----------------------------------
- **Batched logging.** Every temporal entity is written by one ``send_columns`` call
  (a UAV's positions, a UAV's trail, all frames ...), never one ``log`` per sample:
  a 50-UAV run with its flight records in about 0.25 s. Only static data goes through
  ``log``. Every call is strict: a bad logging call raises instead of warning.
- **Between samples.** Positions at other instants (a frame's sender at its time, an
  arrow's tail) are linear interpolations of the flown samples; before its first sample
  a UAV is at its first sample, after its last at its last. Without a flight, UAVs stay
  at their start positions.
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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from netsim.errors import UserError
from netsim.flight import FlightResult
from netsim.network import TransmissionRecord
from netsim.runner import RunResult
from netsim.simulation import LogEntry

APP_ID = "uav-netsim"
TIMELINE = "sim_time"

WORLD = "/world"
AREA = "/world/area"
TARGETS = "/world/targets"
UAVS = "/world/uavs"
TRAILS = "/world/trails"
ASSIGNMENTS = "/world/assignments"
IMPACTS = "/world/impacts"
LINKS = "/world/network/links"
FRAMES = "/world/network/frames"
SENDERS = "/world/network/senders"
GRAPH = "/graph"
UAV_EVENTS = "/events/uavs"
RUN_EVENTS = "/events/run"
FRAMES_SERIES = "/metrics/traffic/frames"
KILOBYTES_SERIES = "/metrics/traffic/kilobytes"
DECISION_SERIES = "/metrics/decision"
TARGET_SERIES = "/metrics/targets"

LABEL_LIMIT = 20
"""UAVs are labelled in the 3-D view only in swarms up to this size (beyond, labels hide
the scene; hovering a UAV still names it)."""

FRAME_FLASH_S = 0.01
"""Longest time (s) a frame stays drawn after it went on the air."""

WARN_KINDS = frozenset({"timeout", "kill"})
"""Note kinds logged at WARN level; every other kind is INFO."""

# State codes of a UAV besides a target index (>= 0).
_UNDECIDED, _RESERVE, _DEAD = -1, -2, -3

# Light tones: 3-D labels are drawn in the point's colour on a grey box, in either theme.
_GREY = (205, 205, 205, 255)
_RESERVE_COLOR = (150, 185, 255, 255)
_DEAD_COLOR = (165, 95, 215, 255)
_LINK_COLOR = (110, 160, 220, 110)
_RECEIVED_COLOR = (40, 200, 235, 230)
_LOST_COLOR = (255, 60, 60, 220)
_SENDER_COLOR = (255, 255, 255, 255)
_IMPACT_COLOR = (255, 250, 230, 255)


@dataclass(frozen=True)
class RecordingStats:
    """What :func:`write_recording` wrote.

    Attributes
    ----------
    path : the ``.rrd`` file.
    bytes : its size in bytes.
    wall_s : wall-clock time the recording took, seconds.
    entity_paths : every entity path that holds data, sorted.
    rows : entity path -> number of temporal rows written to it (static data excluded).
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


def target_colors(kinds: Sequence[str]) -> np.ndarray:
    """One distinct colour per target, its family by type.

    Parameters
    ----------
    kinds : the targets' types in index order ("A" is the high-value type).

    Returns
    -------
    ``(len(kinds), 4)`` uint8 RGBA: type A targets get hues spread from magenta through
    red and orange to yellow, other targets hues from green through cyan to blue;
    neighbours in a family alternate in brightness so that close hues stay apart.
    """
    colors = np.zeros((len(kinds), 4), dtype=np.uint8)
    for warm in (True, False):
        members = [j for j, kind in enumerate(kinds) if (kind == "A") == warm]
        start_deg, span_deg = (-30.0, 90.0) if warm else (120.0, 120.0)
        for rank, j in enumerate(members):
            share = rank / max(len(members) - 1, 1)
            hue = ((start_deg + span_deg * share) % 360.0) / 360.0
            value = 1.0 if rank % 2 == 0 else 0.78
            r, g, b = colorsys.hsv_to_rgb(hue, 0.85, value)
            colors[j] = (round(255 * r), round(255 * g), round(255 * b), 255)
    return colors


def _state_colors(states: np.ndarray, palette: np.ndarray) -> np.ndarray:
    """RGBA (uint8) of an array of state codes."""
    out = np.empty((*states.shape, 4), dtype=np.uint8)
    out[...] = _GREY
    out[states == _RESERVE] = _RESERVE_COLOR
    out[states == _DEAD] = _DEAD_COLOR
    on_target = states >= 0
    out[on_target] = palette[states[on_target]]
    return out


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


class _Recorder:
    """A strict recording stream that counts what it writes."""

    def __init__(self, stream: rr.RecordingStream) -> None:
        self.stream = stream
        self.rows: Counter[str] = Counter()
        self.static: set[str] = set()

    def temporal(self, path: str, times_s: np.ndarray, columns: object) -> None:
        """Send one batch of rows, one per entry of ``times_s`` (seconds)."""
        times_s = np.asarray(times_s, dtype=float)
        if not times_s.size:
            return
        self.stream.send_columns(
            path,
            indexes=[rr.TimeColumn(TIMELINE, duration=times_s)],
            columns=columns,  # type: ignore[arg-type]
            strict=True,
        )
        self.rows[path] += int(times_s.size)

    def static_log(self, path: str, *archetypes: rr.AsComponents) -> None:
        """Log static data (it holds at every time)."""
        self.stream.log(path, *archetypes, static=True, strict=True)
        self.static.add(path)


@dataclass(frozen=True)
class _Scene:
    """Sizes (m) and colours of the 3-D world, derived from its extent."""

    palette: np.ndarray
    target_radius_m: np.ndarray
    uav_radius_m: float
    line_radius_m: float
    low_m: np.ndarray
    high_m: np.ndarray

    @property
    def span_m(self) -> float:
        return float(max(self.high_m[0] - self.low_m[0], self.high_m[1] - self.low_m[1]))

    @property
    def centre_m(self) -> np.ndarray:
        return 0.5 * (self.low_m + self.high_m)


def _scene(result: RunResult, tracks: _Tracks) -> _Scene:
    targets = result.scenario.targets
    target_m = np.array([t.position_m for t in targets], dtype=float).reshape(-1, 3)
    low, high = tracks.bounds()
    low = np.minimum(low, target_m.min(axis=0, initial=np.inf))
    high = np.maximum(high, target_m.max(axis=0, initial=-np.inf))
    margin = 0.1 * max(float(np.max(high[:2] - low[:2])), 20.0)
    low = np.array([low[0] - margin, low[1] - margin, 0.0])
    high = np.array([high[0] + margin, high[1] + margin, max(high[2], 1.0)])
    span = float(max(high[0] - low[0], high[1] - low[1]))
    value = np.array([t.value for t in targets], dtype=float)
    top = float(value.max(initial=1.0)) or 1.0
    return _Scene(
        palette=target_colors([t.kind for t in targets]),
        target_radius_m=0.016 * span * np.sqrt(np.clip(value, 0.0, None) / top) + 0.003 * span,
        uav_radius_m=0.008 * span,
        line_radius_m=0.0015 * span,
        low_m=low,
        high_m=high,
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
        stream.save(path, default_blueprint=_blueprint(result, scene))
    except RuntimeError as err:  # how the SDK reports a file it cannot create
        raise UserError(f"cannot write recording {path}: {err}") from None
    rec = _Recorder(stream)
    _log_world(rec, result, scene)
    _log_uavs(rec, result, tracks, states, scene)
    clear_s = sim.end_s if flight is not None else None
    _log_network(rec, result, frames, tracks, scene, clear_s)
    _log_graph(rec, result, states, scene)
    _log_events(rec, result, flight)
    _log_metrics(rec, result, frames, states, scene, end_s)
    if flight is not None:
        _log_flight(rec, result, flight, tracks, states, scene)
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
    """Frame, ground area and targets (all static)."""
    rec.static_log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    half = 0.5 * (scene.high_m - scene.low_m)
    centre = scene.centre_m
    rec.static_log(
        AREA,
        rr.Boxes3D(
            centers=[[centre[0], centre[1], 0.0]],
            half_sizes=[[half[0], half[1], 0.0]],
            colors=[(52, 64, 52, 255)],
            fill_mode="solid",
        ),
    )
    targets = result.scenario.targets
    if not targets:
        return
    rec.static_log(
        TARGETS,
        rr.Points3D(
            [t.position_m for t in targets],
            radii=scene.target_radius_m,
            colors=scene.palette,
            labels=[f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets],
            show_labels=True,
        ),
    )


def _uav_label(uav_id: int, state: int, target_ids: Sequence[int]) -> str:
    if state >= 0:
        return f"U{uav_id}>T{target_ids[state]}"
    return f"U{uav_id} killed" if state == _DEAD else f"U{uav_id}"


def _log_uavs(
    rec: _Recorder, result: RunResult, tracks: _Tracks, states: _States, scene: _Scene
) -> None:
    """Per UAV: positions on its samples, state colour and label, growing trail."""
    ids = result.problem.uav_ids
    target_ids = result.problem.target_ids
    width = len(str(max(ids)))
    for k, uav_id in enumerate(ids):
        entity = uav_path(UAVS, uav_id, width)
        t, p = tracks.times[k], tracks.points[k]
        rec.static_log(
            entity,
            rr.Points3D.from_fields(
                radii=[scene.uav_radius_m], show_labels=len(ids) <= LABEL_LIMIT
            ),
        )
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
        rec.temporal(
            entity,
            change_t,
            rr.Points3D.columns(
                colors=_state_colors(change_s, scene.palette),
                labels=[_uav_label(uav_id, int(s), target_ids) for s in change_s],
            ),
        )
        if len(t) < 2:
            continue
        trail = uav_path(TRAILS, uav_id, width)
        segments = np.stack((p[:-1], p[1:]), axis=1)
        codes = states.at(k, t[1:])
        # Strikers' paths are what matter; reserves' paths are drawn thinner.
        radii = np.where(codes >= 0, scene.line_radius_m, 0.5 * scene.line_radius_m)
        rec.temporal(
            trail,
            t[1:],
            rr.LineStrips3D.columns(
                strips=segments, colors=_state_colors(codes, scene.palette), radii=radii
            ),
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
    sim = result.sim
    edges = np.array(sorted(tuple(sorted(e)) for e in result.graph.edges), dtype=np.int64)
    edges = edges.reshape(-1, 2)
    kills = _kill_times(sim.log, len(sim.alive))
    dead_at = np.array([math.inf if t is None else t for t in kills])
    frame_t, batches = frames
    link_t = np.unique(np.concatenate(([0.0], frame_t, dead_at[np.isfinite(dead_at)])))
    if clear_s is not None:
        link_t = link_t[link_t < clear_s]
    pos = tracks.at(link_t)
    strips, lengths = [], []
    for row, t_s in enumerate(link_t):
        live = (dead_at[edges[:, 0]] > t_s) & (dead_at[edges[:, 1]] > t_s)
        chosen = edges[live]
        strips.extend(np.stack((pos[row, chosen[:, 0]], pos[row, chosen[:, 1]]), axis=1))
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
        rr.LineStrips3D.columns(strips=np.array(strips).reshape(-1, 2, 3)).partition(
            lengths=lengths
        ),
    )
    if not batches:
        return
    # A flash ends at the next batch or after FRAME_FLASH_S, whichever comes first.
    next_t = np.append(frame_t[1:], math.inf)
    off_t = frame_t + FRAME_FLASH_S
    # Compared at the timeline's 1 ns: an "off" row on the next batch's instant would race it.
    gaps = off_t < next_t - 0.5e-9
    pos = tracks.at(frame_t)
    ring = _circle(2.2 * scene.uav_radius_m)
    strips, colors, lengths, senders, sender_lengths = [], [], [], [], []
    times: list[float] = []
    for row, (t_s, batch) in enumerate(zip(frame_t, batches, strict=True)):
        count = 0
        for record in batch:
            for receivers, color in (
                (record.receivers, _RECEIVED_COLOR),
                (record.lost, _LOST_COLOR),
            ):
                for receiver in receivers:
                    strips.append((pos[row, record.sender], pos[row, receiver]))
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
    rec.static_log(FRAMES, rr.LineStrips3D.from_fields(radii=[1.8 * scene.line_radius_m]))
    rec.temporal(
        FRAMES,
        np.array(times),
        rr.LineStrips3D.columns(
            strips=np.array(strips).reshape(-1, 2, 3), colors=np.array(colors, dtype=np.uint8)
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
    # No positions: the view's force layout shows the topology (hops, clusters,
    # partitions) better than the geometry, which the 3-D view already shows.
    rec.static_log(GRAPH, rr.GraphNodes(node_ids=node_ids, labels=node_ids))
    change_t = states.change_times()
    codes = states.all_at(change_t)
    rec.temporal(
        GRAPH,
        change_t,
        rr.GraphNodes.columns(
            node_ids=np.tile(node_ids, len(change_t)),
            colors=_state_colors(codes, scene.palette).reshape(-1, 4),
        ).partition(lengths=[len(ids)] * len(change_t)),
    )
    dead_at = _kill_times(result.sim.log, len(ids))
    edge_t = np.unique([0.0, *(t for t in dead_at if t is not None)])
    pairs, lengths = [], []
    for t_s in edge_t:
        live = [
            (node_ids[a], node_ids[b])
            for a, b in sorted(tuple(sorted(e)) for e in result.graph.edges)
            if all(dead_at[v] is None or dead_at[v] > t_s for v in (a, b))
        ]
        pairs.extend(live)
        lengths.append(len(live))
    rec.static_log(GRAPH, rr.GraphEdges.from_fields(graph_type=rr.GraphType.Undirected))
    rec.temporal(
        GRAPH,
        edge_t,
        rr.GraphEdges.columns(edges=np.array(pairs, dtype=str).reshape(-1, 2)).partition(
            lengths=lengths
        ),
    )


def _log_events(rec: _Recorder, result: RunResult, flight: FlightResult | None) -> None:
    """Protocol notes per UAV, and what the run was and how its decision ended."""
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
    times, texts, levels = _run_summary(result)
    if flight is not None:
        more = _flight_events(result, flight)
        times += more[0]
        texts += more[1]
        levels += more[2]
    order = np.argsort(times, kind="stable")
    rec.temporal(
        RUN_EVENTS,
        np.array(times)[order],
        rr.TextLog.columns(text=[texts[i] for i in order], level=[levels[i] for i in order]),
    )


def _run_summary(result: RunResult) -> tuple[list[float], list[str], list[str]]:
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
        f"decision phase {how} at {sim.end_s:.3f} s: {assigned} of {len(result.assignment)} "
        f"UAVs assigned, G/G* = {ratio}, {sim.counters.transmissions} frames"
    )
    problems = [*result.verdict.problems, *ev.violations]
    if problems:
        closing += "; " + "; ".join(problems)
    level = "INFO" if result.converged and not ev.violations else "WARN"
    return [0.0, sim.end_s], [opening, closing], ["INFO", level]


def _flight_events(
    result: RunResult, flight: FlightResult
) -> tuple[list[float], list[str], list[str]]:
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    times, texts, levels = [], [], []
    decision_kills = {e.uav for e in result.sim.log if e.kind == "kill"}
    for k, outcome in enumerate(flight.outcome):
        if outcome == "killed" and k not in decision_kills:
            times.append(float(flight.end_time_s[k]))
            texts.append(f"UAV {ids[k]} killed in flight")
            levels.append("WARN")
    for j, tf in sorted(flight.targets.items()):
        arrived = [k for k in tf.members if flight.outcome[k] == "arrived"]
        who = ", ".join(f"U{ids[k]}" for k in arrived) or "nobody"
        need = int(result.scenario.targets[j].required)
        when = (
            float(max(flight.arrival_time_s[k] for k in arrived)) if arrived else tf.arrival_time_s
        )
        text = (
            f"T{target_ids[j]} struck by {who} ({len(arrived)} of N={need}) at {when:.2f} s, "
            f"planned {tf.arrival_time_s:.2f} s"
        )
        if arrived:
            text += (
                f"; spread {tf.arrival_spread_s:.3f} s, impact >= {tf.min_impact_speed_mps:.1f} "
                f"m/s (needs {tf.required_impact_speed_mps:.1f})"
            )
        ok = len(arrived) >= need and tf.min_impact_speed_mps >= tf.required_impact_speed_mps
        times.append(when)
        texts.append(text)
        levels.append("INFO" if ok else "WARN")
    return times, texts, levels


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
    kb = _running_total([sum(r.size_bytes for r in b) / 1000.0 for b in batches])
    rec.static_log(
        FRAMES_SERIES,
        _step_lines(
            names=["frames sent", "receptions", "receptions lost"],
            colors=[(140, 120, 235), _RECEIVED_COLOR[:3], _LOST_COLOR[:3]],
        ),
    )
    rec.temporal(
        FRAMES_SERIES,
        t,
        rr.Scalars.columns(scalars=np.column_stack((sent, received, lost)).ravel()).partition(
            lengths=[3] * len(t)
        ),
    )
    rec.static_log(KILOBYTES_SERIES, _step_lines(names=["kB sent"], colors=[(250, 200, 90)]))
    rec.temporal(KILOBYTES_SERIES, t, rr.Scalars.columns(scalars=kb))

    change_t = np.append(states.change_times(), end_s)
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
    end = np.array([t[-1] for t in tracks.times])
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
    struck = []
    for j, tf in sorted(flight.targets.items()):
        arrived = [k for k in tf.members if flight.outcome[k] == "arrived"]
        if arrived:
            struck.append((float(max(flight.arrival_time_s[k] for k in arrived)), j, arrived))
    struck.sort()
    if not struck:
        return
    ids = result.problem.uav_ids
    rows_t, rings, labels = [], [], []
    for when, j, arrived in struck:
        rows_t.append(when)
        lift = np.array([0.0, 0.0, scene.line_radius_m])
        rings.append(targets_m[j] + lift + _circle(1.7 * scene.target_radius_m[j]))
        labels.append(
            f"T{result.problem.target_ids[j]} hit by "
            + ",".join(f"U{ids[k]}" for k in arrived)
            + f" at {when:.2f} s"
        )
    rec.static_log(
        IMPACTS,
        rr.LineStrips3D.from_fields(
            radii=[1.5 * scene.line_radius_m], colors=[_IMPACT_COLOR], show_labels=False
        ),
    )
    # Each row holds every ring so far: a struck target stays marked.
    count = np.arange(1, len(rings) + 1)
    rec.temporal(
        IMPACTS,
        np.array(rows_t),
        rr.LineStrips3D.columns(
            strips=[ring for c in count for ring in rings[:c]],
            labels=[label for c in count for label in labels[:c]],
        ).partition(lengths=count),
    )


# ------------------------------------------------------------------ blueprint


def _blueprint(result: RunResult, scene: _Scene) -> rrb.Blueprint:
    """3-D world | time series | graph and event log, on the ``sim_time`` timeline."""
    ids = result.problem.uav_ids
    width = len(str(max(ids)))
    # Trails accumulate: show every segment from the start up to the time cursor.
    history = rrb.VisibleTimeRanges(
        rrb.VisibleTimeRange(
            TIMELINE,
            start=rrb.TimeRangeBoundary.infinite(),
            end=rrb.TimeRangeBoundary.cursor_relative(),
        )
    )
    centre = scene.centre_m
    span = scene.span_m
    eye = rrb.EyeControls3D(
        position=(centre[0] - 0.05 * span, centre[1] - 1.1 * span, 1.0 * span),
        look_target=(centre[0], centre[1] + 0.05 * span, 0.0),
        eye_up=(0.0, 0.0, 1.0),
    )
    decision_end = max(result.sim.end_s, 1e-3) * 1.05
    zoom = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=decision_end),
        )
    )

    def series(origin: str, name: str) -> rrb.TimeSeriesView:
        return rrb.TimeSeriesView(origin=origin, name=name, axis_x=zoom)

    world = rrb.Spatial3DView(
        origin=WORLD,
        name="World (m): targets, UAVs, trails, network",
        eye_controls=eye,
        overrides={uav_path(TRAILS, u, width): history for u in ids},
    )
    return rrb.Blueprint(
        rrb.Horizontal(
            world,
            rrb.Vertical(
                series(FRAMES_SERIES, "Frames on the air (cumulative)"),
                series(KILOBYTES_SERIES, "Kilobytes sent (cumulative)"),
                series(DECISION_SERIES, "Share of UAVs decided / assigned"),
                series(TARGET_SERIES, "UAVs holding each target"),
                name="Metrics",
            ),
            rrb.Vertical(
                rrb.GraphView(origin=GRAPH, name="Communication graph"),
                # Every text names its UAV, so the entity-path column would only take room.
                rrb.TextLogView(
                    origin="/events",
                    name="Protocol events",
                    columns=rrb.TextLogColumns(text_log_columns=["LogLevel", "Body"]),
                ),
                name="Network and events",
            ),
            column_shares=[3.0, 1.4, 1.6],
        ),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )
