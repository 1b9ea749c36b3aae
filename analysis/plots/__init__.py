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

Modules, in reading order: :mod:`~analysis.plots.conventions` (columns, width, texts,
files), :mod:`~analysis.plots.heatmaps` and :mod:`~analysis.plots.sizes`; this package
draws a finished sweep's figures (:func:`plot_sweep`) and re-exports what the command
line, the comparison and the studies use.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from analysis.plots.conventions import (
    DPI,
    FORMATS,
    MAX_WIDTH_IN,
    MAX_WIDTH_PX,
    _facet_text,
    label_log_axis,
    latency_text,
    plain_number,
    save,
)
from analysis.plots.heatmaps import EMPTY_HATCH, METRICS, heatmap_figure, heatmaps, ratio_limits
from analysis.plots.sizes import SIZE_COLUMNS, fit_label, power_law_fit, size_curves, size_figure
from analysis.sweep import read_rows, read_spec
from netsim.errors import UserError

__all__ = [
    "DPI",
    "EMPTY_HATCH",
    "FORMATS",
    "MAX_WIDTH_IN",
    "MAX_WIDTH_PX",
    "METRICS",
    "SIZE_COLUMNS",
    "fit_label",
    "heatmap_figure",
    "heatmaps",
    "label_log_axis",
    "latency_text",
    "plain_number",
    "plot_sweep",
    "power_law_fit",
    "ratio_limits",
    "save",
    "size_curves",
    "size_figure",
]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-")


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
