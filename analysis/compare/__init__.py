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

Modules, in reading order
    :mod:`~analysis.compare.methods` (worlds, sizes, methods and their readings),
    :mod:`~analysis.compare.scores` (what a decision is worth; the paper's Table 3),
    :mod:`~analysis.compare.tasks` (one method on one trial, the plan, the journal),
    :mod:`~analysis.compare.stats` (intervals, summaries, paired tests),
    :mod:`~analysis.compare.tables` (printed, Markdown and CSV tables) and
    :mod:`~analysis.compare.figure` (the figures). This package re-exports what the
    command line, the studies and the benchmarks use.
"""

from analysis.compare.figure import FIGURES, compare_figure
from analysis.compare.methods import (
    DISTRIBUTED,
    FAST_PSO,
    METHODS,
    SIZES,
    SLOW,
    WORLDS,
    PSOSettings,
    parse_methods,
    parse_sizes,
    parse_worlds,
)
from analysis.compare.scores import paper_table3, score
from analysis.compare.stats import Interval, holm, mean_interval, paired_tests, summarise
from analysis.compare.tables import (
    SUMMARY_COLUMNS,
    TEST_COLUMNS,
    claim_table,
    format_table,
    format_tests,
    format_worlds,
    write_csv,
    write_summary_csv,
    write_tests_csv,
)
from analysis.compare.tasks import COLUMNS, Task, plan, run_compare, run_task, stored_rows, task_key

__all__ = [
    "COLUMNS",
    "DISTRIBUTED",
    "FAST_PSO",
    "FIGURES",
    "METHODS",
    "SIZES",
    "SLOW",
    "SUMMARY_COLUMNS",
    "TEST_COLUMNS",
    "WORLDS",
    "Interval",
    "PSOSettings",
    "Task",
    "claim_table",
    "compare_figure",
    "format_table",
    "format_tests",
    "format_worlds",
    "holm",
    "mean_interval",
    "paired_tests",
    "paper_table3",
    "parse_methods",
    "parse_sizes",
    "parse_worlds",
    "plan",
    "run_compare",
    "run_task",
    "score",
    "stored_rows",
    "summarise",
    "task_key",
    "write_csv",
    "write_summary_csv",
    "write_tests_csv",
]
