"""The tables of a study: printed (the comparison, the worlds, the tests), Markdown (the
paper's claim, tested) and CSV (``compare.csv``, ``summary.csv``, ``tests.csv``)."""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from analysis.compare.stats import METRICS, Interval, PairedTest, Summary
from analysis.compare.tasks import COLUMNS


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
