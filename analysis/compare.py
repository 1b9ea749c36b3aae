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


_STYLE = {
    "dcsdm": {"color": "tab:red", "marker": "o"},
    "dcsdm-vector": {"color": "tab:orange", "marker": "D"},
    "cbaa": {"color": "tab:green", "marker": "s"},
    "pso": {"color": "tab:blue", "marker": "^"},
    "vpso": {"color": "tab:purple", "marker": "v"},
    "optimum": {"color": "black", "linestyle": "--", "marker": ""},
}


def compare_figure(rows: Sequence[dict[str, Any]]) -> Figure:
    """Figs. 10-12 in one figure: per size, each method's result on every trial.

    Parameters
    ----------
    rows : rows of :func:`run_compare`.

    Returns
    -------
    A figure with one column per size (in row order). Top row: the global benefit G
    per trial, as in the paper; bottom row: G / G* per trial, where the methods'
    differences are visible (they are small beside the spread between trials). In
    every panel, line ``k`` is method ``k`` (in :data:`METHODS` order among those
    present).
    """
    sizes = list(dict.fromkeys(r["size"] for r in rows))
    methods = [m for m in METHODS if any(r["method"] == m for r in rows)]
    from matplotlib.figure import Figure

    figure = Figure(figsize=(5.2 * len(sizes), 7.5), layout="constrained")
    grid = figure.subplots(2, len(sizes), squeeze=False, sharex="col")
    for column, size in enumerate(sizes):
        top, bottom = grid[0, column], grid[1, column]
        n_u, n_t = size.split("x")
        for method in methods:
            own = [r for r in rows if r["size"] == size and r["method"] == method]
            own.sort(key=lambda r: r["trial"])
            trial = [r["trial"] + 1 for r in own]
            style = {"markersize": 3.5, "linewidth": 1.0, **_STYLE[method]}
            label = "optimum G*" if method == "optimum" else method.upper()
            top.plot(trial, [r["G"] for r in own], label=label, **style)
            ratio = [math.nan if r["ratio"] is None else r["ratio"] for r in own]
            bottom.plot(trial, ratio, label=label, **style)
        top.set_title(f"{n_u} UAVs strike {n_t} targets")
        top.set_ylabel("global benefit G (value units)")
        bottom.set_ylabel("G / G* (1 = optimum)")
        bottom.set_xlabel("trial (random layout)")
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
    grid[0, 0].legend(fontsize=8)
    figure.suptitle("Decision results per random trial (cf. paper Figs. 10-12)")
    return figure


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the per-trial rows as CSV (:data:`COLUMNS`; empty cell = not applicable)."""
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if row[k] is None else row[k] for k in COLUMNS})
