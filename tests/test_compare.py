"""`netsim compare`: every method on every trial, nobody beats the optimum, seeded baselines."""

from __future__ import annotations

import argparse
import csv

import numpy as np
import pytest

from analysis.compare import (
    DISTRIBUTED,
    METHODS,
    Task,
    compare_figure,
    format_table,
    parse_sizes,
    run_compare,
    run_task,
    summarise,
)
from analysis.optimum import brute_force_optimum
from analysis.pso import pso, vpso
from analysis.sweep import open_executor
from netsim.commands import compare as compare_cmd
from netsim.engagement import compute_engagement
from netsim.errors import UserError
from scenarios.builtin import get_scenario

SIZES = ("6x3", "8x4")
TRIALS = 2


def deterministic(rows):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def rows():
    return run_compare(SIZES, TRIALS, progress=False)


def test_a_row_for_every_size_trial_and_method_in_order(rows):
    keys = [(r["size"], r["trial"], r["method"]) for r in rows]
    assert keys == [(s, k, m) for s in SIZES for k in range(TRIALS) for m in METHODS]
    for row in rows:
        distributed = row["method"] in DISTRIBUTED
        assert (row["transmissions"] is not None) == distributed
        assert (row["decision_time_s"] is not None) == distributed
        assert row["wall_s"] > 0


def test_no_method_beats_the_optimum_and_the_optimum_is_exact(rows):
    for row in rows:
        assert row["G"] <= row["G_opt"] + 1e-9 * abs(row["G_opt"])
        assert row["violations"] == 0
        if row["method"] == "optimum":
            assert row["G"] == row["G_opt"] and row["ratio"] == 1.0
    for trial in range(TRIALS):
        problem = compute_engagement(get_scenario(f"random:6x3:{trial}")).problem
        _, g_brute = brute_force_optimum(problem)
        g_opts = [r["G_opt"] for r in rows if r["size"] == "6x3" and r["trial"] == trial]
        assert g_opts == [pytest.approx(g_brute)] * len(METHODS)


def test_pso_and_vpso_are_reproducible_from_the_trial_seed(rows):
    with open_executor(2) as pool:
        again = run_compare(SIZES, TRIALS, ("pso", "vpso"), pool, progress=False)
    baseline = [r for r in rows if r["method"] in ("pso", "vpso")]
    assert deterministic(again) == deterministic(baseline)
    problem = compute_engagement(get_scenario("random:8x4:1")).problem
    row = {r["method"]: r for r in baseline if r["size"] == "8x4" and r["trial"] == 1}
    assert row["pso"]["G"] == pso(problem, np.random.default_rng(1)).G
    assert row["vpso"]["G"] == vpso(problem, np.random.default_rng(1)).G


def test_distributed_rows_are_the_simulated_runs():
    row = run_task(Task("8x4", 0, "cbaa"))
    again = run_task(Task("8x4", 0, "cbaa"))
    assert deterministic([row]) == deterministic([again])
    assert row["converged"] is True and row["transmissions"] > 0
    assert 0 < row["decision_time_s"] < 300


def hand_row(trial, method, g, g_opt=11.0, **extra):
    return {
        "size": "9x9",
        "trial": trial,
        "method": method,
        "G": g,
        "G_opt": g_opt,
        "ratio": g / g_opt,
        "eq18": g,
        "violations": extra.get("violations", 0),
        "converged": extra.get("converged"),
        "decision_time_s": extra.get("decision_time_s"),
        "transmissions": extra.get("transmissions"),
        "wall_s": extra.get("wall_s", 1.0),
    }


def test_summary_counts_ties_for_every_tied_method():
    rows = [
        hand_row(0, "dcsdm", 10.0, converged=True, decision_time_s=0.2, transmissions=100),
        hand_row(0, "cbaa", 10.0, converged=False, decision_time_s=0.4, transmissions=50),
        hand_row(0, "pso", 9.0),
        hand_row(0, "optimum", 11.0),
        hand_row(1, "dcsdm", 8.0, converged=True, decision_time_s=0.4, transmissions=300),
        hand_row(1, "cbaa", 9.0, converged=True, decision_time_s=0.2, transmissions=70),
        hand_row(1, "pso", 11.0, violations=1),
        hand_row(1, "optimum", 11.0),
    ]
    summary = {s.method: s for s in summarise(rows)}
    assert summary["dcsdm"].best_share == 0.5
    assert summary["cbaa"].best_share == 0.5
    assert summary["pso"].best_share == 0.5
    assert summary["optimum"].best_share == 0.0
    assert summary["pso"].optimal_share == 0.5 and summary["optimum"].optimal_share == 1.0
    assert summary["pso"].violation_trials == 1
    assert summary["cbaa"].converged_share == 0.5 and summary["pso"].converged_share is None
    assert summary["dcsdm"].mean_decision_time_s == pytest.approx(0.3)
    assert summary["dcsdm"].mean_transmissions == pytest.approx(200)
    assert summary["dcsdm"].mean_ratio == pytest.approx((10 / 11 + 8 / 11) / 2)
    table = format_table(list(summary.values())).splitlines()
    assert [line.split()[1] for line in table[2:]] == ["dcsdm", "cbaa", "pso", "optimum"]
    assert table[2].split()[3] == "50%"


def strips(panel):
    """The panel's per-trial point sets, by gid ``COLUMN/SIZE/METHOD[/not-converged]``."""
    return {c.get_gid(): c.get_offsets()[:, 1].tolist() for c in panel.collections if c.get_gid()}


def test_figure_shows_each_methods_trials_as_a_distribution_per_size(rows):
    figure = compare_figure(rows)
    columns = ("ratio", "decision_time_s", "transmissions")
    assert [ax.get_title().split(":")[0] for ax in figure.axes] == list(columns)
    for panel, column in zip(figure.axes, columns, strict=True):
        methods = [m for m in METHODS if m != "optimum"] if column == "ratio" else DISTRIBUTED
        expected = {
            f"{column}/{size}/{method}": [
                r[column] for r in rows if r["size"] == size and r["method"] == method
            ]
            for size in SIZES
            for method in methods
        }
        assert strips(panel) == expected
        # One box per size and method, and no line joins one trial to the next: every
        # line (whisker, cap, median, the optimum's reference) has at most two points.
        assert len([p for p in panel.patches if type(p).__name__ == "PathPatch"]) == len(expected)
        assert all(len(line.get_xdata()) <= 2 for line in panel.lines)
    # The panels share the x axis: the sizes as in the CSV, under the last one.
    assert [t.get_text() for t in figure.axes[-1].get_xticklabels()] == list(SIZES)
    assert figure.axes[0].get_yscale() == "linear"
    assert {ax.get_yscale() for ax in figure.axes[1:]} == {"log"}


def test_figure_crosses_and_names_the_trials_that_did_not_converge():
    rows = [
        hand_row(0, "dcsdm", 10.0, converged=True, decision_time_s=0.2, transmissions=100),
        hand_row(1, "dcsdm", 8.0, converged=False, decision_time_s=0.4, transmissions=300),
        hand_row(0, "optimum", 11.0),
        hand_row(1, "optimum", 11.0),
    ]
    figure = compare_figure(rows)
    columns = ("ratio", "decision_time_s", "transmissions")
    for panel, column in zip(figure.axes, columns, strict=True):
        failed = strips(panel)[f"{column}/9x9/dcsdm/not-converged"]
        assert failed == [rows[1][column]]
    (legend,) = figure.legends
    assert "run did not converge (9x9: trial 1)" in [t.get_text() for t in legend.get_texts()]
    only_optimum = compare_figure(rows[2:])
    assert [ax.get_title() for ax in only_optimum.axes] == ["ratio: G / G*, per trial"]


def test_sizes_and_trials_are_validated():
    assert parse_sizes(" 20x10,50x15") == ("20x10", "50x15")
    for bad in ("20", "20x0", "20x10,20x10", "ax3"):
        with pytest.raises(UserError, match="--sizes"):
            parse_sizes(bad)
    with pytest.raises(UserError, match="--trials"):
        run_compare(("6x3",), 0, progress=False)


def test_compare_command_writes_csv_figure_and_table(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="netsim")
    compare_cmd.add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "cmp"
    argv = ["compare", "--trials", "2", "--sizes", "6x3", "--no-pso", "--workers", "1"]
    args = parser.parse_args([*argv, "--out", str(out)])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    with open(out / "compare.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [(r["trial"], r["method"]) for r in table] == [
        (str(k), m) for k in range(2) for m in ("dcsdm", "dcsdm-vector", "cbaa", "optimum")
    ]
    assert all(r["transmissions"] == "" for r in table if r["method"] == "optimum")
    for name in ("compare.png", "compare.svg", "summary.txt"):
        assert (out / name).stat().st_size > 0
    assert (out / "summary.txt").read_text().strip() in printed
    assert "pso" not in printed
