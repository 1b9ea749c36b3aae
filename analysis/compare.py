"""The paper's algorithm comparison (section 5.2, Figs. 10-12), with the exact optimum beside it.

For each swarm size ``NUxNT`` (the paper's 20x10, 30x10 and 50x15) and each trial
``k = 0 .. N-1`` the world is the built-in ``random:NUxNT:k``, and six methods decide
on it:

- ``dcsdm`` (the paper's exchange), ``dcsdm-vector`` (this project's full-information
  variant, see ``protocol.dcsdm``) and ``cbaa``: the distributed methods, simulated on
  the network with the default channel of :class:`~netsim.runner.RunConfig` (run seed
  ``k``; the decision only, not flown);
- ``pso`` and ``vpso``: the centralised baselines with the defaults of Tables 4 and 5
  (500 particles, 1000 iterations), each seeded with ``numpy.random.default_rng(k)``;
- ``optimum``: the exact maximum ``G*`` of the global benefit (MILP).

Choices where the paper is silent
    - PSO and VPSO of one trial get the *same* seed: they start from the same swarm and
      differ only by VPSO's damped inertia (common random numbers), so their
      difference on a trial is the effect of the damping and not of the draw.
    - Every method is scored by the same :func:`~analysis.objective.evaluate` against
      the same ``G*``. ``eq18`` (the paper's own score, Eq. 18) is kept beside ``G``.
    - "Best" counts, per trial, the methods whose ``G`` equals the highest ``G`` among
      the *non-optimal* methods run (the optimum is best by construction); ties, within
      a relative ``1e-9``, count for every tied method. "= G*" counts the trials where a
      method reached the optimum.
    - Time: for the distributed methods the decision time is *simulated* seconds (the
      last decision change) and ``wall_s`` is what the simulation cost on this machine;
      for the centralised ones ``wall_s`` is the solver's wall-clock time, the only
      time they have. Neither is comparable with the paper's MATLAB timings.

Each (size, trial, method) is one task, a pure function of its three values (except
``wall_s``), so tasks can run on any number of processes and the rows, sorted by
size, trial and method, are the same.
"""

from __future__ import annotations

import csv
import math
import re
import sys
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

import numpy as np

from analysis.objective import evaluate
from analysis.optimum import optimal_assignment
from analysis.pso import pso, vpso
from analysis.sweep import map_unordered
from netsim.engagement import compute_engagement
from netsim.errors import UserError
from netsim.runner import RunConfig, run
from scenarios.builtin import get_scenario

SIZES = ("20x10", "30x10", "50x15")
"""Section 5.2's swarm sizes, UAVs x targets."""

METHODS = ("dcsdm", "dcsdm-vector", "cbaa", "pso", "vpso", "optimum")
DISTRIBUTED = ("dcsdm", "dcsdm-vector", "cbaa")
SLOW = ("pso", "vpso")
"""The methods ``--no-pso`` skips."""

COLUMNS = (
    "size",
    "trial",
    "method",
    "G",
    "G_opt",
    "ratio",
    "eq18",
    "violations",
    "converged",
    "decision_time_s",
    "transmissions",
    "wall_s",
)
"""The per-trial table; ``converged``, ``decision_time_s``, ``transmissions``: distributed only."""

_TIE = 1e-9
_SIZE = re.compile(r"^(\d+)x(\d+)$")


def parse_sizes(text: str) -> tuple[str, ...]:
    """Parse ``--sizes`` (``20x10,30x10``) into canonical size names.

    Raises
    ------
    UserError : a size is not ``NUxNT`` with positive integers, or is repeated.
    """
    sizes = []
    for part in text.split(","):
        match = _SIZE.match(part.strip())
        if not match or min(int(match[1]), int(match[2])) < 1:
            raise UserError(f"--sizes expects NUxNT,... (e.g. 20x10,50x15), got {part!r}")
        sizes.append(f"{int(match[1])}x{int(match[2])}")
    if len(set(sizes)) != len(sizes):
        raise UserError(f"--sizes repeats a size: {text}")
    return tuple(sizes)


@dataclass(frozen=True)
class Task:
    """One method on one trial: the unit of work (and of parallelism)."""

    size: str
    trial: int
    method: str

    @property
    def scenario(self) -> str:
        """The trial's world, ``random:NUxNT:TRIAL``."""
        return f"random:{self.size}:{self.trial}"


def _ratio(g: float, g_opt: float) -> float | None:
    return g / g_opt if g_opt > 0 and math.isfinite(g) else None


def run_task(task: Task) -> dict[str, Any]:
    """Decide one trial with one method and score it.

    Parameters
    ----------
    task : size, trial number (scenario and run seed) and method.

    Returns
    -------
    One row with the :data:`COLUMNS`; ``converged``, ``decision_time_s`` (simulated s)
    and ``transmissions`` are None for the centralised methods; ``wall_s`` in s.
    """
    if task.method in DISTRIBUTED:
        start = time.perf_counter()
        config = RunConfig(scenario=task.scenario, protocol=task.method, seed=task.trial, fly=False)
        result = run(config)
        wall_s = time.perf_counter() - start
        doc = result.to_json()
        g, g_opt = doc["benefit"]["G"], doc["benefit"]["G_opt"]
        return _row(
            task,
            g=math.nan if g is None else g,
            g_opt=g_opt,
            eq18=doc["benefit"]["eq18"],
            violations=len(doc["violations"]),
            wall_s=wall_s,
            converged=doc["converged"],
            decision_time_s=doc["decision_time_s"],
            transmissions=doc["messages"]["transmissions"],
        )
    problem = compute_engagement(get_scenario(task.scenario)).problem
    optimum = optimal_assignment(problem)
    if task.method == "optimum":
        assignment, wall_s = optimum.assignment, optimum.wall_s
    elif task.method in SLOW:
        solver = pso if task.method == "pso" else vpso
        found = solver(problem, np.random.default_rng(task.trial))
        assignment, wall_s = found.assignment, found.wall_s
    else:
        raise UserError(f"unknown method {task.method!r} (choose from {', '.join(METHODS)})")
    scored = evaluate(problem, assignment, optimum.G)
    return _row(
        task,
        g=scored.G,
        g_opt=optimum.G,
        eq18=scored.eq18,
        violations=len(scored.violations),
        wall_s=wall_s,
    )


def _row(
    task: Task,
    *,
    g: float,
    g_opt: float,
    eq18: float,
    violations: int,
    wall_s: float,
    converged: bool | None = None,
    decision_time_s: float | None = None,
    transmissions: int | None = None,
) -> dict[str, Any]:
    return {
        "size": task.size,
        "trial": task.trial,
        "method": task.method,
        "G": g,
        "G_opt": g_opt,
        "ratio": _ratio(g, g_opt),
        "eq18": eq18,
        "violations": violations,
        "converged": converged,
        "decision_time_s": decision_time_s,
        "transmissions": transmissions,
        "wall_s": wall_s,
    }


def run_compare(
    sizes: Sequence[str] = SIZES,
    trials: int = 50,
    methods: Sequence[str] = METHODS,
    executor: Executor | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every method on every trial of every size.

    Parameters
    ----------
    sizes : ``NUxNT`` names (see :func:`parse_sizes`).
    trials : trials per size (seeds ``0 .. trials - 1``).
    methods : a subset of :data:`METHODS`.
    executor : where tasks go (see :func:`analysis.sweep.open_executor`); None = here.
    progress : show a progress bar on stderr.

    Returns
    -------
    One row per (size, trial, method), sorted in that order (methods in
    :data:`METHODS` order).
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise UserError(f"--trials must be an integer >= 1, got {trials!r}")
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise UserError(f"methods must be among {', '.join(METHODS)}, got {list(methods)}")
    tasks = [Task(s, k, m) for s in sizes for k in range(trials) for m in methods]
    # The slow, large tasks first, so the pool does not end waiting on one straggler.
    ordered = sorted(tasks, key=lambda t: (t.method not in SLOW, -int(t.size.split("x")[0])))
    rows = []
    runs = map_unordered(run_task, ordered, executor)
    from tqdm import tqdm  # only where used: `netsim --help` stays fast

    bar = tqdm(total=len(tasks), disable=not progress, unit="task", desc="compare", file=sys.stderr)
    with bar, closing(runs):
        for _, row in runs:
            rows.append(row)
            bar.update()
    order = {(t.size, t.trial, t.method): k for k, t in enumerate(tasks)}
    return sorted(rows, key=lambda r: order[(r["size"], r["trial"], r["method"])])


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= _TIE * max(1.0, abs(a), abs(b))


@dataclass(frozen=True)
class Summary:
    """One method on one size, over its trials.

    Attributes
    ----------
    size, method : which.
    trials : number of trials.
    mean_ratio : mean G / G* (trials with G* > 0).
    best_share : fraction of trials on which it had the best G among the non-optimal
        methods (ties count for all tied).
    optimal_share : fraction of trials on which it reached G*.
    violation_trials : trials whose decision broke a constraint.
    converged_share, mean_decision_time_s, mean_transmissions : distributed methods
        only (None otherwise); the mean decision time is over trials with one.
    mean_wall_s : mean wall-clock time per trial, s.
    """

    size: str
    method: str
    trials: int
    mean_ratio: float | None
    best_share: float
    optimal_share: float
    violation_trials: int
    converged_share: float | None
    mean_decision_time_s: float | None
    mean_transmissions: float | None
    mean_wall_s: float


def _mean(values: Sequence[float | None]) -> float | None:
    present = [v for v in values if v is not None]
    return float(np.mean(present)) if present else None


def summarise(rows: Sequence[dict[str, Any]]) -> list[Summary]:
    """Aggregate per-trial rows into one :class:`Summary` per (size, method).

    Parameters
    ----------
    rows : rows of :func:`run_compare` (all methods of a trial together).

    Returns
    -------
    Summaries in the rows' order of sizes and methods.
    """
    trials: dict[tuple[str, int], list[dict[str, Any]]] = {}
    for row in rows:
        trials.setdefault((row["size"], row["trial"]), []).append(row)
    best: dict[tuple[str, int, str], bool] = {}
    for (size, trial), members in trials.items():
        rivals = [r for r in members if r["method"] != "optimum" and math.isfinite(r["G"])]
        top = max((r["G"] for r in rivals), default=math.nan)
        for r in members:
            best[(size, trial, r["method"])] = r in rivals and _same(r["G"], top)
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["size"], row["method"]), []).append(row)
    result = []
    for (size, method), members in groups.items():
        n = len(members)
        distributed = method in DISTRIBUTED
        result.append(
            Summary(
                size=size,
                method=method,
                trials=n,
                mean_ratio=_mean([r["ratio"] for r in members]),
                best_share=sum(best[(size, r["trial"], method)] for r in members) / n,
                optimal_share=sum(_same(r["G"], r["G_opt"]) for r in members) / n,
                violation_trials=sum(r["violations"] > 0 for r in members),
                converged_share=(
                    sum(bool(r["converged"]) for r in members) / n if distributed else None
                ),
                mean_decision_time_s=_mean([r["decision_time_s"] for r in members]),
                mean_transmissions=_mean([r["transmissions"] for r in members]),
                mean_wall_s=float(np.mean([r["wall_s"] for r in members])),
            )
        )
    return result


def format_table(summaries: Sequence[Summary]) -> str:
    """The printed comparison table, one line per (size, method).

    Columns: mean G/G*, best share, share at G*, trials with violations, share
    converged, mean decision time (simulated ms), mean transmissions, mean wall time
    (ms); "-" where a column does not apply.
    """

    def cell(value: float | None, fmt: str) -> str:
        return "-" if value is None else format(value, fmt)

    header = (
        f"{'size':<7}{'method':<9}{'G/G*':>7}{'best':>7}{'=G*':>7}{'viol':>6}"
        f"{'conv':>7}{'dec_ms':>9}{'msgs':>8}{'wall_ms':>10}"
    )
    lines = [header, "-" * len(header)]
    for s in summaries:
        decision_ms = None if s.mean_decision_time_s is None else 1e3 * s.mean_decision_time_s
        lines.append(
            f"{s.size:<7}{s.method:<9}{cell(s.mean_ratio, '.4f'):>7}"
            f"{cell(s.best_share, '.0%'):>7}{cell(s.optimal_share, '.0%'):>7}"
            f"{s.violation_trials:>6}{cell(s.converged_share, '.0%'):>7}"
            f"{cell(decision_ms, '.1f'):>9}{cell(s.mean_transmissions, '.0f'):>8}"
            f"{1e3 * s.mean_wall_s:>10.1f}"
        )
    return "\n".join(lines)


_COLOUR = {
    "dcsdm": "tab:red",
    "dcsdm-vector": "tab:orange",
    "cbaa": "tab:green",
    "pso": "tab:blue",
    "vpso": "tab:purple",
}
"""One colour per method, the same in every panel; the optimum is the reference line."""


@dataclass(frozen=True)
class _Panel:
    """One per-trial column of ``compare.csv``, drawn as a distribution per method.

    Attributes
    ----------
    column : the CSV column (it leads the panel title).
    meaning : what the column is, for the title.
    label : y-axis label, with the unit.
    methods : the methods that have the column.
    """

    column: str
    meaning: str
    label: str
    methods: tuple[str, ...]


_PANELS = (
    _Panel("ratio", "G / G*", "G / G* (1 = optimum)", tuple(m for m in METHODS if m != "optimum")),
    _Panel(
        "decision_time_s", "the last decision change", "decision time (s, simulated)", DISTRIBUTED
    ),
    _Panel(
        "transmissions", "frames on the air", "transmissions (frames, relays included)", DISTRIBUTED
    ),
)
"""The panels of :func:`compare_figure`: the optimum's ratio is 1 by construction, and
only the simulated methods have a decision time and messages."""

_GROUP_WIDTH = 0.8
_GOLDEN = (math.sqrt(5) - 1) / 2


def _jitter(trials: Sequence[int], width: float) -> np.ndarray:
    """Horizontal offsets of a strip's points, spread evenly and the same in every run.

    Trial ``k`` sits at the fractional part of ``k`` times the golden ratio: no two
    trials coincide, and a trial keeps its place in every panel and every figure.
    """
    return ((np.asarray(trials) * _GOLDEN) % 1.0 - 0.5) * width


def _distributions(
    ax: Axes, rows: Sequence[dict[str, Any]], panel: _Panel, sizes: list[str]
) -> None:
    """Draw one panel: per size, a box and the trials' points for each method."""
    from analysis.plots import label_log_axis

    methods = [m for m in panel.methods if any(r["method"] == m for r in rows)]
    slot = _GROUP_WIDTH / max(len(methods), 1)
    values_shown = []
    for group, size in enumerate(sizes):
        for k, method in enumerate(methods):
            own = [
                r
                for r in rows
                if r["size"] == size and r["method"] == method and r[panel.column] is not None
            ]
            if not own:
                continue
            values = np.array([r[panel.column] for r in own], dtype=float)
            values_shown.append(values)
            x = group + (k - (len(methods) - 1) / 2) * slot
            colour = _COLOUR[method]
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
                f"{panel.column}/{size}/{method}"
            )
            failed = np.array([r["converged"] is False for r in own])
            if failed.any():
                ax.scatter(
                    spread[failed], values[failed], marker="x", s=22, color="black", lw=1, zorder=4
                ).set_gid(f"{panel.column}/{size}/{method}/not-converged")
    shown = np.concatenate(values_shown) if values_shown else np.array([])
    # Times and counts grow with the swarm: a log axis keeps the small sizes readable.
    if panel.column != "ratio" and shown.size and (shown > 0).all():
        ax.set_yscale("log")
        label_log_axis(ax.yaxis)
    if panel.column == "ratio":
        ax.axhline(1.0, color="black", linestyle="--", linewidth=1)
    ax.set_xticks(range(len(sizes)), sizes)
    ax.set_xlim(-0.5, len(sizes) - 0.5)
    ax.set_title(f"{panel.column}: {panel.meaning}, per trial", fontsize=11)
    ax.set_ylabel(panel.label, fontsize=10)
    ax.grid(alpha=0.3, axis="y", which="both")


def _failures(rows: Sequence[dict[str, Any]], sizes: Sequence[str]) -> str:
    """The CSV trial numbers whose simulated runs did not converge, per size (at most
    five each, then their count), so the crossed points can be looked up."""
    parts = []
    for size in sizes:
        trials = sorted({r["trial"] for r in rows if r["size"] == size and r["converged"] is False})
        if trials:
            more = f", ... ({len(trials)} in all)" if len(trials) > 5 else ""
            parts.append(f"{size}: trial {', '.join(map(str, trials[:5]))}{more}")
    return "; ".join(parts)


def compare_figure(rows: Sequence[dict[str, Any]]) -> Figure:
    """Each method's results over the trials of each size, as distributions.

    Trials are independent random worlds, so they are drawn as a distribution per
    method and size (a box and the trials' points), never as a line from one trial to
    the next (cf. paper Figs. 10-12, which join them).

    Parameters
    ----------
    rows : rows of :func:`run_compare` (the columns of ``compare.csv``).

    Returns
    -------
    A figure with one panel per column of ``_PANELS`` that some row has (the ratio
    always), stacked, the sizes on x in row order: ``ratio`` (G / G*, every method
    but the optimum, which is the dashed line at 1), then ``decision_time_s`` and
    ``transmissions`` (the distributed methods; a log axis when every value is
    positive). Per size and method: a box (quartiles, median in black, white diamond
    = mean, whiskers to the furthest trial within 1.5 interquartile ranges) over
    every trial with a value, converged or not (as the summary table's means), and
    one point per trial (gid ``COLUMN/SIZE/METHOD``), crossed (gid
    ``.../not-converged``) where the run did not converge; the legend names those
    trials by their CSV ``trial`` number.
    """
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    sizes = list(dict.fromkeys(r["size"] for r in rows))
    # The ratio panel always stands: it holds the optimum, even alone.
    panels = [
        p
        for p in _PANELS
        if p.column == "ratio"
        or any(r["method"] in p.methods and r[p.column] is not None for r in rows)
    ]
    figure = Figure(
        figsize=(max(7.0, 1.0 + 2.6 * len(sizes)), 1.5 + 3.2 * len(panels)), layout="constrained"
    )
    axes = figure.subplots(len(panels), 1, squeeze=False, sharex=True)[:, 0]
    for ax, panel in zip(axes, panels, strict=True):
        _distributions(ax, rows, panel, sizes)
    axes[-1].set_xlabel("size (UAVs x targets)", fontsize=10)
    present = [m for m in _COLOUR if any(r["method"] == m for r in rows)]
    handles = [Patch(facecolor=_COLOUR[m], alpha=0.6, label=m) for m in present] + [
        Line2D([], [], color="black", linestyle="--", label="optimum G* (ratio 1)"),
        Line2D([], [], color="k", marker="D", markerfacecolor="w", ls="", label="mean"),
    ]
    failures = _failures(rows, sizes)
    if failures:
        label = f"run did not converge ({failures})"
        handles.append(Line2D([], [], color="black", marker="x", linestyle="", label=label))
    figure.legend(handles=handles, loc="outside lower center", ncols=4, fontsize=9)
    trials = sorted({len({r["trial"] for r in rows if r["size"] == s}) for s in sizes})
    count = "/".join(map(str, trials))
    figure.suptitle(
        f"compare.csv: {count} random trials per size, one point each\n"
        "box: quartiles and median (black), whiskers: furthest trial within 1.5 IQR",
        fontsize=12,
    )
    return figure


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the per-trial rows as CSV (:data:`COLUMNS`; empty cell = not applicable)."""
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if row[k] is None else row[k] for k in COLUMNS})
