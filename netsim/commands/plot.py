"""``netsim plot``: draw a finished sweep's figures (heatmaps, size curves; PNG and SVG).

What is aggregated and how is documented in :mod:`analysis.plots`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from analysis.plots import FORMATS, plot_sweep
from netsim.commands.values import nonempty
from netsim.errors import UserError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plot`` on the top-level subparsers."""
    p = sub.add_parser(
        "plot",
        help="draw the figures of a sweep (heatmaps over latency x loss, size curves)",
        description="Draw heatmaps over latency x loss of the converged fraction, the median "
        "decision time (log colour scale; cells with no converged run hatched), median "
        "transmissions and mean G/G* (colour range fitted to the data, at most 1); and, when "
        "the sweep covers several swarm sizes, log-log curves of decision time, frames and "
        "bytes against N with the fitted power-law exponent. Titles and ticks use the "
        "names and values of the sweep's CSV columns.",
    )
    p.add_argument(
        "out",
        type=nonempty,
        metavar="OUT",
        help="the sweep's output directory (netsim sweep --out)",
    )
    p.add_argument(
        "--figures", type=nonempty, metavar="DIR", help="where to write (default OUT/figures)"
    )
    p.add_argument(
        "--format",
        type=nonempty,
        default=",".join(FORMATS),
        help="comma-separated image formats (default %(default)s)",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Draw and list the figures; returns the exit status."""
    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    if not formats:
        raise UserError(f"--format names no image format: {args.format!r}")
    report(plot_sweep(args.out, args.figures, formats))
    return 0


def report(written: list[Path]) -> None:
    """Print the figures written, or why there are none."""
    for path in written:
        print(f"wrote {path}")
    if not written:
        print(
            "nothing to draw: the sweep has fewer than two latencies or losses "
            "and a single swarm size"
        )
