"""The comparison's unit of work: one method on one trial, its row, the plan of a study
and the journal that lets an interrupted study resume."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from contextlib import closing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from analysis.compare.methods import (
    DISTRIBUTED,
    METHODS,
    SIZES,
    SLOW,
    WORLDS,
    PSOSettings,
    check_method,
    split_method,
)
from analysis.compare.scores import score
from analysis.optimum import Optimum, optimal_assignment
from analysis.parallel import journaled, read_journal
from analysis.pso import pso, vpso
from analysis.sweep import MAX_RUNS
from netsim.errors import UserError
from netsim.flight.engagement import compute_engagement
from netsim.runner import RunConfig, run
from protocol.problem import AllocationProblem, Assignment
from scenarios.builtin import get_scenario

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
    :func:`analysis.parallel.read_journal`; a torn last line is cut off).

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
    executor : where tasks go (see :func:`analysis.parallel.open_executor`); None = here.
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
