"""Conventions every command keeps: --version, --quiet, --strict, progress only on a
terminal, a fast --help, a summary that hides no setting, no orphan workers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

import netsim
from netsim.cli import main

HEAVY = ("scipy", "matplotlib", "rerun", "pyarrow", "tqdm", "dask", "distributed")


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"netsim {netsim.__version__}"


def test_help_imports_no_heavy_library():
    probe = textwrap.dedent(
        """
        import contextlib, io, sys
        from netsim.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["--help"]) == 0
            for command in ("run", "sweep", "compare", "plot", "view", "scenarios"):
                assert main([command, "--help"]) == 0
        print(" ".join(sorted({m.split(".")[0] for m in sys.modules})))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    loaded = set(done.stdout.split())
    assert "netsim" in loaded
    assert loaded.isdisjoint(HEAVY), loaded & set(HEAVY)


def test_run_on_paper_imports_only_what_it_uses(tmp_path):
    # Decide, score against G*, fly and record, as the Quickstart does: scipy (a third of a
    # second to import) is used by none of it, nor is another command's module.
    probe = textwrap.dedent(
        f"""
        import contextlib, io, sys
        from netsim.cli import main
        with contextlib.redirect_stdout(io.StringIO()):
            assert main(["run", "--record", {str(tmp_path / "a.rrd")!r}]) == 0
        print(" ".join(sorted(sys.modules)))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=300
    )
    loaded = set(done.stdout.split())
    assert {"rerun", "netsim.recording", "analysis.optimum"} <= loaded  # it did record, score
    assert not any(m == "scipy" or m.startswith("scipy.") for m in loaded)
    assert not {"netsim.commands.compare", "analysis.compare"} & loaded


def test_strict_exits_3_when_the_run_did_not_converge(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--topology", "swarmB", "--no-record", "--quiet"]
    assert main(argv) == 0  # without --strict a failed decision is a result, not an error
    assert main([*argv, "--strict"]) == 3
    assert main(["run", "--topology", "swarmA", "--no-record", "--quiet", "--strict"]) == 0
    assert capsys.readouterr() == ("", "")  # --quiet: nothing but errors


def test_summary_names_every_non_default_setting_and_every_kill(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    argv = ["run", "--topology", "swarmA", "--no-record", "--burst", "ge:0.05:0.3:0.9"]
    argv += ["--bitrate", "250000", "--processing", "0.001", "--kill", "2@0.5", "--mtu", "512"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    (settings,) = [line for line in out.splitlines() if line.startswith("settings: ")]
    for shown in ("burst ge:0.05:0.3:0.9", "bitrate 250000.0 bit/s", "processing 0.001 s"):
        assert shown in settings
    assert "mtu 512 B" in settings
    assert "killed: UAV 2 at 0.5 s" in out
    assert "reserve: UAV 2" not in out and "reserve: " not in out.split("killed:")[0]
    assert "of receptions)" in out  # losses as a share, beside the count


def test_sweep_draws_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path):
    out = tmp_path / "s"
    command = [sys.executable, "-m", "netsim.cli", "sweep", "--scenario", "swarmA"]
    command += ["--loss", "0,0.2", "--latency", "const:0.005", "--seeds", "1", "--workers", "1"]
    done = subprocess.run(
        [*command, "--out", str(out)], capture_output=True, text=True, check=True, timeout=300
    )
    assert "\r" not in done.stderr and "sweep:" not in done.stderr
    assert done.stdout.startswith("2 runs, ")
    quiet = subprocess.run(
        [*command, "--out", str(out), "--quiet"], capture_output=True, text=True, check=True
    )
    assert quiet.stdout == "" and quiet.stderr == ""


def test_default_sweep_directories_differ_by_grid(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    base = ["sweep", "--scenario", "swarmA", "--latency", "const:0.005", "--seeds", "1"]
    assert main([*base, "--loss", "0", "--workers", "1"]) == 0
    assert main([*base, "--loss", "0.1", "--workers", "1"]) == 0  # once refused: runs/sweep
    assert len(list((tmp_path / "runs").glob("sweep-*/sweep.csv"))) == 2
    assert main([*base, "--loss", "0", "--workers", "1"]) == 0  # the same grid resumes
    assert len(list((tmp_path / "runs").iterdir())) == 2
    assert "1 runs" in capsys.readouterr().out


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL")
def test_pool_workers_exit_when_their_parent_is_killed(tmp_path):
    """``kill -9`` gives a sweep no chance to stop its pool; the workers notice alone."""
    parent = textwrap.dedent(
        """
        import os, time
        from analysis.sweep import open_executor

        with open_executor(2) as pool:
            futures = [pool.submit(time.sleep, 60) for _ in range(2)]
            time.sleep(1.0)
            print(" ".join(str(pid) for pid in pool._processes), flush=True)
            os.kill(os.getpid(), 9)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", parent], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == -signal.SIGKILL
    workers = [int(pid) for pid in done.stdout.split()]
    assert len(workers) == 2
    # A guard that keeps a worker that never exits from hanging the suite, not a speed
    # claim: a worker checks its parent every 0.5 s (ORPHAN_CHECK_S), so it is gone long before.
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not any(_alive(pid) for pid in workers)


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, exited but not yet reaped, counts as gone)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().split()[2] != "Z"
    except FileNotFoundError:
        return False
    except OSError:  # not Linux: fall back to a signal probe
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        return True


def test_json_with_quiet_still_prints_the_document(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "--topology", "swarmA", "--no-record", "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["scenario"] == "swarmA"


def test_a_reader_that_went_away_gets_no_traceback(tmp_path):
    """``netsim run | head`` closes the pipe early: exit quietly, as ``cat`` does."""
    read_end, write_end = os.pipe()
    os.close(read_end)  # gone before netsim writes a byte, so its first write fails
    try:
        done = subprocess.run(
            [sys.executable, "-m", "netsim.cli", "run", "--no-record"],
            stdout=write_end,
            stderr=subprocess.PIPE,
            text=True,
            cwd=tmp_path,
            timeout=600,
        )
    finally:
        os.close(write_end)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
