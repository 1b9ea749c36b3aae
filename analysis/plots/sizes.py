"""The cost of a decision against swarm size: the quartiles of each size, a least-squares
power law per curve, and the log-log figure (the package docstring, "Size curves")."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

import numpy as np

from analysis.plots.conventions import (
    BYTES,
    DECISION_TIME,
    MAX_WIDTH_IN,
    TRANSMISSIONS,
    _cells,
    _facet_text,
    label_log_axis,
)
from analysis.sweep import AXES, SweepSpec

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
