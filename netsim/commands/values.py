"""Value types every command's parser shares (argparse ``type=`` callables).

A path or spec option given as an empty string is refused at parse time, the same way
for every command: argparse's own ``None`` means "absent", and ``''`` must never be
read as absent (``--record ''`` once wrote the default recording) nor reach a file or
spec parser that says something less clear.
"""

from __future__ import annotations

import argparse


def nonempty(value: str) -> str:
    """``value`` if it holds more than white space.

    Raises
    ------
    argparse.ArgumentTypeError : ``value`` is empty or blank (argparse reports it as one
        line naming the option).
    """
    if not value.strip():
        raise argparse.ArgumentTypeError("is empty (leave the option out for its default)")
    return value
