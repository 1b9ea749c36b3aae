"""Sweep figures drawn from hand-made rows: colour scales, empty cells, fitted size laws.

The rows are written here, not simulated, so every expected number is known and the
tests take milliseconds; tests/test_sweep.py draws the figures of a real sweep.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.colors import LogNorm

from analysis import medium, mobility, plots
from analysis.sweep import SweepSpec

LATENCIES = ("const:0.001", "const:0.1")
LOSSES = (0.0, 0.5, 0.9)


def run_row(latency, loss, seed, **columns):
    """One run's row with the columns the figures read; ``columns`` override the defaults."""
    row = {
        "grid.scenario": "swarmA",
        "grid.topology": None,
        "grid.protocol": "dcsdm",
        "grid.bitrate_bps": None,
        "grid.latency": latency,
        "grid.loss": loss,
        "grid.seed": seed,
        "n_uavs": 6,
        "converged": True,
        "decision_time_s": 1.0,
        "messages.transmissions": 100,
        "messages.bytes": 5000,
        "benefit.ratio": 0.99,
    }
    return {**row, **columns}


# Per cell (latency, loss): the two seeds' (converged, decision time, G / G*).
CELLS = {
    ("const:0.001", 0.0): ((True, 0.1, 0.999), (True, 0.3, 0.999)),
    ("const:0.001", 0.5): ((True, 0.5, 0.994), (True, 0.7, 0.994)),
    ("const:0.001", 0.9): ((True, 2.0, 0.98), (False, 9.0, 0.90)),
    ("const:0.1", 0.0): ((True, 5.0, 0.999), (True, 7.0, 0.999)),
    ("const:0.1", 0.5): ((False, 3.0, 0.97), (True, 40.0, 0.97)),
    ("const:0.1", 0.9): ((False, 60.0, 0.5), (False, 80.0, 0.7)),
}


@pytest.fixture(scope="module")
def heatmap():
    spec = SweepSpec(scenario=("swarmA",), latency=LATENCIES, loss=LOSSES, seed=(0, 1))
    rows = [
        run_row(latency, loss, seed, converged=ok, decision_time_s=t, **{"benefit.ratio": g})
        for (latency, loss), runs in CELLS.items()
        for seed, (ok, t, g) in enumerate(runs)
    ]
    (only,) = plots.heatmaps(spec, rows)
    return only


def panel(figure, name):
    """The heatmap panel of metric ``name`` (panels follow METRICS; colourbars come after)."""
    return figure.axes[[m.name for m in plots.METRICS].index(name)]


def cell_text(ax, x, y):
    (text,) = [t.get_text() for t in ax.texts if t.get_position() == (x, y)]
    return text


def test_decision_time_is_on_a_log_scale_fitted_to_the_positive_cells(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    ax = panel(figure, "decision_time_s")
    medians = [0.2, 0.6, 2.0, 6.0, 40.0]  # converged runs of each cell but the last
    norm = ax.images[0].norm
    assert isinstance(norm, LogNorm)
    assert (norm.vmin, norm.vmax) == (pytest.approx(min(medians)), pytest.approx(max(medians)))
    assert ax.images[0].get_cmap().name.startswith("viridis")


def test_a_cell_without_a_converged_run_is_hatched_and_the_legend_says_so(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    ax = panel(figure, "decision_time_s")
    # The cell at latency 0.1, loss 0.9 (y 1, x 2) has no converged run: it is masked,
    # so the hatched background shows, and is not given a colour of the scale.
    mask = np.ma.getmaskarray(ax.images[0].get_array())
    assert mask.tolist() == [[False, False, False], [False, False, True]]
    assert ax.patch.get_hatch() == plots.EMPTY_HATCH
    (legend,) = figure.legends
    assert [t.get_text() for t in legend.get_texts()] == ["decision time: no run converged"]
    # The annotations say from how many converged runs a median is taken, when not all.
    assert cell_text(ax, 2, 1) == "0/2"
    assert cell_text(ax, 1, 1) == "40\n1/2"
    assert cell_text(ax, 2, 0) == "2\n1/2"
    assert cell_text(ax, 0, 0) == "0.2"


def test_ratio_colour_range_is_fitted_to_the_data_and_stops_at_one(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    ax = panel(figure, "ratio")
    norm = ax.images[0].norm
    # Cell means are 0.999 at best (below 1: the top of the scale) and 0.6 at worst.
    assert norm.vmax == pytest.approx(0.999) and norm.vmax <= 1
    assert norm.vmin == pytest.approx(0.6)
    # 0.994 and 0.999 are told apart by the annotation and by the colour.
    assert (cell_text(ax, 1, 0), cell_text(ax, 0, 0)) == ("0.9940", "0.9990")
    assert norm(0.999) - norm(0.994) > 0.01


@pytest.mark.parametrize(
    ("cells", "limits"),
    [
        ([0.99137, 0.9946, np.nan], (0.9913, 0.9946)),
        ([-0.188, 0.9946], (-0.2, 0.9946)),
        ([0.98, 1.0, 1.0 + 1e-12], (0.98, 1.0)),
        ([np.nan], (0.0, 1.0)),
    ],
)
def test_ratio_limits_round_the_bottom_down_and_never_pass_one(cells, limits):
    assert plots.ratio_limits(np.array(cells)) == pytest.approx(limits)


def test_ratio_limits_of_a_single_value_open_a_range_below_it():
    low, high = plots.ratio_limits(np.array([0.995, 0.995]))
    assert low < high == 0.995


def test_panels_are_named_in_words_with_units_and_latency_in_ms(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    titles = [panel(figure, m.name).get_title() for m in plots.METRICS]
    assert [t.split("\n")[0] for t in titles] == [
        "Share of runs converged",
        "Median decision time, converged runs",
        "Median transmissions",
        "Mean G / G*",
    ]
    for metric in plots.METRICS:
        ax = panel(figure, metric.name)
        assert not re.search(r"[a-z][._][a-z]", ax.get_title())  # no CSV column name
        assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "0.5", "0.9"]
        assert [t.get_text() for t in ax.get_yticklabels()] == ["1", "100"]  # const:0.001, :0.1
        assert ax.get_xlabel() == "loss probability per reception"
        assert ax.get_ylabel() == "per-hop latency (ms)"
    assert "grid." not in figure.get_suptitle()


@pytest.mark.parametrize(
    ("spec", "text"),
    [
        ("const:0.2", "200"),
        ("const:0.005", "5"),
        ("const:0.0001", "0.1"),
        ("uniform:0.001:0.02", "uniform 1-20"),
        ("exp:0.01", "exp 10"),
        ("lognormal:0.01:0.5", "lognormal 10 (σ 0.5)"),
        ("fast:1", "fast:1"),
    ],
)
def test_latency_specs_are_written_in_milliseconds(spec, text):
    assert plots.latency_text(spec) == text


@pytest.mark.parametrize(
    ("value", "text"),
    [(0.05, "0.05"), (2000, "2000"), (20000, "20k"), (1e6, "1M"), (5e6, "5M"), (2e9, "2G")],
)
def test_log_ticks_have_no_exponent(value, text):
    assert plots.plain_number(value) == text


def pixel_width(figure) -> float:
    return figure.get_figwidth() * plots.DPI


def test_a_wide_grid_stacks_its_panels_within_the_page_width():
    # The paper sweep's grid: 7 latencies x 10 losses.
    latencies = tuple(f"const:{s:g}" for s in (0.001, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2))
    losses = tuple(round(0.1 * k, 1) for k in range(10))
    spec = SweepSpec(scenario=("swarmA",), latency=latencies, loss=losses, seed=(0,))
    rows = [run_row(a, p, 0) for a in latencies for p in losses]
    (wide,) = plots.heatmaps(spec, rows)
    figure = plots.heatmap_figure(wide, seeds=1)
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    panels = [ax for ax in figure.axes if ax.images]
    assert len({round(ax.get_position().x0, 3) for ax in panels}) == 1  # one column


def test_a_small_grid_keeps_two_columns_within_the_page_width(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    panels = [ax for ax in figure.axes if ax.images]
    assert len({round(ax.get_position().x0, 3) for ax in panels}) == 2


SIZES = (10, 20, 40)


@pytest.fixture(scope="module")
def size_rows():
    """Three seeds per size and protocol; frames grow as N^1.5 and N^1.2, bytes as 40x."""
    rows = []
    for protocol, power in (("dcsdm", 1.5), ("cbaa", 1.2)):
        for n in SIZES:
            for seed in range(3):
                frames = round(2 * n**power * (1 + 0.1 * seed**2))
                columns = {
                    "grid.scenario": f"random:{n}x5:{{seed}}",
                    "grid.protocol": protocol,
                    "n_uavs": n,
                    "converged": seed != 2 or n != 20,
                    "decision_time_s": 0.01 * n**0.5 + 0.003 * seed,
                    "messages.transmissions": frames,
                    "messages.bytes": 40 * frames,
                }
                rows.append(run_row("const:0.005", 0.0, seed, **columns))
    spec = SweepSpec(
        scenario=tuple(f"random:{n}x5:{{seed}}" for n in SIZES),
        protocol=("dcsdm", "cbaa"),
        latency=("const:0.005",),
        loss=(0.0,),
        seed=(0, 1, 2),
    )
    return spec, rows


def test_size_figure_is_log_log_with_the_fitted_exponent_in_the_legend(size_rows):
    spec, rows = size_rows
    curves = plots.size_curves(spec, rows)
    assert [c.label for c in curves] == ["dcsdm", "cbaa"]
    figure = plots.size_figure(curves, "t")
    for ax, column in zip(figure.axes, plots.SIZE_COLUMNS, strict=True):
        assert (ax.get_xscale(), ax.get_yscale()) == ("log", "log")
        assert ax.get_title().startswith(f"Median {column.title}")
        assert ax.get_xlabel() == "swarm size N (UAVs)"
        assert [t.get_text() for t in ax.get_xticklabels()] == [str(n) for n in SIZES]
        medians_drawn = [line for line in ax.lines if not line.get_label().startswith("_")]
        legend = [t.get_text() for t in ax.get_legend().get_texts()]
        for k, protocol in enumerate(("dcsdm", "cbaa")):
            own = [r for r in rows if r["grid.protocol"] == protocol]
            if column.converged_only:
                own = [r for r in own if r["converged"]]
            per_size = [[r[column.name] for r in own if r["n_uavs"] == n] for n in SIZES]
            medians = [np.median(v) for v in per_size]
            np.testing.assert_allclose(medians_drawn[k].get_ydata(), medians)
            exponent = np.polyfit(np.log(SIZES), np.log(medians), 1)[0]
            assert legend[k] == f"{protocol}: {column.symbol} ~ N^{exponent:.2f}"
            # The band runs between the quartiles of each size.
            band = [c for c in ax.collections if isinstance(c, PolyCollection)][k]
            low, high = np.array([np.percentile(v, [25, 75]) for v in per_size]).T
            edge = band.get_paths()[0].vertices[:, 1]
            assert set(np.round(edge, 12)) == set(np.round([*low, *high], 12))
    # The fitted law is the dashed line over the sizes shown, and recovers the powers.
    frames = figure.axes[1]
    dashed = [line for line in frames.lines if line.get_linestyle() == "--"]
    assert [tuple(line.get_xdata()) for line in dashed] == [(10, 40), (10, 40)]
    fits = [c.fits["messages.transmissions"].exponent for c in curves]
    assert fits == [pytest.approx(1.5, abs=0.05), pytest.approx(1.2, abs=0.05)]


def test_power_law_fit_needs_two_sizes_with_positive_values():
    law = plots.power_law_fit(np.array([10, 100]), np.array([3.0, 300.0]))
    assert (law.exponent, law.coefficient) == (pytest.approx(2.0), pytest.approx(0.03))
    assert plots.power_law_fit(np.array([10, 100]), np.array([3.0, np.nan])) is None
    assert plots.power_law_fit(np.array([10, 100]), np.array([0.0, 5.0])) is None
    assert plots.fit_label("cbaa", "bytes", None) == "cbaa: no fit"


def test_log_axes_are_labelled_in_plain_numbers(size_rows):
    figure = plots.size_figure(plots.size_curves(*size_rows), "t")
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    figure.canvas.draw()
    labels = [t.get_text() for t in figure.axes[0].get_yticklabels() if t.get_text()]
    assert labels and all(re.fullmatch(r"[0-9.]+", text) for text in labels)


# The study figures (analysis.mobility, analysis.medium), drawn from hand-made summaries.


def mobility_summary():
    """``paper``, latency part: at 5 ms both seeds converge, at 500 ms one, at 1 s none.

    Where a run does not converge its decision time is its last decision change: early
    at 1 s (each UAV decided alone), which drawn as a mean reads as a faster decision.
    """
    cells = {0.005: ((True, 0.3), (True, 0.4)), 0.5: ((True, 40.0), (False, 60.0))}
    cells[1.0] = ((False, 1.0), (False, 1.1))
    rows = []
    for world_mobility in ("on", "off"):
        for latency_s, runs in cells.items():
            for seed, (ok, t_s) in enumerate(runs):
                row = {name: 1.0 for name in mobility.MEASURES}
                row |= {
                    "world": "paper",
                    "mobility": world_mobility,
                    "latency_s": latency_s,
                    "seed": seed,
                    "converged": ok,
                    "decision_time_s": t_s,
                    "converged_decision_time_s": t_s if ok else None,
                    "targets_lost": 0 if ok else 3 + seed,
                }
                rows.append(row)
    summary = mobility.summarise(rows, ("world", "mobility", "latency_s"))
    return [{"part": "latency", **s} for s in summary]


def mobility_panel(figure, measure):
    """The panel of ``measure`` in a one-column mobility figure (a row per measure)."""
    return figure.axes[[m for m, _ in mobility._PANELS].index(measure)]


def marks(ax, gid):
    (line,) = [line for line in ax.lines if line.get_gid() == gid]
    return line


def test_mobility_decision_time_is_of_converged_runs_and_a_point_without_one_is_a_cross():
    figure = mobility.mobility_figure(mobility_summary())
    ax = mobility_panel(figure, "decision_time_s")
    (line,) = [line for line in ax.lines if line.get_label() == "mobility on"]
    # Converged runs only: the 500 ms mean is its one converged run, 1 s has none.
    np.testing.assert_allclose(line.get_ydata(), [0.35, 40.0, np.nan])
    assert not [line for line in ax.lines if line.get_linestyle() == ":"]  # nothing to the cross
    # Elsewhere the solid line stops before a point where no run converged; a dotted one
    # goes on to it.
    lost = mobility_panel(figure, "targets_lost")
    (solid,) = [line for line in lost.lines if line.get_label() == "mobility on"]
    np.testing.assert_allclose(solid.get_ydata(), [0.0, 2.0, np.nan])
    dotted = [line for line in lost.lines if line.get_linestyle() == ":"]
    assert [list(line.get_ydata()) for line in dotted] == [[0.0, 2.0, 3.5]] * 2
    cross = marks(ax, "mobility on/none")
    assert (list(cross.get_xdata()), list(cross.get_ydata())) == ([1000.0], [pytest.approx(1.05)])
    assert cross.get_marker() == "X"
    hollow = marks(ax, "mobility on/some")
    assert list(hollow.get_xdata()) == [500.0] and hollow.get_markerfacecolor() == "white"
    assert list(marks(ax, "mobility on/all").get_xdata()) == [5.0]
    legend = [t.get_text() for t in figure.legends[0].get_texts()]
    assert "no run converged (decision time: the last decision change)" in legend


def test_mobility_figure_fits_the_page_with_integer_counts_and_latency_in_ms():
    figure = mobility.mobility_figure(mobility_summary())
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    figure.canvas.draw()
    lost = mobility_panel(figure, "targets_lost")
    ticks = [t for t in lost.get_yticks() if lost.get_ylim()[0] <= t <= lost.get_ylim()[1]]
    assert ticks and all(float(t).is_integer() for t in ticks)
    # A count that is 0 at every point still gets whole-number ticks only.
    flat = [
        {**s, "targets_lost": 0.0, "targets_lost_low": 0.0, "targets_lost_high": 0.0}
        for s in mobility_summary()
    ]
    zero = mobility.mobility_figure(flat)
    zero.canvas.draw()
    lost = mobility_panel(zero, "targets_lost")
    low, high = lost.get_ylim()
    ticks = [t for t in lost.get_yticks() if low <= t <= high]
    assert 0 in ticks and all(float(t).is_integer() for t in ticks)
    # Times and counts cannot be negative, and neither can their shaded interval.
    for measure in ("mission_time_s", "decision_time_s", "targets_lost"):
        bands = mobility_panel(figure, measure).collections
        assert bands and all(b.get_paths()[0].vertices[:, 1].min() >= 0 for b in bands)
    ax = mobility_panel(figure, "decision_time_s")
    assert ax.get_xlabel() == "per-hop latency (ms)"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["5", "20", "50", "200", "500", "1000"]
    for panel in figure.axes:
        assert not re.search(r"[a-z][._][a-z]", panel.get_title() + panel.get_ylabel())


def test_restrike_figure_fits_the_page_and_counts_targets_in_whole_numbers():
    rows = [
        {name: 1.0 for name in mobility.MEASURES}
        | {"world": w, "kills": k, "restrike": r, "seed": s, "converged": True}
        | {"targets_lost": (k if r == "off" else 0) + 0.5 * s}
        for w in ("paper", "random:50x15:SEED")
        for k in mobility.KILLS
        for r in ("on", "off")
        for s in range(2)
    ]
    figure = mobility.restrike_figure(mobility.summarise(rows, ("world", "kills", "restrike")))
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    assert len(figure.axes) == 4  # a row per world
    figure.canvas.draw()
    lost = figure.axes[1]
    assert lost.get_ylabel() == "targets lost"
    assert all(float(t).is_integer() for t in lost.get_yticks())


def medium_summary():
    """Two sizes, one protocol and range; the 50-UAV decision time's interval reaches
    below zero (one slow seed of three), as the study's 200 UAVs at 50 m once did."""
    rows = [
        {name: 1.0 for name in medium.MEASURES}
        | {"protocol": "dcsdm", "n_uavs": n, "range_m": 50.0, "seed": s, "converged": True}
        | {"decision_time_s": t, "transmissions": 1000 * n + s, "bytes": 5e4 * n + s}
        for n, times in ((20, (0.07, 0.08, 0.09)), (50, (0.4, 0.5, 30.0)))
        for s, t in enumerate(times)
    ]
    return mobility.summarise(rows, ("protocol", "n_uavs", "range_m"), medium.MEASURES)


def error_bar_ends(ax):
    """(low, high) of every error bar drawn in ``ax``."""
    ends = []
    for container in ax.containers:
        for collection in container.lines[2]:
            ends += [(seg[0][1], seg[1][1]) for seg in collection.get_segments()]
    return ends


def test_medium_intervals_on_log_axes_are_clipped_above_zero_and_marked():
    summary = medium_summary()
    slow = next(s for s in summary if s["n_uavs"] == 50)
    assert slow["decision_time_s_low"] < 0  # the t-interval the old figure drew below 0
    figure = medium.medium_figure(summary)
    assert pixel_width(figure) <= plots.MAX_WIDTH_PX
    panels = dict(zip([m for m, _, _ in medium._PANELS], figure.axes, strict=False))
    time_ax = panels["decision_time_s"]
    assert time_ax.get_yscale() == "log"
    lows = [low for low, _ in error_bar_ends(time_ax)]
    assert lows and min(lows) > 0
    (clipped,) = [line for line in time_ax.lines if line.get_gid() == "clipped"]
    assert list(clipped.get_xdata()) == [50.0]
    shown = [s[k] for s in summary for k in ("decision_time_s", "decision_time_s_low")]
    floor = medium.log_floor(np.array(shown))
    assert 0 < floor < min(v for v in shown if v > 0)  # half the smallest positive value
    assert clipped.get_ydata()[0] == pytest.approx(floor)
    assert "clipped" in figure.get_suptitle()
    # The intervals that stay above zero are drawn as they are.
    assert min(lo for lo, _ in error_bar_ends(panels["transmissions"])) > 0
    figure.canvas.draw()
    labels = [t.get_text() for t in panels["bytes"].get_yticklabels() if t.get_text()]
    assert labels and not any("e+" in text for text in labels)
    for ax in figure.axes:
        assert ax.get_xlabel() == "swarm size N (UAVs)"
