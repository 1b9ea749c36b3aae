"""What every figure of a sweep shares (the package docstring, "Names" and "Width"): the
columns it shows and their words, the figure width, the texts of latencies, facets and log
axes, the grouping of rows into cells, and the files a figure is written to."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure


FORMATS = ("png", "svg")
DPI = 150
MAX_WIDTH_PX = 1600
"""The widest a figure is drawn, pixels at :data:`DPI` (the package docstring, "Width")."""
MAX_WIDTH_IN = MAX_WIDTH_PX / DPI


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


def _cells(rows: Iterable[dict[str, Any]], axes: Sequence[str]) -> dict[tuple, list[dict]]:
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault(tuple(row[f"grid.{a}"] for a in axes), []).append(row)
    return cells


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
