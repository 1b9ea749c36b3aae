"""The Rerun recording, read back from disk (``netsim view`` is tests/test_view.py).

Every expectation is derived from the run and its flight (the SimResult log, the flight's
samples, the transmission log), never copied from the recording itself.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import subprocess
from collections import Counter
from pathlib import Path

import networkx as nx
import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader
from scipy.spatial.distance import cdist, pdist

import netsim.commands.view as view
import netsim.recording as recording
import netsim.recording.palette as pal
from netsim.errors import UserError
from netsim.flight.flying import FlightResult
from netsim.recording import (
    RecordingStats,
    graph_layout,
    stress_layout,
    target_colors,
    write_recording,
)
from netsim.recording.history import Tracks
from netsim.recording.scene import Scene, build_scene
from netsim.runner import RunConfig, RunResult, run
from netsim.swarm.simulation import commit_times_s

RERUN = view.rerun_binary()


@pytest.fixture(scope="module", autouse=True)
def strict_logging():
    """Bad logging calls raise instead of warning, in every test of this module."""
    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


@dataclasses.dataclass
class Recorded:
    result: RunResult
    flight: FlightResult | None
    stats: RecordingStats
    chunks: dict[str, list[pa.RecordBatch]]  # temporal, by entity path
    static: dict[str, list[pa.RecordBatch]]

    @property
    def ids(self) -> tuple[int, ...]:
        return self.result.problem.uav_ids

    def strikers(self) -> list[tuple[int, int]]:
        """(target, UAV) index pairs of the flight's strikers, team by team: the order of
        the distance series."""
        return sorted((j, k) for k, j in enumerate(self.flight.assignment) if j is not None)

    def column(self, path: str, name: str) -> tuple[np.ndarray, list]:
        """Times (s) and values of the rows of ``path`` that hold component ``name``."""
        times, values = [], []
        for batch in self.chunks.get(path, []):
            if name not in batch.schema.names:
                continue
            t = batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9
            col = batch.column(name)
            for i in range(batch.num_rows):
                if col[i].is_valid:
                    times.append(t[i])
                    values.append(col[i].as_py())
        order = np.argsort(times, kind="stable")
        return np.array(times)[order], [values[i] for i in order]


CASES = {
    "swarmA": RunConfig(scenario="swarmA", log_transmissions=True),
    "paper": RunConfig(scenario="paper", log_transmissions=True),
    # A UAV killed in the decision phase, and some receptions lost.
    "swarmA-kill": RunConfig(
        scenario="swarmA", log_transmissions=True, kills=((3, 0.01),), loss=0.1
    ),
    # A partitioned swarm: three views, and target 5 struck by two UAVs where N = 1.
    "swarmB": RunConfig(scenario="swarmB", log_transmissions=True),
}


def _record(tmp: Path, name: str, with_flight: bool = True) -> Recorded:
    result = run(dataclasses.replace(CASES[name], fly=with_flight))
    flight = result.flight
    stats = write_recording(
        result, flight, tmp / f"{name}-{'flight' if with_flight else 'decision'}.rrd"
    )
    chunks: dict[str, list[pa.RecordBatch]] = {}
    static: dict[str, list[pa.RecordBatch]] = {}
    for chunk in RrdReader(stats.path).stream():
        target = static if chunk.is_static else chunks
        target.setdefault(chunk.entity_path, []).append(chunk.to_record_batch())
    return Recorded(result, flight, stats, chunks, static)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict[str, Recorded]:
    tmp = tmp_path_factory.mktemp("rrd")
    out = {name: _record(tmp, name) for name in CASES}
    out["paper-decision"] = _record(tmp, "paper", with_flight=False)
    return out


ALL = ["swarmA", "paper", "swarmA-kill", "swarmB", "paper-decision"]
FLOWN = ["swarmA", "paper", "swarmA-kill", "swarmB"]


def packed(rgba) -> int:
    """A colour as the recording stores it (one uint32)."""
    return rr.components.ColorBatch([tuple(int(c) for c in rgba)]).as_arrow_array()[0].as_py()


def rgba(color: int) -> tuple[int, int, int, int]:
    """A stored colour as RGBA."""
    return tuple((color >> shift) & 0xFF for shift in (24, 16, 8, 0))


def static_value(rec: Recorded, path: str, name: str) -> list:
    """The static value of component ``name`` at ``path`` (its one row)."""
    (value,) = [
        b.column(name)[0].as_py() for b in rec.static.get(path, []) if name in b.schema.names
    ]
    return value


def blueprint_values(path: Path) -> dict[str, list]:
    """Every blueprint component of a recording: name -> the values of its rows."""
    reader = RrdReader(path)
    (blueprint,) = reader.blueprints()
    values: dict[str, list] = {}
    for chunk in reader.stream(store=blueprint):
        batch = chunk.to_record_batch()
        for name in batch.schema.names:
            if ":" in name:
                values.setdefault(name, []).extend(batch.column(name).to_pylist())
    return values


def named_uavs(rec: Recorded) -> set[int]:
    """Indices of the UAVs that ever hold a target or die (the drawn names' candidates)."""
    sim = rec.result.sim
    held = {c.uav for c in sim.decision_changes if c.decision is not None}
    dead = {e.uav for e in sim.log if e.kind == "kill"}
    if rec.flight is not None:
        dead |= {k for k, outcome in enumerate(rec.flight.outcome) if outcome == "killed"}
    return held | dead


def wrong_targets(rec: Recorded) -> set[int]:
    """Target indices struck by more or fewer UAVs than they need, too slowly, or not at all
    (without a flight: held by more than they need when the decision ends)."""
    targets = rec.result.scenario.targets
    if rec.flight is None:
        sim = rec.result.sim
        held = Counter(j for j, a in zip(sim.decisions, sim.alive, strict=True) if a)
        return {j for j, n in held.items() if j is not None and n > targets[j].required}
    out = set()
    for j, tf in rec.flight.targets.items():
        arrived = sum(rec.flight.outcome[k] == "arrived" for k in tf.members)
        slow = tf.min_impact_speed_mps < tf.required_impact_speed_mps
        if arrived != targets[j].required or slow:
            out.add(j)
    return out


@pytest.mark.parametrize("name", ALL)
def test_rrd_verify_accepts_the_file_and_rejects_a_damaged_copy(recorded, name, tmp_path):
    path = recorded[name].stats.path
    assert recorded[name].stats.bytes == path.stat().st_size > 0
    good = subprocess.run([RERUN, "rrd", "verify", str(path)], capture_output=True)
    assert good.returncode == 0, good.stderr.decode()
    damaged = tmp_path / "damaged.rrd"
    data = path.read_bytes()
    damaged.write_bytes(data[: len(data) // 2])
    bad = subprocess.run([RERUN, "rrd", "verify", str(damaged)], capture_output=True)
    assert bad.returncode != 0


@pytest.mark.parametrize("name", ALL)
def test_entity_paths_are_the_expected_ones(recorded, name):
    rec = recorded[name]
    schema_paths = set(RrdReader(rec.stats.path).store().schema().entity_paths())
    expected = {recording.WORLD, recording.AREA, recording.TARGETS, recording.GRAPH}
    expected |= {recording.LINKS, recording.FRAMES, recording.SENDERS, recording.RUN_EVENTS}
    expected |= {recording.FRAMES_SERIES, recording.KILOBYTES_SERIES}
    expected |= {recording.DECISION_SERIES, recording.TARGET_SERIES, recording.TARGET_LABELS}
    expected.add(recording.UAVS)
    expected.add(recording.UAV_EVENTS)
    sim = rec.result.sim
    if any(
        j is not None and t is not None
        for j, t in zip(sim.decisions, commit_times_s(sim), strict=True)
    ):
        expected.add(recording.COMMITS)
    if 0 < len(named_uavs(rec)) <= recording.LABEL_LIMIT:
        expected.add(recording.UAV_LABELS)
    expected.add(recording.VERDICT)
    if not rec.result.converged:
        expected.add(recording.VERDICT_LABEL)
    if wrong_targets(rec):
        expected.add(recording.PROBLEM_LABELS)
    if rec.flight is not None:
        expected |= {recording.TRAILS, recording.ASSIGNMENTS, recording.IMPACTS}
        if rec.strikers():
            expected.add(recording.RANGES)
    assert schema_paths == expected
    assert set(rec.stats.entity_paths) == expected
    # What the writer says it wrote is what the file holds.
    for path in expected:
        rows = sum(b.num_rows for b in rec.chunks.get(path, []))
        assert rows == rec.stats.rows.get(path, 0), path


@pytest.mark.parametrize("name", ALL)
def test_one_text_log_row_per_note_naming_its_uav_with_its_level(recorded, name):
    rec = recorded[name]
    log = sorted(rec.result.sim.log, key=lambda e: e.t_s)
    times, texts = rec.column(recording.UAV_EVENTS, "TextLog:text")
    _, levels = rec.column(recording.UAV_EVENTS, "TextLog:level")
    assert len(texts) == len(log) > 0
    np.testing.assert_allclose(times, [e.t_s for e in log], atol=1e-9)
    for note, (text,), (level,) in zip(log, texts, levels, strict=True):
        # One entity holds every UAV's notes: each row names its UAV first.
        assert text.startswith(f"[{note.kind}] UAV {rec.ids[note.uav]}")
        if note.kind != "kill":
            assert text.endswith(note.text)
        assert level == ("WARN" if note.kind in ("timeout", "kill") else "INFO")


def row_at(times: np.ndarray, t_s: float) -> int:
    """The row holding at ``t_s`` (the last at or before it, as the viewer's latest-at
    query finds it; instants are whole nanoseconds on the timeline)."""
    return int(np.searchsorted(times, t_s + 1e-9, side="right")) - 1


def flown_instants(flight: FlightResult) -> np.ndarray:
    """Every instant at which some UAV has a flown sample: its grid samples and its exact
    end where that falls between two (an arrival or death off the grid)."""
    instants = []
    for k in range(len(flight.uav_ids)):
        t = flight.t_s[~np.isnan(flight.x_m[k])]
        end = float(flight.end_time_s[k])
        instants.extend(t if end <= t[-1] + 1e-9 else np.append(t, end))
    return np.unique(np.round(np.array(instants) * 1e9)) * 1e-9


@pytest.mark.parametrize("name", FLOWN)
def test_one_uav_entity_holds_every_uav_at_every_flown_instant(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    n = len(rec.ids)
    times, rows = rec.column(recording.UAVS, "Points3D:positions")
    np.testing.assert_allclose(times, flown_instants(flight), atol=2e-9)
    # Instance k is UAV k in every row: N instances a row, at the flight's positions.
    assert {len(row) for row in rows} == {n}
    positions = np.array(rows)
    final = np.column_stack(flight.final.columns()[:3])
    for k in range(n):
        on_grid = ~np.isnan(flight.x_m[k])
        flown = np.column_stack([c[k, on_grid] for c in (flight.x_m, flight.y_m, flight.z_m)])
        at = [row_at(times, t) for t in flight.t_s[on_grid]]
        np.testing.assert_allclose(
            positions[at, k], flown, atol=1e-3 * max(1.0, np.abs(flown).max())
        )
        end = row_at(times, float(flight.end_time_s[k]))
        np.testing.assert_allclose(positions[end, k], final[k], rtol=1e-5, atol=1e-3)
        # After its end a UAV stays where it ended.
        np.testing.assert_allclose(
            positions[end:, k], positions[end, k][None, :].repeat(len(times) - end, 0), atol=1e-3
        )
    # A striker vanishes when it hits (radius 0; its instance stays); every other UAV stays.
    radius_t, radii = rec.column(recording.UAVS, "Points3D:radii")
    assert {len(row) for row in radii} == {n}
    radii = np.array(radii)
    for k in range(n):
        gone = radius_t >= flight.end_time_s[k] - 1e-9
        assert np.all(radii[~gone, k] > 0)
        if flight.outcome[k] == "arrived":
            assert gone.any() and np.all(radii[gone, k] == 0.0)
        else:
            assert np.all(radii[gone, k] > 0)


@pytest.mark.parametrize("name", FLOWN)
def test_one_trail_entity_holds_each_uavs_path_named_by_its_class_id(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    times, strips = rec.column(recording.TRAILS, "LineStrips3D:strips")
    class_t, classes = rec.column(recording.TRAILS, "LineStrips3D:class_ids")
    np.testing.assert_array_equal(class_t, times)
    # A row per flown instant after the first: each row draws what was flown since the last.
    np.testing.assert_allclose(times, flown_instants(flight)[1:], atol=2e-9)
    final = np.column_stack(flight.final.columns()[:3])
    for k, uav in enumerate(rec.ids):
        mine = [
            (t, np.array(strip))
            for t, row, ids in zip(times, strips, classes, strict=True)
            for strip, c in zip(row, ids, strict=True)
            if c == uav
        ]
        end = float(flight.end_time_s[k])
        # One segment per row up to the UAV's end, and none after.
        assert [t for t, _ in mine] == [t for t in times if t <= end + 1e-9]
        # One continuous path from its first flown sample to where it ended.
        for (_, before), (_, after) in itertools.pairwise(mine):
            np.testing.assert_allclose(before[1], after[0])
        first = [flight.x_m[k, 0], flight.y_m[k, 0], flight.z_m[k, 0]]
        np.testing.assert_allclose(mine[0][1][0], first, rtol=1e-5, atol=1e-3)
        np.testing.assert_allclose(mine[-1][1][1], final[k], rtol=1e-5, atol=1e-3)
    # The trail's annotation context names each class id after its UAV, for hovering.
    (context,) = [
        b.column("AnnotationContext:context")[0].as_py()
        for b in rec.static[recording.TRAILS]
        if "AnnotationContext:context" in b.schema.names
    ]
    (classes,) = context
    names = {c["class_id"]: c["class_description"]["info"]["label"] for c in classes}
    assert names == {u: f"U{u}" for u in rec.ids}


@pytest.mark.parametrize("name", ALL)
def test_targets_are_one_static_row(recorded, name):
    rec = recorded[name]
    targets = rec.result.scenario.targets
    (batch,) = rec.static[recording.TARGETS]
    assert batch.num_rows == 1
    assert recording.TARGETS not in rec.chunks
    positions = batch.column("Points3D:positions")[0].as_py()
    labels = batch.column("Points3D:labels")[0].as_py()
    np.testing.assert_allclose(positions, [t.position_m for t in targets])
    names = [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]
    assert labels == names
    radii = batch.column("Points3D:radii")[0].as_py()
    values = [t.value for t in targets]
    # Larger value, larger sphere.
    for a, b in itertools.pairwise(np.argsort(values)):
        assert radii[a] <= radii[b] + 1e-6
    # The drawn names are dark (the viewer puts a 3-D label on a light box, in its point's
    # colour) and anchored south of the impact ring (1.7 radii), so they leave it free.
    assert batch.column("Points3D:show_labels")[0].as_py() == [False]
    assert static_value(rec, recording.TARGET_LABELS, "Points3D:labels") == names
    (dark,) = static_value(rec, recording.TARGET_LABELS, "Points3D:colors")
    assert sum(rgba(dark)[:3]) < 100
    anchors = np.array(static_value(rec, recording.TARGET_LABELS, "Points3D:positions"))
    offset = np.array(positions) - anchors
    np.testing.assert_allclose(offset[:, [0, 2]], 0.0, atol=1e-6)
    assert np.all(offset[:, 1] > 1.7 * np.array(radii))


@pytest.mark.parametrize("name", ALL)
def test_every_frame_is_drawn_once(recorded, name):
    rec = recorded[name]
    tx = rec.result.sim.transmissions
    times, strips = rec.column(recording.FRAMES, "LineStrips3D:strips")
    assert sum(len(s) for s in strips) == sum(
        len(r.receivers) + len(r.lost) + len(r.collided) for r in tx
    )
    lit_ns = sorted({round(t * 1e9) for t, s in zip(times, strips, strict=True) if s})
    assert lit_ns == sorted({round(r.t_s * 1e9) for r in tx if r.receivers or r.lost})
    # Every sender flashes, also one that nobody could hear.
    ring_t, rings = rec.column(recording.SENDERS, "LineStrips3D:strips")
    flashes = Counter(round(t * 1e9) for t, row in zip(ring_t, rings, strict=True) for _ in row)
    assert flashes == Counter(t_ns for t_ns, _ in {(round(r.t_s * 1e9), r.sender) for r in tx})
    # A flash is over at most FRAME_FLASH_S later, and the last one is cleared.
    assert strips[-1] == []
    lit = [t for t, s in zip(times, strips, strict=True) if s]
    dark = [t for t, s in zip(times, strips, strict=True) if not s]
    for t in lit:
        following = [d for d in dark if d > t] + [u for u in lit if u > t]
        assert min(following) - t <= recording.FRAME_FLASH_S + 1e-9
    if any(r.lost for r in tx):
        _, colors = rec.column(recording.FRAMES, "LineStrips3D:colors")
        red = rr.components.ColorBatch([pal.LOST_COLOR]).as_arrow_array()[0].as_py()
        assert sum(c == red for row in colors for c in row) == sum(len(r.lost) for r in tx)


@pytest.mark.parametrize("name", ALL)
def test_final_metrics_match_the_run(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    _, frames = rec.column(recording.FRAMES_SERIES, "Scalars:scalars")
    sent, received, lost, collided = frames[-1]
    assert sent == sim.counters.transmissions
    assert lost == sim.counters.dropped
    assert collided == sim.counters.collisions == 0  # no shared medium here
    assert received == sum(len(r.receivers) for r in sim.transmissions)
    names = static_value(rec, recording.FRAMES_SERIES, "SeriesLines:names")
    assert names == ["frames sent", "receptions", "receptions lost", "receptions collided"]
    _, kb = rec.column(recording.KILOBYTES_SERIES, "Scalars:scalars")
    assert kb[-1][0] == pytest.approx(sim.counters.bytes_sent / 1000.0)
    # Cumulative series never go down.
    assert np.all(np.diff(np.array(frames), axis=0) >= 0)
    _, counts = rec.column(recording.TARGET_SERIES, "Scalars:scalars")
    holding = Counter(d for d, alive in zip(sim.decisions, sim.alive, strict=True) if alive)
    assert counts[-1] == [holding.get(j, 0) for j in range(len(rec.result.scenario.targets))]
    assert counts[0] == [0] * len(rec.result.scenario.targets)
    _, shares = rec.column(recording.DECISION_SERIES, "Scalars:scalars")
    n = len(rec.ids)
    decided = sum(f is not None for f in sim.finish_times_s) / n
    assigned = sum(d is not None for d, a in zip(sim.decisions, sim.alive, strict=True) if a) / n
    assert shares[-1] == pytest.approx([decided, assigned])


@pytest.mark.parametrize("name", ALL)
def test_uavs_end_in_the_colour_of_their_decision(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    palette = target_colors(len(rec.result.scenario.targets))
    killed = {e.uav for e in sim.log if e.kind == "kill"}
    times, colors = rec.column(recording.UAVS, "Points3D:colors")
    _, labels = rec.column(recording.UAVS, "Points3D:labels")
    assert times[0] == 0.0 and set(colors[0]) == {packed(pal.UNDECIDED_COLOR)}
    for k in range(len(rec.ids)):
        if k in killed:
            want, label = pal.DEAD_COLOR, f"U{rec.ids[k]} killed"
        elif sim.decisions[k] is not None:
            j = sim.decisions[k]
            want, label = palette[j], f"U{rec.ids[k]}>T{rec.result.problem.target_ids[j]}"
        elif sim.finish_times_s[k] is not None:
            want, label = pal.RESERVE_COLOR, f"U{rec.ids[k]}"
        else:
            want, label = pal.UNDECIDED_COLOR, f"U{rec.ids[k]}"
        assert colors[-1][k] == packed(want)
        # The full name is for hovering; UAV_LABELS draws the legible ones.
        assert labels[-1][k] == label


def test_a_kill_shows_in_events_graph_and_links(recorded):
    rec = recorded["swarmA-kill"]
    k = 2  # UAV 3
    kill_t = 0.01
    times, texts = rec.column(recording.UAV_EVENTS, "TextLog:text")
    _, levels = rec.column(recording.UAV_EVENTS, "TextLog:level")
    (row,) = [i for i, (text,) in enumerate(texts) if text == "[kill] UAV 3 killed"]
    assert levels[row] == ["WARN"] and times[row] == pytest.approx(kill_t)
    edge_t, edges = rec.column(recording.GRAPH, "GraphEdges:edges")
    assert edge_t.tolist() == pytest.approx([0.0, kill_t])
    graph = rec.result.graph
    assert len(edges[0]) == graph.number_of_edges()
    assert len(edges[1]) == graph.number_of_edges() - graph.degree[k]
    assert all("U3" not in (e["first"], e["second"]) for e in edges[1])
    link_t, links = rec.column(recording.LINKS, "LineStrips3D:strips")
    end_s = rec.result.sim.end_s - 1e-9  # the timeline keeps whole nanoseconds
    after = [len(s) for t, s in zip(link_t, links, strict=True) if kill_t <= t < end_s]
    assert after and set(after) == {graph.number_of_edges() - graph.degree[k]}


@pytest.mark.parametrize("name", FLOWN)
def test_strikes_and_arrows_follow_the_flight(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    times, rings = rec.column(recording.IMPACTS, "LineStrips3D:strips")
    struck = sorted(
        max(flight.arrival_time_s[k] for k in tf.members if flight.outcome[k] == "arrived")
        for tf in flight.targets.values()
        if any(flight.outcome[k] == "arrived" for k in tf.members)
    )
    np.testing.assert_allclose(times, struck)
    assert [len(r) for r in rings] == list(range(1, len(struck) + 1))
    arrow_t, vectors = rec.column(recording.ASSIGNMENTS, "Arrows3D:vectors")
    _, origins = rec.column(recording.ASSIGNMENTS, "Arrows3D:origins")
    target_m = np.array([t.position_m for t in rec.result.scenario.targets])
    for t, vs, os_ in zip(arrow_t, vectors, origins, strict=True):
        flying = [
            k
            for k, j in enumerate(flight.assignment)
            # Times on the timeline are whole nanoseconds.
            if j is not None
            and commit_times_s(rec.result.sim)[k] <= t + 1e-9 < flight.end_time_s[k]
        ]
        assert len(vs) == len(flying)
        # Every arrow points from a UAV at its own target.
        heads = np.array(os_).reshape(-1, 3) + np.array(vs).reshape(-1, 3)
        want = target_m[[flight.assignment[k] for k in flying]].reshape(-1, 3)
        np.testing.assert_allclose(heads, want, atol=1e-3)
    _, run_text = rec.column(recording.RUN_EVENTS, "TextLog:text")
    tids = rec.result.problem.target_ids
    for j in flight.targets:
        assert sum(text.startswith(f"T{tids[j]} ") for (text,) in run_text) == 1


def test_recording_identity_and_blueprint(recorded, tmp_path):
    rec = recorded["paper"]
    reader = RrdReader(rec.stats.path)
    (store,) = reader.recordings()
    assert store.application_id == recording.APP_ID
    again = write_recording(rec.result, rec.flight, tmp_path / "again.rrd")
    (store_again,) = RrdReader(again.path).recordings()
    assert store_again.recording_id == store.recording_id
    other = recorded["paper-decision"]
    (store_other,) = RrdReader(other.stats.path).recordings()
    assert store_other.recording_id != store.recording_id
    (blueprint,) = reader.blueprints()
    kinds = Counter()
    for chunk in reader.stream(store=blueprint):
        batch = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in batch.schema.names:
            kinds.update(
                v
                for row in batch.column("ViewBlueprint:class_identifier").to_pylist()
                for v in row or []
            )
    assert kinds == {"3D": 1, "TimeSeries": 6, "Graph": 1, "TextDocument": 1, "TextLog": 1}
    values = blueprint_values(rec.stats.path)
    # The run's document wraps its lines (a text log's table cuts them).
    assert values["TextDocumentFormat:word_wrap"] == [[True]]
    assert values["TimePanelBlueprint:timeline"] == [[recording.TIMELINE]]
    # The graph keeps the recorded layout: every force of the view's own layout is off.
    for force in ("ForceLink", "ForceManyBody", "ForcePosition", "ForceCollisionRadius"):
        assert values[f"{force}:enabled"] == [[False]], force
    assert values["ForceCenter:enabled"] == [[False]]


def test_bad_input_is_named(recorded, tmp_path):
    rec = recorded["swarmA"]
    unlogged = dataclasses.replace(rec.result.sim, transmissions=())
    with pytest.raises(ValueError, match="log_transmissions"):
        write_recording(dataclasses.replace(rec.result, sim=unlogged), None, tmp_path / "x.rrd")
    with pytest.raises(UserError, match="does not exist"):
        write_recording(rec.result, None, tmp_path / "missing" / "x.rrd")
    (tmp_path / "taken.rrd").mkdir()
    with pytest.raises(UserError, match=r"taken\.rrd"):
        write_recording(rec.result, None, tmp_path / "taken.rrd")
    other = recorded["paper"].flight
    with pytest.raises(ValueError, match="uav_ids"):
        write_recording(rec.result, other, tmp_path / "x.rrd")


def cielab(rgb) -> np.ndarray:
    """sRGB (0-255, shape (..., 3)) to CIELAB (D65): distances there track what eyes see."""
    c = np.asarray(rgb, dtype=float) / 255.0
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    to_xyz = np.array(
        [[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]]
    )
    xyz = linear @ to_xyz.T / np.array([0.95047, 1.0, 1.08883])
    f = np.where(xyz > 216 / 24389, np.cbrt(xyz), (24389 / 27 * xyz + 16) / 116)
    return np.stack(
        (116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])),
        axis=-1,
    )


def test_palette_keeps_24_targets_apart():
    colors = target_colors(24)
    assert np.all(colors[:, 3] == 255)
    lab = cielab(colors[:, :3])
    # CIE76 distance: 2.3 is just noticeable; 25 is another colour at a glance.
    assert pdist(lab).min() > 25.0
    # ... and none is taken for a UAV's state colour (undecided, reserve, dead).
    states = [pal.UNDECIDED_COLOR, pal.RESERVE_COLOR, pal.DEAD_COLOR]
    assert cdist(lab, cielab([c[:3] for c in states])).min() > 15.0
    # A target keeps its colour whatever the number of targets, and more stay distinct.
    many = target_colors(40)
    assert np.array_equal(many[:24], colors)
    assert pdist(cielab(many[:, :3])).min() > 5.0


@pytest.mark.parametrize("name", ALL)
def test_decision_timeline_holds_the_decision_phase_alone(recorded, name):
    rec = recorded[name]
    end_ns = round(rec.result.sim.end_s * 1e9)
    latest = 0
    for path, batches in rec.chunks.items():
        for batch in batches:
            sim_ns = batch.column(recording.TIMELINE).cast(pa.int64()).to_numpy()
            if recording.DECISION_TIMELINE not in batch.schema.names:
                # The flight after the decision is on sim_time only.
                assert np.all(sim_ns > end_ns), path
                continue
            decision_ns = batch.column(recording.DECISION_TIMELINE).cast(pa.int64()).to_numpy()
            # The same instants, up to the end of the decision phase (1 ns of rounding).
            np.testing.assert_array_equal(decision_ns, sim_ns)
            assert np.all(decision_ns <= end_ns + 1), path
            latest = max(latest, int(decision_ns.max()))
    # The verdict row sits at the end, so the decision timeline spans the whole phase.
    assert abs(latest - end_ns) <= 1


@pytest.mark.parametrize("name", ALL)
def test_one_commit_marker_per_committed_uav_at_its_commit_time(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    tids = rec.result.problem.target_ids
    palette = target_colors(len(tids))
    commits = {
        (round(t_s * 1e6), j)  # to the microsecond: the timeline truncates to whole ns
        for j, t_s in zip(sim.decisions, commit_times_s(sim), strict=True)
        if j is not None and t_s is not None
    }
    assert commits
    # One entity: a marker per commit at its instant, its height the target's id, its
    # colour the target's (same-instant commits to one target are one marker).
    times, values = rec.column(recording.COMMITS, "Scalars:scalars")
    color_t, colors = rec.column(recording.COMMITS, "SeriesPoints:colors")
    np.testing.assert_array_equal(color_t, times)
    drawn = set()
    for t_s, (value,), (color,) in zip(times, values, colors, strict=True):
        (j,) = [j for j, tid in enumerate(tids) if float(tid) == value]
        assert rgba(color)[:3] == tuple(palette[j, :3])
        drawn.add((round(t_s * 1e6), j))
    assert len(drawn) == len(times) and drawn == commits


@pytest.mark.parametrize("name", FLOWN)
def test_striker_distances_run_through_the_flight_and_meet_zero_together(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    targets_m = np.array([t.position_m for t in rec.result.scenario.targets])
    strikers = rec.strikers()
    times, rows = rec.column(recording.RANGES, "Scalars:scalars")
    distances = np.array(rows)
    # One series (instance) per striker, team by team; no reserve has one.
    assert distances.shape == (len(times), len(strikers))
    hits: dict[int, list[float]] = {}
    for i, (j, k) in enumerate(strikers):
        drawn = ~np.isnan(distances[:, i])
        t, distance_m = times[drawn], distances[drawn, i]
        # From the start, past the decision, to the UAV's end (arrival or death), then none.
        assert t[0] == 0.0 and t[-1] > rec.result.sim.end_s
        assert t[-1] == pytest.approx(flight.end_time_s[k], abs=1e-9)
        assert not drawn[times > flight.end_time_s[k] + 1e-9].any()
        on_grid = ~np.isnan(flight.x_m[k])
        flown = np.column_stack([c[k, on_grid] for c in (flight.x_m, flight.y_m, flight.z_m)])
        at = [row_at(t, s) for s in flight.t_s[on_grid]]
        np.testing.assert_allclose(
            distance_m[at], np.linalg.norm(flown - targets_m[j], axis=1), rtol=1e-5, atol=1e-3
        )
        if flight.outcome[k] == "arrived":
            # Read back: when the line first reaches (about) 0.
            hits.setdefault(j, []).append(float(t[np.argmax(distance_m < 0.5)]))
    assert hits
    for j, when in hits.items():
        # Synchronised arrival, seen in the data: every striker of a target hits together.
        assert max(when) - min(when) < 0.05, j
        assert min(when) == pytest.approx(flight.targets[j].arrival_time_s, abs=0.05)


@pytest.mark.parametrize("name", FLOWN)
def test_each_strike_is_one_row_warning_when_over_or_under_struck(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    tids = rec.result.problem.target_ids
    _, texts = rec.column(recording.RUN_EVENTS, "TextLog:text")
    _, levels = rec.column(recording.RUN_EVENTS, "TextLog:level")
    rows = dict(zip([t for (t,) in texts], [lv for (lv,) in levels], strict=True))
    for j, tf in flight.targets.items():
        (row,) = [t for t in rows if t.startswith(f"T{tids[j]} ")]
        arrived = sum(flight.outcome[k] == "arrived" for k in tf.members)
        need = rec.result.scenario.targets[j].required
        slow = arrived and tf.min_impact_speed_mps < tf.required_impact_speed_mps
        assert rows[row] == ("WARN" if arrived != need or slow else "INFO"), row
        if arrived > need:
            assert "OVER-STRUCK" in row
        elif 0 < arrived < need:
            assert "UNDER-STRUCK" in row


def test_an_over_struck_partitioned_run_warns(recorded):
    rec = recorded["swarmB"]
    result = rec.result
    assert result.partition.over_struck and not result.converged
    times, texts = rec.column(recording.RUN_EVENTS, "TextLog:text")
    _, levels = rec.column(recording.RUN_EVENTS, "TextLog:level")
    warnings = {t for (t,), (lv,) in zip(texts, levels, strict=True) if lv == "WARN"}
    tids = result.problem.target_ids
    for j in result.partition.over_struck:
        assert any(t.startswith(f"T{tids[j]} OVER-STRUCK") for t in warnings)
    (closing,) = [t for (t,) in texts if t.startswith("decision ")]
    assert "DID NOT CONVERGE (disagreement)" in closing and closing in warnings
    # Every problem is a row of its own (joined into one, they were cut off).
    for problem in (*result.verdict.problems, *result.evaluation.violations):
        assert problem in warnings
    problem_t = [t for t, (text,) in zip(times, texts, strict=True) if text in warnings]
    assert min(problem_t) == pytest.approx(result.sim.end_s, abs=1e-9)


@pytest.mark.parametrize("name", ALL)
def test_graph_nodes_have_fixed_spread_positions(recorded, name):
    rec = recorded[name]
    graph = rec.result.graph
    positions = np.array(static_value(rec, recording.GRAPH, "GraphNodes:positions"))
    assert positions.shape == (len(rec.ids), 2) and np.all(np.isfinite(positions))
    # Spread for their names: no two nodes closer than half a mean edge.
    assert pdist(positions).min() > 0.5 * recording.GRAPH_EDGE_UNITS
    edges = np.array(graph.edges)
    linked = np.linalg.norm(positions[edges[:, 0]] - positions[edges[:, 1]], axis=1)
    assert linked.mean() == pytest.approx(recording.GRAPH_EDGE_UNITS)
    # Hops read as distances: linked nodes sit closer than the average pair.
    assert linked.mean() < pdist(positions).mean()
    # The view's visible range holds every node.
    (bounds,) = blueprint_values(rec.stats.path)["VisualBounds2D:range"]
    (box,) = bounds
    assert box["x_range"][0] < positions[:, 0].min() and positions[:, 0].max() < box["x_range"][1]
    assert box["y_range"][0] < positions[:, 1].min() and positions[:, 1].max() < box["y_range"][1]


def test_graph_layout_is_the_same_in_every_recording_of_a_run(recorded):
    flown = static_value(recorded["paper"], recording.GRAPH, "GraphNodes:positions")
    alone = static_value(recorded["paper-decision"], recording.GRAPH, "GraphNodes:positions")
    assert flown == alone


def test_graph_layout_follows_the_map_and_spreads_a_line(recorded):
    # swarmB: three components; each stays centred on its UAVs.
    result = recorded["swarmB"].result
    start = np.array([u.position_m[:2] for u in result.scenario.uavs])
    layout = graph_layout(result.graph, start)
    for members in nx.connected_components(result.graph):
        nodes = sorted(members)
        np.testing.assert_allclose(layout[nodes].mean(axis=0), start[nodes].mean(axis=0))
    # Twenty UAVs on one line, 10 m apart, linked to their neighbours within 25 m: drawn
    # at their starts the graph is a line with every node on its neighbours' edges.
    line = nx.Graph((a, b) for a in range(20) for b in range(a + 1, min(a + 3, 20)))
    start_m = np.column_stack((10.0 * np.arange(20), np.zeros(20)))
    spread = graph_layout(line, start_m)
    assert np.ptp(spread[:, 1]) > 0.1 * np.ptp(spread[:, 0])
    assert pdist(spread).min() > 4.0
    # Kept along the line, as on the map, and the same on every call (no random draw).
    assert np.ptp(spread[:, 0]) > np.ptp(spread[:, 1])
    np.testing.assert_array_equal(spread, graph_layout(line, start_m))


def _largest_component(graph: nx.Graph) -> nx.Graph:
    members = max(nx.connected_components(graph), key=len)
    return nx.convert_node_labels_to_integers(graph.subgraph(members))


def _kamada_kawai_energy(graph: nx.Graph, layout: np.ndarray) -> float:
    """Kamada-Kawai's energy of ``layout`` (rows: sorted nodes) at its best scale."""
    nodes = sorted(graph)
    hops = np.array(nx.floyd_warshall_numpy(graph, nodelist=nodes))
    upper = np.triu_indices(len(nodes), 1)
    d, span = hops[upper], pdist(layout)
    weight = d**-2.0
    scale = (weight * span * d).sum() / (weight * span**2).sum()
    return float((weight * (scale * span - d) ** 2).sum())


@pytest.mark.parametrize(
    "graph",
    [
        nx.Graph((a, b) for a in range(20) for b in range(a + 1, min(a + 3, 20))),
        nx.convert_node_labels_to_integers(nx.grid_2d_graph(6, 6)),
        nx.barbell_graph(8, 4),
        _largest_component(nx.random_geometric_graph(80, 0.22, seed=3)),
    ],
    ids=["line", "grid", "barbell", "range-graph"],
)
def test_stress_layout_reaches_the_energy_of_networkx_kamada_kawai(graph):
    ours = stress_layout(graph)
    solved = nx.kamada_kawai_layout(graph)  # scipy's quasi-Newton on the same energy
    theirs = np.array([solved[v] for v in sorted(graph)])
    assert _kamada_kawai_energy(graph, ours) <= 1.01 * _kamada_kawai_energy(graph, theirs)
    # From the same circle, never a random draw: the same picture on every call.
    np.testing.assert_array_equal(ours, stress_layout(graph))


@pytest.mark.parametrize("name", ALL)
def test_camera_sees_every_flown_point_and_fills_the_view(recorded, name):
    rec = recorded[name]
    values = blueprint_values(rec.stats.path)
    (eye,) = values["EyeControls3D:position"][0]
    (look,) = values["EyeControls3D:look_target"][0]
    points = [p for row in rec.column(recording.UAVS, "Points3D:positions")[1] for p in row]
    (centre,) = static_value(rec, recording.AREA, "Boxes3D:centers")
    (half,) = static_value(rec, recording.AREA, "Boxes3D:half_sizes")
    points += [
        [centre[0] + sx * half[0], centre[1] + sy * half[1], 0.0]
        for sx in (-1, 1)
        for sy in (-1, 1)
    ]
    # The viewer's camera: a pinhole looking from eye to look, up +z.
    forward = np.subtract(look, eye) / np.linalg.norm(np.subtract(look, eye))
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = np.array(points) - eye
    depth = rel @ forward
    tan_y = math.tan(math.radians(recording.VIEW_FOV_Y_DEG) / 2.0)
    x = rel @ right / depth / (tan_y * recording.world_view_aspect())
    y = rel @ up / depth / tan_y
    assert np.all(depth > 0)
    assert np.abs(x).max() <= 1.0 and np.abs(y).max() <= 1.0
    # One side spans the view (less its margin); the other as far as the area's shape lets.
    assert max(np.ptp(x), np.ptp(y)) / 2.0 > 0.85
    assert np.ptp(x) * np.ptp(y) / 4.0 > 0.5


@pytest.mark.parametrize("name", ["paper", "paper-decision"])
def test_strikers_stand_out_from_reserves(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    strikers = [k for k, j in enumerate(sim.decisions) if j is not None and sim.alive[k]]
    reserves = [
        k
        for k, j in enumerate(sim.decisions)
        if j is None and sim.alive[k] and sim.finish_times_s[k] is not None
    ]
    assert strikers and reserves

    # As the decision ends (with a flight, strikers vanish later as they hit).
    def last(k: int, component: str):
        times, rows = rec.column(recording.UAVS, f"Points3D:{component}")
        return rows[row_at(times, sim.end_s)][k]

    assert min(last(k, "radii") for k in strikers) >= 2.0 * max(last(k, "radii") for k in reserves)
    for k in reserves:
        r, g, b, a = rgba(last(k, "colors"))
        # Grey (no hue to take for a target's) and see-through.
        assert max(r, g, b) - min(r, g, b) < 30 and a < 128
    assert all(rgba(last(k, "colors"))[3] == 255 for k in strikers)


@pytest.mark.parametrize("name", ALL)
def test_drawn_uav_names_are_dark_and_only_for_strikers_and_the_dead(recorded, name):
    rec = recorded[name]
    named = named_uavs(rec)
    if not 0 < len(named) <= recording.LABEL_LIMIT:
        assert recording.UAV_LABELS not in rec.chunks
        return
    (dark,) = static_value(rec, recording.UAV_LABELS, "Points3D:colors")
    assert sum(rgba(dark)[:3]) < 100
    times, rows = rec.column(recording.UAV_LABELS, "Points3D:labels")
    drawn = {label.split()[0] for row in rows for label in row}
    assert drawn == {f"U{rec.ids[k]}" for k in named}
    # Each committed UAV is named from its commit on, until it hits.
    sim = rec.result.sim
    for k, (j, t_s) in enumerate(zip(sim.decisions, commit_times_s(sim), strict=True)):
        if j is None or t_s is None or not sim.alive[k]:
            continue
        after = [row for t, row in zip(times, rows, strict=True) if t >= t_s - 1e-9]
        assert f"U{rec.ids[k]}" in after[0]
    killed = {e.uav for e in sim.log if e.kind == "kill"}
    assert {f"U{rec.ids[k]} killed" for k in killed} <= set(rows[-1])


def test_recording_is_written_in_batches(recorded):
    # One send_columns per entity, not one rr.log per sample (which took several seconds
    # for a 20-UAV flight), and every UAV in each row of one entity: thousands of
    # positions come in a few hundred rows and a few chunks per entity.
    rec = recorded["paper"]
    _, rows = rec.column(recording.UAVS, "Points3D:positions")
    assert sum(len(row) for row in rows) > 5000 and len(rows) < 500
    assert max(len(batches) for batches in rec.chunks.values()) <= 4


def recorded_rows(path: Path, entity: str, component: str) -> list[tuple[float, list]]:
    """(time s, value) of every temporal row of ``entity`` holding ``component``, read back."""
    rows = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        t = batch.column("sim_time").cast(pa.int64()).to_numpy() * 1e-9
        values = batch.column(component).to_pylist()
        rows += [(float(t[i]), values[i]) for i in range(batch.num_rows) if values[i] is not None]
    return rows


def test_links_that_come_and_go_are_drawn_when_they_change(tmp_path):
    """paper at 0.5 s per hop: the graph view's edges follow ``sim.link_changes``."""
    result = run(RunConfig(scenario="paper", latency="const:0.5", log_transmissions=True))
    changes = result.sim.link_changes
    assert changes
    stats = write_recording(result, result.flight, tmp_path / "moving.rrd")
    rows = {
        round(t, 6): {(e["first"], e["second"]) for e in edges}
        for t, edges in recorded_rows(stats.path, recording.GRAPH, "GraphEdges:edges")
    }
    ids = result.problem.uav_ids
    expected = {(min(a, b), max(a, b)) for a, b in result.graph.edges}
    assert rows[0.0] == {(f"U{ids[a]}", f"U{ids[b]}") for a, b in expected}
    for t_s in sorted({c.t_s for c in changes}):
        for c in changes:
            if c.t_s == t_s:
                (expected.add if c.up else expected.discard)((c.a, c.b))
        assert rows[round(t_s, 6)] == {(f"U{ids[a]}", f"U{ids[b]}") for a, b in expected}


def test_restrike_waves_and_the_outcome_are_in_the_run_log(tmp_path):
    config = RunConfig(topology="complete", kills=((2, 5.0),), log_transmissions=True)
    result = run(config)
    (wave,) = result.waves
    stats = write_recording(result, result.flight, tmp_path / "restrike.rrd")
    rows = [
        (t, text[0]) for t, text in recorded_rows(stats.path, recording.RUN_EVENTS, "TextLog:text")
    ]
    waves = [(t, text) for t, text in rows if text.startswith("restrike wave")]
    assert [t for t, _ in waves] == pytest.approx([wave.start_s])
    assert "UAV 2 (T1) killed at 5.00 s" in waves[0][1] and wave.end_reason in waves[0][1]
    (mission,) = [(t, text) for t, text in rows if text.startswith("mission:")]
    assert mission[0] == pytest.approx(result.outcome.mission_time_s, abs=1e-6)
    assert f"{len(result.outcome.struck)} of 5 targets struck" in mission[1]


def test_collisions_on_a_shared_medium_are_drawn_apart_from_losses(tmp_path):
    config = RunConfig(
        mac="csma", bitrate_bps=1e6, latency="const:0.0001", loss=0.1, log_transmissions=True
    )
    result = run(config)
    stats = write_recording(result, result.flight, tmp_path / "csma.rrd")
    rows = recorded_rows(stats.path, recording.FRAMES, "LineStrips3D:colors")
    colors = [c for _, row in rows for c in row]
    tx = result.sim.transmissions
    collided = sum(len(r.collided) for r in tx)
    assert collided == result.sim.counters.collisions > 0
    for color, expected in (
        (pal.COLLIDED_COLOR, collided),
        (pal.LOST_COLOR, sum(len(r.lost) for r in tx)),
    ):
        packed = rr.components.ColorBatch([color]).as_arrow_array()[0].as_py()
        assert sum(c == packed for c in colors) == expected


def test_share_decided_rises_when_the_uavs_finish(recorded):
    # swarmA: every UAV holds its target before it finishes, so finishing changes no
    # state; the share must still reach 1 at the last finish, inside the decision phase.
    rec = recorded["swarmA"]
    sim = rec.result.sim
    finish = sorted(sim.finish_times_s)
    assert None not in finish and max(finish) <= sim.end_s
    times, shares = rec.column(recording.DECISION_SERIES, "Scalars:scalars")
    decided = np.array([row[0] for row in shares])
    for t_s in finish:
        at = decided[times <= t_s + 1e-9][-1]
        assert at == pytest.approx(sum(f <= t_s + 1e-9 for f in finish) / len(finish))
    assert decided[times <= max(finish) + 1e-9][-1] == 1.0


def _documents(rec: Recorded) -> tuple[np.ndarray, list[str]]:
    times, texts = rec.column(recording.VERDICT, "TextDocument:text")
    return times, [text for (text,) in texts]


@pytest.mark.parametrize("name", ALL)
def test_the_run_document_holds_every_run_row_whole_with_the_verdict_first(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    assert static_value(rec, recording.VERDICT, "TextDocument:media_type") == ["text/markdown"]
    times, documents = _documents(rec)
    row_t, rows = rec.column(recording.RUN_EVENTS, "TextLog:text")
    _, levels = rec.column(recording.RUN_EVENTS, "TextLog:level")
    # Each row, whole (a table cut them), in the document from its instant on, WARN marked.
    for t_s, (text,), (level,) in zip(row_t, rows, levels, strict=True):
        later = [d for t, d in zip(times, documents, strict=True) if t >= t_s - 1e-9]
        line = f"{'**WARN** ' if level == 'WARN' else ''}`{t_s:.3f} s` {text}"
        assert later and all(line in d.split("\n\n") for d in later), text
        assert not any(line in d for t, d in zip(times, documents, strict=True) if t < t_s - 1e-9)
    before = [d for t, d in zip(times, documents, strict=True) if t < sim.end_s - 1e-9]
    assert before and all(d.endswith("deciding ...") for d in before)
    assert "deciding" not in documents[-1]
    # The verdict follows the run's first row, above every strike, whatever follows.
    (closing,) = [t for (t,) in rows if t.startswith("decision ")]
    paragraphs = documents[-1].split("\n\n")
    assert closing in paragraphs[1]
    verdict = "converged" if rec.result.converged else "DID NOT CONVERGE"
    assert f"decision {verdict}" in paragraphs[1]


def test_a_run_that_did_not_converge_says_so_on_the_map_and_marks_its_over_struck_target(
    recorded,
):
    rec = recorded["swarmB"]
    result = rec.result
    times, labels = rec.column(recording.VERDICT_LABEL, "Points3D:labels")
    assert times.tolist() == pytest.approx([result.sim.end_s])
    assert labels == [["DID NOT CONVERGE (disagreement)"]]
    (color,) = rec.column(recording.VERDICT_LABEL, "Points3D:colors")[1][0]
    r, g, b, _ = rgba(color)
    assert r > 120 and g + b < 60  # dark red on the label's light box
    assert recording.VERDICT_LABEL not in recorded["paper"].chunks
    tids = result.problem.target_ids
    (j,) = result.partition.over_struck
    mark_t, marks = rec.column(recording.PROBLEM_LABELS, "Points3D:labels")
    assert marks[-1] == [f"T{tids[j]} OVER-STRUCK 2 of N=1"]
    tf = rec.flight.targets[j]
    assert mark_t[0] == pytest.approx(max(rec.flight.arrival_time_s[k] for k in tf.members))
    # Its impact ring is red; a strike as it should be rings white.
    _, colors = rec.column(recording.IMPACTS, "LineStrips3D:colors")
    struck = sorted(
        (max(rec.flight.arrival_time_s[k] for k in t.members), i)
        for i, t in rec.flight.targets.items()
        if any(rec.flight.outcome[k] == "arrived" for k in t.members)
    )
    for (_, i), color in zip(struck, colors[-1], strict=True):
        want = pal.LOST_COLOR if i in wrong_targets(rec) else pal.IMPACT_COLOR
        assert color == packed(want)


def test_a_decision_alone_marks_an_over_filled_target(tmp_path):
    result = run(dataclasses.replace(CASES["swarmB"], fly=False))
    stats = write_recording(result, None, tmp_path / "alone.rrd")
    held = Counter(j for j, a in zip(result.sim.decisions, result.sim.alive, strict=True) if a)
    targets = result.scenario.targets
    want = [
        f"T{t.id} OVER-FILLED {held[j]} for N={t.required}"
        for j, t in enumerate(targets)
        if held.get(j, 0) > t.required
    ]
    assert want
    ((t_s, labels),) = recorded_rows(stats.path, recording.PROBLEM_LABELS, "Points3D:labels")
    assert t_s == pytest.approx(result.sim.end_s, abs=1e-9) and labels == want


def test_distances_run_past_the_last_end_grouped_by_team(recorded):
    rec = recorded["swarmB"]
    ends_ns = [
        end
        for (row,) in blueprint_values(rec.stats.path)["TimeAxis:view_range"]
        for end in [row["end"]]
    ]
    # Five plots zoomed to the decision phase; the distances past the last end, so that the
    # last team's synchronised zero is not on the plot's border.
    last_s = float(max(rec.flight.end_time_s))
    decision = 1.05 * max(rec.result.sim.end_s, 1e-3)
    assert sorted(ends_ns)[:-1] == [pytest.approx(decision * 1e9, abs=1)] * 5
    assert max(ends_ns) == pytest.approx((1 + recording.RANGE_TAIL) * last_s * 1e9, abs=1)
    # One series per striker, team by team, named by team and UAV, in the team's colour.
    tids = rec.result.problem.target_ids
    palette = target_colors(len(tids))
    strikers = rec.strikers()
    names = static_value(rec, recording.RANGES, "SeriesLines:names")
    assert names == [f"T{tids[j]}: U{rec.ids[k]}" for j, k in strikers]
    colors = static_value(rec, recording.RANGES, "SeriesLines:colors")
    assert [rgba(c)[:3] for c in colors] == [tuple(palette[j, :3]) for j, _ in strikers]


def test_frames_that_all_collide_show_in_the_plot_the_log_and_the_map(tmp_path):
    # ALOHA on paper at the default constant latency, without the paced transport's jitter:
    # every UAV sends in step, so every frame overlaps another.
    config = RunConfig(mac="aloha", bitrate_bps=1e6, transport="flood", log_transmissions=True)
    result = run(config)
    counters = result.sim.counters
    assert counters.receptions == 0 < counters.collisions
    stats = write_recording(result, result.flight, tmp_path / "aloha.rrd")
    ((_, last),) = recorded_rows(stats.path, recording.FRAMES_SERIES, "Scalars:scalars")[-1:]
    sent, received, lost, collided = last
    assert (sent, received, lost) == (counters.transmissions, 0, 0)
    assert collided == sum(len(r.collided) for r in result.sim.transmissions) > 0
    rows = recorded_rows(stats.path, recording.RUN_EVENTS, "TextLog:text")
    levels = recorded_rows(stats.path, recording.RUN_EVENTS, "TextLog:level")
    warned = [
        text for (_, (text,)), (_, (level,)) in zip(rows, levels, strict=True) if level == "WARN"
    ]
    assert any("100% of receptions collided" in t and "decided alone" in t for t in warned)
    ((_, (words,)),) = recorded_rows(stats.path, recording.VERDICT_LABEL, "Points3D:labels")
    assert "DID NOT CONVERGE" in words and "100% of receptions collided" in words


def _scene(rec: Recorded) -> Scene:
    return build_scene(rec.result, Tracks(rec.result, rec.flight))


def _boxes_overlap(a, b) -> bool:
    """Two (centre, half width, half height) boxes on the view share area."""
    return (
        abs(a[0][0] - b[0][0]) < a[1] + b[1] - 1e-9 and abs(a[0][1] - b[0][1]) < a[2] + b[2] - 1e-9
    )


@pytest.mark.parametrize("name", FLOWN)
def test_drawn_uav_names_never_cover_a_targets_name(recorded, name):
    rec = recorded[name]
    if recording.UAV_LABELS not in rec.chunks:
        return
    scene = _scene(rec)
    (anchors,) = [static_value(rec, recording.TARGET_LABELS, "Points3D:positions")]
    names = static_value(rec, recording.TARGET_LABELS, "Points3D:labels")
    boxes = [
        (scene.screen(np.array(a)), *scene.label_half_m(len(n), np.array(a)))
        for a, n in zip(anchors, names, strict=True)
    ]
    _, positions = rec.column(recording.UAV_LABELS, "Points3D:positions")
    _, labels = rec.column(recording.UAV_LABELS, "Points3D:labels")
    drawn = 0
    for row, texts in zip(positions, labels, strict=True):
        for at, text in zip(row, texts, strict=True):
            box = (scene.screen(np.array(at)), *scene.label_half_m(len(text), np.array(at)))
            assert not any(_boxes_overlap(box, other) for other in boxes), text
            drawn += 1
    assert drawn


@pytest.mark.parametrize("name", FLOWN)
def test_drawn_uav_names_never_cover_each_other(recorded, name):
    # Strikers closing on one target (paper's U2 and U3 on T1) would stack their names.
    rec = recorded[name]
    scene = _scene(rec)
    _, positions = rec.column(recording.UAV_LABELS, "Points3D:positions")
    _, labels = rec.column(recording.UAV_LABELS, "Points3D:labels")
    assert any(len(row) > 1 for row in labels)
    for row, texts in zip(positions, labels, strict=True):
        boxes = [
            (scene.screen(np.array(at)), *scene.label_half_m(len(text), np.array(at)))
            for at, text in zip(row, texts, strict=True)
        ]
        for a, b in itertools.combinations(boxes, 2):
            assert not _boxes_overlap(a, b), texts


def test_target_names_do_not_pile_up(recorded):
    rec = recorded["paper"]
    scene = _scene(rec)
    # Twenty targets, 4 m apart in a row and in a tight cluster: not every name fits.
    row_m = np.column_stack((40.0 * np.arange(10), np.zeros(10), np.zeros(10)))
    cluster_m = np.column_stack((4.0 * np.arange(10), np.full(10, 150.0), np.zeros(10)))
    target_m = np.vstack((row_m, cluster_m))
    scene = dataclasses.replace(scene, target_radius_m=np.full(20, scene.uav_radius_m))
    chars = [3] * 20
    anchors, shown = recording.target_label_anchors(target_m, chars, scene)
    boxes = [
        (scene.screen(anchors[j]), *scene.label_half_m(3, anchors[j]))
        for j in np.flatnonzero(shown)
    ]
    for a, b in itertools.combinations(boxes, 2):
        assert not _boxes_overlap(a, b)
    # Apart, each name sits south of its target; crowded, some are left to hovering.
    np.testing.assert_allclose(anchors[:10, 0], row_m[:, 0])
    assert np.all(anchors[:10, 1] < 0.0) and shown[:10].all()
    assert 0 < shown[10:].sum() < 10


@pytest.mark.parametrize("name", ALL)
def test_graph_names_are_dark_enough_to_read_on_white(recorded, name):
    rec = recorded[name]
    _, rows = rec.column(recording.GRAPH, "GraphNodes:colors")

    def luminance(c: float) -> float:
        c /= 255.0
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    for row in rows:
        for color in row:
            r, g, b, a = rgba(color)
            y = 0.2126 * luminance(r) + 0.7152 * luminance(g) + 0.0722 * luminance(b)
            # WCAG contrast of the name against white: 4.5 is readable body text.
            assert 1.05 / (y + 0.05) >= 4.5 and a == 255


def test_links_on_a_start_line_are_drawn_apart(recorded):
    # paper: 20 UAVs 10 m apart on one line, linked to their neighbours within 25 m.
    rec = recorded["paper"]
    (t0, first), *_ = zip(*rec.column(recording.LINKS, "LineStrips3D:strips"), strict=True)
    assert t0 == 0.0
    start = np.array([u.position_m for u in rec.result.scenario.uavs])
    radius = max(r for row in rec.column(recording.UAVS, "Points3D:radii")[1] for r in row)
    arcs = np.array(first)
    assert arcs.shape == (rec.result.graph.number_of_edges(), recording.ARC_POINTS, 3)
    ends = {tuple(np.round(p, 6)) for p in start}
    assert all(tuple(np.round(a[0], 6)) in ends and tuple(np.round(a[-1], 6)) in ends for a in arcs)
    # No arc runs under a UAV's sphere, and no two arcs share their middle: each is seen.
    middles = arcs[:, recording.ARC_POINTS // 2]
    assert cdist(middles, start).min() > radius
    assert pdist(middles).min() > 1.0


def test_links_are_redrawn_on_a_grid_not_per_frame(recorded):
    rec = recorded["paper"]
    sim = rec.result.sim
    times, _ = rec.column(recording.LINKS, "LineStrips3D:strips")
    frame_times = {round(r.t_s * 1e9) for r in sim.transmissions}
    grid = math.ceil(sim.end_s / recording.LINK_REDRAW_S)
    assert len(times) <= grid + len(sim.link_changes) + 2 < len(frame_times)


def test_a_200_uav_recording_is_small_and_one_entity_per_family(tmp_path):
    result = run(RunConfig(scenario="random:200x20", log_transmissions=True))
    stats = write_recording(result, result.flight, tmp_path / "large.rrd")
    # 204 MB once (every link redrawn at every frame), 20.8 MB with an entity per UAV,
    # per trail and per UAV's notes, which the web viewer took over 4 minutes to open.
    assert stats.bytes < 25e6
    # The entities do not grow with the swarm: one per family of things.
    assert len(stats.entity_paths) <= 30
    # The UAVs: 200 instances in one row per instant, at the flight's positions.
    flight = result.flight
    rows = recorded_rows(stats.path, recording.UAVS, "Points3D:positions")
    assert {len(row) for _, row in rows} == {200}
    times = np.array([t for t, _ in rows])
    for g in (1, len(flight.t_s) // 2, len(flight.t_s) - 1):
        row = np.array(rows[row_at(times, float(flight.t_s[g]))][1])
        flying = ~np.isnan(flight.x_m[:, g])
        assert flying.any()
        flown = np.column_stack([c[flying, g] for c in (flight.x_m, flight.y_m, flight.z_m)])
        np.testing.assert_allclose(row[flying], flown, rtol=1e-5, atol=1e-2)
    trails = recorded_rows(stats.path, recording.TRAILS, "LineStrips3D:strips")
    assert max(len(row) for _, row in trails) == 200
