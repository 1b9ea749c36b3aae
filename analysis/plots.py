"""Figures of a sweep: heatmaps over latency x loss, and curves against swarm size.

Everything is drawn from a finished sweep's rows (``OUT/sweep.parquet``) and its spec
(``OUT/spec.json``, which gives the axes and their order). Aggregation and drawing are
separate: :func:`heatmaps` and :func:`size_curves` compute the numbers, the
``*_figure`` functions only draw them, so a test can check that a figure shows exactly
the aggregates of the rows.

Aggregates (choices where the task left them open)
    Rows are grouped into *cells* by every axis but ``seed``; a cell's seeds are its
    samples.

    - **convergence rate**: the fraction of the cell's runs with ``converged`` true
      (the runner's convergence: every live agent finished, nothing in flight, and
      one shared view of the decision).
    - **median decision time**, over the runs that *converged* only: a run that did
      not converge has no final decision, and its last decision change is only a
      lower bound. A cell with no converged run is blank (grey).
    - **median transmissions** (frames put on the air, relays included), over all
      runs: the channel is used whether or not the decision converges.
    - **mean G / G\\***, over the runs that have a ratio (``G* > 0``), converged or
      not: the value of what the swarm would actually strike.

    Heatmaps (when the sweep has at least two latencies and two losses): one figure
    per combination of the other axes but seed (scenario, topology, protocol,
    bitrate), four panels, loss on x and latency on y, each cell annotated
    with its value. Size curves: when the rows cover at least two swarm sizes, one
    figure with median decision time and median transmissions against the number of
    UAVs, one line per combination of the other axes, shaded between the quartiles.

Figures are built on :class:`matplotlib.figure.Figure` directly, never through
``pyplot``, so no global backend or figure registry is touched (PNG and SVG need no
display); each is written as PNG (150 dpi) and SVG.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

import numpy as np

from analysis.sweep import AXES, SweepSpec, read_rows, read_spec
from netsim.errors import UserError

FORMATS = ("png", "svg")
FACET_AXES = ("scenario", "topology", "protocol", "bitrate_bps")
"""Axes that pick a heatmap figure; latency and loss are its y and x, seeds its samples."""

# Viridis reads in greyscale and for colour-blind readers; empty cells are light grey.


def _converged(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    return [r for r in rows if r["converged"]]


def _median(values: Iterable[float | None]) -> float:
    present = [v for v in values if v is not None]
    return float(np.median(present)) if present else float("nan")


def _mean(values: Iterable[float | None]) -> float:
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else float("nan")


@dataclass(frozen=True)
class Metric:
    """One aggregate of a cell of runs, and how to show it.

    Attributes
    ----------
    name : key in :attr:`Heatmap.values`.
    title : panel title.
    unit_label : colourbar label, with the unit.
    aggregate : rows of one cell -> number (NaN: nothing to aggregate).
    limits : fixed ends of the colour range; None = fit to the data.
    fmt : format of the cell annotation.
    """

    name: str
    title: str
    unit_label: str
    aggregate: Callable[[Sequence[dict[str, Any]]], float]
    limits: tuple[float | None, float | None]
    fmt: str


METRICS = (
    Metric(
        "convergence_rate",
        "Convergence rate",
        "runs converged (fraction)",
        lambda rows: sum(bool(r["converged"]) for r in rows) / len(rows),
        (0.0, 1.0),
        "{:.2f}",
    ),
    Metric(
        "decision_time_s",
        "Median decision time (converged runs)",
        "decision time (s, simulated)",
        lambda rows: _median(r["decision_time_s"] for r in _converged(rows)),
        (None, None),
        "{:.3g}",
    ),
    Metric(
        "transmissions",
        "Median transmissions",
        "transmissions (frames, relays included)",
        lambda rows: _median(r["messages.transmissions"] for r in rows),
        (None, None),
        "{:.0f}",
    ),
    Metric(
        "ratio",
        "Mean benefit ratio G / G*",
        "G / G* (1 = optimum)",
        lambda rows: _mean(r["benefit.ratio"] for r in rows),
        (None, 1.0),
        "{:.3f}",
    ),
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
    """

    facet: tuple[tuple[str, Any], ...]
    latencies: tuple[str, ...]
    losses: tuple[float, ...]
    values: dict[str, np.ndarray]
    runs: np.ndarray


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
    rows : its rows (``grid.*`` columns, ``converged``, ``decision_time_s``,
        ``messages.transmissions``, ``benefit.ratio``).

    Returns
    -------
    Heatmaps in the spec's order of facets; facets without rows are left out.
    """
    cell_axes = [a for a in AXES if a != "seed"]
    cells = _cells(rows, cell_axes)
    result = []
    facets = _product(spec, FACET_AXES)
    for facet in facets:
        shape = (len(spec.latency), len(spec.loss))
        values = {m.name: np.full(shape, np.nan) for m in METRICS}
        runs = np.zeros(shape, dtype=int)
        for y, latency in enumerate(spec.latency):
            for x, loss in enumerate(spec.loss):
                cell = cells.get((*facet, latency, loss), [])
                runs[y, x] = len(cell)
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
                )
            )
    return result


def _product(spec: SweepSpec, axes: Sequence[str]) -> list[tuple]:
    combos: list[tuple] = [()]
    for axis in axes:
        combos = [(*c, v) for c in combos for v in getattr(spec, axis)]
    return combos


def _facet_text(facet: Iterable[tuple[str, Any]]) -> str:
    parts = []
    for axis, value in facet:
        if axis == "topology":
            parts.append(f"topology {value or 'default'}")
        elif axis == "bitrate_bps":
            parts.append("unlimited bitrate" if value is None else f"{value:g} bit/s")
        elif axis == "latency":
            parts.append(f"latency {value}")
        elif axis == "loss":
            parts.append(f"loss {value:g}")
        else:
            parts.append(str(value))
    return ", ".join(parts)


def _latency_axis(latencies: Sequence[str]) -> tuple[str, list[str]]:
    """Axis label and tick labels: milliseconds when every model is constant."""
    if all(s.startswith("const:") for s in latencies):
        return "per-hop latency (ms)", [f"{1e3 * float(s[6:]):g}" for s in latencies]
    return "per-hop latency model (s)", list(latencies)


def heatmap_figure(heatmap: Heatmap, seeds: int) -> Figure:
    """Draw one facet's four heatmaps (2 x 2 panels, colourbars, annotated cells).

    Parameters
    ----------
    heatmap : the aggregates to draw.
    seeds : seeds per cell, for the title.

    Returns
    -------
    The figure; panel ``k`` shows ``heatmap.values[METRICS[k].name]``.
    """
    import matplotlib as mpl  # matplotlib only where used: `netsim --help` stays fast
    from matplotlib.figure import Figure

    cmap = mpl.colormaps["viridis"].with_extremes(bad="0.85")
    figure = Figure(figsize=(12, 9.5), layout="constrained")
    axes = figure.subplots(2, 2)
    y_label, y_ticks = _latency_axis(heatmap.latencies)
    x_ticks = [f"{p:g}" for p in heatmap.losses]
    for ax, metric in zip(axes.flat, METRICS, strict=True):
        data = heatmap.values[metric.name]
        masked = np.ma.masked_invalid(data)
        vmin, vmax = metric.limits
        image = ax.imshow(masked, origin="lower", aspect="auto", vmin=vmin, vmax=vmax, cmap=cmap)
        colorbar = figure.colorbar(image, ax=ax)
        colorbar.set_label(metric.unit_label)
        ax.set_title(metric.title)
        ax.set_xlabel("loss probability per reception")
        ax.set_ylabel(y_label)
        ax.set_xticks(range(len(x_ticks)), x_ticks)
        ax.set_yticks(range(len(y_ticks)), y_ticks)
        low, high = image.get_clim()
        middle = (low + high) / 2
        for (y, x), value in np.ndenumerate(data):
            text = "n/a" if np.isnan(value) else metric.fmt.format(value)
            # Viridis is bright at the top of its range: dark text there, light below.
            bright = np.isnan(value) or value > middle
            colour = "black" if bright else "white"
            ax.text(x, y, text, ha="center", va="center", fontsize=7, color=colour)
    figure.suptitle(
        f"{_facet_text(heatmap.facet)}: latency x loss, {seeds} seed{'s' * (seeds != 1)} per cell"
    )
    return figure


@dataclass(frozen=True)
class SizeCurve:
    """Decision time and transmissions against swarm size, for one line.

    Attributes
    ----------
    label : the other axes' values.
    n_uavs : swarm sizes (x), increasing.
    decision_time_s : (q1, median, q3) rows over converged runs, shape (3, len(n_uavs)).
    transmissions : (q1, median, q3) rows over all runs, same shape.
    """

    label: str
    n_uavs: np.ndarray
    decision_time_s: np.ndarray
    transmissions: np.ndarray


def _quartiles(values: Iterable[float | None]) -> np.ndarray:
    present = [v for v in values if v is not None]
    if not present:
        return np.full(3, np.nan)
    return np.percentile(present, [25, 50, 75])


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
        label = _facet_text((a, named[a]) for a in varying) or named["protocol"]
        curves.append(
            SizeCurve(
                label=label,
                n_uavs=sizes,
                decision_time_s=np.column_stack(
                    [
                        _quartiles(r["decision_time_s"] for r in _converged(by_size[n]))
                        for n in sizes
                    ]
                ),
                transmissions=np.column_stack(
                    [_quartiles(r["messages.transmissions"] for r in by_size[n]) for n in sizes]
                ),
            )
        )
    return curves


def _sorted_by_size(rows: Iterable[dict[str, Any]]) -> dict[int, list[dict[str, Any]]]:
    groups: dict[int, list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault(int(row["n_uavs"]), []).append(row)
    return groups


def size_figure(curves: Sequence[SizeCurve], title: str) -> Figure:
    """Draw decision time and transmissions against swarm size (two panels).

    Parameters
    ----------
    curves : from :func:`size_curves`.
    title : figure title.

    Returns
    -------
    The figure; line ``k`` of each panel is the median of ``curves[k]``.
    """
    from matplotlib.figure import Figure

    figure = Figure(figsize=(12, 4.8), layout="constrained")
    left, right = figure.subplots(1, 2)
    for curve in curves:
        for ax, band in ((left, curve.decision_time_s), (right, curve.transmissions)):
            (line,) = ax.plot(curve.n_uavs, band[1], marker="o", label=curve.label)
            ax.fill_between(curve.n_uavs, band[0], band[2], color=line.get_color(), alpha=0.2)
    left.set_title("Decision time (median of converged runs, quartile band)")
    left.set_ylabel("decision time (s, simulated)")
    right.set_title("Transmissions (median, quartile band)")
    right.set_ylabel("transmissions (frames, relays included)")
    for ax in (left, right):
        ax.set_xlabel("swarm size (UAVs)")
        ax.grid(alpha=0.3)
    left.legend(fontsize=8)
    figure.suptitle(title)
    return figure


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-")


def save(figure: Figure, stem: Path, formats: Sequence[str] = FORMATS) -> list[Path]:
    """Write ``figure`` as ``stem.<format>`` for each format; return the paths."""
    paths = []
    for fmt in formats:
        path = stem.with_suffix(f".{fmt}")
        figure.savefig(path, dpi=150)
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
        title = f"Cost of the decision against swarm size ({len(spec.seed)} seeds per point)"
        written += save(size_figure(curves, title), directory / "size", formats)
    return written
