"""The comparison's vocabulary: its worlds, sizes and methods (with readings), and the
PSO settings, each parsed from the command line."""

from __future__ import annotations

import re
from dataclasses import dataclass

from netsim.errors import UserError
from netsim.runner.checks import dcsdm_rules
from protocol.dcsdm import DEFAULT_READING

WORLDS = ("random", "scarce", "constrained")
"""The world families (built-in scenario names), in table order."""

SIZES = ("20x10", "30x10", "50x15")
"""Section 5.2's swarm sizes, UAVs x targets."""

METHODS = (
    "dcsdm",
    "dcsdm-vector",
    "cbaa",
    "pso",
    "vpso",
    "pso-repaired",
    "vpso-repaired",
    "optimum",
)
DISTRIBUTED = ("dcsdm", "dcsdm-vector", "cbaa")
SLOW = ("pso", "vpso", "pso-repaired", "vpso-repaired")
"""The methods ``--no-pso`` skips."""

READABLE = ("dcsdm", "dcsdm-vector")
"""The methods that take a reading (``METHOD:READING``)."""

_SIZE = re.compile(r"^(\d+)x(\d+)$")


@dataclass(frozen=True)
class PSOSettings:
    """Swarm size and iterations of the four PSO variants (defaults: Tables 4-5).

    Attributes
    ----------
    particles : swarm size (Table 4: 500).
    iterations : velocity/position updates (Table 4: 1000).
    """

    particles: int = 500
    iterations: int = 1000


FAST_PSO = PSOSettings(particles=40, iterations=60)
"""``--fast``: a small swarm for smoke tests, not the paper's parameters."""


def parse_sizes(text: str) -> tuple[str, ...]:
    """Parse ``--sizes`` (``20x10,30x10``) into canonical size names.

    Raises
    ------
    UserError : a size is not ``NUxNT`` with positive integers, or is repeated.
    """
    sizes = []
    for part in text.split(","):
        match = _SIZE.match(part.strip())
        if not match or min(int(match[1]), int(match[2])) < 1:
            raise UserError(f"--sizes expects NUxNT,... (e.g. 20x10,50x15), got {part!r}")
        sizes.append(f"{int(match[1])}x{int(match[2])}")
    if len(set(sizes)) != len(sizes):
        raise UserError(f"--sizes repeats a size: {text}")
    return tuple(sizes)


def split_method(method: str) -> tuple[str, str]:
    """``(base, reading)`` of a method name: ``dcsdm:single-pass`` -> ``("dcsdm",
    "single-pass")``; a method without a reading has the default one."""
    base, _, reading = method.partition(":")
    return base, reading or DEFAULT_READING


def check_method(method: str) -> str:
    """The canonical name of ``method``: one of :data:`METHODS`, or a method of
    :data:`READABLE` with a reading (``dcsdm:resign+single-pass`` -> its
    ``Reading.name`` order, ``dcsdm:default`` -> ``dcsdm``).

    Raises
    ------
    UserError : an unknown method, a reading on a method that takes none, or a reading
        the method cannot have.
    """
    base, reading = split_method(method.strip())
    if base not in METHODS:
        raise UserError(f"--methods: unknown method {base!r} (choose from {', '.join(METHODS)})")
    if ":" not in method:
        return base
    if base not in READABLE:
        raise UserError(f"--methods {method}: only {', '.join(READABLE)} take a reading")
    name = dcsdm_rules(base, reading, f"--methods {base}:").reading.name
    return base if name == DEFAULT_READING else f"{base}:{name}"


def parse_methods(text: str) -> tuple[str, ...]:
    """Parse ``--methods`` (``dcsdm,dcsdm:single-pass,optimum``) into canonical names.

    Raises
    ------
    UserError : a method :func:`check_method` refuses, or one given twice.
    """
    methods = tuple(check_method(part) for part in text.split(","))
    if len(set(methods)) != len(methods):
        raise UserError(f"--methods repeats a method: {text}")
    return methods


def parse_worlds(text: str) -> tuple[str, ...]:
    """Parse ``--worlds`` (``random,scarce``) into world family names, in the given order.

    Raises
    ------
    UserError : a name is not one of :data:`WORLDS`, or is repeated.
    """
    worlds = tuple(part.strip() for part in text.split(","))
    for world in worlds:
        if world not in WORLDS:
            raise UserError(f"--worlds expects names among {', '.join(WORLDS)}, got {world!r}")
    if len(set(worlds)) != len(worlds):
        raise UserError(f"--worlds repeats a world: {text}")
    return worlds
