"""Heatmaps of a sweep over latency x loss: the aggregates of each cell (the package
docstring, "Aggregates"), their colour scales, and the figure of four panels per facet."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

import numpy as np

from analysis.plots.conventions import (
    CONVERGED,
    DECISION_TIME,
    MAX_WIDTH_IN,
    RATIO,
    TRANSMISSIONS,
    Column,
    _cells,
    _facet_text,
    label_log_axis,
    latency_text,
)
from analysis.sweep import AXES, SweepSpec

FACET_AXES = ("scenario", "topology", "protocol", "bitrate_bps")
"""Axes that pick a heatmap figure; latency and loss are its y and x, seeds its samples."""

COLORMAP = "viridis"
EMPTY_COLOUR = "0.9"
EMPTY_HATCH = "///"
EMPTY_HATCH_COLOUR = "0.6"
"""How a heatmap cell without a value is drawn: hatched light grey, not a colour of the scale."""
ANNOTATION_PT = 8.0
CELL_IN = (0.58, 0.42)
"""Font size of a heatmap cell's annotation, and the cell's width and height in inches."""


def _finite(data: np.ndarray) -> np.ndarray:
    return data[np.isfinite(data)]


def _fraction_norm(data: np.ndarray) -> Normalize:
    """0 to 1 whatever the data: a rate reads the same in every figure."""
    from matplotlib.colors import Normalize

    return Normalize(0.0, 1.0)


def _linear_norm(data: np.ndarray) -> Normalize:
    """The data's finite range."""
    from matplotlib.colors import Normalize

    finite = _finite(data)
    return Normalize(finite.min(), finite.max()) if finite.size else Normalize(0.0, 1.0)


def _log_norm(data: np.ndarray) -> Normalize:
    """Logarithmic over the data's positive range (a log scale has no place for 0)."""
    from matplotlib.colors import LogNorm

    positive = data[np.isfinite(data) & (data > 0)]
    return LogNorm(positive.min(), positive.max()) if positive.size else LogNorm(1.0, 10.0)


def ratio_limits(data: np.ndarray) -> tuple[float, float]:
    """The colour range of a G / G* panel: fitted to the data, never above 1.

    Parameters
    ----------
    data : cell values (NaN where a cell has none).

    Returns
    -------
    ``(low, high)``: ``high`` is the largest value, or 1 if that is larger (1 is the
    optimum: nothing above it is a result). ``low`` is the smallest value rounded down
    to a tenth of the range's power of ten: in a range of 0.005 (steps of 0.0001)
    0.99137 goes down to 0.9913, in a range of 1.2 (steps of 0.1) -0.188 goes down to
    -0.2; so the scale starts at a round number. A range of zero (one value) is opened
    downwards by a thousandth of the value. ``(0, 1)`` when there is no value.
    """
    finite = _finite(data)
    if not finite.size:
        return 0.0, 1.0
    high = min(1.0, float(finite.max()))
    low = min(float(finite.min()), high)
    span = high - low
    step = 10.0 ** (math.floor(math.log10(span)) - 1) if span > 0 else 1e-3 * max(abs(high), 1.0)
    floor = min(low, math.floor(low / step) * step)
    return (floor if floor < high else high - step), high


def _ratio_norm(data: np.ndarray) -> Normalize:
    from matplotlib.colors import Normalize

    return Normalize(*ratio_limits(data))


@dataclass(frozen=True)
class Metric:
    """One aggregate of a cell of runs, and how its heatmap panel shows it.

    Attributes
    ----------
    name : key in :attr:`Heatmap.values`.
    statistic : ``"mean"`` or ``"median"``, of :attr:`column` over a cell's runs.
    column : the CSV column aggregated (its label goes on the colourbar).
    norm : a panel's values -> its colour scale (fitted to them; NaN = no value).
    fmt : format of a cell annotation.
    missing : why a cell has no value (the legend of hatched cells).
    """

    name: str
    statistic: str
    column: Column
    norm: Callable[[np.ndarray], Normalize]
    fmt: str
    missing: str

    @property
    def title(self) -> str:
        """Panel title: the statistic and the quantity it is taken of, in words."""
        if self.column is CONVERGED:
            return "Share of runs converged"
        scope = ", converged runs\n(k/n in a cell: k of its n runs converged)"
        return f"{self.statistic.capitalize()} {self.column.title}" + (
            scope if self.column.converged_only else ""
        )

    def aggregate(self, rows: Sequence[dict[str, Any]]) -> float:
        """The statistic over one cell's runs; NaN when no run has a value."""
        values = self.column.values(rows)
        return float(getattr(np, self.statistic)(values)) if values else math.nan


METRICS = (
    Metric("convergence_rate", "mean", CONVERGED, _fraction_norm, "{:.2f}", "no run"),
    Metric("decision_time_s", "median", DECISION_TIME, _log_norm, "{:.3g}", "no run converged"),
    Metric("transmissions", "median", TRANSMISSIONS, _linear_norm, "{:.0f}", "no run"),
    Metric("ratio", "mean", RATIO, _ratio_norm, "{:.4f}", "no run with G* > 0"),
)


@dataclass(frozen=True)
class Heatmap:
    """The aggregates of one facet over latency x loss.

    Attributes
    ----------
    facet : (axis, value) for each of :data:`FACET_AXES`.
    latencies : y values (latency specs), spec order.
    losses : x values (loss probabilities), spec order.
    values : metric name -> array of shape (len(latencies), len(losses)); NaN where a
        cell has nothing to aggregate.
    runs : runs per cell, same shape.
    converged : converged runs per cell, same shape.
    """

    facet: tuple[tuple[str, Any], ...]
    latencies: tuple[str, ...]
    losses: tuple[float, ...]
    values: dict[str, np.ndarray]
    runs: np.ndarray
    converged: np.ndarray


def heatmaps(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> list[Heatmap]:
    """Aggregate a sweep's rows into one :class:`Heatmap` per facet.

    Parameters
    ----------
    spec : the sweep's spec (axes and their order).
    rows : its rows (``grid.*`` columns and the columns of :data:`METRICS`).

    Returns
    -------
    Heatmaps in the spec's order of facets; facets without rows are left out.
    """
    cell_axes = [a for a in AXES if a != "seed"]
    cells = _cells(rows, cell_axes)
    result = []
    for facet in _product(spec, FACET_AXES):
        shape = (len(spec.latency), len(spec.loss))
        values = {m.name: np.full(shape, np.nan) for m in METRICS}
        runs = np.zeros(shape, dtype=int)
        converged = np.zeros(shape, dtype=int)
        for y, latency in enumerate(spec.latency):
            for x, loss in enumerate(spec.loss):
                cell = cells.get((*facet, latency, loss), [])
                runs[y, x] = len(cell)
                converged[y, x] = sum(bool(r["converged"]) for r in cell)
                for metric in METRICS if cell else ():
                    values[metric.name][y, x] = metric.aggregate(cell)
        if runs.any():
            result.append(
                Heatmap(
                    facet=tuple(zip(FACET_AXES, facet, strict=True)),
                    latencies=spec.latency,
                    losses=spec.loss,
                    values=values,
                    runs=runs,
                    converged=converged,
                )
            )
    return result


def _product(spec: SweepSpec, axes: Sequence[str]) -> list[tuple]:
    combos: list[tuple] = [()]
    for axis in axes:
        combos = [(*c, v) for c in combos for v in getattr(spec, axis)]
    return combos


def _cell_text(metric: Metric, value: float, runs: int, converged: int) -> str:
    """A cell's annotation: its value, and the converged share its value is taken from."""
    lines = [] if math.isnan(value) else [metric.fmt.format(value)]
    if metric.column.converged_only and converged < runs:
        lines.append(f"{converged}/{runs}")
    return "\n".join(lines) or "n/a"


def _hatch_empty(ax: Axes) -> None:
    """Show the axes background, hatched grey, through the cells without a value."""
    ax.set_facecolor(EMPTY_COLOUR)
    ax.patch.set_hatch(EMPTY_HATCH)
    # A hatch takes the patch's edge colour; the axes patch has no edge to draw.
    ax.patch.set_edgecolor(EMPTY_HATCH_COLOUR)


def heatmap_figure(heatmap: Heatmap, seeds: int) -> Figure:
    """Draw one facet's four heatmaps (2 x 2 panels, colourbars, annotated cells).

    Parameters
    ----------
    heatmap : the aggregates to draw.
    seeds : seeds per cell, for the title.

    Returns
    -------
    The figure; panel ``k`` is an image of ``heatmap.values[METRICS[k].name]``
    (masked where NaN) with the colour scale ``METRICS[k].norm`` fits to it; the last
    axes are the colourbars. When some cell has no value, a figure legend explains the
    hatching, one entry per panel concerned.
    """
    import matplotlib as mpl  # matplotlib only where used: `netsim --help` stays fast
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    # Cells without a value are transparent: the hatched background shows through.
    cmap = mpl.colormaps[COLORMAP].with_extremes(bad=(0, 0, 0, 0))
    y_ticks = [latency_text(spec) for spec in heatmap.latencies]
    x_ticks = [f"{p:g}" for p in heatmap.losses]
    # The figure grows with the grid, so that every cell has room for "-0.1234" at
    # ANNOTATION_PT; the constants are the room the labels and the colourbar take. Two
    # columns of panels where they fit in MAX_WIDTH_IN, else one.
    panel_width = 2.9 + CELL_IN[0] * max(len(x_ticks), 4)
    columns = 2 if 2 * panel_width <= MAX_WIDTH_IN else 1
    rows = len(METRICS) // columns
    width = min(columns * panel_width, MAX_WIDTH_IN)
    height = 1.8 + rows * (1.5 + CELL_IN[1] * max(len(y_ticks), 3))
    figure = Figure(figsize=(width, height), layout="constrained")
    panels = figure.subplots(rows, columns).flat
    empty = []
    for ax, metric in zip(panels, METRICS, strict=True):
        data = heatmap.values[metric.name]
        _hatch_empty(ax)
        norm = metric.norm(data)
        image = ax.imshow(
            np.ma.masked_invalid(data), origin="lower", aspect="auto", cmap=cmap, norm=norm
        )
        if np.isfinite(data).any():
            colorbar = figure.colorbar(image, ax=ax)
            colorbar.set_label(metric.column.label, fontsize=10)
            if isinstance(norm, LogNorm):
                label_log_axis(colorbar.ax.yaxis)
        if np.isnan(data).any():
            empty.append(metric)
        ax.set_title(metric.title, fontsize=11)
        ax.set_xlabel("loss probability per reception", fontsize=10)
        ax.set_ylabel("per-hop latency (ms)", fontsize=10)
        ax.set_xticks(range(len(x_ticks)), x_ticks)
        ax.set_yticks(range(len(y_ticks)), y_ticks)
        for (y, x), value in np.ndenumerate(data):
            text = _cell_text(metric, value, heatmap.runs[y, x], heatmap.converged[y, x])
            # Viridis is bright at the top of its range: dark text there, light below.
            bright = not np.isfinite(value) or norm(value) > 0.55
            colour = "black" if bright else "white"
            ax.text(x, y, text, ha="center", va="center", fontsize=ANNOTATION_PT, color=colour)
    if empty:
        figure.legend(
            handles=[
                Patch(
                    facecolor=EMPTY_COLOUR,
                    edgecolor=EMPTY_HATCH_COLOUR,
                    hatch=EMPTY_HATCH,
                    label=f"{m.column.title}: {m.missing}",
                )
                for m in empty
            ],
            title="hatched cell",
            loc="outside lower center",
            ncols=len(empty),
            fontsize=9,
        )
    figure.suptitle(
        f"{_facet_text(heatmap.facet, human=True)}: per-hop latency x loss, "
        f"{seeds} seed{'s' * (seeds != 1)} per cell (sweep.csv)",
        fontsize=12,
    )
    return figure
