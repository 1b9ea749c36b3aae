"""``netsim view FILE.rrd``: open a recording in the Rerun viewer, or say how to.

The viewer is the ``rerun`` binary shipped inside the installed ``rerun-sdk`` (package
``rerun_cli``), so the viewer always matches the SDK that wrote the file. With a display
(``DISPLAY`` or ``WAYLAND_DISPLAY`` set on Linux; always on macOS and Windows) and not
under CI, the native viewer is started and ``netsim view`` returns when it is closed,
with its exit status. Otherwise nothing is started: the command prints the two ways to
open the file -- the native viewer on a machine with a display, and the web viewer
served from this one -- and exits 0.

The viewer also runs a gRPC server, by default on every interface (0.0.0.0) at port
9876; and if that port is taken, the viewer hands the recording to whatever holds it
(possibly someone else's viewer). So every viewer this command starts or prints is
bound to 127.0.0.1 and given ports that were free a moment before (:func:`free_ports`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import socket
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path

from netsim.commands.values import nonempty
from netsim.errors import UserError

LOOPBACK = "127.0.0.1"
"""The only address a viewer started or suggested here listens on."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``view FILE.rrd`` on the CLI's subparsers ``sub``."""
    p = sub.add_parser(
        "view",
        help="open a recording (.rrd) in the Rerun viewer",
        description="Open a recording written by netsim in the Rerun viewer of the installed "
        "rerun-sdk. Without a display (or under CI) print how to open it instead.",
    )
    p.add_argument("file", type=nonempty, metavar="FILE.rrd", help="the recording to open")
    p.set_defaults(func=run)


def rerun_binary() -> str:
    """Path of the ``rerun`` viewer binary inside the installed ``rerun_cli`` package."""
    try:
        import rerun_cli
    except ImportError:
        raise UserError("the Rerun viewer is not installed (package rerun-sdk)") from None
    return os.path.join(os.path.dirname(rerun_cli.__file__), "rerun")


def has_display(env: Mapping[str, str], platform: str | None = None) -> bool:
    """Whether a native viewer window can open here.

    Parameters
    ----------
    env : environment variables (``os.environ``).
    platform : ``sys.platform`` (the default); macOS and Windows always have a display.

    Returns
    -------
    False under CI (``CI`` set to anything but empty, ``0`` or ``false``); else True on
    macOS and Windows, and on other systems iff ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set.
    """
    if env.get("CI", "").strip().lower() not in ("", "0", "false"):
        return False
    if (platform or sys.platform) in ("darwin", "win32"):
        return True
    return bool(env.get("DISPLAY") or env.get("WAYLAND_DISPLAY"))


def free_ports(count: int, host: str = LOOPBACK) -> list[int]:
    """``count`` distinct TCP ports on ``host`` that nothing listens on right now.

    The OS picks them; every probe stays open until all are picked, so the ports differ.
    """
    with contextlib.ExitStack() as stack:
        probes = [stack.enter_context(socket.socket()) for _ in range(count)]
        for probe in probes:
            probe.bind((host, 0))
        return [probe.getsockname()[1] for probe in probes]


def viewer_argv(binary: str, path: Path, grpc_port: int) -> list[str]:
    """The native viewer's command line: ``path``, its server on 127.0.0.1:``grpc_port``."""
    return [binary, str(path), "--bind", LOOPBACK, "--port", str(grpc_port)]


def instructions(path: Path, command: str, version: str, web_port: int, grpc_port: int) -> str:
    """How to open ``path`` by hand (several lines).

    Parameters
    ----------
    path : the recording.
    command : how to start this environment's viewer from a shell here.
    version : the rerun-sdk version that wrote it (a viewer elsewhere should match).
    web_port, grpc_port : the web viewer's HTTP port and the port its page fetches the
        recording from (both on 127.0.0.1; free when this was printed).
    """
    quoted = str(path) if " " not in str(path) else f'"{path}"'
    return "\n".join(
        [
            "no display here (DISPLAY/WAYLAND_DISPLAY unset, or CI): not starting the viewer.",
            f"To open {quoted}:",
            f"  native viewer, on a machine with a display and rerun-sdk {version}:",
            f"    rerun {quoted} --bind {LOOPBACK} --port auto",
            f"  web viewer served from this machine, on {LOOPBACK} only:",
            f"    {command} {quoted} --web-viewer --bind {LOOPBACK} "
            f"--web-viewer-port {web_port} --port {grpc_port}",
            "  then open the address it prints; from another machine, tunnel both ports first:",
            f"    ssh -L {web_port}:{LOOPBACK}:{web_port} "
            f"-L {grpc_port}:{LOOPBACK}:{grpc_port} THIS_HOST",
        ]
    )


def _sdk_version() -> str:
    # Imported here, not at the top: the CLI imports every command module to build its
    # parser, and the SDK takes a noticeable time to import.
    import rerun

    return rerun.__version__


def _viewer_command(binary: str) -> str:
    """The shortest name that starts this environment's viewer from a shell."""
    # rerun-sdk installs a `rerun` script next to the interpreter; plain `rerun` is that
    # script only if the shell finds this one first (another install could be older).
    script = Path(sys.executable).with_name("rerun")
    if not script.is_file():
        return binary
    found = shutil.which("rerun")
    return "rerun" if found and Path(found) == script else str(script)


def run(args: argparse.Namespace) -> int:
    """Open ``args.file`` in the viewer, or print how to; return the exit status."""
    path = Path(args.file)
    if not path.is_file():
        raise UserError(f"no recording at {path}")
    binary = rerun_binary()
    if not has_display(os.environ):
        command = _viewer_command(binary)
        print(instructions(path, command, _sdk_version(), *free_ports(2)))
        return 0
    return subprocess.run(viewer_argv(binary, path, *free_ports(1)), check=False).returncode
