"""``netsim compare``: the paper's section 5.2 comparison (Figs. 10-12) with the optimum.

Runs DCSDM and CBAA on the simulated network, PSO and VPSO (Tables 4-5, as the paper
describes them and with this project's repair) and the exact optimum on ``--trials``
trials per world family and size (see :mod:`analysis.compare`), then writes
``OUT/compare.csv`` (one row per world, size, trial and method), ``OUT/summary.csv``
(mean and 95 % interval of every metric per world, size and method), ``OUT/tests.csv``
(Wilcoxon signed-rank tests of DCSDM against every rival), ``OUT/compare.png`` and
``.svg`` (the scores' distributions per method, one panel row per world),
``OUT/compare-cost.png`` and ``.svg`` (decision time and frames of the simulated
methods, drawn when the study has them), ``OUT/summary.txt``
(the printed tables) and ``OUT/claim.md`` (the paired tests as Markdown tables, "the
paper's claim, tested"), and prints the tables.

The default ``OUT`` is named by the study's settings (``runs/compare-<digest>``), so a
different study never replaces another's files. Every finished task is appended to
``OUT/rows.jsonl`` as it ends and the settings are kept in ``OUT/study.json``: the
same command run again (after an interruption, say) runs only the tasks not yet done
and then writes the tables. An ``--out`` holding a comparison of other settings is
refused; ``--force`` starts it afresh.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from dataclasses import asdict
from pathlib import Path

from analysis.compare import (
    FAST_PSO,
    FIGURES,
    METHODS,
    SIZES,
    SLOW,
    WORLDS,
    PSOSettings,
    claim_table,
    compare_figure,
    format_table,
    format_tests,
    format_worlds,
    paired_tests,
    parse_methods,
    parse_sizes,
    parse_worlds,
    plan,
    run_compare,
    stored_rows,
    summarise,
    task_key,
    write_csv,
    write_summary_csv,
    write_tests_csv,
)
from analysis.plots import save
from analysis.sweep import MAX_RUNS, WORKERS_HELP, open_executor
from netsim.commands.values import nonempty
from netsim.errors import UserError
from scenarios.loader import check_size, read_input_file


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``compare`` on the top-level subparsers."""
    p = sub.add_parser(
        "compare",
        help="DCSDM vs CBAA vs PSO/VPSO vs the optimum on random, scarce, constrained worlds",
        description="The paper's algorithm comparison: trials per world family and swarm "
        "size, every method scored by the global benefit G and by Eq. 18 against the exact "
        "optimum G*, DCSDM tested against every rival trial by trial (Wilcoxon).",
    )
    p.add_argument(
        "--trials",
        type=int,
        default=50,
        help=f"trials per world and size; at most {MAX_RUNS} tasks (worlds x sizes x trials x "
        "methods) in all, each row held in memory (default 50)",
    )
    p.add_argument(
        "--sizes",
        type=nonempty,
        default=",".join(SIZES),
        help="comma-separated UAVSxTARGETS (default %(default)s)",
    )
    p.add_argument(
        "--worlds",
        type=nonempty,
        default=",".join(WORLDS),
        help="comma-separated world families among %(default)s (default: all)",
    )
    p.add_argument(
        "--methods",
        type=nonempty,
        default=",".join(METHODS),
        help="comma-separated methods among %(default)s, and readings of dcsdm or "
        "dcsdm-vector as METHOD:READING (dcsdm:single-pass, dcsdm:invite-eligible+resign; "
        "docs/readings.md), each tested against dcsdm (default: all methods)",
    )
    p.add_argument(
        "--out",
        type=nonempty,
        metavar="DIR",
        help="output directory (default: runs/compare-<digest of the settings>)",
    )
    p.add_argument("--force", action="store_true", help="replace an earlier comparison in --out")
    p.add_argument(
        "--quiet",
        action="store_true",
        help="print nothing but errors (the progress bar is shown only on a terminal)",
    )
    p.add_argument(
        "--workers",
        type=int,
        metavar="N",
        help=WORKERS_HELP,
    )
    p.add_argument(
        "--no-pso", action="store_true", help="skip the four PSO variants (the slow ones)"
    )
    p.add_argument(
        "--fast",
        action="store_true",
        help=f"PSO variants with {FAST_PSO.particles} particles and {FAST_PSO.iterations} "
        "iterations instead of Tables 4-5's 500 and 1000 (a smoke test, not the paper's)",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Run the comparison, write its files and print the tables; returns the exit status."""
    sizes = parse_sizes(args.sizes)
    worlds = parse_worlds(args.worlds)
    methods = [m for m in parse_methods(args.methods) if not (args.no_pso and m in SLOW)]
    settings = FAST_PSO if args.fast else PSOSettings()
    for size in sizes:
        n_uavs, n_targets = map(int, size.split("x"))
        check_size(n_uavs, n_targets, f"--sizes {size}")
    study = study_settings(worlds, sizes, args.trials, methods, settings)
    out = Path(args.out) if args.out else default_out(study)
    progress = not args.quiet and sys.stderr.isatty()
    tasks = plan(sizes, args.trials, methods, worlds, settings)
    with open_executor(args.workers) as executor:
        if _prepare_out(out, study, force=args.force) and not args.quiet:
            stored = stored_rows(out / ROWS_FILE)
            done = sum(task_key(asdict(t)) in stored for t in tasks)
            print(f"netsim: resuming {out}: {done} of {len(tasks)} tasks done", file=sys.stderr)
        rows = run_compare(
            sizes,
            args.trials,
            methods,
            executor,
            progress=progress,
            worlds=worlds,
            pso_settings=settings,
            journal=out / ROWS_FILE,
        )
    summaries = summarise(rows)
    tests = paired_tests(rows)
    write_csv(rows, out / "compare.csv")
    write_summary_csv(summaries, out / "summary.csv")
    write_tests_csv(tests, out / "tests.csv")
    for stem, columns in FIGURES.items():
        figure = compare_figure(rows, columns, settings)
        if figure is not None:
            save(figure, out / stem)
    text = "\n\n".join(
        [format_worlds(rows), format_table(summaries)] + ([format_tests(tests)] if tests else [])
    )
    (out / "summary.txt").write_text(text + "\n")
    claims = [f"{title}\n\n{claim_table(tests, metric)}\n" for metric, title in CLAIMS]
    (out / "claim.md").write_text("\n".join(claims))
    if not args.quiet:
        print(text)
        print(f"wrote {out}/{{{', '.join(OUTPUTS)}}}")
    return 0


OUTPUTS = (
    "compare.csv",
    "summary.csv",
    "tests.csv",
    "compare.png",
    "compare.svg",
    "compare-cost.png",
    "compare-cost.svg",
    "summary.txt",
    "claim.md",
)
CLAIMS = (
    ("G", "DCSDM against each rival by the global benefit G (verdict, W/L/T, Holm p)"),
    ("eq18", "DCSDM against each rival by the paper's Eq. 18 (verdict, W/L/T, Holm p)"),
)
"""The tables of ``claim.md``: the metric and its heading."""
STUDY_FILE = "study.json"
"""The settings of the comparison in a directory, so that a re-run can resume it."""
ROWS_FILE = "rows.jsonl"
"""The journal of finished tasks (see :func:`analysis.sweep.read_journal`)."""


def study_settings(
    worlds: tuple[str, ...],
    sizes: tuple[str, ...],
    trials: int,
    methods: list[str],
    settings: PSOSettings,
) -> dict[str, object]:
    """Everything that decides a comparison's rows, as stored in ``study.json``.

    The package version is part of it, so rows of another release are never mixed in
    on resume (within one release the code is assumed not to change under a study).
    """
    from netsim.version import __version__

    return {
        "netsim_version": __version__,
        "worlds": list(worlds),
        "sizes": list(sizes),
        "trials": trials,
        "methods": methods,
        "pso": asdict(settings),
    }


def default_out(study: dict[str, object]) -> Path:
    """``runs/compare-<digest>``: one directory per :func:`study_settings`."""
    text = json.dumps(study, sort_keys=True)
    return Path("runs") / f"compare-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def _prepare_out(out: Path, study: dict[str, object], *, force: bool) -> bool:
    """Create or adopt ``out`` for ``study``; True if it holds a journal to resume.

    A directory of the same study is resumed; one of another study (or an earlier
    comparison without ``study.json``) is refused unless ``force``, which clears it.
    """
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, not a directory")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"--out {out}: cannot create the directory ({err.strerror})") from None
    study_path, journal = out / STUDY_FILE, out / ROWS_FILE
    earlier = [name for name in (*OUTPUTS, ROWS_FILE) if (out / name).exists()]
    stored: object = None
    if study_path.exists():
        earlier.insert(0, STUDY_FILE)
        try:
            stored = json.loads(read_input_file(study_path))
        except (OSError, ValueError):
            stored = None
        readable = isinstance(stored, dict) and bool(stored)
        what = "a comparison of other settings" if readable else f"an unreadable {STUDY_FILE}"
    else:
        what = "an earlier comparison"
    if stored != study and earlier and not force:
        raise UserError(
            f"--out {out}: holds {what} ({earlier[0]}); --force to start afresh, or another --out"
        )
    if force or stored != study:
        for name in (*OUTPUTS, ROWS_FILE):
            (out / name).unlink(missing_ok=True)
        study_path.write_text(json.dumps(study, indent=2) + "\n")
        return False
    return journal.exists()
