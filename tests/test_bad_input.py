"""Bad input, across every command: one ``netsim: error: ...`` line, exit 2, no work done.

Each case names the command line and a phrase the error must contain. The commands'
work functions are replaced by ones that fail the test, so a case passes only if the
input is refused *before* any run starts (and before any output is prepared).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

import pytest

import analysis.compare
import analysis.sweep
import netsim.commands.run
from analysis.sweep import SweepSpec, check_points, run_sweep
from netsim.cli import build_parser, main
from scenarios.builtin import get_scenario
from scenarios.loader import (
    MAX_FILE_BYTES,
    MAX_TOML_DEPTH,
    ScenarioError,
    check_toml_depth,
    dump_scenario,
)

# A small valid scenario whose fields the file cases break one at a time.
SCENARIO = dump_scenario(get_scenario("swarmA"))


def _edited(old: str, new: str) -> str:
    assert old in SCENARIO
    return SCENARIO.replace(old, new, 1)


FILES = {
    "afile": "just text\n",
    "far.toml": _edited("[40.0, -50.0, 50.0]", "[1e308, -50.0, 50.0]"),
    "huge_required.toml": _edited("required = 2", "required = 99999999999999999999"),
    "huge_value.toml": _edited("value = 200.0", "value = 1e308"),
    "nan.toml": _edited("speed_mps = 10.0", "speed_mps = nan"),
    "malformed.toml": "[scenario\nname = 'x'\n",
    "bad_run.toml": "[run\n",
    "unknown_key.toml": "[run]\nspeed = 1\n",
    "wrong_type.toml": "[run]\nloss = 'high'\n",
    "bad_kill.toml": "[run]\nkills = [[3]]\n",
    "bad_cuts.toml": "[run]\ncuts = [1]\n",
    "existing.rrd": "an earlier recording\n",
    "export/run.toml": "[run]\n",
    "compared/compare.csv": "size,trial\n",
    "corrupt/sweep.parquet": "not parquet\n",
    # Nested past MAX_TOML_DEPTH (and past tomllib's recursion limit), as scenario and run.
    "deep.toml": "x = " + "[" * 5000 + "]" * 5000 + "\n",
    "deep_run.toml": "[run]\nkills = " + "[" * 5000 + "]" * 5000 + "\n",
}
LONG = "n" * 300  # a file name longer than any file system takes (255 bytes)


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory) -> Path:
    """A real (two-run) sweep, for the ``plot`` cases that need one."""
    out = tmp_path_factory.mktemp("sweep")
    spec = SweepSpec(scenario=("swarmA",), latency=("const:0.005",), loss=(0.0, 0.3), seed=(0,))
    run_sweep(spec, out, progress=False)
    return out


@pytest.fixture
def world(tmp_path, monkeypatch, finished_sweep):
    """A working directory holding :data:`FILES`; running anything fails the test."""
    monkeypatch.chdir(tmp_path)
    for name, text in FILES.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    spec = SweepSpec(scenario=("swarmA",), loss=(0.0,), seed=(0,))
    (tmp_path / "corrupt" / "spec.json").write_text(json.dumps(spec.to_json()))
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir.toml").mkdir()
    os.mkfifo(tmp_path / "fifo.toml")  # opening it for reading would wait for a writer
    with open(tmp_path / "big.toml", "wb") as big:  # a comment just past the size bound
        big.write(b"#" * (MAX_FILE_BYTES + 1))

    def no_work(*args, **kwargs):
        raise AssertionError("bad input must be refused before any work starts")

    monkeypatch.setattr(netsim.commands.run, "run", no_work)
    monkeypatch.setattr(analysis.sweep, "run", no_work)
    monkeypatch.setattr(analysis.compare.tasks, "run_task", no_work)
    return {"sweep": str(finished_sweep)}


CASES = [
    # --- netsim run: channel and protocol options
    ("run --loss 1.5", "loss must be a probability in [0, 1], got 1.5"),
    ("run --loss nan", "loss"),
    ("run --loss abc", "run: argument --loss: invalid float value: 'abc'"),
    ("run --latency bogus:1", "bogus"),
    ("run --latency const:-1", "latency"),
    ("run --bitrate 0", "bitrate"),
    ("run --bitrate fast", "expected bit/s or inf"),
    ("run --burst ge:x", "burst"),
    ("run --burst ''", "argument --burst: is empty"),
    ("run --processing -1", "--processing must be a finite number of seconds >= 0"),
    ("run --mtu 10", "--mtu must be 64 to 65535 bytes, got 10"),
    ("run --ttl 3", "--ttl and --routing"),
    ("run --protocol cbaa --routing shortest", "cbaa sends one-hop frames"),
    ("run --protocol nosuch", "invalid choice: 'nosuch'"),
    ("run --until -1", "--until"),
    ("run --until nan", "--until"),
    ("run --round-timeout 0", "--round-timeout must be a finite number of seconds >= 0.001"),
    ("run --resend-interval inf", "--resend-interval"),
    ("run --seed -1", "--seed must be an integer >= 0, got -1"),
    ("run --seed one", "invalid int value: 'one'"),
    # --- scenario and topology
    ("run --topology nosuch", "nosuch"),
    ("run --topology ''", "argument --topology: is empty"),
    ("run --topology disk:-3", "disk"),
    ("run --topology swarmA --scenario paper", "swarmA"),
    ("run --scenario nosuch", "unknown scenario 'nosuch'"),
    ("run --scenario ''", "argument --scenario: is empty"),
    ("run --scenario /no/such/file.toml", "/no/such/file.toml"),
    ("run --scenario random:100000x1", "has 100000 UAVs; at most 5000 are supported"),
    ("run --scenario random:10x2000", "has 2000 targets; at most 1000 are supported"),
    ("run --scenario random:0x3", "n_uavs: must be an integer >= 1"),
    ("run --scenario far.toml", "position_m[x]: must be a coordinate within +-1e+06 m"),
    ("run --scenario huge_required.toml", "required: must be an integer in [1, 5000]"),
    ("run --scenario huge_value.toml", "value: must be a positive number <= 1e+09"),
    ("run --scenario nan.toml", "speed_mps: must be a finite number, got nan"),
    ("run --scenario malformed.toml", "invalid TOML"),
    # --- kills
    ("run --kill 99@1", "no UAV 99"),
    ("run --kill 3", "UAV@SECONDS"),
    ("run --kill 3@-1", "UAV@SECONDS"),
    ("run --kill 3@1 --kill 3@2", "--kill names UAV 3 twice"),
    # --- medium access
    ("run --mac csma", "--mac csma needs a finite --bitrate"),
    ("run --mac tdma", "invalid choice: 'tdma'"),
    ("run --mac aloha --bitrate 1e6 --latency-per-link", "--latency-per-link would give"),
    ("run --mac slotted-aloha --bitrate 1e6 --slot 0", "slot_s must be a positive number"),
    ("run --mac csma --bitrate 1e6 --cw 0", "cw_slots must be an integer in [1, 1048576]"),
    ("run --mac csma --bitrate 1e6 --difs -1", "difs_s must be a finite number of seconds"),
    ("run --mac csma --bitrate 1e6 --retry-limit 3", "dcsdm sends only broadcasts"),
    ("run --mac csma --bitrate 1e6 --sensing-range 300", "--sensing-range needs a shared medium"),
    ("run --mac csma --bitrate 1e6 --cw-counting edca", "invalid choice: 'edca'"),
    ("run --mac csma --bitrate 1e6 --capture last", "invalid choice: 'last'"),
    (
        "run --mac csma --bitrate 1e6 --reception logdistance --capture none",
        "--capture is the disk model's rule",
    ),
    (
        "run --mac csma --bitrate 1e6 --reception logdistance --sensing-range -5",
        "sensing_range_m must be a positive number of metres",
    ),
    # --- reception
    ("run --fading rayleigh", "--fading needs --reception logdistance"),
    ("run --topology radio", "--topology radio needs --reception logdistance"),
    ("run --reception foo", "invalid choice: 'foo'"),
    ("run --reception logdistance --fading nakagami:x", "fading must be none, rayleigh or"),
    ("run --reception logdistance --path-loss-exponent 0", "path_loss_exponent must be"),
    ("run --reception logdistance --noise nan", "noise_dbm must be a finite number"),
    # --- link faults
    ("run --cut 1-2", "--cut expects A-B@T1[:T2]"),
    ("run --cut 1-99@0", "no UAV 99"),
    ("run --cut 2-2@0", "two different UAVs"),
    ("run --cut 1-2@soon", "got a time 'soon'"),
    ("run --cut 1-2@0.5:0.1", "0 <= T1 < T2"),
    ("run --cut 1-2@-1", "0 <= T1 < T2"),
    ("run --jam 0,0@1", "--jam expects X,Y,R@T1[:T2]"),
    ("run --jam 0,0,5", "--jam expects X,Y,R@T1[:T2]"),
    ("run --jam 0,0,-5@0", "radius must be a finite distance > 0 m"),
    ("run --jam nan,0,5@0", "centre must be finite"),
    ("run --jam 0,0,5@nan", "0 <= T1 < T2"),
    ("run --config bad_cuts.toml", "[run].cuts items are strings"),
    ("run --restrike-detection 1e9", "--restrike-detection must be a number of seconds in [0, 60]"),
    ("run --restrike-detection nan", "--restrike-detection must be a number of seconds in [0, 60]"),
    ("run --restrike-detection -1", "--restrike-detection must be a number of seconds in [0, 60]"),
    # --- outputs, checked before the run
    ("run --record afile/x.rrd", "afile is a file, not a directory"),
    ("run --export afile/sub", "afile is a file, not a directory"),
    ("run --record /proc/netsim/x.rrd", "cannot create the directory"),
    ("run --record /proc/x.rrd", "cannot write it"),
    ("run --record adir", "is a directory"),
    ("run --record existing.rrd", "exists (--force to overwrite it)"),
    ("run --export export", "holds an earlier run (run.toml)"),
    ("run --export /proc/netsim", "cannot create the directory"),
    ("run --export afile", "afile is a file, not a directory"),
    # --- run files
    ("run --config /no/such/run.toml", "cannot read it"),
    ("run --config bad_run.toml", "not a TOML run file"),
    ("run --config unknown_key.toml", "[run].speed is not an option"),
    ("run --config wrong_type.toml", "[run].loss must be int or float, got 'high'"),
    ("run --config bad_kill.toml", "kills items are [UAV id, seconds]"),
    # --- netsim scenarios
    ("scenarios show nosuch", "unknown scenario 'nosuch'"),
    ("scenarios show nan.toml", "speed_mps: must be a finite number"),
    ("scenarios show random:100000x1", "at most 5000"),
    # --- netsim sweep: every value of every axis is checked before the first run
    ("sweep --loss 0,1.5 --out s", "--loss values must be probabilities in [0, 1], got 1.5"),
    ("sweep --latency const:0.005,bogus:1 --out s", "bogus:1"),
    ("sweep --topology ring,nosuch --out s", "nosuch"),
    ("sweep --scenario paper,random:100000x2 --out s", "at most 5000"),
    ("sweep --scenario paper,nosuch --out s", "unknown scenario 'nosuch'"),
    ("sweep --protocol dcsdm,nosuch --out s", "--protocol 'nosuch'"),
    ("sweep --seeds 0 --out s", "--seeds must be in [1, 1000000]"),
    ("sweep --bitrate fast --out s", "--bitrate expects numbers"),
    ("sweep --loss 0,,0.1 --out s", "--loss has an empty item"),
    ("sweep --ttl 3 --out s", "--ttl and --routing"),
    ("sweep --workers 0 --out s", "--workers must be an integer in [1, 512], got 0"),
    ("sweep --out afile", "afile"),
    # --- netsim plot
    ("plot afile", "not a sweep output directory"),
    ("plot /no/such/dir", "not a sweep output directory"),
    ("plot corrupt", "not a readable Parquet file"),
    ("plot {sweep} --format bmpx", "--format 'bmpx': not an image format"),
    ("plot {sweep} --format ,", "--format names no image format"),
    ("plot {sweep} --figures afile/figs", "afile"),
    # --- netsim compare
    ("compare --sizes 100000x1 --workers 1", "has 100000 UAVs; at most 5000"),
    ("compare --sizes 3x --workers 1", "--sizes expects NUxNT"),
    ("compare --sizes 4x2,4x2 --workers 1", "--sizes repeats a size"),
    ("compare --trials 0 --workers 1", "--trials must be an integer >= 1"),
    ("compare --out afile --workers 1", "is a file, not a directory"),
    ("compare --out compared --workers 1", "holds an earlier comparison (compare.csv)"),
    ("compare --workers 0 --out c", "--workers must be an integer in [1, 512], got 0"),
    # --- netsim view, and the top level
    ("view /no/such.rrd", "no recording at /no/such.rrd"),
    ("view adir", "no recording at adir"),
    ("view", "the following arguments are required: FILE.rrd"),
    ("nosuch", "invalid choice: 'nosuch'"),
    ("", "the following arguments are required: COMMAND"),
    # --- input files: only regular files, read up to a bound, nested within a bound
    ("run --scenario /dev/zero", "/dev/zero: cannot read scenario file: is a special file"),
    ("run --config /dev/zero", "--config /dev/zero: is a special file, not a regular file"),
    ("sweep --scenario /dev/zero --out s", "/dev/zero: cannot read scenario file: is a special"),
    ("scenarios show /dev/zero", "/dev/zero: cannot read scenario file: is a special"),
    ("run --scenario fifo.toml", "fifo.toml: cannot read scenario file: is a special file"),
    ("run --config fifo.toml", "--config fifo.toml: is a special file"),
    ("run --scenario adir.toml", "adir.toml: cannot read scenario file: is a directory"),
    ("run --config adir", "--config adir: is a directory, not a regular file"),
    ("run --scenario big.toml", "big.toml: cannot read scenario file: is larger than 8 MiB"),
    ("run --config big.toml", "--config big.toml: is larger than 8 MiB"),
    ("run --scenario deep.toml", f"nested deeper than {MAX_TOML_DEPTH} levels"),
    ("run --config deep_run.toml", f"nested deeper than {MAX_TOML_DEPTH} levels"),
    ("scenarios show deep.toml", "line 1: arrays or tables nested deeper than"),
    # --- counts: every one has an upper bound
    (f"compare --no-pso --workers 1 --trials {10**30}", "a comparison holds at most 1000000"),
    ("compare --trials 20000 --workers 1 --out c", "a comparison holds at most 1000000"),
    (f"sweep --seeds {10**30} --out s", "--seeds must be in [1, 1000000]"),
    ("sweep --seeds 600000 --loss 0,0.1 --latency const:0.1 --out s", "the grid has 1200000 runs"),
    ("sweep --workers 100000 --out s", "--workers must be an integer in [1, 512]"),
    ("run --mtu 100000", "--mtu must be 64 to 65535 bytes"),
    ("run --mac csma --bitrate 1e6 --cw 2000000", "cw_slots must be an integer in [1,"),
    # --- empty strings are refused, never read as "absent"
    ("run --record ''", "run: argument --record: is empty"),
    ("run --export ''", "run: argument --export: is empty"),
    ("run --config ''", "run: argument --config: is empty"),
    ("run --kill ''", "run: argument --kill: is empty"),
    ("sweep --out ''", "sweep: argument --out: is empty"),
    ("compare --out '' --workers 1", "compare: argument --out: is empty"),
    ("plot {sweep} --figures ''", "plot: argument --figures: is empty"),
    # --- abbreviations are not guesses
    ("sweep --seed 1 --out s", "unrecognized arguments: --seed 1"),
    ("run --scen paper", "unrecognized arguments: --scen paper"),
    ("compare --trial 3 --workers 1", "unrecognized arguments: --trial 3"),
    # --- a value that starts with a minus sign is a value, and is judged as one
    ("run --jam -61.2,40,-100@0", "radius must be a finite distance > 0 m"),
    ("run --jam -.5,40,100@-1", "0 <= T1 < T2"),
    # --- sweep refuses what run refuses
    ("sweep --protocol cbaa --relay backbone --out s", "--relay chooses which DCSDM agents"),
    # --- outputs that cannot be written, found before the run
    (f"run --record {LONG}.rrd", "cannot write it (File name too long)"),
    (f"run --export {LONG}", "--export"),
    (f"run --scenario {LONG}", "unknown scenario"),
    ("run --record /dev/full --force", "--record /dev/full: not a regular file"),
    (f"sweep --out {LONG}", "File name too long"),
    (f"compare --out {LONG} --workers 1", "File name too long"),
    (f"plot {LONG}", "File name too long"),
    (f"view {LONG}.rrd", "File name too long"),
    ("run --export adir", "--export adir: exists; --force to write into it"),
]


def _argv(line: str, world: dict[str, str]) -> list[str]:
    """Split a case's command line as a shell would ('' is an empty argument)."""
    import shlex

    return shlex.split(line.format(**world))


def test_the_matrix_covers_every_command():
    commands = {line.split()[0] if line else "" for line, _ in CASES}
    assert {"run", "scenarios", "sweep", "plot", "compare", "view"} <= commands
    assert len(CASES) >= 40


@pytest.mark.parametrize(("line", "needle"), CASES, ids=[line or "(none)" for line, _ in CASES])
def test_bad_input_is_one_line_and_exit_2(line, needle, world, capsys):
    before = sorted(p.relative_to(Path.cwd()) for p in Path.cwd().rglob("*"))
    status = main(_argv(line, world))
    out, err = capsys.readouterr()
    assert status == 2, (out, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("netsim: error: "), err
    assert needle in lines[0]
    assert out == ""
    after = sorted(p.relative_to(Path.cwd()) for p in Path.cwd().rglob("*"))
    assert after == before, "a refused command must leave no files behind"


def test_a_timer_above_the_old_hidden_maximum_runs(tmp_path, monkeypatch, capsys):
    """``--round-timeout 11`` once hit a hidden 10 s cap with a traceback; it is a valid
    (slow-to-give-up) timer, so the run goes ahead and converges."""
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--round-timeout", "11", "--topology", "swarmA", "--no-record", "--json"]
    assert main(argv) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["config"]["round_timeout_s"] == 11.0
    assert document["converged"] is True


def test_the_depth_bound_counts_brackets_outside_strings_and_comments_only():
    check_toml_depth("kills = " + "[" * MAX_TOML_DEPTH + "]" * MAX_TOML_DEPTH)
    quoted = "a = '" + "[" * 40 + "' # " + "{" * 40 + '\nb = """\n' + "[" * 40 + '\n"""\n'
    check_toml_depth(quoted + 'c = "\\"[[[["\n')
    with pytest.raises(ScenarioError, match="line 5: arrays or tables nested deeper than 16"):
        check_toml_depth(quoted + "c = " + "[" * (MAX_TOML_DEPTH + 1))


def test_the_size_bound_holds_the_largest_scenario_ten_times():
    """:data:`MAX_FILE_BYTES`' reason: every scenario the bounds allow fits ten times over."""
    largest = dump_scenario(get_scenario("random:5000x1000:1")).encode()
    assert 10 * len(largest) < MAX_FILE_BYTES


def test_sweep_refuses_what_run_refuses(world, capsys):
    """One shared check (``netsim.runner.checks.check_protocol_options``): an option no protocol
    of the sweep reads is refused with run's message; one some protocol reads is taken."""
    refused = ["--protocol", "cbaa", "--relay", "backbone"]
    assert main(["run", *refused]) == 2
    run_error = capsys.readouterr().err
    assert main(["sweep", *refused, "--out", "s"]) == 2
    sweep_error = capsys.readouterr().err
    assert "--relay chooses which DCSDM agents" in run_error
    assert sweep_error == run_error
    points = SweepSpec(protocol=("dcsdm", "cbaa"), loss=(0.0,), seed=(0,)).points()
    base = dataclasses.replace(SweepSpec().base, relay="backbone")
    check_points(points, base)  # dcsdm reads --relay: the mixed grid is valid


def test_a_value_starting_with_a_minus_sign_is_a_value(tmp_path, monkeypatch, capsys):
    """The README's own form ``--jam -61.2,40,100@0``, not only ``--jam=-61.2,...``."""
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--topology", "swarmA", "--no-record", "--json"]
    argv += ["--jam", "-61.2,40,100@0", "--tx-power", "-5", "--noise", "-90"]
    assert main(argv) == 0
    config = json.loads(capsys.readouterr().out)["config"]
    assert config["jams"] == ["-61.2,40,100@0"]
    assert (config["tx_power_dbm"], config["noise_dbm"]) == (-5.0, -90.0)


def test_no_parser_takes_abbreviations():
    parsers = list(build_parser().commands.values())
    while parsers:
        parser = parsers.pop()
        assert parser.allow_abbrev is False, parser.prog
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                parsers.extend(action.choices.values())


def test_a_short_difs_is_taken_where_nothing_is_acknowledged(tmp_path, monkeypatch, capsys):
    """SIFS must undercut DIFS only for acknowledged unicasts (``--routing shortest``),
    which no shipped protocol sends: a DIFS under the 10 us SIFS is theirs to choose."""
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--topology", "swarmA", "--no-record", "--json", "--mac", "csma"]
    assert main([*argv, "--bitrate", "1e6", "--difs", "5e-6"]) == 0
    assert json.loads(capsys.readouterr().out)["config"]["difs_s"] == 5e-6


def test_a_sweep_row_is_a_few_kilobytes(finished_sweep):
    """:data:`analysis.sweep.MAX_RUNS`' reason: rows are held in memory, a few kB each."""
    rows = (finished_sweep / "rows.jsonl").read_bytes().splitlines()
    assert rows and all(1_000 < len(row) < 10_000 for row in rows)
