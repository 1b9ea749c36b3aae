"""Many independent tasks at once: on local worker processes or a Dask cluster, results in
completion order, and each row journaled (appended and synced as its task ends) so an
interrupted study resumes where it stopped. Sweeps, the comparison and the studies all
run this way."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import IO, Any, Protocol, TypeVar

from netsim.errors import UserError

MAX_WORKERS = 512
"""Worker processes: each is a process with its own interpreter, numpy and simulator, so
more than a large machine has cores only costs memory; the default is the CPU count,
clamped to this."""
WORKERS_HELP = (
    f"worker processes, at most {MAX_WORKERS} (each a process of its own) (default: the CPU count)"
)
"""``--workers``' help, in every command that takes it (the option is :func:`open_executor`'s)."""

T = TypeVar("T")
R = TypeVar("R")


@contextlib.contextmanager
def open_executor(workers: int | None = None, dask: str | None = None) -> Iterator[Executor | None]:
    """Open the executor that runs are sent to, and close it on exit.

    Parameters
    ----------
    workers : local worker processes (default: the CPU count); with 1 and no ``dask``,
        runs stay in this process (no executor, ``None`` is yielded). With ``dask =
        "local"`` it is the number of worker processes of the local cluster.
    dask : ``None`` (local processes), ``"local"`` (a Dask ``LocalCluster``) or the
        address of a Dask scheduler (``tcp://host:8786``). Dask is imported only here.

    Yields
    ------
    A :class:`concurrent.futures.Executor` (a Dask client's executor for Dask), or None.

    Raises
    ------
    UserError : ``workers`` outside [1, :data:`MAX_WORKERS`], or ``dask`` given but
        ``dask[distributed]`` missing.
    """
    if workers is None:
        workers = min(os.cpu_count() or 1, MAX_WORKERS)
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        raise UserError(f"--workers must be an integer in [1, {MAX_WORKERS}], got {workers!r}")
    if dask is None:
        if workers == 1:
            yield None
            return
        pool = ProcessPoolExecutor(
            max_workers=workers, initializer=_init_worker, initargs=(os.getpid(),)
        )
        try:
            yield pool
        finally:
            pool.shutdown(cancel_futures=True)
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise UserError(
            "--dask needs the optional dependency dask[distributed] "
            "(pip install 'uav-netsim[dask]')"
        ) from None
    with contextlib.ExitStack() as stack:
        if dask == "local":
            cluster = stack.enter_context(
                LocalCluster(n_workers=workers, threads_per_worker=1, dashboard_address=None)
            )
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(dask, timeout="10s"))
            except OSError as err:
                raise UserError(f"--dask {dask}: cannot reach the scheduler ({err})") from None
        # pure=False: every submission is a fresh run, never a cached result.
        yield client.get_executor(pure=False)


ORPHAN_CHECK_S = 0.5
"""How often a pool worker checks that the process that started it is still alive."""


def _init_worker(parent_pid: int) -> None:
    """Pool worker initializer: Ctrl-C is the parent's to handle (it cancels what is
    queued); and a worker whose parent died (``kill -9`` gives it no chance to stop the
    pool) exits within :data:`ORPHAN_CHECK_S` instead of living on for good."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_when_orphaned, args=(parent_pid,), daemon=True).start()


def _exit_when_orphaned(parent_pid: int) -> None:
    while os.getppid() == parent_pid:
        time.sleep(ORPHAN_CHECK_S)
    os._exit(1)


def map_unordered(
    fn: Callable[[T], R], items: Iterable[T], executor: Executor | None = None
) -> Iterator[tuple[T, R]]:
    """Apply ``fn`` to every item, yielding ``(item, result)`` as each finishes.

    Parameters
    ----------
    fn : a picklable (module-level) function.
    items : its arguments.
    executor : where to run; None = here, in order.

    Yields
    ------
    ``(item, fn(item))`` in completion order. An exception in ``fn`` is raised here;
    closing the generator (or an exception in the consumer, inside
    ``contextlib.closing``) cancels every call not yet started.
    """
    if executor is None:
        for item in items:
            yield item, fn(item)
        return
    futures = {executor.submit(fn, item): item for item in items}
    try:
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        for future in futures:
            future.cancel()


def read_journal(
    path: Path, key: Callable[[dict[str, Any]], str], what: str
) -> dict[str, dict[str, Any]]:
    """The rows already in a JSON-lines journal, by key; a torn last line is cut off.

    A journal is how a long study survives an interruption: one JSON row per finished
    run, appended and synced as each run ends (:func:`append_row`), so a re-run skips
    what is already there.

    Parameters
    ----------
    path : the journal (absent = nothing done yet).
    key : the row's identity (a run written twice keeps its first row).
    what : what a row is, for the error message ("sweep row").

    Returns
    -------
    key -> row.

    Raises
    ------
    UserError : a line other than the last is not a JSON row with a key.
    """
    if not path.exists():
        return {}
    if not path.is_file():  # a FIFO or a device would block or never end
        raise UserError(f"{path}: not a regular file")
    data = path.read_bytes()
    complete = data.rfind(b"\n") + 1
    if complete < len(data):
        # The writer died mid-line: that run is simply not done.
        with open(path, "r+b") as handle:
            handle.truncate(complete)
    rows: dict[str, dict[str, Any]] = {}
    for number, line in enumerate(data[:complete].splitlines(), start=1):
        try:
            row = json.loads(line)
            rows.setdefault(key(row), row)
        except (ValueError, KeyError, TypeError):
            raise UserError(f"{path}:{number}: not a {what}; the file is damaged") from None
    return rows


def journaled(
    fn: Callable[[T], dict[str, Any]],
    todo: Sequence[T],
    executor: Executor | None,
    journal: Path | None,
    *,
    total: int,
    desc: str,
    unit: str,
    progress: bool,
) -> Iterator[tuple[T, dict[str, Any]]]:
    """Run ``fn`` over ``todo`` (:func:`map_unordered`), each row appended to ``journal`` as it
    finishes, under a progress bar of ``total`` items (those not in ``todo`` done already).

    Parameters
    ----------
    fn, todo, executor : as :func:`map_unordered`.
    journal : the JSON-lines journal (:func:`append_row`); None: keep nothing.
    total, desc, unit, progress : the bar's size, label, unit and whether it is drawn.

    Yields
    ------
    ``(item, row)`` in completion order, each row already stored; closing the generator
    cancels what has not started.
    """
    from tqdm import tqdm  # only where used: `netsim --help` stays fast

    bar = tqdm(
        total=total,
        initial=total - len(todo),
        disable=not progress,
        unit=unit,
        desc=desc,
        file=sys.stderr,
    )
    runs = map_unordered(fn, todo, executor)
    with bar, contextlib.ExitStack() as files, contextlib.closing(runs):
        handle = files.enter_context(open(journal, "a")) if journal is not None else None
        for item, row in runs:
            if handle is not None:
                append_row(handle, row)
            bar.update()
            yield item, row


class Task(Protocol):
    """A unit of work of a journaled study: its ``key()`` names it in the journal."""

    def key(self) -> str: ...


K = TypeVar("K", bound=Task)


def journaled_tasks(
    fn: Callable[[K], dict[str, Any]],
    tasks: Sequence[K],
    executor: Executor | None,
    journal: Path,
    *,
    what: str,
    progress: bool,
) -> list[dict[str, Any]]:
    """Every task's row, running only those not yet in ``journal`` (:func:`journaled`).

    Parameters
    ----------
    fn : a task's row, which carries the task's ``key()`` under ``"key"``.
    tasks, executor : as :func:`map_unordered`.
    journal : the JSON-lines journal of finished rows.
    what : what a task is, for the progress bar and the journal's error message.
    progress : whether to draw the bar.

    Returns
    -------
    The rows in ``tasks`` order.
    """
    done = read_journal(journal, lambda row: row["key"], f"{what} row")
    todo = [t for t in tasks if t.key() not in done]
    runs = journaled(
        fn, todo, executor, journal, total=len(tasks), desc=what, unit="run", progress=progress
    )
    with contextlib.closing(runs):
        for task, row in runs:
            done[task.key()] = row
    return [done[t.key()] for t in tasks]


def append_row(handle: IO[str], row: dict[str, Any]) -> None:
    """Append one row to an open journal and sync it to disk before going on."""
    handle.write(json.dumps(row, allow_nan=False) + "\n")
    handle.flush()
    os.fsync(handle.fileno())
