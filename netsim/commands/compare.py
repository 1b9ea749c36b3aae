"""``netsim compare``: the paper's section 5.2 comparison (Figs. 10-12) with the optimum.

Runs DCSDM and CBAA on the simulated network, PSO and VPSO (Tables 4-5) and the exact
optimum on ``--trials`` random worlds per size (see :mod:`analysis.compare`), then
writes ``OUT/compare.csv`` (one row per trial and method), ``OUT/compare.png`` and
``.svg`` (distributions per method, one panel per size) and ``OUT/summary.txt``, and
prints the summary table.

The default ``OUT`` is named by the study's settings (``runs/compare-<digest>``), so a
different study never replaces another's files; an ``--out`` that already holds a
comparison is refused unless ``--force``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

from analysis.compare import (
    METHODS,
    SIZES,
    SLOW,
    compare_figure,
    format_table,
    parse_sizes,
    run_compare,
    summarise,
    write_csv,
)
from analysis.plots import save
from analysis.sweep import open_executor
from netsim.errors import UserError
from scenarios.loader import check_size


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``compare`` on the top-level subparsers."""
    p = sub.add_parser(
        "compare",
        help="DCSDM vs CBAA vs PSO vs VPSO vs the optimum on random trials (paper 5.2)",
        description="The paper's algorithm comparison: random trials per swarm size, every "
        "method scored by the global benefit G against the exact optimum G*.",
    )
    p.add_argument("--trials", type=int, default=50, help="trials per size (default 50)")
    p.add_argument(
        "--sizes",
        default=",".join(SIZES),
        help="comma-separated UAVSxTARGETS (default %(default)s)",
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="output directory (default: runs/compare-<digest of sizes, trials, methods>)",
    )
    p.add_argument("--force", action="store_true", help="replace an earlier comparison in --out")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="print nothing but errors (the progress bar is shown only on a terminal)",
    )
    p.add_argument(
        "--workers", type=int, metavar="N", help="worker processes (default: the CPU count)"
    )
    p.add_argument("--no-pso", action="store_true", help="skip PSO and VPSO (the slow ones)")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run the comparison, write its files and print the table; returns the exit status."""
    sizes = parse_sizes(args.sizes)
    methods = [m for m in METHODS if not (args.no_pso and m in SLOW)]
    if args.trials < 1:
        raise UserError(f"--trials must be an integer >= 1, got {args.trials}")
    for size in sizes:
        n_uavs, n_targets = map(int, size.split("x"))
        check_size(n_uavs, n_targets, f"--sizes {size}")
    out = Path(args.out) if args.out else default_out(sizes, args.trials, methods)
    progress = not args.quiet and sys.stderr.isatty()
    with open_executor(args.workers) as executor:
        replaced = _prepare_out(out, force=args.force or not args.out)
        rows = run_compare(sizes, args.trials, methods, executor, progress=progress)
    write_csv(rows, out / "compare.csv")
    save(compare_figure(rows), out / "compare")
    table = format_table(summarise(rows))
    (out / "summary.txt").write_text(table + "\n")
    if not args.quiet:
        print(table)
        how = " (replaced the earlier comparison of the same settings)" if replaced else ""
        print(f"wrote {out}/{{{', '.join(OUTPUTS)}}}{how}")
    return 0


OUTPUTS = ("compare.csv", "compare.png", "compare.svg", "summary.txt")


def default_out(sizes: tuple[str, ...], trials: int, methods: list[str]) -> Path:
    """``runs/compare-<digest>``: one directory per (sizes, trials, methods)."""
    text = json.dumps([list(sizes), trials, methods])
    return Path("runs") / f"compare-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def _prepare_out(out: Path, *, force: bool) -> bool:
    """Create ``out``; refuse one holding a comparison unless ``force``. True if it did."""
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"--out {out}: cannot create the directory ({err.strerror})") from None
    earlier = [name for name in OUTPUTS if (out / name).exists()]
    if earlier and not force:
        raise UserError(f"--out {out}: holds an earlier comparison ({earlier[0]}); --force")
    return bool(earlier)
