"""`netsim compare`: every method on every world and trial, scores, intervals, paired tests."""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import analysis.compare
from analysis.compare import (
    DISTRIBUTED,
    FIGURES,
    METHODS,
    SLOW,
    SUMMARY_COLUMNS,
    TEST_COLUMNS,
    WORLDS,
    PSOSettings,
    Task,
    claim_table,
    compare_figure,
    format_table,
    format_tests,
    holm,
    mean_interval,
    paired_tests,
    paper_table3,
    parse_methods,
    parse_sizes,
    parse_worlds,
    run_compare,
    run_task,
    score,
    summarise,
)
from analysis.objective import violations
from analysis.optimum import brute_force_optimum, optimal_assignment
from analysis.plots import DPI, MAX_WIDTH_PX
from analysis.pso import pso, vpso
from analysis.sweep import open_executor
from netsim.cli import main as cli_main
from netsim.commands import compare as compare_cmd
from netsim.errors import UserError
from netsim.flight.engagement import compute_engagement
from protocol.dcsdm import Reading, Rules, solve_reference
from protocol.problem import AllocationProblem
from scenarios.builtin import get_scenario

SIZES = ("6x3", "8x4")
TRIALS = 2
TINY = PSOSettings(particles=20, iterations=20)


def deterministic(rows):
    return [{k: v for k, v in row.items() if k != "wall_s"} for row in rows]


@pytest.fixture(scope="module")
def rows():
    return run_compare(SIZES, TRIALS, progress=False, pso_settings=TINY)


def test_a_row_for_every_world_size_trial_and_method_in_order(rows):
    keys = [(r["world"], r["size"], r["trial"], r["method"]) for r in rows]
    assert keys == [
        (w, s, k, m) for w in WORLDS for s in SIZES for k in range(TRIALS) for m in METHODS
    ]
    for row in rows:
        distributed = row["method"] in DISTRIBUTED
        for column in ("converged", "decision_time_s", "transmissions", "bytes"):
            assert (row[column] is not None) == distributed
        assert row["wall_s"] > 0
        assert 0 <= row["struck_share"] <= 1


def test_rows_carry_their_worlds_numbers(rows):
    for world in WORLDS:
        for trial in range(TRIALS):
            problem = compute_engagement(get_scenario(f"{world}:8x4:{trial}")).problem
            own = [r for r in rows if (r["world"], r["size"], r["trial"]) == (world, "8x4", trial)]
            assert {r["infeasible_share"] for r in own} == {1 - problem.feasible.mean()}
            assert {r["demand_ratio"] for r in own} == {problem.required.sum() / 8}
    assert all(r["demand_ratio"] > 1 for r in rows if r["world"] == "scarce")


def test_no_method_beats_the_optimum_and_the_optimum_is_exact(rows):
    for row in rows:
        assert row["G"] <= row["G_opt"] + 1e-9 * abs(row["G_opt"])
        assert row["excess_cost"] is None or row["excess_cost"] >= -1e-9
        if row["method"] == "optimum":
            assert row["G"] == row["G_opt"] and row["ratio"] == 1.0
            assert row["excess_cost"] in (0.0, None)
        if row["method"].endswith("-repaired"):
            assert row["violations"] == 0
        if row["method"] == "optimum" and row["world"] != "scarce":
            assert row["violations"] == 0  # Eq. 7, which G* does not impose, cannot bind
    for world in WORLDS:
        for trial in range(TRIALS):
            problem = compute_engagement(get_scenario(f"{world}:6x3:{trial}")).problem
            _, g_brute = brute_force_optimum(problem)
            g_opts = [
                r["G_opt"]
                for r in rows
                if (r["world"], r["size"], r["trial"]) == (world, "6x3", trial)
            ]
            assert g_opts == [pytest.approx(g_brute)] * len(METHODS)


def test_pso_variants_are_reproducible_from_the_trial_seed(rows):
    with open_executor(2) as pool:
        again = run_compare(SIZES, TRIALS, SLOW, pool, progress=False, pso_settings=TINY)
    baseline = [r for r in rows if r["method"] in SLOW]
    assert deterministic(again) == deterministic(baseline)
    problem = compute_engagement(get_scenario("scarce:8x4:1")).problem
    optimum = optimal_assignment(problem)
    row = {
        r["method"]: r
        for r in baseline
        if (r["world"], r["size"], r["trial"]) == ("scarce", "8x4", 1)
    }
    for method, solver, repair in [
        ("pso", pso, False),
        ("vpso", vpso, False),
        ("pso-repaired", pso, True),
        ("vpso-repaired", vpso, True),
    ]:
        found = solver(
            problem, np.random.default_rng(1), particles=20, iterations=20, repair=repair
        )
        assert row[method]["G"] == score(problem, found.assignment, optimum).G


def test_distributed_rows_are_the_simulated_runs():
    row = run_task(Task("constrained", "8x4", 0, "cbaa"))
    again = run_task(Task("constrained", "8x4", 0, "cbaa"))
    assert deterministic([row]) == deterministic([again])
    assert row["converged"] is True and row["transmissions"] > 0 and row["bytes"] > 0
    assert 0 < row["decision_time_s"] < 300


def hand_problem() -> AllocationProblem:
    # Target 0 (V=100, N=2), target 1 (V=50, N=1); UAV 2 cannot strike target 0.
    gain = [[40.0, 30.0], [45.0, 20.0], [float("nan"), 35.0]]
    return AllocationProblem.from_gains(gain, value=[100.0, 50.0], required=[2, 1], cost_per_m=0.1)


def test_scores_count_a_uav_on_a_target_it_cannot_strike_as_not_striking():
    problem = hand_problem()
    optimum = optimal_assignment(problem)  # UAVs 0, 1 on target 0, UAV 2 on target 1
    assert optimum.assignment == (0, 0, 1)
    path_cost = 0.1 * (100 + 50 + 150)  # L = (V/N - a) / c: 100, 50 and 150 m
    assert pytest.approx(150 - path_cost) == optimum.G
    best = score(problem, optimum.assignment, optimum)
    assert (best.G, best.excess_cost, best.struck_share, best.violations) == (
        pytest.approx(optimum.G),
        pytest.approx(0.0),
        1.0,
        0,
    )
    # UAV 2 on target 0, which it cannot strike: target 0 has two feasible members
    # anyway but is over-filled, target 1 unstruck.
    broken = score(problem, (0, 0, 0), optimum)
    assert pytest.approx(100 - 0.1 * 150) == broken.G
    assert broken.eq18 == pytest.approx(85.0)
    assert broken.excess_cost == pytest.approx((optimum.G - broken.G) / path_cost)
    assert broken.struck_share == 0.5
    assert broken.violations == 2  # the infeasible pair, the over-filled target


def test_mean_interval_is_the_student_t_interval():
    values = [0.91, 0.97, 0.94, 0.99, 0.88, 0.95]
    interval = mean_interval(values)
    low, high = stats.t.interval(
        0.95, len(values) - 1, loc=np.mean(values), scale=stats.sem(values)
    )
    assert (interval.n, interval.mean) == (6, pytest.approx(np.mean(values)))
    assert (interval.low, interval.high) == (pytest.approx(low), pytest.approx(high))
    assert interval.half_width == pytest.approx((high - low) / 2)
    assert mean_interval([None, 2.0, math.nan]) == analysis.compare.Interval(1, 2.0, None, None)
    assert mean_interval([None]) == analysis.compare.Interval(0, None, None, None)
    assert mean_interval([3.0, 3.0, 3.0]) == analysis.compare.Interval(3, 3.0, 3.0, 3.0)


def hand_row(trial, method, g, g_opt=11.0, world="scarce", **extra):
    row = dict.fromkeys(analysis.compare.COLUMNS)
    row |= {
        "world": world,
        "size": "9x9",
        "trial": trial,
        "infeasible_share": 0.25,
        "demand_ratio": 1.5,
        "method": method,
        "G": g,
        "G_opt": g_opt,
        "ratio": g / g_opt,
        "eq18": extra.pop("eq18", g),
        "excess_cost": (g_opt - g) / 2.0,
        "struck_share": 1.0,
        "violations": 0,
        "wall_s": 1.0,
    }
    return row | extra


def test_paired_tests_are_scipys_wilcoxon_on_the_per_trial_differences():
    dcsdm = [10.0, 9.0, 8.5, 7.0, 9.9, 10.2, 8.8, 9.4]
    cbaa = [9.0, 9.5, 8.0, 6.0, 9.0, 10.2, 8.1, 9.0]  # one tie (trial 5)
    rows = [hand_row(k, "dcsdm", g) for k, g in enumerate(dcsdm)]
    rows += [hand_row(k, "cbaa", g) for k, g in enumerate(cbaa)]
    rows += [hand_row(k, "optimum", 11.0) for k in range(len(dcsdm))]
    tests = {(t.metric, t.rival): t for t in paired_tests(rows)}
    assert set(tests) == {("G", "cbaa"), ("G", "optimum"), ("eq18", "cbaa"), ("eq18", "optimum")}
    d = np.array(dcsdm) - np.array(cbaa)
    expected = stats.wilcoxon(d, zero_method="wilcox")
    test = tests[("G", "cbaa")]
    assert (test.n, test.wins, test.losses, test.ties) == (8, 6, 1, 1)
    assert test.statistic == pytest.approx(expected.statistic)
    assert test.p_value == pytest.approx(expected.pvalue)
    assert test.median_difference == pytest.approx(np.median(d))
    # DCSDM never reaches the optimum here: every trial a loss, the direction says so.
    below = tests[("G", "optimum")]
    assert (below.wins, below.losses) == (0, 8)
    assert below.p_value == pytest.approx(stats.wilcoxon(np.array(dcsdm) - 11.0).pvalue)
    assert below.verdict == "DCSDM worse"  # 2 / 256 * 4 tests < 0.05
    adjusted = holm([t.p_value for t in tests.values()])
    assert [t.p_holm for t in tests.values()] == pytest.approx(adjusted)


def test_the_claim_table_shows_each_verdict_with_its_evidence():
    dcsdm = [10.0, 9.0, 8.5, 7.0, 9.9, 10.2, 8.8, 9.4]
    rows = [hand_row(k, "dcsdm", g) for k, g in enumerate(dcsdm)]
    rows += [hand_row(k, "optimum", 11.0) for k in range(len(dcsdm))]
    rows += [hand_row(k, "pso", g - 0.5) for k, g in enumerate(dcsdm)]
    rows += [hand_row(k, "cbaa", g) for k, g in enumerate(dcsdm)]
    tests = paired_tests(rows)
    lines = claim_table(tests).splitlines()
    assert lines[0] == "| world | size | optimum | pso | cbaa |"
    (world, size) = rows[0]["world"], rows[0]["size"]
    by_rival = {t.rival: t for t in tests if t.metric == "G"}
    pso_p = f"{by_rival['pso'].p_holm:.2g}"
    assert lines[2] == (
        f"| {world} | {size} | **worse** 0/8/0, p={by_rival['optimum'].p_holm:.2g} "
        f"| **better** 8/0/0, p={pso_p} | n.s. 0/0/8, p=1 |"
    )
    assert claim_table(tests, "nosuch") == ""


def test_all_ties_say_nothing():
    rows = [hand_row(k, m, 10.0 + k) for k in range(5) for m in ("dcsdm", "pso")]
    (g_test, eq18_test) = paired_tests(rows)
    assert (g_test.ties, g_test.statistic, g_test.p_value) == (5, None, 1.0)
    assert g_test.verdict == eq18_test.verdict == "no difference shown"


def test_holm_adjusts_in_order_of_the_p_values():
    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])
    assert holm([]) == []


def test_summary_counts_ties_for_every_tied_method_and_broken_decisions_for_none():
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
    # Trial 0: dcsdm and cbaa tie for best. Trial 1: pso reaches G* only by breaking a
    # constraint, so neither its best nor its "= G*" counts, and cbaa is best.
    assert summary["dcsdm"].best_share == 0.5
    assert summary["cbaa"].best_share == 1.0
    assert summary["pso"].best_share == 0.0
    assert summary["optimum"].best_share is None
    assert summary["pso"].optimal_share == 0.0 and summary["optimum"].optimal_share == 1.0
    assert summary["pso"].violation_trials == 1
    assert summary["cbaa"].converged_share == 0.5 and summary["pso"].converged_share is None
    assert summary["dcsdm"].metrics["decision_time_s"].mean == pytest.approx(0.3)
    assert summary["dcsdm"].metrics["transmissions"].mean == pytest.approx(200)
    assert summary["pso"].metrics["transmissions"].n == 0
    assert summary["dcsdm"].metrics["ratio"] == mean_interval([10 / 11, 8 / 11])
    table = format_table(list(summary.values())).splitlines()
    assert [line.split()[2] for line in table[2:]] == ["dcsdm", "cbaa", "pso", "optimum"]
    assert table[2].split()[3] == f"{9 / 11:.4f}+-{mean_interval([10 / 11, 8 / 11]).half_width:.4f}"


def strips(panel):
    """The panel's per-trial point sets, by gid ``WORLD/COLUMN/SIZE/METHOD[/not-converged]``."""
    return {c.get_gid(): c.get_offsets()[:, 1].tolist() for c in panel.collections if c.get_gid()}


COLUMNS = ("ratio", "excess_cost", "decision_time_s", "transmissions")
TITLES = {p.column: p.title for p in analysis.compare.figure._PANELS}


def test_figures_have_one_panel_row_per_world_and_distributions_per_size(rows):
    assert [c for columns in FIGURES.values() for c in columns] == list(COLUMNS)
    for columns in FIGURES.values():
        figure = compare_figure(rows, columns)
        assert len(figure.axes) == len(WORLDS) * len(columns)
        assert figure.get_figwidth() * DPI <= MAX_WIDTH_PX  # readable at page width
        for k, world in enumerate(WORLDS):
            row_axes = figure.axes[k * len(columns) : (k + 1) * len(columns)]
            titles = [ax.get_title() for ax in row_axes]
            assert titles == [f"{world}: {TITLES[column]}" for column in columns]
            for panel, column in zip(row_axes, columns, strict=True):
                methods = (
                    [m for m in METHODS if m != "optimum"] if column in COLUMNS[:2] else DISTRIBUTED
                )
                expected = {
                    f"{world}/{column}/{size}/{method}": [
                        r[column]
                        for r in rows
                        if (r["world"], r["size"], r["method"]) == (world, size, method)
                    ]
                    for size in SIZES
                    for method in methods
                }
                assert strips(panel) == expected
                # One box per size and method, and no line joins one trial to the next:
                # every line (whisker, cap, median, the optimum's reference) has at most
                # two points.
                boxes = [p for p in panel.patches if type(p).__name__ == "PathPatch"]
                assert len(boxes) == len(expected)
                assert all(len(line.get_xdata()) <= 2 for line in panel.lines)
                assert [t.get_text() for t in panel.get_xticklabels()] == list(SIZES)
            scales = ["linear" if c in COLUMNS[:2] else "log" for c in columns]
            assert [ax.get_yscale() for ax in row_axes] == scales
        assert "particles" not in figure.get_suptitle()  # Tables 4-5's swarm: nothing to say
    fast = compare_figure(rows, FIGURES["compare"], PSOSettings(particles=40, iterations=60))
    assert "PSO and VPSO with 40 particles and 60 iterations" in fast.get_suptitle()


def test_figure_crosses_and_names_the_trials_that_did_not_converge():
    network = {"decision_time_s": 0.2, "transmissions": 100}
    rows = [
        hand_row(0, "dcsdm", 10.0, converged=True, **network),
        hand_row(1, "dcsdm", 8.0, converged=False, **network),
        hand_row(0, "optimum", 11.0),
        hand_row(1, "optimum", 11.0),
    ]
    for columns in FIGURES.values():
        figure = compare_figure(rows, columns)
        for panel, column in zip(figure.axes, columns, strict=True):
            failed = strips(panel)[f"scarce/{column}/9x9/dcsdm/not-converged"]
            assert failed == [rows[1][column]]
        (legend,) = figure.legends
        assert "run did not converge (scarce 9x9: trial 1)" in [
            t.get_text() for t in legend.get_texts()
        ]
    only_optimum = compare_figure(rows[2:])
    assert [ax.get_title() for ax in only_optimum.axes] == [
        f"scarce: {TITLES['ratio']}",
        f"scarce: {TITLES['excess_cost']}",
    ]
    assert compare_figure(rows[2:], FIGURES["compare-cost"]) is None  # the optimum has no cost


def test_sizes_worlds_and_trials_are_validated():
    assert parse_sizes(" 20x10,50x15") == ("20x10", "50x15")
    for bad in ("20", "20x0", "20x10,20x10", "ax3"):
        with pytest.raises(UserError, match="--sizes"):
            parse_sizes(bad)
    assert parse_worlds("constrained, random") == ("constrained", "random")
    for bad in ("", "random,random", "nosuch", "random,"):
        with pytest.raises(UserError, match="--worlds"):
            parse_worlds(bad)
    with pytest.raises(UserError, match="--trials"):
        run_compare(("6x3",), 0, progress=False)


def test_bad_worlds_stop_with_one_line_before_any_work(capsys, monkeypatch, tmp_path):
    def no_work(*args, **kwargs):
        raise AssertionError("bad input must be refused before any work starts")

    monkeypatch.setattr(analysis.compare.tasks, "run_task", no_work)
    status = cli_main(["compare", "--worlds", "random,nosuch", "--out", str(tmp_path / "c")])
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err == (
        "netsim: error: --worlds expects names among random, scarce, constrained, got 'nosuch'\n"
    )
    assert not (tmp_path / "c").exists()


def test_default_out_is_named_by_every_setting():
    names = {
        compare_cmd.default_out(
            compare_cmd.study_settings(worlds, ("6x3",), 2, list(METHODS), settings)
        )
        for worlds in (("random",), ("random", "scarce"))
        for settings in (PSOSettings(), TINY)
    }
    assert len(names) == 4


def test_compare_command_writes_tables_tests_and_figure(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="netsim")
    compare_cmd.add_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "cmp"
    argv = ["compare", "--trials", "2", "--sizes", "6x3", "--worlds", "scarce,constrained"]
    args = parser.parse_args([*argv, "--fast", "--workers", "1", "--out", str(out)])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    with open(out / "compare.csv", newline="") as handle:
        table = list(csv.DictReader(handle))
    assert [(r["world"], r["trial"], r["method"]) for r in table] == [
        (w, str(k), m) for w in ("scarce", "constrained") for k in range(2) for m in METHODS
    ]
    assert all(r["transmissions"] == "" for r in table if r["method"] == "optimum")
    with open(out / "summary.csv", newline="") as handle:
        summary = list(csv.DictReader(handle))
    assert tuple(summary[0]) == SUMMARY_COLUMNS
    assert [(r["world"], r["method"]) for r in summary] == [
        (w, m) for w in ("scarce", "constrained") for m in METHODS
    ]
    with open(out / "tests.csv", newline="") as handle:
        tests = list(csv.DictReader(handle))
    assert tuple(tests[0]) == TEST_COLUMNS
    assert len(tests) == 2 * 2 * (len(METHODS) - 1)  # worlds x metrics x rivals
    for name in ("compare.png", "compare.svg", "compare-cost.png", "summary.txt"):
        assert (out / name).stat().st_size > 0
    assert (out / "summary.txt").read_text().strip() in printed
    assert "infeasible" in printed and "p_holm" in printed
    claim = (out / "claim.md").read_text()
    assert claim.count("| world | size |") == 2 and "Eq. 18" in claim


def test_an_interrupted_study_resumes_where_it_stopped(rows, monkeypatch, tmp_path):
    journal = tmp_path / "rows.jsonl"
    real, ran = analysis.compare.run_task, []

    def interrupted_after_five(task):
        if len(ran) == 5:
            raise KeyboardInterrupt
        ran.append(task)
        return real(task)

    monkeypatch.setattr(analysis.compare.tasks, "run_task", interrupted_after_five)
    with pytest.raises(KeyboardInterrupt):
        run_compare(SIZES, TRIALS, progress=False, pso_settings=TINY, journal=journal)
    assert len(journal.read_text().splitlines()) == 5
    with open(journal, "a") as handle:
        handle.write('{"world": "rand')  # the writer died mid-line: that task is not done
    first = {analysis.compare.task_key(vars(t)) for t in ran}
    resumed = []

    def recording(task):
        resumed.append(analysis.compare.task_key(vars(task)))
        return real(task)

    monkeypatch.setattr(analysis.compare.tasks, "run_task", recording)
    again = run_compare(SIZES, TRIALS, progress=False, pso_settings=TINY, journal=journal)
    assert first.isdisjoint(resumed) and len(first) + len(resumed) == len(rows)
    assert deterministic(again) == deterministic(rows)
    assert len(journal.read_text().splitlines()) == len(rows)


def first_row(out):
    return (out / "rows.jsonl").read_text().splitlines()[0]


def test_a_journal_row_without_every_column_is_damage_not_a_finished_task(tmp_path):
    journal = tmp_path / "rows.jsonl"
    keys = {"world": "random", "size": "6x3", "trial": 0, "method": "optimum"}
    journal.write_text(json.dumps(keys) + "\n" + json.dumps(keys) + "\n")
    with pytest.raises(UserError, match=r"rows.jsonl:1: not a comparison row"):
        run_compare(("6x3",), 1, ("optimum",), progress=False, worlds=("random",), journal=journal)


def test_the_command_resumes_its_own_study_and_refuses_another(tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--trials", "1", "--sizes", "6x3", "--worlds", "random", "--no-pso"]
    argv += ["--workers", "1", "--out", str(out)]
    assert cli_main(argv) == 0
    first = (out / "compare.csv").read_text()
    capsys.readouterr()
    with open(out / "rows.jsonl", "a") as handle:  # a row of a task outside this study
        handle.write(json.dumps({**json.loads(first_row(out)), "trial": 99}) + "\n")
    assert cli_main(argv) == 0  # everything is done: nothing runs, the tables are rewritten
    tasks = len(METHODS) - len(SLOW)
    assert f"resuming {out}: {tasks} of {tasks} tasks done" in capsys.readouterr().err
    assert (out / "compare.csv").read_text().splitlines()[0] == first.splitlines()[0]
    two_trials = ["compare", "--trials", "2", *argv[3:]]
    assert cli_main(two_trials) == 2
    assert "holds a comparison of other settings (study.json)" in capsys.readouterr().err
    for garbage in ("{torn", "{}", "[]", "0"):
        (out / "study.json").write_text(garbage)
        assert cli_main(two_trials) == 2
        assert "holds an unreadable study.json (study.json)" in capsys.readouterr().err
    assert cli_main([*two_trials, "--force"]) == 0
    journal = (out / "rows.jsonl").read_text().splitlines()
    assert len(journal) == 2 * (len(METHODS) - len(SLOW))  # --force started afresh


# --- readings of DCSDM as methods (docs/readings.md) ------------------------------------------


def test_methods_take_readings_by_their_canonical_names():
    assert parse_methods("dcsdm, dcsdm:resign+single-pass,dcsdm-vector:no-tiers,optimum") == (
        "dcsdm",
        "dcsdm:single-pass+resign",
        "dcsdm-vector:no-tiers",
        "optimum",
    )
    assert parse_methods("dcsdm:default") == ("dcsdm",)
    for bad, message in [
        ("dcsdm,dcsdm:default", "repeats"),
        ("pso:resign", "only dcsdm, dcsdm-vector take a reading"),
        ("dcsdm:two-pass", "unknown DCSDM reading 'two-pass'"),
        ("dcsdm-vector:resign", "readings of paper only"),
        ("nosuch", "unknown method 'nosuch'"),
    ]:
        with pytest.raises(UserError, match=message):
            parse_methods(bad)


def test_a_study_orders_each_methods_readings_after_it():
    methods = ("optimum", "dcsdm:resign", "cbaa", "dcsdm", "dcsdm:single-pass")
    tasks = analysis.compare.plan(("6x3",), 1, methods, ("random",), TINY)
    assert [t.method for t in tasks] == [
        "dcsdm",
        "dcsdm:resign",
        "dcsdm:single-pass",
        "cbaa",
        "optimum",
    ]
    with pytest.raises(UserError, match="canonical"):
        analysis.compare.plan(("6x3",), 1, ("dcsdm:resign+single-pass",), ("random",), TINY)


def test_a_reading_row_is_the_simulated_run_of_that_reading():
    """On ``random:8x4:2`` a single pass leaves a target that a second epoch fills: the
    row of ``dcsdm:single-pass`` scores its reference decision, below today's."""
    problem = compute_engagement(get_scenario("random:8x4:2")).problem
    optimum = optimal_assignment(problem)
    today, single = (run_task(Task("random", "8x4", 2, m)) for m in ("dcsdm", "dcsdm:single-pass"))
    assert today["converged"] and single["converged"]
    single_pass = solve_reference(problem, Rules(reading=Reading(passes="single")))
    assert single["G"] == pytest.approx(score(problem, single_pass.assignment, optimum).G)
    assert single["struck_share"] < today["struck_share"] == 1.0
    assert single["G"] < today["G"]


def test_paired_tests_say_whether_a_reading_changes_g():
    today = [10.0, 9.0, 8.5, 7.0, 9.9, 10.2, 8.8, 9.4, 9.1, 8.0]
    rows = [hand_row(k, "dcsdm", g) for k, g in enumerate(today)]
    rows += [hand_row(k, "dcsdm:single-pass", g - 1.0 - k / 10) for k, g in enumerate(today)]
    rows += [hand_row(k, "dcsdm:resign", g) for k, g in enumerate(today)]
    tests = {(t.metric, t.rival): t for t in paired_tests(rows)}
    assert tests[("G", "dcsdm:single-pass")].verdict == "DCSDM better"
    assert tests[("eq18", "dcsdm:single-pass")].wins == 10
    assert tests[("G", "dcsdm:resign")].verdict == "no difference shown"
    lines = format_tests(list(tests.values())).splitlines()
    assert all("dcsdm:single-pass " in line for line in lines if "single" in line)
    summary = {s.method: s for s in summarise(rows)}
    assert summary["dcsdm:resign"].converged_share is not None  # a distributed method
    figure = compare_figure(rows)
    gids = {gid for ax in figure.axes for gid in strips(ax)}
    assert f"{rows[0]['world']}/ratio/{rows[0]['size']}/dcsdm:single-pass" in gids


def test_the_command_refuses_an_unknown_reading_with_one_line(capsys, tmp_path):
    argv = ["compare", "--methods", "dcsdm,dcsdm:two-pass", "--out", str(tmp_path / "c")]
    assert cli_main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("netsim: error: --methods dcsdm:two-pass: unknown")
    assert err.count("\n") == 1 and not (tmp_path / "c").exists()


def test_the_paper_table_3_decision_over_fills_t1_and_t5_and_scores_below_every_reading():
    """Table 3 sends 3 UAVs to T1 (N=2) and 2 to T5 (N=1). Under G the extra members only
    cost path; Eq. 18 credits each its net gain a = V_j / N_j - c L, so it exceeds G by
    the extra members' shares plus nothing else (their path is in both)."""
    problem = compute_engagement(get_scenario("paper")).problem
    optimum = optimal_assignment(problem)
    table3 = paper_table3(problem)
    counts = {t: table3.count(problem.target_ids.index(t)) for t in problem.target_ids}
    assert counts == {1: 3, 2: 2, 3: 1, 4: 2, 5: 2}
    assert violations(problem, table3) == [
        "target 1 over-filled: 3 UAVs, 2 required",
        "target 5 over-filled: 2 UAVs, 1 required",
    ]
    scored = score(problem, table3, optimum)
    extra = sum(
        (counts[t] - problem.required[j]) * problem.value[j] / problem.required[j]
        for j, t in enumerate(problem.target_ids)
    )
    assert scored.eq18 - scored.G == pytest.approx(extra)
    assert scored.struck_share == 1.0 and scored.G < optimum.G
    for name in ("default", "invite-eligible", "single-pass", "resign", "no-tiers"):
        ours = solve_reference(problem, Rules(reading=Reading.parse(name))).assignment
        assert violations(problem, ours) == []
        assert scored.G < score(problem, ours, optimum).G <= optimum.G + 1e-9


def test_the_readings_bench_measures_every_reading_on_every_world():
    """``bench/bench_readings.py`` (docs/readings.md's numbers) on one trial per cell."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    import bench_readings

    rows = bench_readings.measure(trials=1)
    n_worlds = 3 + len(WORLDS) * len(analysis.compare.SIZES)
    assert len(rows) == n_worlds * len(bench_readings.READINGS)
    assert not any(r["differs"] for r in rows if r["reading"] == "default")
    # Each row is that reading's reference decision, scored as compare scores it.
    row = next(r for r in rows if (r["world"], r["reading"]) == ("random", "single-pass"))
    problem = compute_engagement(get_scenario(f"random:{row['size']}:0")).problem
    decided = solve_reference(problem, Rules(reading=Reading.parse("single-pass")))
    assert row["G"] == pytest.approx(
        score(problem, decided.assignment, optimal_assignment(problem)).G
    )
    assert row["rounds"] == decided.rounds
    table = bench_readings.format_readings(rows)
    assert all(f"{name} " in table for name in bench_readings.READINGS)
    table3 = bench_readings.format_table3()
    assert "paper Table 3" in table3 and "target 5 over-filled" in table3
