"""``netsim view``: what it starts, what it prints, and that it listens on loopback only."""

from __future__ import annotations

import argparse
import os
import socket
import subprocess

import pytest
import rerun as rr

import netsim.commands.view as view
from netsim.errors import UserError

RERUN = view.rerun_binary()


@pytest.fixture
def recording(tmp_path):
    """Any file will do: the viewer itself is never started here."""
    path = tmp_path / "run.rrd"
    path.write_bytes(b"RRF2")
    return path


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="netsim")
    view.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser.parse_args(["view", *argv])


def test_view_missing_file_is_a_user_error(tmp_path):
    args = _args(str(tmp_path / "nope.rrd"))
    with pytest.raises(UserError, match="no recording at"):
        args.func(args)


@pytest.mark.parametrize(
    ("env", "platform", "expected"),
    [
        ({}, "linux", False),
        ({"DISPLAY": ":0"}, "linux", True),
        ({"WAYLAND_DISPLAY": "wayland-0"}, "linux", True),
        ({"DISPLAY": ":0", "CI": "true"}, "linux", False),
        ({"DISPLAY": ":0", "CI": "false"}, "linux", True),
        ({}, "darwin", True),
        ({"CI": "1"}, "win32", False),
    ],
)
def test_has_display(env, platform, expected):
    assert view.has_display(env, platform) is expected


def test_free_ports_are_distinct_and_can_be_bound_on_loopback():
    ports = view.free_ports(3)
    assert len(set(ports)) == 3
    for port in ports:
        with socket.socket() as probe:
            probe.bind((view.LOOPBACK, port))  # raises if something holds it


def test_view_without_display_prints_loopback_commands_with_free_ports(
    recording, monkeypatch, capsys
):
    for name in ("DISPLAY", "WAYLAND_DISPLAY", "CI"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setattr(view.sys, "platform", "linux")

    def refuse(*args, **kwargs):
        raise AssertionError("must not start a viewer without a display")

    monkeypatch.setattr(view.subprocess, "run", refuse)
    monkeypatch.setattr(view, "free_ports", lambda count: [40001, 40002][:count])
    args = _args(str(recording))
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert f"    rerun {recording} --bind 127.0.0.1 --port auto\n" in out
    assert f"{recording} --web-viewer --bind 127.0.0.1 --web-viewer-port 40001 --port 40002" in out
    assert "ssh -L 40001:127.0.0.1:40001 -L 40002:127.0.0.1:40002" in out
    assert rr.__version__ in out
    assert "0.0.0.0" not in out


def test_view_with_display_starts_the_installed_viewer_on_loopback(recording, monkeypatch):
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.delenv("CI", raising=False)
    started = []

    def fake_run(command, check):
        started.append(command)
        return subprocess.CompletedProcess(command, 3)

    monkeypatch.setattr(view.subprocess, "run", fake_run)
    args = _args(str(recording))
    assert args.func(args) == 3
    ((binary, path, *options),) = started
    assert (binary, path) == (RERUN, str(recording))
    assert options[:3] == ["--bind", "127.0.0.1", "--port"]
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", int(options[3])))  # the port it was given is free
    assert os.access(RERUN, os.X_OK)
