"""The paper's algorithm comparison (section 5.2, Figs. 10-12), on worlds that discriminate.

For each world family, each swarm size ``NUxNT`` (the paper's 20x10, 30x10 and 50x15)
and each trial ``k = 0 .. N-1`` the world is the built-in ``WORLD:NUxNT:k`` (see
:mod:`scenarios.builtin`):

- ``random``: section 5.2's trials (Table 1's two target types, sum N_j < N_u, 95-98 %
  of the pairs feasible on average over seeds 0-49). Nearly every target is struck by
  every method there, so G / G* is mostly the constant sum of values and methods
  differ mainly in path cost;
- ``scarce``: the same layout with sum N_j = 1.5 N_u and drawn targets of unequal
  V_j / N_j, so Eq. 7 binds and the choice of targets matters. The exact optimum G*
  maximises G without Eq. 7 (see :mod:`analysis.optimum`), and on most scarce trials
  its decision breaks Eq. 7 (its ``violations`` column says on how many): G* is then
  a bound that a method obeying the paper's priority rule cannot reach, and the
  shortfall of such a method measures the price of that rule as well as its own;
- ``constrained``: targets among and behind the UAVs, so the attack constraints
  (Eq. 16-17) rule out a sizeable share of the pairs (measured per trial and reported).

On each world eight methods decide:

- ``dcsdm`` (the paper's exchange), ``dcsdm-vector`` (this project's full-information
  variant, see ``protocol.dcsdm``) and ``cbaa``: the distributed methods, simulated on
  the network with the default channel of :class:`~netsim.runner.RunConfig` (run seed
  ``k``; the decision only, not flown) in the world of t = 0 (static links, gains of the
  starting positions: every method solves the same problem; what flying on while the
  swarm talks costs is ``analysis.mobility``'s study);
- ``pso`` and ``vpso``: the paper's baselines as it describes them, Tables 4 and 5
  (500 particles, 1000 iterations), constraints handled by a penalty in the fitness and
  nothing else (:mod:`analysis.pso`, ``repair=False``): their decisions may break
  constraints;
- ``pso-repaired`` and ``vpso-repaired``: the same swarms with this project's
  problem-specific repair (``repair=True``): every decision valid, a stronger baseline
  than the paper's;
- ``optimum``: the exact maximum ``G*`` of the global benefit (MILP).

A distributed DCSDM method can also run under another reading of the paper's open
points (``protocol.dcsdm.Reading``, docs/readings.md): ``dcsdm:single-pass``,
``dcsdm:invite-eligible+resign``, ``dcsdm-vector:no-tiers`` (:func:`parse_methods`).
Such a method is one more rival, so the paired tests set today's reading against it:
they say whether a reading changes G or Eq. 18 significantly.

Scores (every method, the same arithmetic)
    ``G`` (the global benefit), ``ratio`` = G / G*, ``eq18`` (the paper's own score,
    Eq. 18), ``excess_cost`` = (G* - G) / (c sum L*), the shortfall in units of the
    optimum's path cost ``c sum L*`` (on ``random`` every method strikes every target
    and this is the extra path cost in per cent of the optimum's), ``struck_share``
    (targets struck / N_t), ``violations`` (the number of broken constraints listed by
    :func:`~analysis.objective.violations`, Eq. 7 included), and for the distributed
    methods ``converged``, ``decision_time_s`` (simulated), ``transmissions`` and
    ``bytes``. Every row also carries the world's ``infeasible_share`` (pairs with
    A_ij = 0) and ``demand_ratio`` (sum N_j / N_u).

Choices where the paper is silent
    - A decision that puts a UAV on a target it cannot strike (only the penalised PSO
      ever does) has no G in :mod:`analysis.objective` (NaN). Here that UAV is scored as
      not striking: its target is one UAV short and its path costs nothing. So every
      trial has a number, and the breach still counts among the violations.
    - Eq. 18 credits every member of a target with its gain, so on a decision that
      over-fills a target (only the penalised PSOs and a partitioned swarm make them)
      it can exceed G, even G*; on a valid decision it equals G. The Eq. 18 tests are
      therefore the paper's score, kept to show what it rewards, and the G tests are
      the ones to read.
    - "Best" and "= G*" count only decisions that break no constraint (``violations``
      = 0): a broken decision scored as flown can reach G* without being a decision
      a swarm could carry out. The optimum is the reference, not a rival: it has no
      "best" share and is at G* by definition.
    - All four PSO variants of one trial get the *same* seed ``k``: they start from the
      same swarm (common random numbers), so their differences on a trial are the
      effect of damping and repair and not of the draw.
    - Summaries: the mean over trials with a two-sided 95 % Student-t interval,
      ``mean +- t(0.975, n - 1) s / sqrt(n)`` (``s`` the sample standard deviation),
      on the trials that have the metric.
    - Paired tests: per (world, size) and rival, the per-trial differences
      ``d_k = G_dcsdm - G_rival`` (and the same for Eq. 18) go to the Wilcoxon
      signed-rank test (``scipy.stats.wilcoxon``, two-sided). Differences within a
      relative ``1e-9`` are ties and are dropped first (``zero_method="wilcox"``); with
      no difference left the test says nothing (p = 1). The direction is that of the
      signed-rank sums (DCSDM ahead when ``W+ > W-``). p-values are Holm-adjusted over
      every test of the study, and a verdict ("DCSDM better"/"DCSDM worse") is only
      given when the adjusted p is below 0.05.
    - "Best" counts, per trial, the methods whose valid decision's ``G`` equals the
      highest ``G`` among the valid decisions of the *non-optimal* methods run (ties,
      within a relative ``1e-9``, count for every tied method). "= G*" counts the
      trials where a method's valid decision reached the optimum.
    - Time: for the distributed methods the decision time is *simulated* seconds (the
      last decision change) and ``wall_s`` is what the simulation cost on this machine;
      for the centralised ones ``wall_s`` is the solver's wall-clock time, the only
      time they have. Neither is comparable with the paper's MATLAB timings.

Each (world, size, trial, method) is one task, a pure function of its values (except
``wall_s``), so tasks can run on any number of processes and the rows, sorted by world,
size, trial and method, are the same.
"""

from __future__ import annotations

import csv
import math
import re
import time
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import Executor
from contextlib import closing
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

import numpy as np

from analysis.objective import eq18_value, global_benefit, violations
from analysis.optimum import Optimum, optimal_assignment
from analysis.pso import pso, vpso
from analysis.sweep import MAX_RUNS, journaled, read_journal
from netsim.errors import UserError
from netsim.flight.engagement import compute_engagement
from netsim.runner import RunConfig, run
from netsim.runner.checks import dcsdm_rules
from protocol.dcsdm import DEFAULT_READING
from protocol.problem import AllocationProblem, Assignment
from scenarios.builtin import get_scenario

WORLDS = ("random", "scarce", "constrained")
"""The world families (built-in scenario names), in table order."""

SIZES = ("20x10", "30x10", "50x15")
"""Section 5.2's swarm sizes, UAVs x targets."""

METHODS = (
    "dcsdm",
    "dcsdm-vector",
    "cbaa",
    "pso",
    "vpso",
    "pso-repaired",
    "vpso-repaired",
    "optimum",
)
DISTRIBUTED = ("dcsdm", "dcsdm-vector", "cbaa")
SLOW = ("pso", "vpso", "pso-repaired", "vpso-repaired")
"""The methods ``--no-pso`` skips."""

REFERENCE = "dcsdm"
"""The method the paired tests set against every other (the paper's claim is about it)."""

COLUMNS = (
    "world",
    "size",
    "trial",
    "infeasible_share",
    "demand_ratio",
    "method",
    "G",
    "G_opt",
    "ratio",
    "eq18",
    "excess_cost",
    "struck_share",
    "violations",
    "converged",
    "decision_time_s",
    "transmissions",
    "bytes",
    "wall_s",
)
"""The per-trial table; ``converged``, ``decision_time_s``, ``transmissions``, ``bytes``:
distributed only."""

METRICS = (
    "G",
    "ratio",
    "eq18",
    "excess_cost",
    "struck_share",
    "violations",
    "decision_time_s",
    "transmissions",
    "bytes",
    "wall_s",
)
"""The per-trial columns summarised as mean and 95 % interval."""

READABLE = ("dcsdm", "dcsdm-vector")
"""The methods that take a reading (``METHOD:READING``)."""

TESTED = ("G", "eq18")
"""The scores the paired tests compare."""

ALPHA = 0.05
"""Significance level of the verdicts (on Holm-adjusted p-values)."""

_TIE = 1e-9
_SIZE = re.compile(r"^(\d+)x(\d+)$")


@dataclass(frozen=True)
class PSOSettings:
    """Swarm size and iterations of the four PSO variants (defaults: Tables 4-5).

    Attributes
    ----------
    particles : swarm size (Table 4: 500).
    iterations : velocity/position updates (Table 4: 1000).
    """

    particles: int = 500
    iterations: int = 1000


FAST_PSO = PSOSettings(particles=40, iterations=60)
"""``--fast``: a small swarm for smoke tests, not the paper's parameters."""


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


def split_method(method: str) -> tuple[str, str]:
    """``(base, reading)`` of a method name: ``dcsdm:single-pass`` -> ``("dcsdm",
    "single-pass")``; a method without a reading has the default one."""
    base, _, reading = method.partition(":")
    return base, reading or DEFAULT_READING


def check_method(method: str) -> str:
    """The canonical name of ``method``: one of :data:`METHODS`, or a method of
    :data:`READABLE` with a reading (``dcsdm:resign+single-pass`` -> its
    ``Reading.name`` order, ``dcsdm:default`` -> ``dcsdm``).

    Raises
    ------
    UserError : an unknown method, a reading on a method that takes none, or a reading
        the method cannot have.
    """
    base, reading = split_method(method.strip())
    if base not in METHODS:
        raise UserError(f"--methods: unknown method {base!r} (choose from {', '.join(METHODS)})")
    if ":" not in method:
        return base
    if base not in READABLE:
        raise UserError(f"--methods {method}: only {', '.join(READABLE)} take a reading")
    name = dcsdm_rules(base, reading, f"--methods {base}:").reading.name
    return base if name == DEFAULT_READING else f"{base}:{name}"


def parse_methods(text: str) -> tuple[str, ...]:
    """Parse ``--methods`` (``dcsdm,dcsdm:single-pass,optimum``) into canonical names.

    Raises
    ------
    UserError : a method :func:`check_method` refuses, or one given twice.
    """
    methods = tuple(check_method(part) for part in text.split(","))
    if len(set(methods)) != len(methods):
        raise UserError(f"--methods repeats a method: {text}")
    return methods


def parse_worlds(text: str) -> tuple[str, ...]:
    """Parse ``--worlds`` (``random,scarce``) into world family names, in the given order.

    Raises
    ------
    UserError : a name is not one of :data:`WORLDS`, or is repeated.
    """
    worlds = tuple(part.strip() for part in text.split(","))
    for world in worlds:
        if world not in WORLDS:
            raise UserError(f"--worlds expects names among {', '.join(WORLDS)}, got {world!r}")
    if len(set(worlds)) != len(worlds):
        raise UserError(f"--worlds repeats a world: {text}")
    return worlds


@dataclass(frozen=True)
class Task:
    """One method on one trial of one world: the unit of work (and of parallelism).

    Attributes
    ----------
    world : a family of :data:`WORLDS`.
    size : ``NUxNT``.
    trial : the scenario's seed, the run seed of the distributed methods and the seed
        of the PSO variants.
    method : one of :data:`METHODS`, or ``METHOD:READING`` (:func:`check_method`).
    pso : swarm settings of the PSO variants.
    """

    world: str
    size: str
    trial: int
    method: str
    pso: PSOSettings = field(default_factory=PSOSettings)

    @property
    def scenario(self) -> str:
        """The trial's world, ``WORLD:NUxNT:TRIAL``."""
        return f"{self.world}:{self.size}:{self.trial}"


@dataclass(frozen=True)
class Score:
    """What one decision is worth, by every score of the comparison (module docstring).

    Attributes
    ----------
    G : global benefit, a UAV on a target it cannot strike counted as not striking.
    eq18 : the paper's Eq. 18 value.
    excess_cost : (G* - G) / (c sum L*); None when the optimum flies no path.
    struck_share : targets struck (by feasible members) / N_t.
    violations : number of broken constraints, Eq. 7 included.
    """

    G: float
    eq18: float
    excess_cost: float | None
    struck_share: float
    violations: int


PAPER_TABLE_3: Mapping[int, tuple[int, ...]] = MappingProxyType(
    {1: (5, 7, 14), 2: (1, 15), 3: (18,), 4: (9, 20), 5: (2, 8)}
)
"""The paper's Table 3 (section 5.1): target number -> the numbers of the UAVs on it."""


def paper_table3(problem: AllocationProblem) -> Assignment:
    """The paper's Table 3 decision as an assignment of ``problem``.

    Parameters
    ----------
    problem : the ``paper`` scenario's problem (its UAV and target ids are the paper's
        numbers; the start layout is ours, Fig. 8 not being in the text, so the same
        numbers stand for other positions: docs/model.md).

    Returns
    -------
    UAV k's target index, or None for the ten UAVs Table 3 leaves in reserve.

    Raises
    ------
    ValueError : ``problem`` lacks one of Table 3's UAV or target numbers.
    """
    uav_index = {u: k for k, u in enumerate(problem.uav_ids)}
    target_index = {t: j for j, t in enumerate(problem.target_ids)}
    assignment: list[int | None] = [None] * problem.n_uavs
    for target, uavs in PAPER_TABLE_3.items():
        for uav in uavs:
            if uav not in uav_index or target not in target_index:
                raise ValueError(f"Table 3's UAV {uav} on T{target} is not in this problem")
            assignment[uav_index[uav]] = target_index[target]
    return tuple(assignment)


def _strikable(problem: AllocationProblem, assignment: Assignment) -> Assignment:
    """The assignment with every UAV on a target it cannot strike sent to reserve."""
    return tuple(
        j if j is not None and problem.feasible[i, j] else None for i, j in enumerate(assignment)
    )


def score(problem: AllocationProblem, assignment: Assignment, optimum: Optimum) -> Score:
    """Score one decision against the exact optimum of the same problem.

    Parameters
    ----------
    problem : the allocation problem.
    assignment : the decision (target index or ``None`` per UAV), valid or not.
    optimum : :func:`~analysis.optimum.optimal_assignment` of ``problem``.

    Returns
    -------
    The :class:`Score`; its violations are those of ``assignment`` as decided.
    """
    flown = _strikable(problem, assignment)
    g = global_benefit(problem, flown)
    chosen = [(i, j) for i, j in enumerate(optimum.assignment) if j is not None]
    path_cost = problem.cost_per_m * sum(float(problem.path_length_m[i, j]) for i, j in chosen)
    counts = np.bincount([j for j in flown if j is not None], minlength=problem.n_targets)
    return Score(
        G=g,
        eq18=eq18_value(problem, assignment),
        excess_cost=(optimum.G - g) / path_cost if path_cost > 0 else None,
        struck_share=float(np.mean(counts >= problem.required)),
        violations=len(violations(problem, assignment)),
    )


def _solve(task: Task, problem: AllocationProblem, optimum: Optimum) -> tuple[Assignment, float]:
    """A centralised method's decision and its wall time in s."""
    if task.method == "optimum":
        return optimum.assignment, optimum.wall_s
    if task.method not in SLOW:
        raise UserError(f"unknown method {task.method!r} (choose from {', '.join(METHODS)})")
    solver = vpso if task.method.startswith("vpso") else pso
    found = solver(
        problem,
        np.random.default_rng(task.trial),
        particles=task.pso.particles,
        iterations=task.pso.iterations,
        repair=task.method.endswith("-repaired"),
    )
    return found.assignment, found.wall_s


def run_task(task: Task) -> dict[str, Any]:
    """Decide one trial with one method and score it.

    Parameters
    ----------
    task : world, size, trial number (scenario, run and PSO seed) and method.

    Returns
    -------
    One row with the :data:`COLUMNS`; ``converged``, ``decision_time_s`` (simulated s),
    ``transmissions`` and ``bytes`` are None for the centralised methods; ``wall_s`` in s.
    """
    network: dict[str, Any] = dict.fromkeys(
        ("converged", "decision_time_s", "transmissions", "bytes")
    )
    base, reading = split_method(task.method)
    if base in DISTRIBUTED:
        start = time.perf_counter()
        config = RunConfig(
            scenario=task.scenario,
            protocol=base,
            dcsdm_reading=reading,
            seed=task.trial,
            fly=False,
            # Every method decides on the t = 0 problem (mobility is a study of its own).
            static_topology=True,
            stale_information=True,
        )
        result = run(config)
        wall_s = time.perf_counter() - start
        problem, optimum, assignment = result.problem, result.optimum, result.assignment
        doc = result.to_json()
        network = {
            "converged": doc["converged"],
            "decision_time_s": doc["decision_time_s"],
            "transmissions": doc["messages"]["transmissions"],
            "bytes": doc["messages"]["bytes"],
        }
    else:
        problem = compute_engagement(get_scenario(task.scenario)).problem
        optimum = optimal_assignment(problem)
        assignment, wall_s = _solve(task, problem, optimum)
    scored = score(problem, assignment, optimum)
    return {
        "world": task.world,
        "size": task.size,
        "trial": task.trial,
        "infeasible_share": float(1.0 - problem.feasible.mean()),
        "demand_ratio": int(problem.required.sum()) / problem.n_uavs,
        "method": task.method,
        "G": scored.G,
        "G_opt": optimum.G,
        "ratio": scored.G / optimum.G if optimum.G > 0 else None,
        "eq18": scored.eq18,
        "excess_cost": scored.excess_cost,
        "struck_share": scored.struck_share,
        "violations": scored.violations,
        **network,
        "wall_s": wall_s,
    }


def task_key(row: Mapping[str, Any]) -> str:
    """A task's identity in the journal: ``WORLD:NUxNT:TRIAL:METHOD``."""
    return f"{row['world']}:{row['size']}:{row['trial']}:{row['method']}"


def _row_key(row: dict[str, Any]) -> str:
    """:func:`task_key` of a journal row that has every column (KeyError if not)."""
    missing = [c for c in COLUMNS if c not in row]
    if missing:
        raise KeyError(missing[0])
    return task_key(row)


def stored_rows(journal: Path) -> dict[str, dict[str, Any]]:
    """The rows a study's journal holds, by :func:`task_key` (see
    :func:`analysis.sweep.read_journal`; a torn last line is cut off).

    Raises
    ------
    UserError : a line other than the last is not a complete comparison row.
    """
    return read_journal(journal, _row_key, "comparison row")


def plan(
    sizes: Sequence[str],
    trials: int,
    methods: Sequence[str],
    worlds: Sequence[str],
    pso_settings: PSOSettings,
) -> list[Task]:
    """The tasks of a study, in table order (parameters as for :func:`run_compare`).

    Raises
    ------
    UserError : ``trials < 1``, more than :data:`analysis.sweep.MAX_RUNS` tasks, or a
        method or world that does not exist.
    """
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise UserError(f"--trials must be an integer >= 1, got {trials!r}")
    tasks = len(worlds) * len(sizes) * trials * len(methods)
    if tasks > MAX_RUNS:
        raise UserError(
            f"--trials {trials} makes {tasks} tasks (worlds x sizes x trials x methods); "
            f"a comparison holds at most {MAX_RUNS}"
        )
    if not methods:
        raise UserError(f"methods must be among {', '.join(METHODS)}, got {list(methods)}")
    for method in methods:
        if check_method(method) != method:
            raise UserError(f"method {method!r} is not a canonical name ({check_method(method)})")
    if not worlds or any(w not in WORLDS for w in worlds):
        raise UserError(f"worlds must be among {', '.join(WORLDS)}, got {list(worlds)}")
    # METHODS order; a method's readings right after it, in the order given.
    ordered_methods = sorted(methods, key=lambda m: (METHODS.index(split_method(m)[0]), ":" in m))
    return [
        Task(w, s, k, m, pso_settings)
        for w in worlds
        for s in sizes
        for k in range(trials)
        for m in ordered_methods
    ]


def run_compare(
    sizes: Sequence[str] = SIZES,
    trials: int = 50,
    methods: Sequence[str] = METHODS,
    executor: Executor | None = None,
    progress: bool = True,
    *,
    worlds: Sequence[str] = WORLDS,
    pso_settings: PSOSettings = PSOSettings(),
    journal: Path | None = None,
) -> list[dict[str, Any]]:
    """Run every method on every trial of every size of every world.

    Parameters
    ----------
    sizes : ``NUxNT`` names (see :func:`parse_sizes`).
    trials : trials per world and size (seeds ``0 .. trials - 1``).
    methods : a subset of :data:`METHODS`, and readings of :data:`READABLE` ones.
    executor : where tasks go (see :func:`analysis.sweep.open_executor`); None = here.
    progress : show a progress bar on stderr.
    worlds : a subset of :data:`WORLDS`.
    pso_settings : swarm size and iterations of the PSO variants.
    journal : a JSON-lines file (see :func:`stored_rows`): the tasks it already holds
        are not run again (rows of other tasks in it are left out), and every new row
        is appended and synced as its task ends, so an interrupted study loses
        nothing. The caller makes sure that the rows in it are of the same settings.
        None = keep nothing.

    Returns
    -------
    One row per (world, size, trial, method), sorted in that order (worlds and sizes
    as given, methods in :data:`METHODS` order, each one's readings after it).
    """
    tasks = plan(sizes, trials, methods, worlds, pso_settings)
    order = {task_key(asdict(t)): k for k, t in enumerate(tasks)}
    stored = stored_rows(journal) if journal else {}
    rows = [row for key, row in stored.items() if key in order]
    todo = [t for t in tasks if task_key(asdict(t)) not in stored]
    # The slow, large tasks first, so the pool does not end waiting on one straggler.
    todo.sort(key=lambda t: (t.method not in SLOW, -int(t.size.split("x")[0])))
    runs = journaled(
        run_task,
        todo,
        executor,
        Path(journal) if journal else None,
        total=len(tasks),
        desc="compare",
        unit="task",
        progress=progress,
    )
    with closing(runs):
        rows += [row for _, row in runs]
    return sorted(rows, key=lambda r: order[task_key(r)])


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= _TIE * max(1.0, abs(a), abs(b))


@dataclass(frozen=True)
class Interval:
    """Mean of one metric over trials, with its two-sided 95 % Student-t interval.

    Attributes
    ----------
    n : trials with a value.
    mean : their mean (None when ``n = 0``).
    low, high : ``mean -+ t(0.975, n - 1) s / sqrt(n)``; None when ``n < 2``.
    """

    n: int
    mean: float | None
    low: float | None
    high: float | None

    @property
    def half_width(self) -> float | None:
        """``(high - low) / 2``, the "+-" of the tables; None without an interval."""
        return None if self.low is None or self.high is None else (self.high - self.low) / 2


def mean_interval(values: Sequence[float | None], confidence: float = 0.95) -> Interval:
    """Mean and Student-t confidence interval of the values that are present.

    Parameters
    ----------
    values : one value per trial; None and NaN entries are left out.
    confidence : two-sided coverage of the interval.

    Returns
    -------
    The :class:`Interval` (a zero-width one when every value is the same).
    """
    present = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = len(present)
    if n == 0:
        return Interval(0, None, None, None)
    mean = float(present.mean())
    if n < 2:
        return Interval(1, mean, None, None)
    from scipy.stats import t  # only where used: `netsim --help` stays fast

    half = float(t.ppf((1 + confidence) / 2, n - 1)) * float(present.std(ddof=1)) / math.sqrt(n)
    return Interval(n, mean, mean - half, mean + half)


@dataclass(frozen=True)
class Summary:
    """One method on one size of one world, over its trials.

    Attributes
    ----------
    world, size, method : which.
    trials : number of trials.
    metrics : mean and 95 % interval of every :data:`METRICS` column (intervals with
        ``n = 0`` where the method has no such column).
    best_share : fraction of trials on which its decision was valid and had the best G
        among the valid decisions of the non-optimal methods (ties count for all tied);
        None for the optimum, the reference.
    optimal_share : fraction of trials on which its decision was valid and reached G*
        (1 for the optimum).
    violation_trials : trials whose decision broke a constraint.
    converged_share : distributed methods only (None otherwise).
    """

    world: str
    size: str
    method: str
    trials: int
    metrics: Mapping[str, Interval]
    best_share: float | None
    optimal_share: float
    violation_trials: int
    converged_share: float | None


def _trials(rows: Sequence[dict[str, Any]]) -> dict[tuple[str, str, int], list[dict[str, Any]]]:
    """The rows grouped by trial: (world, size, trial) -> that trial's rows."""
    grouped: dict[tuple[str, str, int], list[dict[str, Any]]] = {}
    for row in rows:
        grouped.setdefault((row["world"], row["size"], row["trial"]), []).append(row)
    return grouped


def summarise(rows: Sequence[dict[str, Any]]) -> list[Summary]:
    """Aggregate per-trial rows into one :class:`Summary` per (world, size, method).

    Parameters
    ----------
    rows : rows of :func:`run_compare` (all methods of a trial together).

    Returns
    -------
    Summaries in the rows' order of worlds, sizes and methods.
    """
    best: dict[tuple[str, str, int, str], bool] = {}
    for (world, size, trial), members in _trials(rows).items():
        rivals = [r for r in members if r["method"] != "optimum" and r["violations"] == 0]
        top = max((r["G"] for r in rivals), default=math.nan)
        for r in members:
            best[(world, size, trial, r["method"])] = r in rivals and _same(r["G"], top)
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        groups.setdefault((row["world"], row["size"], row["method"]), []).append(row)
    result = []
    for (world, size, method), members in groups.items():
        n = len(members)
        result.append(
            Summary(
                world=world,
                size=size,
                method=method,
                trials=n,
                metrics=MappingProxyType(
                    {m: mean_interval([r[m] for r in members]) for m in METRICS}
                ),
                best_share=(
                    None
                    if method == "optimum"
                    else sum(best[(world, size, r["trial"], method)] for r in members) / n
                ),
                optimal_share=(
                    1.0
                    if method == "optimum"
                    else sum(r["violations"] == 0 and _same(r["G"], r["G_opt"]) for r in members)
                    / n
                ),
                violation_trials=sum(r["violations"] > 0 for r in members),
                converged_share=(
                    sum(bool(r["converged"]) for r in members) / n
                    if split_method(method)[0] in DISTRIBUTED
                    else None
                ),
            )
        )
    return result


@dataclass(frozen=True)
class PairedTest:
    """The Wilcoxon signed-rank test of :data:`REFERENCE` against one rival on one score.

    Attributes
    ----------
    world, size : which trials.
    metric : the score compared (``G`` or ``eq18``).
    rival : the other method.
    n : trials both methods have.
    wins, losses, ties : trials where DCSDM scored higher, lower, the same (relative 1e-9).
    median_difference : median over trials of ``DCSDM - rival``.
    statistic : scipy's W (the smaller signed-rank sum); None when every trial is a tie.
    p_value : two-sided p (1 when every trial is a tie).
    p_holm : Holm-adjusted over every test of the same call of :func:`paired_tests`.
    verdict : "DCSDM better" or "DCSDM worse" when ``p_holm < ALPHA`` (direction: the
        larger signed-rank sum), else "no difference shown".
    """

    world: str
    size: str
    metric: str
    rival: str
    n: int
    wins: int
    losses: int
    ties: int
    median_difference: float | None
    statistic: float | None
    p_value: float
    p_holm: float
    verdict: str


def _signed_rank(differences: np.ndarray) -> tuple[float | None, float, int]:
    """(W, p, sign of W+ - W-) of the Wilcoxon test on the nonzero differences."""
    nonzero = differences[differences != 0]
    if nonzero.size == 0:
        return None, 1.0, 0
    from scipy.stats import rankdata, wilcoxon

    ranks = rankdata(np.abs(nonzero))
    lead = float(ranks[nonzero > 0].sum() - ranks[nonzero < 0].sum())
    result = wilcoxon(nonzero)
    return float(result.statistic), float(result.pvalue), int(np.sign(lead))


def holm(p_values: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the order given.

    Parameters
    ----------
    p_values : the raw p-values of a family of tests.

    Returns
    -------
    ``max_{k <= rank} min(1, (m - k) p_(k))`` for each test (``p_(k)`` sorted ascending).
    """
    m = len(p_values)
    order = np.argsort(p_values, kind="stable")
    adjusted = np.empty(m)
    running = 0.0
    for k, index in enumerate(order):
        running = max(running, min(1.0, (m - k) * p_values[index]))
        adjusted[index] = running
    return adjusted.tolist()


def paired_tests(
    rows: Sequence[dict[str, Any]], metrics: Sequence[str] = TESTED
) -> list[PairedTest]:
    """Wilcoxon signed-rank tests of DCSDM against every other method, per world and size.

    Parameters
    ----------
    rows : rows of :func:`run_compare`; trials without a :data:`REFERENCE` row are skipped.
    metrics : the per-trial scores to compare.

    Returns
    -------
    One :class:`PairedTest` per (world, size, metric, rival), in the rows' order of
    worlds, sizes and methods; p-values Holm-adjusted over all of them.
    """
    by_trial = {key: {r["method"]: r for r in members} for key, members in _trials(rows).items()}
    cells = list(dict.fromkeys((w, s) for w, s, _ in by_trial))
    methods = list(dict.fromkeys(r["method"] for r in rows if r["method"] != REFERENCE))
    raw = []
    for world, size in cells:
        trials = [t for (w, s, _), t in by_trial.items() if (w, s) == (world, size)]
        for metric in metrics:
            for rival in methods:
                pairs = [
                    (t[REFERENCE][metric], t[rival][metric])
                    for t in trials
                    if REFERENCE in t and rival in t
                ]
                pairs = [(a, b) for a, b in pairs if math.isfinite(a) and math.isfinite(b)]
                if not pairs:
                    continue
                d = np.array([0.0 if _same(a, b) else a - b for a, b in pairs])
                statistic, p, lead = _signed_rank(d)
                raw.append((world, size, metric, rival, d, statistic, p, lead))
    adjusted = holm([entry[6] for entry in raw])
    tests = []
    for (world, size, metric, rival, d, statistic, p, lead), p_holm in zip(
        raw, adjusted, strict=True
    ):
        verdict = "no difference shown"
        if p_holm < ALPHA and lead != 0:
            verdict = "DCSDM better" if lead > 0 else "DCSDM worse"
        tests.append(
            PairedTest(
                world=world,
                size=size,
                metric=metric,
                rival=rival,
                n=len(d),
                wins=int((d > 0).sum()),
                losses=int((d < 0).sum()),
                ties=int((d == 0).sum()),
                median_difference=float(np.median(d)),
                statistic=statistic,
                p_value=p,
                p_holm=p_holm,
                verdict=verdict,
            )
        )
    return tests


def _cell(interval: Interval, fmt: str, scale: float = 1.0, spread: bool = True) -> str:
    """``mean+-half`` (or the mean alone) of an interval, scaled; "-" when it does not apply."""
    if interval.mean is None:
        return "-"
    text = format(scale * interval.mean, fmt)
    half = interval.half_width
    return text if half is None or not spread else f"{text}+-{format(scale * half, fmt)}"


def _name_width(names: Iterable[str]) -> int:
    """The width of a method column: 14, or one more than the longest name (a reading)."""
    return max(14, *(len(n) + 1 for n in names))


def format_table(summaries: Sequence[Summary]) -> str:
    """The printed comparison table, one line per (world, size, method).

    Columns: mean +- 95 % half-width of G/G*, of the excess cost (per cent of the
    optimum's path cost), of the struck share (per cent) and of the violations; best
    share, share at G*, share converged, mean decision time (simulated ms), mean
    transmissions, mean kilobytes sent, mean wall time (ms); "-" where a column does
    not apply.
    """
    w = _name_width(s.method for s in summaries)
    header = (
        f"{'world':<12}{'size':<7}{'method':<{w}}{'G/G*':>16}{'excess%':>14}{'struck%':>10}"
        f"{'viol':>11}{'best':>6}{'=G*':>6}{'conv':>6}{'dec_ms':>8}{'msgs':>8}{'kB':>8}"
        f"{'wall_ms':>9}"
    )
    lines = [header, "-" * len(header)]
    for s in summaries:
        m = s.metrics
        conv = "-" if s.converged_share is None else format(s.converged_share, ".0%")
        best = "-" if s.best_share is None else format(s.best_share, ".0%")
        lines.append(
            f"{s.world:<12}{s.size:<7}{s.method:<{w}}{_cell(m['ratio'], '.4f'):>16}"
            f"{_cell(m['excess_cost'], '.1f', 100):>14}{_cell(m['struck_share'], '.0f', 100):>10}"
            f"{_cell(m['violations'], '.1f'):>11}{best:>6}{s.optimal_share:>6.0%}"
            f"{conv:>6}{_cell(m['decision_time_s'], '.0f', 1e3, spread=False):>8}"
            f"{_cell(m['transmissions'], '.0f', spread=False):>8}"
            f"{_cell(m['bytes'], '.1f', 1e-3, spread=False):>8}"
            f"{_cell(m['wall_s'], '.0f', 1e3, spread=False):>9}"
        )
    return "\n".join(lines)


def format_worlds(rows: Sequence[dict[str, Any]]) -> str:
    """The worlds' own numbers, one line per (world, size): what makes them discriminate.

    Columns: trials, sum N_j / N_u (mean), infeasible share of the pairs (mean and the
    range over trials, per cent).
    """
    lines = [f"{'world':<12}{'size':<7}{'trials':>7}{'sumN/NU':>9}{'infeasible % (min-max)':>24}"]
    cells: dict[tuple[str, str], dict[int, dict[str, Any]]] = {}
    for row in rows:
        cells.setdefault((row["world"], row["size"]), {})[row["trial"]] = row
    for (world, size), trials in cells.items():
        share = [100 * r["infeasible_share"] for r in trials.values()]
        demand = np.mean([r["demand_ratio"] for r in trials.values()])
        spread = f"{np.mean(share):.1f} ({min(share):.1f}-{max(share):.1f})"
        lines.append(f"{world:<12}{size:<7}{len(trials):>7}{demand:>9.2f}{spread:>24}")
    return "\n".join(lines)


def format_tests(tests: Sequence[PairedTest]) -> str:
    """The paired tests, one line per (world, size, metric, rival): wins/losses/ties of
    DCSDM, median difference, p, Holm-adjusted p and the verdict."""
    w = _name_width(t.rival for t in tests)
    header = (
        f"{'world':<12}{'size':<7}{'metric':<7}{'rival':<{w}}{'n':>4}{'W/L/T':>10}"
        f"{'median d':>11}{'p':>10}{'p_holm':>10}  verdict"
    )
    lines = [header, "-" * len(header)]
    for t in tests:
        wlt = f"{t.wins}/{t.losses}/{t.ties}"
        lines.append(
            f"{t.world:<12}{t.size:<7}{t.metric:<7}{t.rival:<{w}}{t.n:>4}{wlt:>10}"
            f"{t.median_difference:>11.2f}{t.p_value:>10.2g}{t.p_holm:>10.2g}  {t.verdict}"
        )
    return "\n".join(lines)


_MARK = {"DCSDM better": "**better**", "DCSDM worse": "**worse**", "no difference shown": "n.s."}


def claim_table(tests: Sequence[PairedTest], metric: str = "G") -> str:
    """The paper's claim, tested: one Markdown table of DCSDM against every rival.

    Parameters
    ----------
    tests : :func:`paired_tests` of a study.
    metric : which score's tests to show (``G`` or ``eq18``).

    Returns
    -------
    A Markdown table, one row per (world, size), one column per rival; a cell is the
    verdict for DCSDM ("**better**", "**worse**" when the Holm-adjusted p is below
    :data:`ALPHA`, else "n.s.", not shown), then wins/losses/ties of DCSDM over the trials and the
    Holm-adjusted p. Empty when no test is of ``metric``.
    """
    chosen = [t for t in tests if t.metric == metric]
    if not chosen:
        return ""
    rivals = list(dict.fromkeys(t.rival for t in chosen))
    cells: dict[tuple[str, str], dict[str, PairedTest]] = {}
    for t in chosen:
        cells.setdefault((t.world, t.size), {})[t.rival] = t
    lines = [
        "| world | size | " + " | ".join(rivals) + " |",
        "|---|---|" + "---|" * len(rivals),
    ]
    for (world, size), by_rival in cells.items():
        entries = []
        for rival in rivals:
            t = by_rival.get(rival)
            entries.append(
                "-"
                if t is None
                else f"{_MARK[t.verdict]} {t.wins}/{t.losses}/{t.ties}, p={t.p_holm:.2g}"
            )
        lines.append(f"| {world} | {size} | " + " | ".join(entries) + " |")
    return "\n".join(lines)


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


def _write(path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]]) -> None:
    """One CSV table; None becomes an empty cell (not applicable)."""
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: "" if row[k] is None else row[k] for k in columns})


def write_csv(rows: Sequence[dict[str, Any]], path: Path) -> None:
    """Write the per-trial rows as CSV (:data:`COLUMNS`; empty cell = not applicable)."""
    _write(path, COLUMNS, rows)


SUMMARY_COLUMNS = (
    "world",
    "size",
    "method",
    "trials",
    *(f"{m}_{part}" for m in METRICS for part in ("n", "mean", "ci_low", "ci_high")),
    "best_share",
    "optimal_share",
    "violation_trials",
    "converged_share",
)
"""``summary.csv``: one row per (world, size, method); for every metric its trial count,
mean and 95 % t-interval."""


def write_summary_csv(summaries: Sequence[Summary], path: Path) -> None:
    """Write the summaries as CSV (:data:`SUMMARY_COLUMNS`)."""
    rows = []
    for s in summaries:
        row: dict[str, Any] = {"world": s.world, "size": s.size, "method": s.method}
        row["trials"] = s.trials
        for name, interval in s.metrics.items():
            row |= {
                f"{name}_n": interval.n,
                f"{name}_mean": interval.mean,
                f"{name}_ci_low": interval.low,
                f"{name}_ci_high": interval.high,
            }
        row |= {
            "best_share": s.best_share,
            "optimal_share": s.optimal_share,
            "violation_trials": s.violation_trials,
            "converged_share": s.converged_share,
        }
        rows.append(row)
    _write(path, SUMMARY_COLUMNS, rows)


TEST_COLUMNS = tuple(f.name for f in fields(PairedTest))
"""``tests.csv``: one row per paired test, the fields of :class:`PairedTest`."""


def write_tests_csv(tests: Sequence[PairedTest], path: Path) -> None:
    """Write the paired tests as CSV (:data:`TEST_COLUMNS`)."""
    _write(path, TEST_COLUMNS, [asdict(t) for t in tests])
