"""The medium study's pieces (``analysis.medium``); the study itself is too long for CI."""

from __future__ import annotations

import csv
import json

import pytest

from analysis import medium
from netsim.radio.channel import ChannelConfig


@pytest.mark.parametrize("range_m", medium.RANGES_M)
def test_the_transmit_power_gives_the_radio_range_asked_for(range_m):
    power = medium.tx_power_for_range_dbm(range_m)
    assert ChannelConfig(tx_power_dbm=power).radio_range_m == pytest.approx(range_m)


def test_a_row_counts_the_medium_and_density_follows_the_range():
    near = medium.run_task(medium.MediumTask("dcsdm", 20, 50.0, 0))
    far = medium.run_task(medium.MediumTask("dcsdm", 20, 200.0, 0))
    assert set(medium.MEASURES) <= set(near)
    assert near["mean_degree"] < far["mean_degree"] == pytest.approx(19.0)  # all hear all
    # Hidden terminals at 50 m: some receptions overlap. At 200 m all hear all: carrier
    # sense sees every frame, and the jittered agents (protocol.pacing) rarely collide.
    assert near["collisions"] > far["collisions"] >= 0
    for row in (near, far):
        heard = row["receptions"] + row["collisions"] + row["faded"]
        assert row["collision_share"] == pytest.approx(row["collisions"] / heard)
        assert 0.0 < row["busy_share"] < 1.0
        assert (row["G_ratio"] is None) == (not row["converged"])


def test_an_interrupted_study_resumes_without_running_a_finished_task_again(tmp_path, monkeypatch):
    monkeypatch.setattr(medium, "SIZES", (10,))
    monkeypatch.setattr(medium, "RANGES_M", (60.0,))
    out = tmp_path / "medium"
    assert medium.main(["--out", str(out), "--seeds", "1", "--workers", "1"]) == 0
    journal = out / "medium.jsonl"
    rows = [json.loads(line) for line in journal.read_text().splitlines()]
    assert sorted(r["protocol"] for r in rows) == ["cbaa", "dcsdm"]
    calls = []
    monkeypatch.setattr(medium, "run_task", lambda task: calls.append(task))
    assert medium.main(["--out", str(out), "--seeds", "1", "--workers", "1"]) == 0
    assert calls == []  # both rows came from the journal
    with open(out / "medium_summary.csv") as handle:
        summary = list(csv.DictReader(handle))
    assert {s["protocol"] for s in summary} == {"cbaa", "dcsdm"}
    assert all(int(s["runs"]) == 1 for s in summary)
    assert (out / "medium.png").stat().st_size > 10_000


def test_the_world_where_a_straggler_lost_its_only_lineage_converges():
    """The study, once (100 UAVs, 50 m, seed 0): UAV 99, with two neighbours and half their
    frames lost, missed the one lineage section sent to it, never adopted the branch the
    swarm closed round 3 on, and decided alone for 30 s (a disagreement). Lineages now go
    again to a straggler still behind an RTO later; ``tests/test_dcsdm.py`` pins that rule
    down with chosen losses. Since frames carry their summaries in the shortest form
    (``protocol.gossip``), this world's frames are shorter, collide less and no UAV here
    needs a lineage any more: what stays checked is that the world decides, and fast."""
    from netsim.runner import run

    # Bianchi's counting, the study's rule then: under plain DCF, without a send jitter of
    # its own, DCSDM's agents collide in lockstep and decide alone (netsim.radio.mac).
    result = run(medium.MediumTask("dcsdm", 100, 50.0, 0, "bianchi").config())
    assert result.converged, result.end_reason
    assert result.sim.decision_time_s < 10.0


def test_a_short_study_runs_the_sizes_asked_for_and_refuses_bad_ones(capsys):
    assert {t.n_uavs for t in medium.tasks(1, (20, 50))} == {20, 50}
    assert {t.n_uavs for t in medium.tasks(1)} == set(medium.SIZES)
    for bad in ("20,x", "0"):
        with pytest.raises(SystemExit) as stop:
            medium.main(["--sizes", bad])
        assert stop.value.code == 2
        assert "--sizes must be" in capsys.readouterr().err
