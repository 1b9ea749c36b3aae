"""The statistics of a study: the mean and Student-t interval of each metric, the
per-method summaries, and the paired Wilcoxon tests of DCSDM against every rival with their
Holm adjustment (the package docstring's "Choices where the paper is silent")."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from analysis.compare.methods import DISTRIBUTED, split_method

REFERENCE = "dcsdm"
"""The method the paired tests set against every other (the paper's claim is about it)."""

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

TESTED = ("G", "eq18")
"""The scores the paired tests compare."""

ALPHA = 0.05
"""Significance level of the verdicts (on Holm-adjusted p-values)."""

_TIE = 1e-9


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
