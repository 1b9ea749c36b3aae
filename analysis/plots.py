"""Figures of a sweep: heatmaps over latency x loss, and curves against swarm size.

Everything is drawn from a finished sweep's rows (``OUT/sweep.parquet``, the same
rows as ``OUT/sweep.csv``) and its spec (``OUT/spec.json``, which gives the axes and
their order). Aggregation and drawing are separate: :func:`heatmaps` and
:func:`size_curves` compute the numbers, the ``*_figure`` functions only draw them, so
a test can check that a figure shows exactly the aggregates of the rows.

Aggregates (choices where the task left them open)
    Rows are grouped into *cells* by every axis but ``seed``; a cell's seeds are its
    samples.

    - **convergence rate**: the mean of ``converged`` (the runner's convergence: every
      live agent finished, nothing in flight, and one shared view of the decision).
    - **median decision time** (``decision_time_s``), over the runs that *converged*
      only: a run that did not converge has no final decision, and its last decision
      change is only a lower bound. A cell where not all runs converged also shows
      ``k/n``: the median is over ``k`` of its ``n`` runs.
    - **median transmissions** (``messages.transmissions``, frames put on the air,
      relays included), over all runs: the channel is used whether or not the
      decision converges.
    - **mean G / G\\*** (``benefit.ratio``), over the runs that have a ratio
      (``G* > 0``), converged or not: the value of what the swarm would actually
      strike.

Heatmaps
    Drawn when the sweep has at least two latencies and two losses: one figure per
    combination of the other axes but seed (scenario, topology, protocol, bitrate),
    four panels, ``grid.loss`` on x and ``grid.latency`` on y, each cell annotated with
    its value. The colour scale of each panel is fitted
    to its data:

    - convergence rate: 0 to 1, fixed, so panels of different figures compare;
    - decision time: logarithmic, from the smallest to the largest positive cell (the
      times span orders of magnitude between a lossless short hop and a lossy
      satellite link);
    - transmissions: linear, from the smallest to the largest cell;
    - G / G\\*: linear, up to the largest cell but never above 1 (the optimum), down to
      the smallest cell rounded down (:func:`ratio_limits`), so 0.994 and 0.999 get
      different colours; cells are annotated with four decimals.

    A cell without a value (no run converged, or no run has a ratio) is hatched grey,
    and a legend under the panels says what hatching means in which panel.

Names
    Titles and axis labels are the quantities in words, with their units (``Median
    decision time, converged runs``; ``per-hop latency (ms)``), never the CSV's column
    names; the columns are named in the module docstring above. Latency ticks are in
    milliseconds (:func:`latency_text`: ``const:0.005`` is ``5``, ``uniform:0.001:0.02``
    is ``uniform 1-20``), losses as the probabilities they are, log axes in plain
    numbers (``k`` and ``M`` for thousands and millions).

Width
    A figure is at most :data:`MAX_WIDTH_PX` pixels wide at :data:`DPI`, readable at a
    page width of about 1,600 px without zooming: a heatmap figure stacks its four
    panels in one column when two columns of its grid would be wider.

Size curves
    Drawn when the rows cover at least two swarm sizes: median decision time,
    transmissions and bytes sent against ``n_uavs`` on log-log axes, one line per
    combination of the other axes, shaded between the quartiles. Each line carries a
    least-squares power law fitted to its medians over the sizes shown
    (:func:`power_law_fit`), dashed, with the exponent in the legend
    (``bytes ~ N^1.46``).

Figures are built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``, so no global backend or figure registry is touched (PNG and SVG need no
display); each is written as PNG (150 dpi) and SVG. Colours come from viridis, which is
perceptually uniform and reads in greyscale and for colour-blind readers.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

import numpy as np

from analysis.sweep import AXES, SweepSpec, read_rows, read_spec
from netsim.errors import UserError

FORMATS = ("png", "svg")
DPI = 150
MAX_WIDTH_PX = 1600
"""The widest a figure is drawn, pixels at :data:`DPI` (module docstring, "Width")."""
MAX_WIDTH_IN = MAX_WIDTH_PX / DPI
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


@dataclass(frozen=True)
class Column:
    """A per-run column of ``sweep.csv`` that a figure shows.

    Attributes
    ----------
    name : the column's name in the CSV, and the row key.
    label : axis or colourbar label: the quantity and its unit.
    symbol : its short name in a fitted law's legend (``bytes ~ N^1.46``).
    title : the quantity in words, for a panel title (``decision time``).
    converged_only : take it from converged runs only (a run that did not converge has
        no final decision, so its decision time is only a lower bound).
    """

    name: str
    label: str
    symbol: str
    title: str
    converged_only: bool = False

    def values(self, rows: Iterable[dict[str, Any]]) -> list[Any]:
        """The column over the rows it applies to, missing cells left out.

        Parameters
        ----------
        rows : runs (flat dicts, as in the CSV).

        Returns
        -------
        The non-null values of :attr:`name`, over the converged rows if
        :attr:`converged_only`; a row without the column counts as missing.
        """
        chosen = (r for r in rows if r["converged"]) if self.converged_only else rows
        return [v for r in chosen if (v := r.get(self.name)) is not None]


CONVERGED = Column("converged", "share of runs converged", "converged", "runs converged")
DECISION_TIME = Column(
    "decision_time_s", "decision time (s, simulated)", "time", "decision time", converged_only=True
)
TRANSMISSIONS = Column(
    "messages.transmissions", "transmissions (frames, relays included)", "frames", "transmissions"
)
BYTES = Column("messages.bytes", "bytes sent (B, relays included)", "bytes", "bytes sent")
RATIO = Column("benefit.ratio", "G / G* (1 = optimum)", "G/G*", "G / G*")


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


def _cells(rows: Iterable[dict[str, Any]], axes: Sequence[str]) -> dict[tuple, list[dict]]:
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault(tuple(row[f"grid.{a}"] for a in axes), []).append(row)
    return cells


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


def latency_text(spec: str) -> str:
    """A latency spec in milliseconds, for a tick or a legend (the unit goes beside it).

    Parameters
    ----------
    spec : ``const:S``, ``uniform:LO:HI``, ``exp:MEAN`` or ``lognormal:MEDIAN:SIGMA``,
        seconds (``netsim.radio.channel.parse_latency``).

    Returns
    -------
    ``5`` for ``const:0.005``; ``uniform 1-20``, ``exp 10`` (the mean) and ``lognormal 10
    (σ 0.5)`` (median and sigma) for the others; a spec of another form unchanged.
    """
    model, _, params = spec.partition(":")
    try:
        numbers = [float(p) for p in params.split(":")]
    except ValueError:
        return spec
    ms = [f"{1000 * v:.6g}" for v in numbers]
    if model == "const" and len(ms) == 1:
        return ms[0]
    if model == "uniform" and len(ms) == 2:
        return f"uniform {ms[0]}-{ms[1]}"
    if model == "exp" and len(ms) == 1:
        return f"exp {ms[0]}"
    if model == "lognormal" and len(ms) == 2:
        return f"lognormal {ms[0]} (σ {numbers[1]:g})"
    return spec


def _facet_text(facet: Iterable[tuple[str, Any]], *, human: bool = False) -> str:
    """The values of some axes: as in the CSV (the stem of figure file names), or with
    ``human`` in words and milliseconds (titles and legends)."""
    parts = []
    for axis, value in facet:
        if axis == "topology":
            parts.append(
                f"{value or 'default'} topology" if human else f"topology {value or 'default'}"
            )
        elif axis == "bitrate_bps":
            parts.append("unlimited bitrate" if value is None else f"{value:g} bit/s")
        elif axis == "latency":
            parts.append(f"latency {latency_text(value)} ms" if human else f"latency {value}")
        elif axis == "loss":
            parts.append(f"loss {value:g}")
        else:
            parts.append(str(value))
    return ", ".join(parts)


def label_log_axis(axis: Any) -> None:
    """Label a logarithmic axis at 1, 2 and 5 times each power of ten, in plain numbers.

    A decision time from 0.3 to 20 s would otherwise be labelled at 1 and 10 only, or
    at a few minor ticks in scientific notation. From 10,000 on, the thousands and
    millions are written ``k`` and ``M`` (``20k``, ``5M``), never ``5e+06``.

    Parameters
    ----------
    axis : a matplotlib ``XAxis`` or ``YAxis`` (of a log-scaled axes or colourbar).
    """
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda value, _: plain_number(value)))
    axis.set_minor_formatter(NullFormatter())


def plain_number(value: float) -> str:
    """A tick value without an exponent: ``0.05``, ``2000``, ``20k``, ``5M``.

    Parameters
    ----------
    value : the tick's value.

    Returns
    -------
    ``f"{value:g}"`` below 10,000 (in magnitude), else the value in thousands (``k``),
    millions (``M``) or billions (``G``) in at most three significant digits.
    """
    for scale, suffix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(value) >= 10 * scale or (suffix != "k" and abs(value) >= scale):
            return f"{value / scale:.3g}{suffix}"
    return f"{value:.6g}"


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


SIZE_COLUMNS = (DECISION_TIME, TRANSMISSIONS, BYTES)
"""The columns drawn against swarm size, one panel each."""


@dataclass(frozen=True)
class PowerLaw:
    """``y = coefficient * N ** exponent``.

    Attributes
    ----------
    exponent : the power of N.
    coefficient : the value at N = 1.
    """

    exponent: float
    coefficient: float

    def __call__(self, n: np.ndarray) -> np.ndarray:
        """The law at sizes ``n``."""
        return self.coefficient * np.asarray(n, dtype=float) ** self.exponent


def power_law_fit(n: np.ndarray, y: np.ndarray) -> PowerLaw | None:
    """Fit ``y ~ a N^b`` by least squares on ``log y = log a + b log N``.

    Parameters
    ----------
    n : sizes.
    y : values at those sizes; points where ``y`` is NaN or not positive are left out.

    Returns
    -------
    The fitted law, or None when fewer than two distinct sizes remain.
    """
    n, y = np.asarray(n, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(y) & (y > 0)
    if len(np.unique(n[keep])) < 2:
        return None
    exponent, log_coefficient = np.polyfit(np.log(n[keep]), np.log(y[keep]), 1)
    return PowerLaw(float(exponent), float(np.exp(log_coefficient)))


@dataclass(frozen=True)
class SizeCurve:
    """The :data:`SIZE_COLUMNS` against swarm size, for one combination of the other axes.

    Attributes
    ----------
    label : the other axes' values (those that vary in the sweep).
    n_uavs : swarm sizes (x), increasing.
    quartiles : column name -> rows (q1, median, q3) over its runs (converged ones for
        decision time), shape (3, len(n_uavs)); NaN where a size has no value.
    fits : column name -> :func:`power_law_fit` of the medians over ``n_uavs``.
    """

    label: str
    n_uavs: np.ndarray
    quartiles: dict[str, np.ndarray]
    fits: dict[str, PowerLaw | None]


def _quartiles(values: Sequence[float]) -> np.ndarray:
    return np.percentile(values, [25, 50, 75]) if values else np.full(3, np.nan)


def size_curves(spec: SweepSpec, rows: Sequence[dict[str, Any]]) -> list[SizeCurve]:
    """Aggregate rows into one :class:`SizeCurve` per combination of the non-size axes.

    Parameters
    ----------
    spec : the sweep's spec.
    rows : its rows (also needs ``n_uavs``).

    Returns
    -------
    One curve per combination present in the rows; empty if the rows hold fewer
    than two swarm sizes.
    """
    if len({r["n_uavs"] for r in rows}) < 2:
        return []
    line_axes = [a for a in AXES if a not in ("scenario", "seed")]
    varying = [a for a in line_axes if len(getattr(spec, a)) > 1]
    curves = []
    for combo, members in _cells(rows, line_axes).items():
        by_size = _sorted_by_size(members)
        sizes = np.array(sorted(by_size))
        named = dict(zip(line_axes, combo, strict=True))
        quartiles = {
            c.name: np.column_stack([_quartiles(c.values(by_size[n])) for n in sizes])
            for c in SIZE_COLUMNS
        }
        curves.append(
            SizeCurve(
                label=_facet_text(((a, named[a]) for a in varying), human=True)
                or named["protocol"],
                n_uavs=sizes,
                quartiles=quartiles,
                fits={name: power_law_fit(sizes, q[1]) for name, q in quartiles.items()},
            )
        )
    return curves


def _sorted_by_size(rows: Iterable[dict[str, Any]]) -> dict[int, list[dict[str, Any]]]:
    groups: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(int(row["n_uavs"]), []).append(row)
    return groups


def fit_label(label: str, symbol: str, fit: PowerLaw | None) -> str:
    """A size curve's legend entry: its label and fitted exponent, ``bytes ~ N^1.46``."""
    return f"{label}: {symbol} ~ N^{fit.exponent:.2f}" if fit else f"{label}: no fit"


def size_figure(curves: Sequence[SizeCurve], title: str) -> Figure:
    """Draw the :data:`SIZE_COLUMNS` against swarm size on log-log axes, one panel each.

    Parameters
    ----------
    curves : from :func:`size_curves`.
    title : figure title.

    Returns
    -------
    The figure; in panel ``p`` (column ``SIZE_COLUMNS[p]``), the ``k``-th line with a
    legend label is the median of ``curves[k]`` (labelled by :func:`fit_label`), shaded
    between the quartiles; its fitted law is the dashed line of the same colour,
    drawn over the sizes the curve covers.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullLocator

    # The legends sit under the panels, so the figure grows with them.
    height = 4.6 + 0.16 * len(curves)
    figure = Figure(figsize=(MAX_WIDTH_IN, height), layout="constrained")
    panels = figure.subplots(1, len(SIZE_COLUMNS), squeeze=False)[0]
    sizes = sorted({int(n) for c in curves for n in c.n_uavs})
    for ax, column in zip(panels, SIZE_COLUMNS, strict=True):
        for k, curve in enumerate(curves):
            band, fit = curve.quartiles[column.name], curve.fits[column.name]
            colour = f"C{k % 10}"
            ax.fill_between(curve.n_uavs, band[0], band[2], color=colour, alpha=0.2, lw=0)
            label = fit_label(curve.label, column.symbol, fit)
            ax.plot(curve.n_uavs, band[1], marker="o", color=colour, label=label)
            if fit:
                ends = curve.n_uavs[[0, -1]]
                ax.plot(ends, fit(ends), linestyle="--", linewidth=1, color=colour)
        ax.set_xscale("log")
        ax.set_yscale("log")
        label_log_axis(ax.yaxis)
        # The sizes run, not powers of ten, are the ticks: they are the CSV's n_uavs.
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.xaxis.set_minor_locator(NullLocator())
        scope = ", converged runs" if column.converged_only else ""
        ax.set_title(f"Median {column.title}{scope}", fontsize=10)
        ax.set_xlabel("swarm size N (UAVs)", fontsize=9)
        ax.set_ylabel(column.label, fontsize=9)
        ax.grid(alpha=0.3, which="both")
        # Under the panel: inside, a legend would hide some curve of some sweep.
        ax.legend(
            fontsize=7,
            title="median; dashed: least-squares power law",
            title_fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.14),
        )
    figure.suptitle(f"{title}\nshaded: interquartile range", fontsize=12)
    return figure


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-")


def save(figure: Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``figure`` as ``stem.<format>`` for each format.

    Parameters
    ----------
    figure : the figure.
    stem : the path without suffix.
    formats : image formats matplotlib can write (raster ones at :data:`DPI`).

    Returns
    -------
    The paths written, in ``formats`` order.
    """
    paths = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        figure.savefig(path, dpi=DPI)
        paths.append(path)
    return paths


def plot_sweep(
    out: str | Path, figures: str | Path | None = None, formats: Sequence[str] = FORMATS
) -> list[Path]:
    """Draw every figure of a finished sweep.

    Parameters
    ----------
    out : the sweep's output directory.
    figures : where to write (default ``OUT/figures``; created).
    formats : image formats (default PNG and SVG).

    Returns
    -------
    The files written: ``heatmap[-FACET].FMT`` per facet (the suffix only when there
    are several facets) when the sweep has at least two latencies and two losses, and
    ``size.FMT`` when it covers several swarm sizes; empty if neither holds.

    Raises
    ------
    UserError : ``out`` is not a finished sweep, or a format is unknown.
    """
    from matplotlib.figure import Figure

    for fmt in formats:
        if fmt not in Figure().canvas.get_supported_filetypes():
            raise UserError(f"--format {fmt!r}: not an image format matplotlib can write")
    spec, rows = read_spec(Path(out)), read_rows(Path(out))
    directory = Path(figures) if figures is not None else Path(out) / "figures"
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"{directory}: cannot create the directory ({err.strerror})") from None
    written = []
    # A latency x loss map needs two of each; a sweep over sizes alone gets only curves.
    crossed = len(spec.latency) > 1 and len(spec.loss) > 1
    maps = heatmaps(spec, rows) if crossed else []
    for heatmap in maps:
        name = "heatmap" if len(maps) == 1 else f"heatmap-{_slug(_facet_text(heatmap.facet))}"
        written += save(heatmap_figure(heatmap, len(spec.seed)), directory / name, formats)
    curves = size_curves(spec, rows)
    if curves:
        seeds = len(spec.seed)
        title = f"Cost of the decision against swarm size ({seeds} seeds per point, sweep.csv)"
        written += save(size_figure(curves, title), directory / "size", formats)
    return written
