"""`netsim run`: the simulated decision against the reference, partitions, loss, the CLI."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun_cli

import netsim
from netsim.cli import main
from netsim.commands.run import summary
from netsim.runner import RunConfig, run
from netsim.runner.config import resolve_scenario
from protocol.dcsdm import solve_reference
from protocol.problem import AllocationProblem
from scenarios.builtin import get_scenario
from scenarios.loader import dump_scenario, load_scenario


@pytest.fixture(autouse=True)
def _in_a_scratch_directory(tmp_path, monkeypatch):
    """`netsim run` records to runs/ by default: keep that out of the repository."""
    monkeypatch.chdir(tmp_path)


LATENCIES = ("const:0.005", "uniform:0.001:0.02", "exp:0.01", "lognormal:0.01:0.5")
# The world of t = 0 (links and gains as at the start): what the reference solver decides on.
STILL = {"static_topology": True, "stale_information": True}
TOPOLOGIES = ("complete", "line", "ring", "grid", "knn:3", "disk:60", "er:0.5")


@pytest.mark.parametrize("latency", LATENCIES)
@pytest.mark.parametrize("topology", TOPOLOGIES)
def test_perfect_channel_reaches_the_reference_decision(latency, topology):
    for seed in (1, 2):
        config = RunConfig(
            scenario=f"random:12x5:{seed}",
            topology=topology,
            latency=latency,
            seed=seed,
            fly=False,
            **STILL,
        )
        result = run(config)
        if len(result.sim.network.components) > 1:
            continue  # a random topology that came out disconnected says nothing here
        assert result.converged, result.end_reason
        assert result.assignment == result.reference
        assert result.to_json()["reference"]["matches"] is True


def test_paper_and_swarm_a_decide_as_the_reference_on_their_default_topologies():
    for name in ("paper", "swarmA"):
        result = run(RunConfig(scenario=name))
        assert result.converged
        assert result.assignment == solve_reference(result.problem).assignment
        assert result.evaluation.violations == ()
        assert result.sim.decision_time_s > 0


def _sub_problem(problem: AllocationProblem, rows: list[int]) -> AllocationProblem:
    return AllocationProblem(
        value=problem.value,
        required=problem.required,
        feasible=problem.feasible[rows],
        path_length_m=problem.path_length_m[rows],
        gain=problem.gain[rows],
        cost_per_m=problem.cost_per_m,
        uav_ids=tuple(problem.uav_ids[k] for k in rows),
        target_ids=problem.target_ids,
    )


def test_swarm_b_partition_each_component_decides_alone():
    result = run(RunConfig(scenario="swarmB"))
    doc = result.to_json()
    assert doc["network"]["components"] == [[1], [2, 3, 5], [4, 6]]
    assert doc["network"]["diameter"] is None
    assert not doc["converged"] and doc["end_reason"] == "disagreement"
    assert doc["agreement"]["views"] == 3
    # Three views, one per component: every side agreed within itself.
    assert [c["views"] for c in doc["agreement"]["per_component"]] == [1, 1, 1]
    assert doc["problems"] == [
        "3 different views of the decision; each of the 3 components of t = 0 agreed in itself"
    ]
    assert doc["agreement"]["decided_alone"] == [1]
    # Each component decides what the reference decides for its own UAVs alone (its members
    # time out waiting for the others once, mark them absent, and go on without them).
    problem = result.problem
    for component in result.sim.network.components:
        rows = list(component)
        sub = solve_reference(_sub_problem(problem, rows)).assignment
        assert tuple(result.assignment[k] for k in rows) == sub
    # What the partition did, from the UAVs' own decisions.
    counts = np.bincount([j for j in result.assignment if j is not None], minlength=5)
    over = {
        str(problem.target_ids[j]): int(n) for j, n in enumerate(counts) if n > problem.required[j]
    }
    under = {
        str(problem.target_ids[j]): int(n)
        for j, n in enumerate(counts)
        if 0 < n < problem.required[j]
    }
    assert doc["agreement"]["over_struck"] == over
    assert doc["agreement"]["under_struck"] == under
    assert over or under or doc["violations"]  # the split swarm does not decide cleanly


def test_total_loss_ends_within_the_bound_without_converging():
    result = run(RunConfig(scenario="paper", loss=1.0, until_s=30.0))
    doc = result.to_json()
    assert doc["converged"] is False
    assert doc["end_time_s"] <= 30.0
    assert doc["messages"]["receptions"] == 0
    assert doc["messages"]["dropped"] > 0
    assert doc["agreement"]["views"] == result.scenario.n_uavs  # everyone decided alone


def test_a_tight_time_bound_stops_the_run_and_says_so():
    result = run(RunConfig(scenario="paper", loss=1.0, until_s=0.5))
    assert not result.converged and result.end_reason == "time_bound"
    assert result.sim.end_s == pytest.approx(0.5)


def test_same_seed_same_json_and_different_seeds_differ_under_loss():
    def doc(seed):
        return json.dumps(run(RunConfig(scenario="paper", loss=0.3, seed=seed)).to_json())

    # the flight is part of the document and as reproducible as the rest

    assert doc(7) == doc(7)
    assert len({doc(seed) for seed in (1, 2, 3)}) == 3


def test_decision_time_grows_with_latency():
    times = [
        run(RunConfig(scenario="paper", latency=f"const:{s}", fly=False)).sim.decision_time_s
        for s in (0.001, 0.01, 0.05)
    ]
    assert times[0] < times[1] < times[2]


def test_loss_costs_messages_and_decision_time_and_up_to_60_percent_still_converges():
    """Measured (docs/studies.md, "Delay and loss sensitivity"): every seed converges up to
    60 % loss on paper; frames and decision time grow with loss, the lost records being asked
    for and sent again."""

    def runs(loss):
        return [
            run(RunConfig(scenario="paper", loss=loss, seed=s, fly=False, **STILL))
            for s in range(3)
        ]

    levels = [runs(p) for p in (0.0, 0.3, 0.6)]
    assert all(r.converged and r.assignment == r.reference for rs in levels for r in rs)
    frames = [np.mean([r.sim.counters.transmissions for r in rs]) for rs in levels]
    times = [np.mean([r.sim.decision_time_s for r in rs]) for rs in levels]
    assert frames[0] < frames[1] < frames[2]
    assert times[0] < times[1] < times[2]


def test_a_killed_uav_strikes_nothing_and_the_others_still_decide():
    result = run(RunConfig(scenario="paper", kills=((7, 0.0),)))
    doc = result.to_json()
    assert doc["killed_uavs"] == [7]
    assert all(7 not in team for team in doc["assignment"].values())
    assert doc["converged"] and doc["violations"] == []
    assert 7 not in doc["unassigned_uavs"]  # a killed UAV is not in reserve


def test_cbaa_on_a_perfect_channel_reaches_its_greedy_reference():
    result = run(RunConfig(scenario="random:12x5:3", protocol="cbaa", topology="complete"))
    assert result.converged
    assert result.assignment == result.reference


# --- the command line ------------------------------------------------------------------------


def test_cli_run_swarm_a_prints_a_summary_and_records_by_default(capsys, tmp_path):
    assert main(["run", "--topology", "swarmA"]) == 0
    out = capsys.readouterr().out
    assert "scenario swarmA: 6 UAVs, 5 targets" in out
    assert "converged at" in out and "G/G* =" in out
    (recording,) = (tmp_path / "runs").glob("swarmA_dcsdm_seed0_*.rrd")
    assert f"netsim view runs/{recording.name}" in out
    verify = subprocess.run(
        [str(Path(rerun_cli.__file__).parent / "rerun"), "rrd", "verify", str(recording)],
        capture_output=True,
        check=False,
    )
    assert verify.returncode == 0


@pytest.mark.parametrize("mac", ["aloha", "slotted-aloha"])
def test_summary_warns_when_every_reception_collides_and_not_otherwise(mac, capsys):
    # paper at the default constant latency, without the paced transport's jitter: every UAV
    # sends in step, so all frames overlap.
    argv = ["run", "--mac", mac, "--bitrate", "1e6", "--transport", "flood", "--no-record"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    (warning,) = [line for line in out.splitlines() if line.startswith("WARN:")]
    assert "100% of receptions collided" in warning and "every UAV decided alone" in warning
    assert " 0 receptions" in out
    assert main(["run", "--no-record"]) == 0
    assert "WARN" not in capsys.readouterr().out
    assert main(["run", "--mac", mac, "--bitrate", "1e6", "--no-record"]) == 0  # paced
    assert "WARN" not in capsys.readouterr().out


def test_summary_wall_time_counts_the_recording():
    result = run(RunConfig(scenario="swarmA"))
    document = result.to_json()
    assert f"wall time: {result.wall_s:.2f} s (engagement, simulation, optimum, flight)\n" in (
        summary(result, document) + "\n"
    )
    recorded = summary(result, document, recording_s=2.5)
    parts = "engagement, simulation, optimum, flight, recording"
    assert f"wall time: {result.wall_s + 2.5:.2f} s ({parts})" in recorded


def test_cli_default_recording_names_differ_by_settings_and_repeat_for_the_same(tmp_path, capsys):
    assert main(["run", "--topology", "swarmA"]) == 0
    assert main(["run", "--topology", "swarmA", "--latency", "const:0.02"]) == 0
    assert len(list((tmp_path / "runs").glob("swarmA_dcsdm_seed0_*.rrd"))) == 2
    capsys.readouterr()
    assert main(["run", "--topology", "swarmA"]) == 0
    assert "replaced" in capsys.readouterr().out
    assert len(list((tmp_path / "runs").glob("*.rrd"))) == 2


def test_cli_no_record_writes_nothing(tmp_path, capsys):
    assert main(["run", "--topology", "swarmA", "--no-record"]) == 0
    assert not (tmp_path / "runs").exists()
    assert "recording:" not in capsys.readouterr().out


def test_cli_json_document_has_the_documented_keys(capsys):
    assert main(["run", "--topology", "swarmB", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert isinstance(doc["converged"], bool)
    assert set(doc["messages"]) >= {"originated", "transmissions", "receptions", "dropped", "bytes"}
    assert set(doc["benefit"]) == {"G", "G_opt", "ratio", "eq18"}
    assert set(doc["network"]) == {
        *("nodes", "edges", "components", "diameter"),
        *("link_changes", "links_up", "links_down"),
    }
    assigned = [u for team in doc["assignment"].values() for u in team]
    assert sorted(assigned + doc["unassigned_uavs"]) == [1, 2, 3, 4, 5, 6]
    assert all(isinstance(v, str) for v in doc["violations"])


def test_cli_export_writes_the_seven_files(tmp_path, capsys):
    out = tmp_path / "exp"
    assert main(["run", "--scenario", "swarmA", "--export", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "decision.json",
        "engagement.csv",
        "metrics.json",
        "outcome.csv",
        "run.toml",
        "scenario.toml",
        "trajectories.csv",
    ]
    metrics = json.loads((out / "metrics.json").read_text())
    outcome = list(csv.DictReader((out / "outcome.csv").open()))
    assert [int(r["target"]) for r in outcome] == [t.id for t in get_scenario("swarmA").targets]
    for row in outcome:
        target = metrics["outcome"]["targets"][row["target"]]
        assert (row["struck"] == "True") == target["struck"]
        assert row["strikers"].split() == [str(u) for u in target["strikers"]]
    samples = list(csv.DictReader((out / "trajectories.csv").open()))
    assert set(samples[0]) == {
        "t_s",
        "uav",
        "x_m",
        "y_m",
        "z_m",
        "speed_mps",
        "yaw_rad",
        "pitch_rad",
    }
    steps = np.diff(sorted({float(r["t_s"]) for r in samples if r["uav"] == "1"}))
    assert steps.max() <= 0.05 + 1e-9
    assert {r["uav"] for r in samples} == {str(k) for k in range(1, 7)}
    rows = list(csv.DictReader((out / "engagement.csv").open()))
    assert len(rows) == 6 * 5
    assert set(rows[0]) == {"uav", "target", "feasible", "path_length_m", "t_min_s", "gain"}
    metrics = json.loads((out / "metrics.json").read_text())
    decision = json.loads((out / "decision.json").read_text())
    assert decision["assignment"] == metrics["assignment"]
    assert load_scenario(out / "scenario.toml") == resolve_scenario("swarmA")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--loss", "1.5"], "loss must be a probability in [0, 1], got 1.5"),
        (["--topology", "nosuch"], "nosuch"),
        (["--scenario", "/no/such/file.toml"], "/no/such/file.toml"),
        (["--latency", "bogus:1"], "bogus"),
        (["--kill", "99@1"], "no UAV 99"),
        (["--kill", "3"], "UAV@SECONDS"),
        (["--until", "-1"], "--until"),
        (["--topology", "swarmA", "--scenario", "paper"], "swarmA"),
    ],
)
def test_cli_bad_options_give_one_line_and_exit_2(argv, needle, capsys):
    assert main(["run", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("netsim: error:")
    assert needle in err[0]


def test_installed_console_entry_point_runs_and_fails_cleanly():
    ok = subprocess.run(
        [sys.executable, "-m", "netsim.cli", "run", "--topology", "swarmA", "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0 and json.loads(ok.stdout)["network"]["nodes"] == 6
    bad = subprocess.run(
        [sys.executable, "-m", "netsim.cli", "run", "--loss", "1.5"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2 and "Traceback" not in bad.stderr


def test_the_run_flies_its_decision_after_each_commit():
    doc = run(RunConfig(scenario="paper", latency="const:0.02")).to_json()
    assert set(doc["flight"]) == set(doc["assignment"])
    for target, metrics in doc["flight"].items():
        team = doc["assignment"][target]
        assert metrics["members"] == team
        assert metrics["arrival_spread_s"] <= 0.1
        assert metrics["min_impact_speed_mps"] >= metrics["required_impact_speed_mps"]
        assert metrics["max_miss_m"] <= 1.0
        # nobody strikes before the last member of its team has committed
        assert metrics["arrival_time_s"] > max(doc["commit_time_s"][str(u)] for u in team)


def test_a_slow_multi_hop_network_is_waited_for_not_cut_off():
    """200 ms per hop on paper's 10-hop graph: a round's records need ~2 s to cross it, more than
    the 1 s minimum round timeout. The agents learn the crossing time and wait (a fixed 1 s
    deadline made every such run disagree)."""
    result = run(RunConfig(scenario="paper", latency="const:0.2", loss=0.3, fly=False, **STILL))
    assert result.converged
    assert result.assignment == result.reference
    assert result.sim.decision_time_s > result.sim.network.diameter * 0.2


# --- the JSON document against its published schema ------------------------------------------

SCHEMA = json.loads((Path(__file__).parents[1] / "docs" / "run.schema.json").read_text())


@pytest.mark.parametrize(
    "argv",
    [
        ["--topology", "swarmA"],
        ["--topology", "swarmB", "--kill", "3@0.05"],
        ["--scenario", "swarmA", "--protocol", "cbaa", "--loss", "0.3", "--bitrate", "250000"],
        ["--scenario", "swarmA", "--protocol", "dcsdm-vector", "--seed", "7"],
        ["--scenario", "swarmA", *(f"--kill={uav}@0" for uav in range(1, 7))],
    ],
)
def test_json_document_follows_the_published_schema(argv, capsys, tmp_path):
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    assert main(["run", *argv, "--json", "--record", str(tmp_path / "r.rrd")]) == 0
    document = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator(SCHEMA).validate(document)
    assert document["netsim_version"] == netsim.__version__
    assert document["command_line"].startswith("netsim run ")


def test_schema_rejects_what_a_run_never_writes():
    jsonschema = pytest.importorskip("jsonschema")
    result = run(RunConfig(scenario="swarmA", topology="swarmA", fly=False))
    document = result.to_json()
    validator = jsonschema.Draft202012Validator(SCHEMA)
    validator.validate(document)  # the Python API's document (no command line, no flight)
    for broken in (
        {**document, "converged": "yes"},
        {**document, "end_reason": "finished"},
        {**document, "surprise": 1},
        {k: v for k, v in document.items() if k != "end_reason"},
        {**document, "assignment": {"1": [0]}},  # ids count from 1
    ):
        assert not validator.is_valid(broken)


def test_export_then_config_repeats_the_run_exactly(tmp_path, capsys):
    """Every option of a run survives ``--export`` -> ``--config`` (one option of each kind)."""
    options = ["--scenario", "swarmB", "--loss", "0.2", "--kill", "3@0.05", "--seed", "4"]
    options += ["--bitrate", "250000", "--latency", "uniform:0.002:0.01", "--mtu", "256"]
    options += ["--round-timeout", "0.5", "--resend-interval", "0.02", "--until", "60"]
    options += ["--burst", "ge:0.05:0.3:0.9", "--latency-per-link", "--processing", "0.001"]
    options += ["--cut", "2-3@0.01:0.03", "--jam", "0,0,20@0.02", "--stale-information"]
    options += ["--static-topology"]
    out = tmp_path / "exp"
    assert main(["run", *options, "--export", str(out), "--no-record", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    assert main(["run", "--config", str(out / "run.toml"), "--no-record", "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    differ = {k for k in first if first[k] != again[k]}
    assert differ == {"command_line", "config", "scenario_source"}
    assert {k for k in first["config"] if first["config"][k] != again["config"][k]} == {"scenario"}
    assert again["config"]["scenario"] == str((out / "scenario.toml").resolve())
    assert again["run_digest"] == first["run_digest"]  # the run is named by its content
    # an option on the command line wins over the file's
    assert (
        main(["run", "--config", str(out / "run.toml"), "--seed", "5", "--no-record", "--json"])
        == 0
    )
    assert json.loads(capsys.readouterr().out)["seed"] == 5


def test_the_radio_options_reach_the_run_file_the_json_and_the_summary(tmp_path, capsys):
    """--cw-counting and --capture: in the JSON's config and channel, named in the summary's
    settings, and repeated by the exported run file."""
    options = ["--mac", "csma", "--bitrate", "1000000", "--latency", "const:0.0001"]
    options += ["--cw-counting", "bianchi", "--capture", "none"]
    out = tmp_path / "exp"
    assert main(["run", *options, "--export", str(out), "--no-record", "--json"]) == 0
    first = json.loads(capsys.readouterr().out)
    for where in (first["config"], first["channel"]):
        assert (where["cw_counting"], where["capture"]) == ("bianchi", "none")
    assert 'cw_counting = "bianchi"' in (out / "run.toml").read_text()
    assert main(["run", "--config", str(out / "run.toml"), "--no-record", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["run_digest"] == first["run_digest"]
    assert main(["run", *options, "--no-record"]) == 0
    (settings,) = [s for s in capsys.readouterr().out.splitlines() if s.startswith("settings: ")]
    assert "cw counting bianchi" in settings and "capture none" in settings


def test_an_edited_scenario_under_the_same_name_records_elsewhere(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    edited = tmp_path / "swarmB.toml"
    text = dump_scenario(resolve_scenario("swarmB"))
    edited.write_text(text.replace("value = 200.0", "value = 210.0", 1))
    assert main(["run", "--topology", "swarmB"]) == 0
    assert main(["run", "--scenario", str(edited), "--topology", "swarmB"]) == 0
    names = sorted(p.name for p in (tmp_path / "runs").glob("swarmB_dcsdm_seed0_*.rrd"))
    assert len(names) == 2


def test_views_within_a_component_tell_a_split_swarm_from_one_that_disagrees_inside():
    # Connected, but 85 % loss: the one component itself ends with many views.
    doc = run(RunConfig(loss=0.85, fly=False)).to_json()
    assert doc["end_reason"] == "disagreement" and len(doc["network"]["components"]) == 1
    (component,) = doc["agreement"]["per_component"]
    assert component["views"] == doc["agreement"]["views"] > 1
    assert doc["problems"] == [f"{component['views']} different views of the decision"]
