"""What went wrong, written on the map in dark red.

- ``/world/labels/verdict``: over the far edge of the ground, from the decision's end,
  ``DID NOT CONVERGE (...)`` and a medium whose receptions mostly collided.
- ``/world/labels/problems``: on the far side of a target's ring from its name, from its
  strike, ``T5 OVER-STRUCK 2 of N=1`` (and UNDER-STRUCK, TOO SLOW, NOT STRUCK; without a
  flight, an over-filled target).

A run that went as it should writes nothing here.
"""

from __future__ import annotations

from collections import Counter

import numpy as np
import rerun as rr

from netsim.recording.context import Context
from netsim.recording.flight import strikes
from netsim.recording.palette import WARN_TEXT_COLOR
from netsim.recording.paths import PROBLEM_LABELS, VERDICT_LABEL
from netsim.recording.scene import RING_SHARE, target_name_places
from netsim.recording.stream import Recorder
from netsim.runner.report import collision_warning


def log_verdict_mark(rec: Recorder, ctx: Context) -> None:
    """The verdict of a decision that did not converge (or whose frames mostly collided),
    over the far edge of the ground, from the decision's end."""
    result, scene = ctx.result, ctx.scene
    sim = result.sim
    problem = collision_warning(sim.counters.receptions, sim.counters.collisions)
    words = [] if result.converged else [f"DID NOT CONVERGE ({result.end_reason})"]
    words += [problem.removeprefix("WARN: ").split(";")[0]] if problem else []
    if words:
        far = np.array([[scene.centre_m[0], scene.high_m[1], 0.0]])
        rec.static_log(VERDICT_LABEL, rr.Points3D.from_fields(radii=[0.0], show_labels=True))
        rec.temporal(
            VERDICT_LABEL,
            [sim.end_s],
            rr.Points3D.columns(positions=far, labels=["; ".join(words)], colors=[WARN_TEXT_COLOR]),
        )


def log_problem_marks(rec: Recorder, ctx: Context) -> None:
    """The problem of each target, on the far side of its ring from its name, from its
    strike (with a flight) or the decision's end (without: an over-filled target only)."""
    result, flight, scene = ctx.result, ctx.flight, ctx.scene
    sim = result.sim
    target_ids = result.problem.target_ids
    marks: list[tuple[float, int, str]] = []
    if flight is not None:
        for x in strikes(result, flight):
            if x.problem:
                count = f"{len(x.arrived)} of N={x.need}"
                marks.append((x.when_s, x.target, f"T{target_ids[x.target]} {x.problem} {count}"))
    else:
        holders = Counter(j for j, alive in zip(sim.decisions, sim.alive, strict=True) if alive)
        for j, target in enumerate(result.scenario.targets):
            if holders.get(j, 0) > target.required:
                text = f"T{target.id} OVER-FILLED {holders[j]} for N={target.required}"
                marks.append((sim.end_s, j, text))
    if not marks:
        return
    marks.sort()
    target_m = ctx.targets_m
    _, anchors, shown = target_name_places(result, scene)
    # Opposite the name (north of a name-less target).
    away = np.where(shown[:, None], 2.0 * target_m - anchors, anchors)
    away[~shown, 1] += RING_SHARE * scene.target_radius_m[~shown] + 2.0 * scene.label_half_m(1)[1]
    count = np.arange(1, len(marks) + 1)
    rec.static_log(PROBLEM_LABELS, rr.Points3D.from_fields(radii=[0.0], show_labels=True))
    rec.temporal(
        PROBLEM_LABELS,
        np.array([t for t, _, _ in marks]),
        rr.Points3D.columns(
            positions=[away[j] for c in count for _, j, _ in marks[:c]],
            labels=[text for c in count for _, _, text in marks[:c]],
            colors=[WARN_TEXT_COLOR] * int(count.sum()),
        ).partition(lengths=count),
    )
