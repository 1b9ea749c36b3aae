"""Parameter sweeps: many runs over a grid, one tidy row per run, resumable and parallel.

A sweep is the Cartesian product of a few *axes* -- scenario, topology, protocol,
bitrate, latency, loss and seed -- with every other knob of :class:`RunConfig` held
fixed (the spec's ``base``). Each grid point is one :func:`netsim.runner.run`, and a
run is a pure function of its :class:`RunConfig` (one seeded generator draws every
random number), so the table of results does not depend on how the runs were
scheduled: serially, on ``N`` local processes or on a Dask cluster
(:mod:`analysis.parallel`), rows come back in completion order and are sorted by grid
order before they are written.

Grid order
    Axes are nested in :data:`AXES` order, the first outermost and ``seed`` innermost,
    each axis in the order its values were given. A row's ``point`` column is its
    place in that order.

Rows (choices where the task left them open)
    A row is the run's ``netsim run --json`` document flattened:

    - nested dicts with field-name keys become columns with the keys joined by ``.``
      (``messages.transmissions``, ``benefit.ratio``);
    - lists, and dicts keyed by UAV or target ids (``assignment``,
      ``commit_time_s``, ``agreement.over_struck``), are kept as compact JSON text in
      one column, so every run of every scenario has the same columns and nothing is
      dropped (an id-keyed dict flattened would give a column per UAV).

    In front come the grid coordinates as given (``grid.scenario``, ``grid.topology``
    with ``None`` for the scenario's own, ``grid.bitrate_bps`` with ``None`` for
    unlimited, ...), then ``n_uavs`` and ``n_targets``; ``wall_s`` (wall-clock seconds
    of the run, measured around :func:`~netsim.runner.run`) is the only column that is
    not a pure function of the grid point.

    A scenario value may contain ``{seed}``, replaced by the run's seed, so
    ``random:20x10:{seed}`` draws a fresh world for every seed while ``random:20x10``
    keeps one world and varies only the channel draws.

Durability and resuming
    ``OUT/spec.json`` holds the spec. Every finished run is appended to
    ``OUT/rows.jsonl`` as one JSON line, flushed and fsync'ed before the next one is
    taken, so an interrupted sweep (Ctrl-C, a kill, a crash) loses at most the runs in
    flight. A re-run with the same ``OUT`` skips every point whose key (the JSON list of
    its grid coordinates) is already in ``rows.jsonl``; a torn last line (the process
    died while writing it) is cut off. ``OUT/sweep.parquet`` and ``OUT/sweep.csv`` are
    rewritten from the rows at the end, in grid order.

A changed spec with the same OUT (our choice: *extend, never mix*)
    The fixed settings must be identical, or the sweep is refused with a message
    naming the first setting that differs: rows run under other settings would sit in
    one table with nothing to tell them apart. Each axis may *gain* values (more
    seeds, another loss value), which extends the grid and reuses every point already
    run; an axis that would *lose* a value some stored row used is refused too, so no
    stored row silently falls out of the table (a value no row used, e.g. a mistyped
    topology that failed at once, may go). The stored spec is then replaced by the
    new one.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import itertools
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pyarrow as pa

from analysis.parallel import WORKERS_HELP as WORKERS_HELP  # re-exported
from analysis.parallel import journaled, read_journal
from analysis.parallel import open_executor as open_executor  # re-exported
from netsim.errors import UserError
from netsim.radio.channel import parse_latency
from netsim.runner import RunConfig, run
from netsim.runner.checks import check_config, check_protocol_options
from netsim.runner.config import PROTOCOLS
from scenarios.loader import read_input_file

AXES = ("scenario", "topology", "protocol", "bitrate_bps", "latency", "loss", "seed")
"""The axes of a sweep, in grid order (first outermost); each is a RunConfig field."""

MAX_RUNS = 1_000_000
"""Runs of one sweep (the product of its axes) or tasks of one comparison: every run's
key and row are held in memory (a row is a few kB, so gigabytes at the bound)."""

SPEC_FILE = "spec.json"
ROWS_FILE = "rows.jsonl"
PARQUET_FILE = "sweep.parquet"
CSV_FILE = "sweep.csv"

DEFAULT_LATENCIES = (
    "const:0.001",
    "const:0.005",
    "const:0.01",
    "const:0.02",
    "const:0.05",
    "const:0.1",
    "const:0.2",
)
"""Per-hop latency of the default sweep: 1 ms (short-range radio) to 200 ms (satellite)."""

DEFAULT_LOSSES = (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
"""Reception loss probabilities of the default sweep."""

_SPEC_VERSION = 1
_OPTION = {
    "scenario": "--scenario",
    "topology": "--topology",
    "protocol": "--protocol",
    "bitrate_bps": "--bitrate",
    "latency": "--latency",
    "loss": "--loss",
    "seed": "--seeds",
}


@dataclass(frozen=True)
class SweepSpec:
    """A grid of runs: one tuple of values per axis, and the fixed knobs.

    Parameters
    ----------
    scenario : scenario names or TOML paths; ``{seed}`` is replaced by the run's seed.
    topology : topology specs; ``None`` = each scenario's own.
    protocol : ``dcsdm`` and/or ``cbaa``.
    bitrate_bps : transmitter bitrates in bit/s; ``None`` = unlimited.
    latency : per-hop latency models, MODEL:PARAMS in seconds.
    loss : reception loss probabilities in [0, 1].
    seed : run seeds (integers >= 0).
    base : every other knob (processing, burst, TTL, routing, time bound, timers,
        flight); its own axis fields are overridden at every grid point. The
        default does not fly the decision (``fly=False``): a sweep studies the
        decision, and integrating the flight costs about ten times the simulation.

    Raises
    ------
    UserError : an empty axis, a repeated value or an invalid value, naming the option.
    """

    scenario: tuple[str, ...] = ("paper",)
    topology: tuple[str | None, ...] = (None,)
    protocol: tuple[str, ...] = ("dcsdm",)
    bitrate_bps: tuple[float | None, ...] = (None,)
    latency: tuple[str, ...] = DEFAULT_LATENCIES
    loss: tuple[float, ...] = DEFAULT_LOSSES
    seed: tuple[int, ...] = tuple(range(5))
    base: RunConfig = field(default_factory=lambda: RunConfig(fly=False))

    def __post_init__(self) -> None:
        for axis in AXES:
            values = getattr(self, axis)
            option = _OPTION[axis]
            if not isinstance(values, tuple) or not values:
                raise UserError(f"{option} needs at least one value")
            if len(set(values)) != len(values):
                raise UserError(f"{option} repeats a value: {list(values)}")
        runs = math.prod(len(getattr(self, axis)) for axis in AXES)
        if runs > MAX_RUNS:
            raise UserError(f"the grid has {runs} runs; a sweep holds at most {MAX_RUNS}")
        for p in self.protocol:
            if p not in PROTOCOLS:
                raise UserError(f"--protocol {p!r}: choose from {', '.join(PROTOCOLS)}")
        for spec in self.latency:
            parse_latency(spec)
        for p in self.loss:
            if not (_is_number(p) and 0.0 <= p <= 1.0):
                raise UserError(f"--loss values must be probabilities in [0, 1], got {p!r}")
        for b in self.bitrate_bps:
            if b is not None and not (_is_number(b) and math.isfinite(b) and b > 0):
                raise UserError(f"--bitrate values must be > 0 bit/s (or inf), got {b!r}")
        for s in self.seed:
            if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                raise UserError(f"--seeds must be integers >= 0, got {s!r}")
        # Keys and stored specs compare values as JSON: 0 and 0.0 must be one point.
        object.__setattr__(self, "loss", tuple(float(p) for p in self.loss))
        object.__setattr__(
            self, "bitrate_bps", tuple(None if b is None else float(b) for b in self.bitrate_bps)
        )

    def points(self) -> list[GridPoint]:
        """Every grid point, in grid order (see the module docstring)."""
        return [
            GridPoint(**dict(zip(AXES, values, strict=True)))
            for values in itertools.product(*(getattr(self, axis) for axis in AXES))
        ]

    def fixed(self) -> dict[str, Any]:
        """The knobs shared by every run (``base`` without the axis fields), JSON-ready."""
        settings = dataclasses.asdict(self.base)
        for axis in AXES:
            settings.pop(axis)
        return json.loads(json.dumps(settings))

    def to_json(self) -> dict[str, Any]:
        """The document stored as ``OUT/spec.json``."""
        return {
            "version": _SPEC_VERSION,
            "axes": {axis: list(getattr(self, axis)) for axis in AXES},
            "fixed": self.fixed(),
        }

    @classmethod
    def from_json(cls, document: dict[str, Any]) -> SweepSpec:
        """Rebuild a spec from :meth:`to_json`'s document.

        Raises
        ------
        UserError : the document is not a sweep spec of this version.
        """
        if not isinstance(document, dict) or document.get("version") != _SPEC_VERSION:
            raise UserError(f"not a sweep spec (version {_SPEC_VERSION} expected)")
        fixed = dict(document["fixed"])
        fixed["kills"] = tuple(tuple(k) for k in fixed.get("kills", ()))
        for name in ("cuts", "jams"):
            fixed[name] = tuple(fixed.get(name, ()))
        axes = {axis: tuple(document["axes"][axis]) for axis in AXES}
        return cls(**axes, base=RunConfig(**fixed))


def _is_number(x: object) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


@dataclass(frozen=True)
class GridPoint:
    """One point of a sweep's grid: a value for every axis (see :class:`SweepSpec`)."""

    scenario: str
    topology: str | None
    protocol: str
    bitrate_bps: float | None
    latency: str
    loss: float
    seed: int

    def key(self) -> str:
        """The point's identity in ``rows.jsonl``: the JSON list of its coordinates."""
        return json.dumps([getattr(self, axis) for axis in AXES])

    def scenario_name(self) -> str:
        """The scenario this point runs (``{seed}`` replaced by the seed)."""
        return self.scenario.replace("{seed}", str(self.seed))

    def config(self, base: RunConfig) -> RunConfig:
        """The run of this point: ``base`` with the axis fields set (``base.relay`` is
        DCSDM's: a CBAA point relays as CBAA does)."""
        coordinates: dict[str, Any] = {axis: getattr(self, axis) for axis in AXES}
        coordinates["scenario"] = self.scenario_name()
        if self.protocol == "cbaa":
            coordinates["relay"] = RunConfig.relay
        return dataclasses.replace(base, **coordinates)

    def columns(self) -> dict[str, Any]:
        """The grid coordinates as row columns ``grid.<axis>``."""
        return {f"grid.{axis}": getattr(self, axis) for axis in AXES}


def row_key(row: dict[str, Any]) -> str:
    """The :meth:`GridPoint.key` of a row, from its ``grid.*`` columns."""
    return json.dumps([row[f"grid.{axis}"] for axis in AXES])


def flatten(document: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten a run's JSON document into one row (rules in the module docstring).

    Parameters
    ----------
    document : a JSON-ready dict (``RunResult.to_json()``).
    prefix : prepended to every key (used by the recursion).

    Returns
    -------
    A flat dict of scalars (None, bool, int, float, str), in document order.
    """
    row: dict[str, Any] = {}
    for key, value in document.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not _keyed_by_ids(value):
            row.update(flatten(value, f"{name}."))
        elif isinstance(value, dict | list):
            row[name] = json.dumps(value, separators=(",", ":"), allow_nan=False)
        else:
            row[name] = value
    return row


def _keyed_by_ids(mapping: dict[str, Any]) -> bool:
    """True for a map from UAV/target ids to data (all keys are digits; also ``{}``)."""
    return all(str(k).isdigit() for k in mapping)


def run_point(point: GridPoint, base: RunConfig) -> dict[str, Any]:
    """Run one grid point and return its row.

    Parameters
    ----------
    point : the grid coordinates.
    base : the fixed knobs of the sweep.

    Returns
    -------
    The row: ``grid.*`` columns, ``n_uavs``, ``n_targets``, the flattened run
    document and ``wall_s`` (seconds).
    """
    start = time.perf_counter()
    result = run(point.config(base))
    row = point.columns()
    row["n_uavs"] = result.scenario.n_uavs
    row["n_targets"] = result.scenario.n_targets
    row.update(flatten(result.to_json()))
    row["wall_s"] = time.perf_counter() - start
    return row


# ---------------------------------------------------------------------------------------------
# The output directory


def check_extension(
    stored: SweepSpec, given: SweepSpec, rows: Iterable[dict[str, Any]] = ()
) -> None:
    """Refuse a spec that would mix with or drop the rows of the stored one.

    Parameters
    ----------
    stored : the spec in ``OUT/spec.json``.
    given : the spec of this invocation.
    rows : the rows already stored. With none, any spec is accepted; an axis value
        that none of them used may be dropped (so a typo that failed before any run
        can be corrected).

    Raises
    ------
    UserError : a fixed setting differs, or an axis lost a value some row used
        (see the module docstring).
    """
    rows = list(rows)
    if not rows:
        return  # nothing stored, nothing to mix with
    old, new = stored.fixed(), given.fixed()
    for name in old:
        if old[name] != new[name]:
            raise UserError(
                f"the output directory holds a sweep with {name} = {old[name]!r}, this one "
                f"has {new[name]!r}; use another --out (a sweep may only add axis values)"
            )
    for axis in AXES:
        used = {json.dumps(row[f"grid.{axis}"]) for row in rows}
        missing = [
            v
            for v in getattr(stored, axis)
            if v not in getattr(given, axis) and json.dumps(v) in used
        ]
        if missing:
            raise UserError(
                f"the output directory holds a sweep that also ran {_OPTION[axis]} "
                f"{', '.join(map(str, missing))}; give those values too, or use another --out"
            )


def load_rows(out: Path) -> dict[str, dict[str, Any]]:
    """The rows already in ``OUT/rows.jsonl``, by key (see :func:`read_journal`)."""
    return read_journal(out / ROWS_FILE, row_key, "sweep row")


def _open_out(out: Path, spec: SweepSpec) -> dict[str, dict[str, Any]]:
    """Create or adopt ``out`` for ``spec``; return the rows already done."""
    spec_path = out / SPEC_FILE
    if spec_path.exists():
        try:
            stored = SweepSpec.from_json(json.loads(read_input_file(spec_path)))
        except (ValueError, KeyError, TypeError, UserError, OSError) as err:
            raise UserError(f"{spec_path}: not a readable sweep spec ({err})") from None
        done = load_rows(out)
        check_extension(stored, spec, done.values())
    elif (out / ROWS_FILE).exists():
        raise UserError(f"{out} has {ROWS_FILE} but no {SPEC_FILE}; use another --out")
    else:
        done = {}
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UserError(f"--out {out}: cannot create the directory ({err.strerror})") from None
    _write_atomic(spec_path, json.dumps(spec.to_json(), indent=2) + "\n")
    return done


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _column_type(values: list[Any]) -> pa.DataType:
    """One Arrow type per column; ints and floats together are float64."""
    import pyarrow as pa  # pyarrow and tqdm only where used: `netsim --help` stays fast

    present = [v for v in values if v is not None]
    if not present:
        return pa.null()
    if all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.int64()
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def rows_table(rows: list[dict[str, Any]]) -> pa.Table:
    """The rows as an Arrow table (columns in order of first appearance).

    Parameters
    ----------
    rows : flat rows (see :func:`flatten`).

    Returns
    -------
    A ``pyarrow.Table``; a missing cell is null, a column of mixed kinds is text.
    """
    import pyarrow as pa

    names = list(dict.fromkeys(name for row in rows for name in row))
    arrays = {}
    for name in names:
        values = [row.get(name) for row in rows]
        kind = _column_type(values)
        if kind == pa.string():
            values = [None if v is None else str(v) for v in values]
        arrays[name] = pa.array(values, type=kind)
    return pa.table(arrays)


def write_tables(out: Path, rows: list[dict[str, Any]]) -> tuple[Path, Path]:
    """Write ``rows`` to ``OUT/sweep.parquet`` and ``OUT/sweep.csv`` (replacing them).

    Returns
    -------
    The paths of the Parquet and the CSV file.
    """
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    table = rows_table(rows)
    parquet, csv = out / PARQUET_FILE, out / CSV_FILE
    for path, write in ((parquet, pq.write_table), (csv, pa_csv.write_csv)):
        tmp = path.with_name(path.name + ".tmp")
        write(table, tmp)
        os.replace(tmp, path)
    return parquet, csv


def read_spec(out: Path) -> SweepSpec:
    """The spec stored in a sweep's output directory.

    Raises
    ------
    UserError : no readable ``OUT/spec.json``.
    """
    path = Path(out) / SPEC_FILE
    if not Path(out).is_dir():
        raise UserError(f"{out}: not a sweep output directory (not a directory)")
    try:
        return SweepSpec.from_json(json.loads(read_input_file(path)))
    except FileNotFoundError:
        raise UserError(f"{out}: not a sweep output directory (no {SPEC_FILE})") from None
    except OSError as err:
        raise UserError(f"{path}: cannot read it ({err.strerror})") from None
    except (ValueError, KeyError, TypeError) as err:
        raise UserError(f"{path}: not a readable sweep spec ({err})") from None


def read_rows(out: Path) -> list[dict[str, Any]]:
    """The rows of a finished sweep, from ``OUT/sweep.parquet``, in grid order.

    Raises
    ------
    UserError : the Parquet file is missing (the sweep has not finished) or damaged.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(out) / PARQUET_FILE
    if not path.exists():
        raise UserError(f"{out}: no {PARQUET_FILE} (run or resume the sweep to the end first)")
    if not path.is_file():
        raise UserError(f"{path}: not a regular file")
    try:
        return pq.read_table(path).to_pylist()
    except (OSError, pa.ArrowException) as err:
        # rows.jsonl is the durable record; the tables are rebuilt from it on a re-run.
        raise UserError(
            f"{path}: not a readable Parquet file ({str(err).splitlines()[0]}); re-run the "
            "same sweep to rewrite it from rows.jsonl"
        ) from None


# ---------------------------------------------------------------------------------------------
# The sweep


def check_points(points: Sequence[GridPoint], base: RunConfig) -> None:
    """Validate every run of a grid before any is started or any output is written.

    Each distinct run, seeds aside (a seed cannot make a run invalid, except through
    the scenario it names), goes through :func:`netsim.runner.checks.check_config`, so a bad
    value anywhere in any axis fails here with one line, not hours into the sweep.

    Raises
    ------
    UserError : the first bad run, naming its option.
    """
    check_protocol_options(base, tuple(dict.fromkeys(point.protocol for point in points)))
    checked: set[RunConfig] = set()
    for point in points:
        config = dataclasses.replace(point.config(base), seed=0)
        if config not in checked:
            check_config(config)
            checked.add(config)


def default_out(spec: SweepSpec) -> Path:
    """``runs/sweep-<digest>``: a directory of its own for every different grid.

    The digest covers the axes and the fixed knobs, so re-running the same sweep resumes
    it and a different sweep never meets "the output directory holds a sweep that...".
    (To extend a sweep with more values, give its directory as ``--out``.)
    """
    text = json.dumps(spec.to_json(), sort_keys=True)
    return Path("runs") / f"sweep-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike[str],
    executor: Executor | None = None,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every grid point not yet in ``out``, then write the tables.

    Parameters
    ----------
    spec : the grid and the fixed knobs.
    out : output directory (created; resumed if it holds a compatible sweep).
    executor : where runs go (see :func:`open_executor`); None = this process.
    progress : show a progress bar on stderr (the command asks for one only when
        stderr is a terminal, so logs get no ``\\r`` lines).
    on_row : called with each new row right after it is stored (a hook for progress
        reports; an exception raised in it stops the sweep, every stored row kept).

    Returns
    -------
    Every row of the grid in grid order, each with its ``point`` index.

    Raises
    ------
    UserError : a bad scenario or option, an incompatible ``out``.
    """
    out = Path(out)
    points = spec.points()
    check_points(points, spec.base)
    done = _open_out(out, spec)
    todo = [p for p in points if p.key() not in done]
    runs = journaled(
        partial(run_point, base=spec.base),
        todo,
        executor,
        out / ROWS_FILE,
        total=len(points),
        desc="sweep",
        unit="run",
        progress=progress,
    )
    with contextlib.closing(runs):
        for point, row in runs:
            done[point.key()] = row
            if on_row is not None:
                on_row(row)
    rows = [{"point": k, **done[p.key()]} for k, p in enumerate(points)]
    write_tables(out, rows)
    return rows
