"""``netsim sweep``: run a grid of runs (latency x loss x ... x seeds) into tidy tables.

Every axis option takes a comma-separated list; the grid is their product (see
:mod:`analysis.sweep` for the grid order, the row format and how a re-run with the
same ``--out`` resumes or extends). The fixed options mean what they mean for
``netsim run``.
"""

from __future__ import annotations

import argparse
import math
import sys

from analysis.sweep import (
    CSV_FILE,
    DEFAULT_LATENCIES,
    DEFAULT_LOSSES,
    MAX_RUNS,
    PARQUET_FILE,
    WORKERS_HELP,
    SweepSpec,
    default_out,
    open_executor,
    run_sweep,
)
from netsim.commands.options import add_fixed_options, fixed_options
from netsim.commands.values import nonempty
from netsim.errors import UserError
from netsim.runner import RunConfig
from netsim.runner.config import PROTOCOLS

_UNLIMITED = ("inf", "none", "unlimited")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``sweep`` on the top-level subparsers."""
    p = sub.add_parser(
        "sweep",
        help="run a grid of runs (latency x loss x ... x seeds) into CSV/Parquet",
        description="Run the decision over a grid of channels, topologies, scenarios and "
        "protocols, several seeds each. Axis options take comma-separated lists. Results "
        "go to OUT/rows.jsonl as they finish (a re-run resumes), then OUT/sweep.parquet "
        "and OUT/sweep.csv.",
    )
    p.add_argument(
        "--scenario",
        type=nonempty,
        default="paper",
        help="scenario names or TOML paths; {seed} in a name is replaced by the run's "
        "seed, e.g. random:20x10:{seed} (default %(default)s)",
    )
    p.add_argument(
        "--topology",
        type=nonempty,
        default="default",
        help="topology specs; 'default' (the default) = each scenario's own",
    )
    p.add_argument(
        "--protocol",
        type=nonempty,
        default="dcsdm",
        help=f"protocols, of {', '.join(PROTOCOLS)} (default %(default)s)",
    )
    p.add_argument(
        "--latency",
        type=nonempty,
        default=",".join(DEFAULT_LATENCIES),
        help="per-hop latency models, seconds (default %(default)s)",
    )
    p.add_argument(
        "--loss",
        type=nonempty,
        default=",".join(f"{x:g}" for x in DEFAULT_LOSSES),
        help="loss probabilities per reception (default %(default)s)",
    )
    p.add_argument(
        "--bitrate",
        type=nonempty,
        default="inf",
        help="transmitter bitrates, bit/s; inf = unlimited (default %(default)s)",
    )
    p.add_argument(
        "--seeds",
        type=int,
        default=5,
        metavar="N",
        help=f"seeds 0..N-1 per point; the whole grid at most {MAX_RUNS} runs, each held in "
        "memory (default 5)",
    )
    add_fixed_options(p)
    p.add_argument(
        "--fly",
        action="store_true",
        help="also fly each decision (flight metrics in the rows; about 10x slower)",
    )
    p.add_argument(
        "--out",
        type=nonempty,
        metavar="DIR",
        help="output directory; give an earlier sweep's to resume or extend it (default: "
        "runs/sweep-<digest of the grid and settings>, so a different sweep gets its own)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help=WORKERS_HELP,
    )
    p.add_argument(
        "--dask",
        type=nonempty,
        metavar="ADDRESS",
        help="run on Dask: a scheduler address, or 'local' for a LocalCluster "
        "(needs the optional dask extra)",
    )
    p.add_argument("--plot", action="store_true", help="draw the figures at the end")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar and no summary line (the bar is shown only on a terminal)",
    )
    p.set_defaults(func=main)


def _items(text: str, option: str) -> list[str]:
    items = [part.strip() for part in text.split(",")]
    if not all(items):
        raise UserError(f"{option} has an empty item: {text!r}")
    return items


def _floats(text: str, option: str) -> tuple[float, ...]:
    try:
        return tuple(float(x) for x in _items(text, option))
    except ValueError:
        raise UserError(f"{option} expects comma-separated numbers, got {text!r}") from None


def _bitrates(text: str) -> tuple[float | None, ...]:
    rates = []
    for item in _items(text, "--bitrate"):
        if item.lower() in _UNLIMITED:
            rates.append(None)
            continue
        try:
            rates.append(float(item))
        except ValueError:
            raise UserError(f"--bitrate expects numbers (bit/s) or inf, got {item!r}") from None
    return tuple(None if r is not None and math.isinf(r) else r for r in rates)


def spec_from_args(args: argparse.Namespace) -> SweepSpec:
    """Turn parsed options into a :class:`~analysis.sweep.SweepSpec`."""
    if not 1 <= args.seeds <= MAX_RUNS:
        raise UserError(
            f"--seeds must be in [1, {MAX_RUNS}] (runs a sweep holds), got {args.seeds}"
        )
    topologies = _items(args.topology, "--topology")
    return SweepSpec(
        scenario=tuple(_items(args.scenario, "--scenario")),
        topology=tuple(None if t == "default" else t for t in topologies),
        protocol=tuple(_items(args.protocol, "--protocol")),
        bitrate_bps=_bitrates(args.bitrate),
        latency=tuple(_items(args.latency, "--latency")),
        loss=_floats(args.loss, "--loss"),
        seed=tuple(range(args.seeds)),
        base=RunConfig(**fixed_options(args), fly=args.fly),
    )


def main(args: argparse.Namespace) -> int:
    """Run the sweep (and the plots with ``--plot``); returns the exit status."""
    spec = spec_from_args(args)
    out = args.out or default_out(spec)
    progress = not args.quiet and sys.stderr.isatty()
    with open_executor(args.workers, args.dask) as executor:
        rows = run_sweep(spec, out, executor, progress=progress)
    converged = sum(bool(r["converged"]) for r in rows)
    if not args.quiet:
        print(f"{len(rows)} runs, {converged} converged -> {out}/{PARQUET_FILE}, {out}/{CSV_FILE}")
    if args.plot:
        # matplotlib is imported only when there is something to draw.
        from analysis.plots import plot_sweep
        from netsim.commands.plot import report

        written = plot_sweep(out)
        if not args.quiet:
            report(written)
    return 0
