"""Writing a recording: :func:`write_recording`, one small writer per entity family.

Each entry of :data:`FAMILIES` writes one family of entities (the module that holds it
documents them) from the shared :class:`~netsim.recording.context.Context`, so a new
view of the run is one more function here, not a change to the others.
"""

from __future__ import annotations

import time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import rerun as rr

from netsim.errors import UserError
from netsim.flight.flying import FlightResult
from netsim.recording.blueprint import build_blueprint
from netsim.recording.context import Context, make_context
from netsim.recording.decision import log_commits, log_holders, log_shares, log_traffic
from netsim.recording.events import log_run_document, log_run_log, log_uav_notes
from netsim.recording.flight import log_assignments, log_impacts, log_ranges
from netsim.recording.marks import log_problem_marks, log_verdict_mark
from netsim.recording.network import log_frames, log_graph, log_links
from netsim.recording.paths import APP_ID
from netsim.recording.stream import Recorder
from netsim.recording.world import (
    log_ground,
    log_target_names,
    log_targets,
    log_trails,
    log_uav_names,
    log_uavs,
)
from netsim.runner import RunResult

FAMILIES: tuple[Callable[[Recorder, Context], None], ...] = (
    log_ground,
    log_targets,
    log_target_names,
    log_uavs,
    log_trails,
    log_uav_names,
    log_links,
    log_frames,
    log_graph,
    log_uav_notes,
    log_run_log,
    log_run_document,
    log_traffic,
    log_shares,
    log_holders,
    log_commits,
    log_verdict_mark,
    log_problem_marks,
    log_assignments,
    log_impacts,
    log_ranges,
)
"""The writers of a recording, one per entity family, in the order they write."""


@dataclass(frozen=True)
class RecordingStats:
    """What :func:`write_recording` wrote.

    Attributes
    ----------
    path : the ``.rrd`` file.
    bytes : its size in bytes.
    wall_s : wall-clock time the recording took, seconds.
    entity_paths : every entity path that holds data, sorted.
    rows : entity path -> number of temporal rows written to it (static data excluded;
        a row on both timelines counts once).
    static_entities : entity paths holding static data, sorted.
    """

    path: Path
    bytes: int
    wall_s: float
    entity_paths: tuple[str, ...]
    rows: Mapping[str, int]
    static_entities: tuple[str, ...]


def write_recording(
    result: RunResult,
    flight: FlightResult | None,
    path: str | Path,
    *,
    recording_id: str | None = None,
) -> RecordingStats:
    """Record a run (and optionally its flight) to a Rerun ``.rrd`` file.

    Parameters
    ----------
    result : the run, simulated with ``RunConfig(log_transmissions=True)`` so that its
        frames can be drawn.
    flight : the flown decision (:func:`netsim.flight.flying.fly_decision`) or None to record
        the decision phase alone (UAVs then stay at their start positions).
    path : the ``.rrd`` file to write (its directory must exist; overwritten).
    recording_id : Rerun recording id; default derived from the run's configuration.

    Returns
    -------
    :class:`RecordingStats` of the file written. Raises :class:`UserError` when the file
    cannot be written and ValueError when ``result`` lacks its transmission log or
    ``flight`` is not a flight of ``result``'s UAVs.
    """
    start = time.perf_counter()
    path = Path(path)
    sim = result.sim
    if sim.counters.transmissions and not sim.transmissions:
        raise ValueError(
            "result.sim.transmissions is empty although frames were sent: "
            "run with RunConfig(log_transmissions=True) to record the traffic"
        )
    if flight is not None and tuple(flight.uav_ids) != tuple(result.problem.uav_ids):
        raise ValueError("flight.uav_ids do not match the run's UAVs")
    if not path.parent.is_dir():
        raise UserError(f"cannot write recording {path}: directory {path.parent} does not exist")
    if recording_id is None:
        key = f"{result.config!r}|flight={flight is not None}"
        recording_id = str(uuid.uuid5(uuid.NAMESPACE_URL, f"{APP_ID}:{key}"))

    ctx = make_context(result, flight)
    stream = rr.RecordingStream(APP_ID, recording_id=recording_id)
    try:
        stream.save(path, default_blueprint=build_blueprint(ctx))
    except RuntimeError as err:  # how the SDK reports a file it cannot create
        raise UserError(f"cannot write recording {path}: {err}") from None
    rec = Recorder(stream, sim.end_s)
    for family in FAMILIES:
        family(rec, ctx)
    stream.flush()
    stream.disconnect()

    paths = set(rec.rows) | rec.static
    return RecordingStats(
        path=path,
        bytes=path.stat().st_size,
        wall_s=time.perf_counter() - start,
        entity_paths=tuple(sorted(paths)),
        rows=MappingProxyType(dict(sorted(rec.rows.items()))),
        static_entities=tuple(sorted(rec.static)),
    )
