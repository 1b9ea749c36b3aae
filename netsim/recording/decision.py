"""The decision phase as time series: traffic, progress, who holds which target, commits.

Under ``/metrics`` (the first four in steps, to the end of the run):

- ``traffic/frames``: cumulative frames put on the air, receptions, receptions lost and
  receptions collided (:data:`FRAMES_SERIES_NAMES`); ``traffic/kilobytes``: cumulative
  kilobytes sent.
- ``decision``: the share of UAVs that are finished ("decided": their agent's last
  finish time has passed, a row at every finish) and that hold a target ("assigned").
- ``targets``: the number of UAVs holding each target, one series per target in its
  colour (above N_j means over-filled).
- ``commits``: one point per UAV that commits, at its commit time
  (:func:`netsim.swarm.simulation.commit_times_s`), of its target's id, in its target's colour.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from netsim.recording.context import Context
from netsim.recording.palette import COLLIDED_COLOR, LOST_COLOR, RECEIVED_COLOR
from netsim.recording.paths import (
    COMMITS,
    DECISION_SERIES,
    FRAMES_SERIES,
    KILOBYTES_SERIES,
    TARGET_SERIES,
)
from netsim.recording.stream import Recorder
from netsim.swarm.simulation import commit_times_s

FRAMES_SERIES_NAMES = ("frames sent", "receptions", "receptions lost", "receptions collided")
"""The series of :data:`FRAMES_SERIES`, cumulative, in this order."""


def _step_lines(**fields: object) -> rr.SeriesLines:
    """Series styling; every series here is a count that changes in steps, so draw steps."""
    return rr.SeriesLines(interpolation_mode="StepAfter", **fields)  # type: ignore[arg-type]


def _running_total(per_batch: Sequence[float]) -> np.ndarray:
    """0, then the running total after each batch, then that total again (at the end)."""
    total = np.concatenate(([0.0], np.cumsum(per_batch, dtype=float)))
    return np.append(total, total[-1])


def log_traffic(rec: Recorder, ctx: Context) -> None:
    """Frames (sent, received, lost, collided) and kilobytes sent, cumulative."""
    frame_t, batches = ctx.frames
    t = np.concatenate(([0.0], frame_t, [ctx.end_s]))
    sent = _running_total([len(b) for b in batches])
    received = _running_total([sum(len(r.receivers) for r in b) for b in batches])
    lost = _running_total([sum(len(r.lost) for r in b) for b in batches])
    collided = _running_total([sum(len(r.collided) for r in b) for b in batches])
    kb = _running_total([sum(r.size_bytes for r in b) / 1000.0 for b in batches])
    rec.static_log(
        FRAMES_SERIES,
        _step_lines(
            names=list(FRAMES_SERIES_NAMES),
            colors=[(140, 120, 235), RECEIVED_COLOR[:3], LOST_COLOR[:3], COLLIDED_COLOR[:3]],
        ),
    )
    rec.temporal(
        FRAMES_SERIES,
        t,
        rr.Scalars.columns(
            scalars=np.column_stack((sent, received, lost, collided)).ravel()
        ).partition(lengths=[len(FRAMES_SERIES_NAMES)] * len(t)),
    )
    rec.static_log(KILOBYTES_SERIES, _step_lines(names=["kB sent"], colors=[(250, 200, 90)]))
    rec.temporal(KILOBYTES_SERIES, t, rr.Scalars.columns(scalars=kb))


def _progress_times(ctx: Context) -> np.ndarray:
    """Every state change, finish and the run's end: where the progress series step.

    A UAV that holds a target when it finishes changes no state: its finish is a row too.
    """
    finish_t = [f for f in ctx.result.sim.finish_times_s if f is not None]
    return np.unique(np.concatenate((ctx.states.change_times(), finish_t, [ctx.end_s])))


def log_shares(rec: Recorder, ctx: Context) -> None:
    """The share of UAVs decided (finished) and assigned (holding a target)."""
    finish = ctx.result.sim.finish_times_s
    change_t = _progress_times(ctx)
    codes = ctx.states.all_at(change_t)
    n = codes.shape[1]
    decided = np.array([sum(f is not None and f <= t_s for f in finish) for t_s in change_t]) / n
    assigned = (codes >= 0).sum(axis=1) / n
    rec.static_log(
        DECISION_SERIES,
        _step_lines(names=["decided", "assigned"], colors=[(140, 120, 235), (70, 190, 90)]),
    )
    rec.temporal(
        DECISION_SERIES,
        change_t,
        rr.Scalars.columns(scalars=np.column_stack((decided, assigned)).ravel()).partition(
            lengths=[2] * len(change_t)
        ),
    )


def log_holders(rec: Recorder, ctx: Context) -> None:
    """The number of UAVs holding each target, one series per target in its colour."""
    targets = ctx.result.scenario.targets
    if not targets:
        return
    change_t = _progress_times(ctx)
    codes = ctx.states.all_at(change_t)
    counts = np.stack([(codes == j).sum(axis=1) for j in range(len(targets))], axis=1)
    rec.static_log(
        TARGET_SERIES,
        _step_lines(
            names=[f"T{t.id} (N={t.required})" for t in targets], colors=ctx.scene.palette[:, :3]
        ),
    )
    rec.temporal(
        TARGET_SERIES,
        change_t,
        rr.Scalars.columns(scalars=counts.ravel().astype(float)).partition(
            lengths=[len(targets)] * len(change_t)
        ),
    )


def log_commits(rec: Recorder, ctx: Context) -> None:
    """One marker per committed UAV, at its commit time, at the height of its target's id,
    in its target's colour: one series in one entity, a row per commit (an entity per
    target made a large swarm slow to open)."""
    result, scene = ctx.result, ctx.scene
    target_ids = result.problem.target_ids
    # Same-instant commits to one target draw as one marker; to several, one each.
    commits = sorted(
        {
            (t_s, j)
            for j, t_s in zip(result.sim.decisions, commit_times_s(result.sim), strict=True)
            if j is not None and t_s is not None
        }
    )
    if not commits:
        return
    rec.static_log(COMMITS, rr.SeriesPoints(markers=["diamond"], marker_sizes=[5.0]))
    rec.temporal(
        COMMITS,
        np.array([t_s for t_s, _ in commits]),
        [
            *rr.Scalars.columns(scalars=[float(target_ids[j]) for _, j in commits]),
            *rr.SeriesPoints.columns(colors=scene.palette[[j for _, j in commits], :3]),
        ],
    )
