"""``netsim scenarios``: list the built-in scenarios, or print one as a scenario file.

``netsim scenarios`` prints one row per listed name: the fixed built-ins, and for the
``random:NUxNT[:SEED]`` family the four sizes the paper and our benchmarks use, so the
table shows the radius each size gets. ``netsim scenarios show NAME`` prints the
scenario in the TOML format of :mod:`scenarios.loader` (NAME may be any built-in name,
``random:50x15:3``, or a file), so ``show NAME > my.toml`` starts a custom scenario.
Warnings about the scenario (:func:`~scenarios.loader.scenario_warnings`) go to stderr.
"""

from __future__ import annotations

import argparse
import sys

from netsim.commands.values import nonempty
from scenarios.builtin import get_scenario, list_builtin
from scenarios.loader import dump_scenario, scenario_warnings

_COLUMNS = ("NAME", "UAVS", "TARGETS", "SUM_N", "TOPOLOGY", "DESCRIPTION")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``scenarios`` (and its ``show`` action) on the top-level subparsers."""
    parser = subparsers.add_parser(
        "scenarios",
        help="list built-in scenarios, or print one as TOML",
        description="List the built-in scenarios, or print one in the scenario file format.",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    show = actions.add_parser("show", help="print one scenario as TOML")
    show.add_argument(
        "name",
        type=nonempty,
        metavar="NAME",
        help="built-in name (e.g. paper, random:50x15:3) or a .toml path",
    )
    parser.set_defaults(func=run)


def listing_rows() -> list[tuple[str, ...]]:
    """The rows of ``netsim scenarios``, header first.

    Returns
    -------
    Tuples (name, #UAVs, #targets, sum of N_j, default topology, description) as text.
    """
    rows = [_COLUMNS]
    for entry in list_builtin():
        for name in entry.examples:
            s = get_scenario(name)
            total = sum(t.required for t in s.targets)
            rows.append(
                (name, str(s.n_uavs), str(s.n_targets), str(total), s.topology, entry.description)
            )
    return rows


def run(args: argparse.Namespace) -> int:
    """Print the listing, or the scenario ``args.name`` as TOML; returns the exit status."""
    if args.action == "show":
        scenario = get_scenario(args.name)
        for warning in scenario_warnings(scenario):
            print(f"netsim: warning: {warning}", file=sys.stderr)
        sys.stdout.write(dump_scenario(scenario))
        return 0
    rows = listing_rows()
    widths = [max(len(row[k]) for row in rows) for k in range(len(_COLUMNS) - 1)]
    for row in rows:
        cells = [cell.ljust(w) for cell, w in zip(row, widths, strict=False)]
        print("  ".join([*cells, row[-1]]))
    return 0
