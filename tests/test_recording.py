"""The Rerun recording, read back from disk; and ``netsim view``.

Every expectation is derived from the run and its flight (the SimResult log, the flight's
samples, the transmission log), never copied from the recording itself.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import subprocess
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import RrdReader

import netsim.commands.view as view
import netsim.recording as recording
from netsim.errors import UserError
from netsim.flight import FlightResult
from netsim.recording import RecordingStats, target_colors, uav_path, write_recording
from netsim.runner import RunConfig, RunResult, commit_times_s, run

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

    def uav(self, root: str, k: int) -> str:
        return uav_path(root, self.ids[k], len(str(max(self.ids))))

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


ALL = ["swarmA", "paper", "swarmA-kill", "paper-decision"]
FLOWN = ["swarmA", "paper", "swarmA-kill"]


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
    n = len(rec.ids)
    expected = {recording.WORLD, recording.AREA, recording.TARGETS, recording.GRAPH}
    expected |= {recording.LINKS, recording.FRAMES, recording.SENDERS, recording.RUN_EVENTS}
    expected |= {recording.FRAMES_SERIES, recording.KILOBYTES_SERIES}
    expected |= {recording.DECISION_SERIES, recording.TARGET_SERIES}
    expected |= {rec.uav(recording.UAVS, k) for k in range(n)}
    expected |= {rec.uav(recording.UAV_EVENTS, e.uav) for e in rec.result.sim.log}
    if rec.flight is not None:
        expected |= {rec.uav(recording.TRAILS, k) for k in range(n)}
        expected |= {recording.ASSIGNMENTS, recording.IMPACTS}
    assert schema_paths == expected
    assert set(rec.stats.entity_paths) == expected
    # What the writer says it wrote is what the file holds.
    for path in expected:
        rows = sum(b.num_rows for b in rec.chunks.get(path, []))
        assert rows == rec.stats.rows.get(path, 0), path


@pytest.mark.parametrize("name", ALL)
def test_one_text_log_row_per_note_with_its_level(recorded, name):
    rec = recorded[name]
    log = rec.result.sim.log
    total = 0
    for k in range(len(rec.ids)):
        notes = [e for e in log if e.uav == k]
        times, texts = rec.column(rec.uav(recording.UAV_EVENTS, k), "TextLog:text")
        _, levels = rec.column(rec.uav(recording.UAV_EVENTS, k), "TextLog:level")
        assert len(texts) == len(notes)
        np.testing.assert_allclose(times, [e.t_s for e in notes], atol=1e-9)
        for note, (text,), (level,) in zip(notes, texts, levels, strict=True):
            assert text.startswith(f"[{note.kind}] ")
            if note.kind != "kill":
                assert note.text in text
            assert level == ("WARN" if note.kind in ("timeout", "kill") else "INFO")
        total += len(texts)
    assert total == len(log)


@pytest.mark.parametrize("name", FLOWN)
def test_a_position_row_per_uav_per_flight_sample(recorded, name):
    rec = recorded[name]
    flight = rec.flight
    for k in range(len(rec.ids)):
        times, positions = rec.column(rec.uav(recording.UAVS, k), "Points3D:positions")
        on_grid = ~np.isnan(flight.x_m[k])
        grid_t = flight.t_s[on_grid]
        end_s = float(flight.end_time_s[k])
        off_grid = end_s > grid_t[-1] + 1e-9
        arrived = flight.outcome[k] == "arrived"
        assert len(times) == on_grid.sum() + off_grid + arrived
        flown = np.column_stack([c[k, on_grid] for c in (flight.x_m, flight.y_m, flight.z_m)])
        got = np.array([p[0] for p in positions[: on_grid.sum()]])
        np.testing.assert_allclose(got, flown, atol=1e-3 * max(1.0, np.abs(flown).max()))
        np.testing.assert_allclose(times[: on_grid.sum()], grid_t, atol=1e-9)
        final = np.array([c[k] for c in flight.final.columns()[:3]])
        if off_grid:
            np.testing.assert_allclose(positions[on_grid.sum()][0], final, rtol=1e-5, atol=1e-3)
        # A striker vanishes when it hits; every other UAV stays where it ended.
        assert (positions[-1] == []) == arrived


@pytest.mark.parametrize("name", FLOWN)
def test_trails_have_one_segment_per_flown_step(recorded, name):
    rec = recorded[name]
    for k in range(len(rec.ids)):
        samples = (~np.isnan(rec.flight.x_m[k])).sum()
        off_grid = rec.flight.end_time_s[k] > rec.flight.t_s[samples - 1] + 1e-9
        _, strips = rec.column(rec.uav(recording.TRAILS, k), "LineStrips3D:strips")
        assert len(strips) == samples + off_grid - 1
        # Consecutive segments join: the trail is one continuous path.
        for before, after in itertools.pairwise(strips):
            np.testing.assert_allclose(before[0][1], after[0][0])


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
    assert labels == [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]
    radii = batch.column("Points3D:radii")[0].as_py()
    values = [t.value for t in targets]
    # Larger value, larger sphere.
    for a, b in itertools.pairwise(np.argsort(values)):
        assert radii[a] <= radii[b] + 1e-6


@pytest.mark.parametrize("name", ALL)
def test_every_frame_is_drawn_once(recorded, name):
    rec = recorded[name]
    tx = rec.result.sim.transmissions
    times, strips = rec.column(recording.FRAMES, "LineStrips3D:strips")
    assert sum(len(s) for s in strips) == sum(len(r.receivers) + len(r.lost) for r in tx)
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
        red = rr.components.ColorBatch([recording._LOST_COLOR]).as_arrow_array()[0].as_py()
        assert sum(c == red for row in colors for c in row) == sum(len(r.lost) for r in tx)


@pytest.mark.parametrize("name", ALL)
def test_final_metrics_match_the_run(recorded, name):
    rec = recorded[name]
    sim = rec.result.sim
    _, frames = rec.column(recording.FRAMES_SERIES, "Scalars:scalars")
    sent, received, lost = frames[-1]
    assert sent == sim.counters.transmissions
    assert lost == sim.counters.dropped
    assert received == sum(len(r.receivers) for r in sim.transmissions)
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
    palette = target_colors([t.kind for t in rec.result.scenario.targets])

    def packed(rgba) -> int:
        return rr.components.ColorBatch([tuple(int(c) for c in rgba)]).as_arrow_array()[0].as_py()

    killed = {e.uav for e in sim.log if e.kind == "kill"}
    for k in range(len(rec.ids)):
        times, colors = rec.column(rec.uav(recording.UAVS, k), "Points3D:colors")
        _, labels = rec.column(rec.uav(recording.UAVS, k), "Points3D:labels")
        assert times[0] == 0.0 and colors[0] == [packed(recording._GREY)]
        if k in killed:
            want, label = recording._DEAD_COLOR, f"U{rec.ids[k]} killed"
        elif sim.decisions[k] is not None:
            j = sim.decisions[k]
            want, label = palette[j], f"U{rec.ids[k]}>T{rec.result.problem.target_ids[j]}"
        elif sim.finish_times_s[k] is not None:
            want, label = recording._RESERVE_COLOR, f"U{rec.ids[k]}"
        else:
            want, label = recording._GREY, f"U{rec.ids[k]}"
        assert colors[-1] == [packed(want)]
        assert labels[-1] == [label]


def test_a_kill_shows_in_events_graph_and_links(recorded):
    rec = recorded["swarmA-kill"]
    k = 2  # UAV 3
    kill_t = 0.01
    times, levels = rec.column(rec.uav(recording.UAV_EVENTS, k), "TextLog:level")
    assert ["WARN"] in levels and times[levels.index(["WARN"])] == pytest.approx(kill_t)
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
    assert sum(" struck by " in text for (text,) in run_text) == len(flight.targets)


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
    assert kinds == {"3D": 1, "TimeSeries": 4, "Graph": 1, "TextLog": 1}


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


def test_target_colours_are_distinct_and_warm_for_type_a():
    kinds = ["A", "B"] * 8 + ["A"]
    colors = target_colors(kinds)
    assert len({tuple(c) for c in colors}) == len(kinds)
    for kind, (r, g, b, a) in zip(kinds, colors.astype(int), strict=True):
        assert a == 255
        if kind == "A":
            assert r == max(r, g, b)
        else:
            assert r == min(r, g, b) and r < max(g, b)


def test_recording_is_fast_enough_to_batch(recorded):
    # One send_columns per entity: a 20-UAV run with its flight records in well under
    # a second (one rr.log per sample would take several).
    assert recorded["paper"].stats.wall_s < 2.0
    assert sum(recorded["paper"].stats.rows.values()) > 5000


# ----------------------------------------------------------------- netsim view


def _view_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="netsim")
    view.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def test_view_missing_file_is_a_user_error(tmp_path):
    args = _view_parser().parse_args(["view", str(tmp_path / "nope.rrd")])
    with pytest.raises(UserError, match="no recording at"):
        args.func(args)


@pytest.mark.parametrize(
    ("env", "platform", "expected"),
    [
        ({}, "linux", False),
        ({"DISPLAY": ":0"}, "linux", True),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", True),
        ({"DISPLAY": ":0", "CI": "true"}, "linux", False),
        ({"DISPLAY": ":0", "CI": "false"}, "linux", True),
        ({}, "darwin", True),
        ({"CI": "1"}, "win32", False),
    ],
)
def test_has_display(env, platform, expected):
    assert view.has_display(env, platform) is expected


def test_view_without_display_prints_how_to_open(recorded, monkeypatch, capsys):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "CI"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(view.sys, "platform", "linux")

    def refuse(*args, **kwargs):
        raise AssertionError("must not start a viewer without a display")

    monkeypatch.setattr(view.subprocess, "run", refuse)
    path = recorded["swarmA"].stats.path
    args = _view_parser().parse_args(["view", str(path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert f"    rerun {path}\n" in out
    assert f"{path} --web-viewer --bind 127.0.0.1 --web-viewer-port" in out
    assert rr.__version__ in out


def test_view_with_display_starts_the_installed_viewer(recorded, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.delenv("CI", raising=False)
    started = []

    def fake_run(command, check):
        started.append(command)
        return subprocess.CompletedProcess(command, 3)

    monkeypatch.setattr(view.subprocess, "run", fake_run)
    path = recorded["swarmA"].stats.path
    args = _view_parser().parse_args(["view", str(path)])
    assert args.func(args) == 3
    assert started == [[RERUN, str(path)]]
    assert os.access(RERUN, os.X_OK)
