"""The ``netsim`` command line: a thin dispatcher over ``netsim.commands``.

Every subcommand lives in its own module; this file only wires them together and
turns :class:`~netsim.errors.UserError`, :class:`~scenarios.loader.ScenarioError` (bad
scenario names and files; the ``scenarios`` package does not depend on ``netsim``, so
it has its own error type), an operating-system error on a named path, and argparse's
own errors into one line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from netsim.errors import UserError
from netsim.version import __version__
from scenarios.loader import ScenarioError

COMMANDS: tuple[str, ...] = ("scenarios", "run", "view", "compare", "sweep", "plot")
_VALUE_WORD = re.compile(r"-(\.?\d|inf|nan)", re.IGNORECASE)
"""A command-line word that starts like a negative number (``-61.2,40``, ``-.5``,
``-inf``): an option's value, never an option."""


class _OneLineParser(argparse.ArgumentParser):
    """argparse prints its usage block before an error; we print the error alone.

    Subparsers are built with the parent's class, so every subcommand gets this too.
    ``--help`` still prints the full usage.
    """

    commands: dict[str, argparse.ArgumentParser]
    """The subcommands' parsers by name (set on the top-level parser only)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        # An abbreviation is a guess: ``sweep --seed 1`` would silently mean ``--seeds 1``.
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)
        # argparse takes a value for an option only if it looks like a plain negative
        # number, so ``--jam -61.2,40,100@0`` (the README's own form) failed with "expected
        # one argument". No option of ours starts with "-" and a digit, so every such word
        # is a value.
        self._negative_number_matcher = _VALUE_WORD

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("netsim").strip()
        where = f"{command}: " if command else ""
        self.exit(2, f"netsim: error: {where}{message}\n")


def build_parser(argv: Sequence[str] | None = None) -> _OneLineParser:
    """Return the top-level parser with every subcommand registered.

    When ``argv`` names a subcommand first (``netsim run ...``), only that command's
    module is imported and the others are registered by name alone: a command pays for
    its own imports, not for ``compare``'s statistics and plots. Otherwise (no
    ``argv``, ``--help`` or ``--version`` first) every command is registered in full.
    """
    chosen = argv[0] if argv and argv[0] in COMMANDS else None
    parser = _OneLineParser(
        prog="netsim",
        description="Simulate what communication does to a UAV swarm's strike decision. "
        "Exit status: 0 success, 2 bad input (one line on stderr), 3 a run that did not "
        "converge under --strict, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"netsim {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        if chosen in (None, name):
            importlib.import_module(f"netsim.commands.{name}").add_parser(sub)
        else:
            sub.add_parser(name)  # never parsed: argv names another command
    parser.commands = sub.choices
    return parser


def parse(parser: _OneLineParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """Parse ``argv``; with ``--config FILE``, the file's options under the command line's.

    The file's options become the subcommand's defaults and ``argv`` is parsed again,
    so every option given on the command line wins and every other one comes from the
    file (``--kill`` adds to the file's kills).
    """
    args = parser.parse_args(argv)
    config = getattr(args, "config", None)
    if not config:
        return args
    from netsim.commands.runfile import load_run

    parser.commands[args.command].set_defaults(**load_run(config))
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit status."""
    parser = build_parser(sys.argv[1:] if argv is None else argv)
    try:
        try:
            args = parse(parser, argv)
        except SystemExit as done:  # --help, --version, or argparse's one-line error
            return done.code if isinstance(done.code, int) else 0
        args.command_line = ["netsim", *(sys.argv[1:] if argv is None else argv)]
        return int(args.func(args) or 0)
    except (UserError, ScenarioError) as err:
        print(f"netsim: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (``netsim run | head``): not an error of ours. Point stdout
        # at /dev/null so that the interpreter's own flush at exit does not fail again.
        # (Before ``OSError``, of which it is a kind.)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as err:
        if err.filename is None:
            raise
        # A path the system refuses (a name too long, a loop of links) wherever a command
        # first touches it: the user's input, not our bug.
        print(f"netsim: error: {err.filename}: {err.strerror}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("netsim: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
