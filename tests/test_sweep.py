"""`netsim sweep` and `netsim plot`: grid order, executors, resume, spec checks, figures."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from analysis import plots
from analysis.sweep import (
    AXES,
    PARQUET_FILE,
    ROWS_FILE,
    SweepSpec,
    flatten,
    open_executor,
    read_rows,
    run_sweep,
)
from netsim.commands import plot as plot_cmd
from netsim.commands import sweep as sweep_cmd
from netsim.errors import UserError
from netsim.runner import RunConfig, run

TINY = {
    "scenario": ("swarmA",),
    "latency": ("const:0.001", "const:0.01"),
    "loss": (0.0, 0.6),
    "seed": (0, 1),
}


def tiny_spec(**changes) -> SweepSpec:
    return SweepSpec(**{**TINY, **changes})


def deterministic(rows):
    """Rows without wall-clock time, the one column that is not a function of the point."""
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


def jsonl_rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / ROWS_FILE).read_text().splitlines()]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny sweep, run serially without interruption."""
    out = tmp_path_factory.mktemp("reference")
    return run_sweep(tiny_spec(), out, progress=False)


def test_rows_follow_grid_order_and_carry_the_run_document(reference):
    spec = tiny_spec()
    points = spec.points()
    assert [r["point"] for r in reference] == list(range(8))
    for row, point in zip(reference, points, strict=True):
        assert [row[f"grid.{a}"] for a in AXES] == [getattr(point, a) for a in AXES]
        assert row["channel.latency"] == point.latency and row["channel.loss"] == point.loss
    # Seed innermost, then loss, then latency.
    assert [(r["grid.latency"], r["grid.loss"], r["grid.seed"]) for r in reference[:4]] == [
        ("const:0.001", 0.0, 0),
        ("const:0.001", 0.0, 1),
        ("const:0.001", 0.6, 0),
        ("const:0.001", 0.6, 1),
    ]
    # The loss axis reached the channel: nothing dropped without loss, something with it.
    assert all((r["messages.dropped"] > 0) == (r["grid.loss"] > 0) for r in reference)
    # One row is exactly the flattened document of the same run made directly.
    direct = run(points[5].config(spec.base)).to_json()
    assert reference[5]["messages.transmissions"] == direct["messages"]["transmissions"]
    assert reference[5]["decision_time_s"] == direct["decision_time_s"]
    assert json.loads(reference[5]["assignment"]) == direct["assignment"]
    assert reference[5]["n_uavs"] == 6 and reference[5]["n_targets"] == 5


def test_tables_hold_the_rows(reference, tmp_path):
    out = tmp_path / "again"
    rows = run_sweep(tiny_spec(), out, progress=False)
    assert deterministic(read_rows(out)) == deterministic(rows) == deterministic(reference)
    header = (out / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ['"point"', '"grid.scenario"', '"grid.topology"']
    assert len((out / "sweep.csv").read_text().splitlines()) == 1 + len(rows)


def test_same_rows_with_one_two_workers_and_dask(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    with open_executor(2) as pool:
        two = run_sweep(tiny_spec(), tmp_path / "two", pool, progress=False)
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None
    )
    with cluster, distributed.Client(cluster) as client:
        on_dask = run_sweep(tiny_spec(), tmp_path / "dask", client.get_executor(), progress=False)
    assert deterministic(two) == deterministic(reference)
    assert deterministic(on_dask) == deterministic(reference)


def test_interrupted_sweep_resumes_to_the_uninterrupted_rows(reference, tmp_path):
    out = tmp_path / "resumed"
    seen = []

    def stop_after_three(row):
        seen.append(row)
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(tiny_spec(), out, progress=False, on_row=stop_after_three)
    assert len(jsonl_rows(out)) == 3
    assert not (out / PARQUET_FILE).exists()
    # A torn last line, as if the process died while writing a fourth row.
    with open(out / ROWS_FILE, "a") as handle:
        handle.write(json.dumps(reference[7])[:50])
    new = []
    with open_executor(2) as pool:
        rows = run_sweep(tiny_spec(), out, pool, progress=False, on_row=new.append)
    assert len(new) == 5
    assert deterministic(rows) == deterministic(reference)
    stored = jsonl_rows(out)
    assert len(stored) == 8
    assert len({json.dumps([r[f"grid.{a}"] for a in AXES]) for r in stored}) == 8


def test_sweep_killed_hard_resumes_without_duplicates(reference, tmp_path):
    out = tmp_path / "killed"
    script = textwrap.dedent(
        f"""
        import os, signal
        from analysis.sweep import SweepSpec, run_sweep
        count = []
        def die(row):
            count.append(row)
            if len(count) == 2:
                os.kill(os.getpid(), signal.SIGKILL)
        run_sweep(SweepSpec(**{TINY!r}), {str(out)!r}, progress=False, on_row=die)
        """
    )
    process = subprocess.run([sys.executable, "-c", script], capture_output=True, timeout=60)
    assert process.returncode == -9, process.stderr.decode()
    assert len(jsonl_rows(out)) == 2
    new = []
    rows = run_sweep(tiny_spec(), out, progress=False, on_row=new.append)
    assert len(new) == 6
    assert deterministic(rows) == deterministic(reference)
    assert len(jsonl_rows(out)) == 8


def test_changed_spec_is_refused_or_extended(reference, tmp_path):
    out = tmp_path / "grown"
    run_sweep(tiny_spec(), out, progress=False)
    with pytest.raises(UserError, match="processing"):
        run_sweep(tiny_spec(base=RunConfig(processing_s=0.001, fly=False)), out, progress=False)
    with pytest.raises(UserError, match=r"--loss 0\.6"):
        run_sweep(tiny_spec(loss=(0.0,)), out, progress=False)
    new = []
    grown = tiny_spec(seed=(0, 1, 2))
    rows = run_sweep(grown, out, progress=False, on_row=new.append)
    assert len(new) == 4 and all(r["grid.seed"] == 2 for r in new)
    assert deterministic(rows) == deterministic(run_sweep(grown, tmp_path / "fresh", None, False))
    old = [{k: v for k, v in r.items() if k != "point"} for r in deterministic(reference)]
    kept = [{k: v for k, v in r.items() if k != "point"} for r in deterministic(rows)]
    assert all(row in kept for row in old)


def test_a_value_that_failed_before_any_run_may_be_corrected(tmp_path):
    with pytest.raises(UserError, match="topology"):
        run_sweep(tiny_spec(topology=("nosuch",)), tmp_path, progress=False)
    rows = run_sweep(tiny_spec(topology=("ring",)), tmp_path, progress=False)
    assert {r["channel.topology"] for r in rows} == {"ring"}
    with pytest.raises(UserError, match="burst"):
        run_sweep(tiny_spec(base=RunConfig(burst="ge:x", fly=False)), tmp_path / "b", None, False)
    assert not (tmp_path / "b").exists()


def test_seed_placeholder_draws_a_world_per_seed(tmp_path):
    spec = SweepSpec(
        scenario=("random:8x4:{seed}",), latency=("const:0.001",), loss=(0.0,), seed=(0, 1)
    )
    rows = run_sweep(spec, tmp_path, progress=False)
    assert [r["scenario"] for r in rows] == ["random:8x4:0", "random:8x4:1"]
    assert rows[0]["benefit.G_opt"] != rows[1]["benefit.G_opt"]


def test_flatten_joins_record_keys_and_keeps_id_maps_and_lists_as_json():
    doc = {
        "a": 1,
        "messages": {"sent": 3, "inner": {"x": None}},
        "teams": {"1": [2, 3], "4": [5]},
        "empty": {},
        "ids": [1, 2],
    }
    row = flatten(doc)
    assert row == {
        "a": 1,
        "messages.sent": 3,
        "messages.inner.x": None,
        "teams": '{"1":[2,3],"4":[5]}',
        "empty": "{}",
        "ids": "[1,2]",
    }
    assert json.loads(row["teams"]) == doc["teams"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"loss": (0.0, 1.5)}, "--loss"),
        ({"loss": (0.1, 0.1)}, "--loss repeats"),
        ({"protocol": ("gossip",)}, "--protocol"),
        ({"latency": ("fast:1",)}, "latency"),
        ({"seed": ()}, "--seeds"),
        ({"bitrate_bps": (0.0,)}, "--bitrate"),
    ],
)
def test_bad_spec_names_the_option(changes, message):
    with pytest.raises(UserError, match=message):
        tiny_spec(**changes)


def test_unknown_scenario_fails_before_anything_is_written(tmp_path):
    with pytest.raises(ValueError, match="nosuch"):
        run_sweep(tiny_spec(scenario=("nosuch",)), tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_executor_options(monkeypatch):
    with pytest.raises(UserError, match="--workers"), open_executor(0):
        pass
    with open_executor(1) as executor:
        assert executor is None
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(UserError, match="dask"), open_executor(2, "local"):
        pass


# --- netsim plot ---------------------------------------------------------------------------

STUDY = {
    "scenario": ("swarmA", "random:12x5:{seed}"),
    "latency": ("const:0.001", "const:0.2"),
    "loss": (0.0, 0.8),
    "seed": (0, 1),
}


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study")
    spec = SweepSpec(**STUDY)
    return out, spec, run_sweep(spec, out, progress=False)


def naive_cell(rows, latency, loss, scenario):
    cell = [
        r
        for r in rows
        if (r["grid.latency"], r["grid.loss"], r["grid.scenario"]) == (latency, loss, scenario)
    ]
    converged = [r for r in cell if r["converged"]]
    ratios = [r["benefit.ratio"] for r in cell if r["benefit.ratio"] is not None]
    return [
        sum(r["converged"] for r in cell) / len(cell),
        np.median([r["decision_time_s"] for r in converged]) if converged else np.nan,
        np.median([r["messages.transmissions"] for r in cell]),
        np.mean(ratios),
    ]


def test_heatmap_figures_show_the_aggregates_of_the_rows(study):
    _, spec, rows = study
    maps = plots.heatmaps(spec, rows)
    assert [dict(h.facet)["scenario"] for h in maps] == list(STUDY["scenario"])
    rates = []
    for heatmap in maps:
        figure = plots.heatmap_figure(heatmap, len(spec.seed))
        shown = [np.ma.filled(ax.images[0].get_array(), np.nan) for ax in figure.axes if ax.images]
        scenario = dict(heatmap.facet)["scenario"]
        for y, latency in enumerate(spec.latency):
            for x, loss in enumerate(spec.loss):
                expected = naive_cell(rows, latency, loss, scenario)
                got = [panel[y, x] for panel in shown]
                np.testing.assert_allclose(got, expected, equal_nan=True)
                rates.append(expected[0])
    # The study is not degenerate: some cells converge and some do not.
    assert min(rates) < 1.0 and max(rates) == 1.0


def test_size_curves_show_the_medians_per_size_and_their_fitted_law(study):
    _, spec, rows = study
    curves = plots.size_curves(spec, rows)
    assert len(curves) == len(spec.latency) * len(spec.loss)
    figure = plots.size_figure(curves, "t")
    for ax, column in zip(figure.axes, plots.SIZE_COLUMNS, strict=True):
        assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
        medians = [line for line in ax.lines if not line.get_label().startswith("_")]
        for curve, line in zip(curves, medians, strict=True):
            assert list(curve.n_uavs) == [6, 12]
            named = dict(part.split(" ", 1) for part in curve.label.split(", "))
            mine = [
                r
                for r in rows
                if (f"{plots.latency_text(r['grid.latency'])} ms", r["grid.loss"])
                == (named["latency"], float(named["loss"]))
                and (r["converged"] or not column.converged_only)
            ]
            expected = []
            for n in curve.n_uavs:
                values = [r[column.name] for r in mine if r["n_uavs"] == n]
                expected.append(np.median(values) if values else np.nan)
            np.testing.assert_allclose(line.get_ydata(), expected)
            if np.isfinite(expected).all():
                exponent = np.polyfit(np.log(curve.n_uavs), np.log(expected), 1)[0]
                assert line.get_label().endswith(f"~ N^{exponent:.2f}")
            else:
                assert line.get_label().endswith("no fit")


def test_figure_ticks_are_the_csv_values_in_ms_and_titles_name_the_quantities(study):
    out, spec, rows = study
    with open(out / "sweep.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    losses = list(dict.fromkeys(r["grid.loss"] for r in table))
    latencies = list(dict.fromkeys(r["grid.latency"] for r in table))
    sizes = sorted({r["n_uavs"] for r in table}, key=int)
    for heatmap in plots.heatmaps(spec, rows):
        figure = plots.heatmap_figure(heatmap, len(spec.seed))
        assert dict(heatmap.facet)["scenario"] in figure.get_suptitle()
        for ax, metric in zip(figure.axes, plots.METRICS, strict=False):
            assert metric.column.name in table[0]
            assert not re.search(r"[a-z][._][a-z]", ax.get_title())  # no CSV column name
            assert [t.get_text() for t in ax.get_xticklabels()] == losses
            in_ms = [f"{1000 * float(spec.split(':')[1]):g}" for spec in latencies]
            assert [t.get_text() for t in ax.get_yticklabels()] == in_ms
    figure = plots.size_figure(plots.size_curves(spec, rows), "t")
    for ax, column in zip(figure.axes, plots.SIZE_COLUMNS, strict=True):
        assert column.name in table[0] and column.title in ax.get_title()
        assert [t.get_text() for t in ax.get_xticklabels()] == sizes


def cli(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="netsim")
    sub = parser.add_subparsers(dest="command", required=True)
    sweep_cmd.add_parser(sub)
    plot_cmd.add_parser(sub)
    args = parser.parse_args(argv)
    return args.func(args)


def test_plot_command_writes_png_and_svg(study, capsys):
    out, _, _ = study
    assert cli("plot", str(out)) == 0
    written = [Path(line.split(" ", 1)[1]) for line in capsys.readouterr().out.splitlines()]
    names = sorted(p.name for p in written)
    assert names == sorted(
        f"{stem}.{fmt}"
        for stem in (
            "heatmap-swarmA-topology-default-dcsdm-unlimited-bitrate",
            "heatmap-random-12x5-seed-topology-default-dcsdm-unlimited-bitrate",
            "size",
        )
        for fmt in ("png", "svg")
    )
    for path in written:
        head = path.read_bytes()[:200]
        assert head.startswith(b"\x89PNG") if path.suffix == ".png" else b"<svg" in head


def test_sweep_command_end_to_end(tmp_path, capsys):
    out = tmp_path / "cli"
    status = cli(
        "sweep", "--scenario", "swarmA", "--latency", "const:0.001,const:0.01", "--loss", "0, 0.5",
        "--seeds", "2", "--bitrate", "inf,1e6", "--workers", "1", "--out", str(out), "--plot",
    )  # fmt: skip
    assert status == 0
    text = capsys.readouterr().out
    assert "16 runs" in text and "heatmap-" in text
    rows = read_rows(out)
    assert sorted({r["grid.bitrate_bps"] for r in rows}, key=str) == [1e6, None]
    assert {r["channel.bitrate_bps"] for r in rows} == {None, 1e6}
    with pytest.raises(UserError, match="--loss"):
        cli("sweep", "--loss", "0,x", "--out", str(tmp_path / "bad"))
    with pytest.raises(UserError, match=r"no sweep\.parquet|not a sweep"):
        cli("plot", str(tmp_path / "bad"))


def test_plot_of_a_sweep_without_a_map_or_sizes_says_so(tmp_path, capsys):
    run_sweep(tiny_spec(latency=("const:0.001",)), tmp_path, progress=False)
    assert cli("plot", str(tmp_path)) == 0
    assert "nothing to draw" in capsys.readouterr().out
    assert not any((tmp_path / "figures").iterdir())


def test_a_flown_sweep_has_the_outcome_columns(tmp_path):
    """Flown, a sweep's rows carry the mission's outcome (realised G, mission time, ...)."""
    spec = SweepSpec(
        scenario=("swarmA",),
        latency=("const:0.005",),
        loss=(0.0,),
        seed=(0,),
        base=RunConfig(fly=True, kills=((2, 3.0),)),
    )
    (row,) = run_sweep(spec, tmp_path / "flown", progress=False)
    result = run(dataclasses.replace(spec.base, scenario="swarmA"))
    assert row["outcome.realised_G"] == pytest.approx(result.outcome.realised_G)
    assert row["outcome.targets_struck"] == len(result.outcome.struck)
    assert row["outcome.mission_time_s"] == pytest.approx(result.outcome.mission_time_s)
    assert json.loads(row["outcome.waves"]) == result.to_json()["outcome"]["waves"]
