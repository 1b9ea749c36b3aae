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

from analysis import plots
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
    assert [t.get_text() for t in legend.get_texts()] == ["decision_time_s: no run converged"]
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


def test_panels_are_named_by_the_csv_columns(heatmap):
    figure = plots.heatmap_figure(heatmap, seeds=2)
    for metric in plots.METRICS:
        ax = panel(figure, metric.name)
        assert metric.column.name in ax.get_title()
        assert [t.get_text() for t in ax.get_xticklabels()] == ["0", "0.5", "0.9"]
        assert [t.get_text() for t in ax.get_yticklabels()] == list(LATENCIES)
        assert "grid.loss" in ax.get_xlabel() and "grid.latency" in ax.get_ylabel()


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
        assert column.name in ax.get_title()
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
    figure.canvas.draw()
    labels = [t.get_text() for t in figure.axes[0].get_yticklabels() if t.get_text()]
    assert labels and all(re.fullmatch(r"[0-9.]+", text) for text in labels)
