"""The mobility study's pieces (``analysis.mobility``); the study itself is too long for CI."""

from __future__ import annotations

import pytest

from analysis import mobility
from analysis.sweep import GridPoint, run_point
from netsim.runner import RunConfig, run


def test_victims_die_in_flight_each_in_another_team():
    chosen = mobility.victims("paper", 0, 2)
    calm = run(RunConfig(restrike=False))
    flight = calm.flight
    index = {uid: k for k, uid in enumerate(calm.problem.uav_ids)}
    teams = set()
    for uav_id, t_s in chosen:
        k = index[uav_id]
        team = flight.targets[flight.assignment[k]]
        assert flight.commit_time_s[k] < t_s < team.arrival_time_s
        teams.add(flight.assignment[k])
    assert len(teams) == 2


def test_a_restrike_row_against_its_twin_without_restrikes():
    on = mobility.run_restrike(mobility.RestrikeTask("paper", 0, 1, True))
    off = mobility.run_restrike(mobility.RestrikeTask("paper", 0, 1, False))
    assert on["waves"] == 1 and off["waves"] == 0
    assert on["targets_lost"] == 0 and off["targets_lost"] == 1
    assert on["realised_ratio"] > off["realised_ratio"]


def test_tidy_rows_keep_the_study_columns():
    point = GridPoint("paper", None, "dcsdm", None, "const:0.02", 0.0, 0)
    row = mobility.tidy(run_point(point, RunConfig(fly=True)))
    assert row["latency_s"] == 0.02 and row["world"] == "paper"
    assert row["realised_ratio"] == pytest.approx(
        row["realised_G"] / run(RunConfig(latency="const:0.02")).optimum.G
    )
    assert set(mobility.MEASURES) <= set(row)


def test_first_loss_is_the_smallest_latency_at_which_a_seed_lost_a_target():
    rows = [
        {"world": "w", "mobility": "on", "latency_s": lat, "seed": seed, "targets_lost": lost}
        for lat, seed, lost in ((0.1, 0, 0), (0.5, 0, 1), (0.5, 1, 0), (1.0, 0, 2), (1.0, 1, 3))
    ]
    rows += [{**r, "mobility": "off", "targets_lost": 0} for r in rows]
    on, off = mobility.first_loss(rows)
    assert on == {
        "world": "w",
        "mobility": "on",
        "first_loss_latency_s": 0.5,
        "seeds_losing_there": 1,
        "seeds": 2,
    }
    assert off["first_loss_latency_s"] is None


def test_the_summary_has_intervals_and_the_figure_a_panel_per_measure():
    rows = [
        {
            "world": "w",
            "mobility": m,
            "latency_s": lat,
            "seed": s,
            "converged": s != 2,
            **{name: float(s + lat) for name in mobility.MEASURES},
        }
        for m in ("on", "off")
        for lat in (0.1, 0.5)
        for s in range(3)
    ]
    summary = mobility.summarise(rows, ("world", "mobility", "latency_s"))
    cell = next(c for c in summary if c["mobility"] == "on" and c["latency_s"] == 0.1)
    assert cell["runs"] == 3 and cell["converged_share"] == pytest.approx(2 / 3)
    assert cell["realised_G"] == pytest.approx(1.1)
    assert cell["realised_G_low"] < 1.1 < cell["realised_G_high"]
    figure = mobility.mobility_figure([{"part": "latency", **c} for c in summary])
    assert len(figure.axes) == len(mobility._PANELS)


def test_a_short_study_takes_only_the_worlds_it_knows(capsys):
    with pytest.raises(SystemExit) as stop:
        mobility.main(["--worlds", "paper,nowhere"])
    assert stop.value.code == 2
    assert "--worlds: nowhere not among paper, random:50x15:{seed}" in capsys.readouterr().err
    spec = mobility._spec("latency", "on", 1, ("paper",))
    assert spec.scenario == ("paper",)
