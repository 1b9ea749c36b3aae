"""The comparison's figures: each method's results over the trials of each size, as a
distribution (a box and the trials' points), one panel row per world."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

import numpy as np

from analysis.compare.methods import DISTRIBUTED, METHODS, SLOW, PSOSettings, split_method

_COLOUR = {
    "dcsdm": "tab:red",
    "dcsdm-vector": "tab:orange",
    "cbaa": "tab:green",
    "pso": "tab:blue",
    "vpso": "tab:purple",
    "pso-repaired": "tab:cyan",
    "vpso-repaired": "tab:pink",
}
"""One colour per method, the same in every panel; the optimum is the reference line.
A repaired swarm takes the lighter sibling of its paper-faithful colour."""

_READING_COLOURS = ("tab:brown", "tab:olive", "tab:gray", "gold", "navy", "lime", "teal")
"""Colours of the readings a study adds (``METHOD:READING``), in the order they appear."""


def _colours(methods: Iterable[str]) -> dict[str, str]:
    """A colour for each method: its own, or the next reading colour (cycled)."""
    readings = [m for m in dict.fromkeys(methods) if m not in _COLOUR]
    extra = {m: _READING_COLOURS[k % len(_READING_COLOURS)] for k, m in enumerate(readings)}
    return {**_COLOUR, **extra}


@dataclass(frozen=True)
class _Panel:
    """One per-trial column of ``compare.csv``, drawn as a distribution per method.

    Attributes
    ----------
    column : the CSV column (in the gids of the panel's points).
    title : what the column is, in words, for the panel title (after the world).
    label : y-axis label, with the unit.
    methods : the methods that have the column.
    reference : the optimum's value, drawn as a dashed line (None: no line).
    """

    column: str
    title: str
    label: str
    methods: tuple[str, ...]
    reference: float | None = None


_DECIDERS = tuple(m for m in METHODS if m != "optimum")
_PANELS = (
    _Panel("ratio", "G / G*", "G / G* (1 = optimum)", _DECIDERS, 1.0),
    _Panel(
        "excess_cost",
        "excess cost, (G* - G) / c sum L*",
        "excess cost (optimum's path = 1)",
        _DECIDERS,
        0.0,
    ),
    _Panel(
        "decision_time_s",
        "decision time (the last decision change)",
        "decision time (s, simulated)",
        DISTRIBUTED,
    ),
    _Panel(
        "transmissions",
        "transmissions (frames on the air)",
        "frames, relays included",
        DISTRIBUTED,
    ),
)
"""The panels of :func:`compare_figure`: the optimum is the dashed reference line of the
scores, and only the simulated methods have a decision time and messages."""

FIGURES = {
    "compare": ("ratio", "excess_cost"),
    "compare-cost": ("decision_time_s", "transmissions"),
}
"""The comparison's figures (file stem -> the columns of its panels): the scores, and
what the simulated methods' decisions cost. Two panels per row keep each figure within a
page width of 1,600 px, with every box wide enough to read."""

_GROUP_WIDTH = 0.8
_GOLDEN = (math.sqrt(5) - 1) / 2


def _jitter(trials: Sequence[int], width: float) -> np.ndarray:
    """Horizontal offsets of a strip's points, spread evenly and the same in every run.

    Trial ``k`` sits at the fractional part of ``k`` times the golden ratio: no two
    trials coincide, and a trial keeps its place in every panel and every figure.
    """
    return ((np.asarray(trials) * _GOLDEN) % 1.0 - 0.5) * width


def _distributions(
    ax: Axes, rows: Sequence[dict[str, Any]], world: str, panel: _Panel, sizes: list[str]
) -> None:
    """Draw one panel: per size, a box and the trials' points for each method."""
    from analysis.plots import label_log_axis

    colours = _colours(r["method"] for r in rows)
    methods = [
        m for m in dict.fromkeys(r["method"] for r in rows) if split_method(m)[0] in panel.methods
    ]
    slot = _GROUP_WIDTH / max(len(methods), 1)
    values_shown = []
    for group, size in enumerate(sizes):
        for k, method in enumerate(methods):
            own = [
                r
                for r in rows
                if (r["world"], r["size"], r["method"]) == (world, size, method)
                and r[panel.column] is not None
            ]
            if not own:
                continue
            values = np.array([r[panel.column] for r in own], dtype=float)
            values_shown.append(values)
            x = group + (k - (len(methods) - 1) / 2) * slot
            colour = colours[method]
            ax.boxplot(
                values,
                positions=[x],
                widths=0.8 * slot,
                patch_artist=True,
                showfliers=False,  # every trial is drawn as a point anyway
                showmeans=True,
                boxprops={"facecolor": colour, "alpha": 0.3, "edgecolor": colour},
                whiskerprops={"color": colour},
                capprops={"color": colour},
                medianprops={"color": "black", "linewidth": 1.5},
                meanprops={
                    "marker": "D",
                    "markerfacecolor": "white",
                    "markeredgecolor": "black",
                    "markersize": 4,
                },
            )
            spread = x + _jitter([r["trial"] for r in own], 0.6 * slot)
            ax.scatter(spread, values, s=9, color=colour, alpha=0.8, lw=0, zorder=3).set_gid(
                f"{world}/{panel.column}/{size}/{method}"
            )
            failed = np.array([r["converged"] is False for r in own])
            if failed.any():
                ax.scatter(
                    spread[failed], values[failed], marker="x", s=22, color="black", lw=1, zorder=4
                ).set_gid(f"{world}/{panel.column}/{size}/{method}/not-converged")
    shown = np.concatenate(values_shown) if values_shown else np.array([])
    # Times and counts grow with the swarm: a log axis keeps the small sizes readable.
    if panel.reference is None and shown.size and (shown > 0).all():
        ax.set_yscale("log")
        label_log_axis(ax.yaxis)
    if panel.reference is not None:
        ax.axhline(panel.reference, color="black", linestyle="--", linewidth=1)
    ax.set_xticks(range(len(sizes)), sizes)
    ax.set_xlim(-0.5, len(sizes) - 0.5)
    ax.set_title(f"{world}: {panel.title}", fontsize=10)
    ax.set_ylabel(panel.label, fontsize=9)
    ax.tick_params(labelsize=8)
    ax.grid(alpha=0.3, axis="y", which="both")


def _failures(rows: Sequence[dict[str, Any]], cells: Sequence[tuple[str, str]]) -> str:
    """The CSV trial numbers whose simulated runs did not converge, per world and size (at
    most five each, then their count), so the crossed points can be looked up."""
    parts = []
    for world, size in cells:
        trials = sorted(
            {
                r["trial"]
                for r in rows
                if (r["world"], r["size"]) == (world, size) and r["converged"] is False
            }
        )
        if trials:
            more = f", ... ({len(trials)} in all)" if len(trials) > 5 else ""
            parts.append(f"{world} {size}: trial {', '.join(map(str, trials[:5]))}{more}")
    return "; ".join(parts)


def compare_figure(
    rows: Sequence[dict[str, Any]],
    columns: Sequence[str] = FIGURES["compare"],
    pso_settings: PSOSettings | None = None,
) -> Figure | None:
    """Each method's results over the trials of each size, one panel row per world.

    Trials are independent random worlds, so they are drawn as a distribution per
    method and size (a box and the trials' points), never as a line from one trial to
    the next (cf. paper Figs. 10-12, which join them).

    Parameters
    ----------
    rows : rows of :func:`run_compare` (the columns of ``compare.csv``).
    columns : the columns to draw, a panel each (an entry of :data:`FIGURES`).
    pso_settings : the swarm the PSO rows were run with; the title names it when it is
        not Tables 4-5's (None: Tables 4-5).

    Returns
    -------
    A figure at most ``analysis.plots.MAX_WIDTH_PX`` wide, with one row of panels per
    world (in row order) and one column per entry of ``_PANELS`` in ``columns`` that
    some row has (the scores always), the sizes on x in row order: ``ratio`` (G / G*)
    and ``excess_cost`` (every method but the optimum, which is the dashed line at 1 and
    at 0), ``decision_time_s`` and ``transmissions`` (the distributed methods; a log
    axis when every value is positive), each column as wide as the methods it shows.
    Per size and method: a box (quartiles, median in black, white diamond = mean,
    whiskers to the furthest trial within 1.5 interquartile ranges) over every trial
    with a value, converged or not (as the summary's means), and one point per trial
    (gid ``WORLD/COLUMN/SIZE/METHOD``), crossed (gid ``.../not-converged``) where the
    run did not converge; the legend names those trials by their CSV ``trial`` number.
    None when no panel has anything to show (the costs of the optimum alone).
    """
    import textwrap

    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    from analysis.plots import MAX_WIDTH_IN

    worlds = list(dict.fromkeys(r["world"] for r in rows))
    sizes = list(dict.fromkeys(r["size"] for r in rows))
    # The score panels always stand: they hold the optimum, even alone.
    panels = [
        p
        for p in _PANELS
        if p.column in columns
        and (
            p.reference is not None
            or any(
                split_method(r["method"])[0] in p.methods and r[p.column] is not None for r in rows
            )
        )
    ]
    if not panels:
        return None
    colours = _colours(r["method"] for r in rows)
    present = [
        m
        for m in colours
        if any(r["method"] == m for r in rows)
        and any(split_method(m)[0] in p.methods for p in panels)
    ]
    widths = [max(1, sum(split_method(m)[0] in p.methods for m in present)) for p in panels]
    figure = Figure(
        figsize=(min(MAX_WIDTH_IN, 2.0 + 0.55 * len(sizes) * sum(widths)), 1.9 + 2.9 * len(worlds)),
        layout="constrained",
    )
    axes = figure.subplots(
        len(worlds), len(panels), squeeze=False, gridspec_kw={"width_ratios": widths}
    )
    for row_axes, world in zip(axes, worlds, strict=True):
        for ax, panel in zip(row_axes, panels, strict=True):
            _distributions(ax, rows, world, panel, sizes)
    for ax in axes[-1]:
        ax.set_xlabel("size (UAVs x targets)", fontsize=9)
    handles = [Patch(facecolor=colours[m], alpha=0.6, label=m) for m in present]
    if any(p.reference is not None for p in panels):
        line = Line2D([], [], color="black", linestyle="--", label="optimum (G/G* 1, excess 0)")
        handles.append(line)
    handles.append(Line2D([], [], color="k", marker="D", markerfacecolor="w", ls="", label="mean"))
    cells = list(dict.fromkeys((r["world"], r["size"]) for r in rows))
    failures = _failures(rows, cells)
    if failures:
        label = textwrap.fill(f"run did not converge ({failures})", 110)
        handles.append(Line2D([], [], color="black", marker="x", linestyle="", label=label))
    figure.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=8)
    trials = sorted(
        {len({r["trial"] for r in rows if (r["world"], r["size"]) == c}) for c in cells}
    )
    count = "/".join(map(str, trials))
    swarm = ""
    if pso_settings not in (None, PSOSettings()) and any(r["method"] in SLOW for r in rows):
        swarm = (
            f"; PSO and VPSO with {pso_settings.particles} particles and "
            f"{pso_settings.iterations} iterations, not Tables 4-5's"
        )
    figure.suptitle(
        f"compare.csv: {count} trials per world and size, one point each{swarm}\n"
        "box: quartiles and median (black), whiskers: furthest trial within 1.5 IQR",
        fontsize=10,
    )
    return figure
