"""The flight: who flies at what, when each target is struck, how far each striker is.

- ``/world/assignments``: an arrow from each UAV that holds a target to that target,
  until it arrives.
- ``/world/impacts``: a ring around each target once its last striker has arrived (red
  when the strike went wrong: :func:`strikes`).
- ``/metrics/range``: the distance (m) from each striker to its target, one series
  (instance) per striker named ``T2: U7``, team by team in the team's colour, from t = 0
  to its arrival (about 0 there) or death: the strikers of one target reach 0 together
  (the synchronised arrival).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import rerun as rr

from netsim.flight.flying import FlightResult
from netsim.recording.context import Context
from netsim.recording.palette import IMPACT_COLOR, LOST_COLOR
from netsim.recording.paths import ASSIGNMENTS, IMPACTS, RANGES
from netsim.recording.scene import RING_SHARE, circle
from netsim.recording.stream import Recorder
from netsim.runner import RunResult


@dataclass(frozen=True)
class Strike:
    """How one target of the flight was struck: ``problem`` is "" when as it should be."""

    target: int
    when_s: float
    arrived: tuple[int, ...]
    need: int
    problem: str


def strikes(result: RunResult, flight: FlightResult) -> list[Strike]:
    """One :class:`Strike` per target of the flight, by target index.

    A target nobody reached is NOT STRUCK at its planned arrival; one reached by more or
    fewer strikers than it needs is OVER- or UNDER-STRUCK at its last arrival; one hit
    below the impact speed it needs is TOO SLOW.
    """
    out = []
    for j, tf in sorted(flight.targets.items()):
        arrived = tuple(k for k in tf.members if flight.outcome[k] == "arrived")
        need = int(result.scenario.targets[j].required)
        if not arrived:
            out.append(Strike(j, tf.arrival_time_s, arrived, need, "NOT STRUCK"))
            continue
        problem = (
            "OVER-STRUCK"
            if len(arrived) > need
            else "UNDER-STRUCK"
            if len(arrived) < need
            else "TOO SLOW"
            if tf.min_impact_speed_mps < tf.required_impact_speed_mps
            else ""
        )
        when = float(max(flight.arrival_time_s[k] for k in arrived))
        out.append(Strike(j, when, arrived, need, problem))
    return out


def log_assignments(rec: Recorder, ctx: Context) -> None:
    """An arrow from each striker to its target while it flies (on about 200 instants)."""
    flight, tracks, states, scene = ctx.flight, ctx.tracks, ctx.states, ctx.scene
    if flight is None:
        return
    targets_m = ctx.targets_m
    grid = flight.t_s[:: max(1, math.ceil(len(flight.t_s) / 200))]
    end = tracks.ends_s()
    times = np.unique(np.concatenate((grid, states.change_times(), end)))
    pos = tracks.at(times)
    codes = states.all_at(times)
    origins, vectors, colors, lengths = [], [], [], []
    for row, t_s in enumerate(times):
        flying = (codes[row] >= 0) & (t_s < end)
        ks = np.flatnonzero(flying)
        origins.extend(pos[row, ks])
        vectors.extend(targets_m[codes[row, ks]] - pos[row, ks])
        colors.extend(scene.palette[codes[row, ks]])
        lengths.append(len(ks))
    rec.static_log(ASSIGNMENTS, rr.Arrows3D.from_fields(radii=[0.7 * scene.line_radius_m]))
    rec.temporal(
        ASSIGNMENTS,
        times,
        rr.Arrows3D.columns(
            origins=np.array(origins).reshape(-1, 3),
            vectors=np.array(vectors).reshape(-1, 3),
            colors=np.array(colors, dtype=np.uint8).reshape(-1, 4),
        ).partition(lengths=lengths),
    )


def log_impacts(rec: Recorder, ctx: Context) -> None:
    """A ring on each target from its last striker's arrival (red when it went wrong)."""
    result, flight, scene = ctx.result, ctx.flight, ctx.scene
    if flight is None:
        return
    targets_m = ctx.targets_m
    struck = sorted(
        (strike for strike in strikes(result, flight) if strike.arrived),
        key=lambda strike: strike.when_s,
    )
    if not struck:
        return
    ids = result.problem.uav_ids
    lift = np.array([0.0, 0.0, scene.line_radius_m])
    rings = [
        targets_m[x.target] + lift + circle(RING_SHARE * scene.target_radius_m[x.target])
        for x in struck
    ]
    labels = [
        f"T{result.problem.target_ids[x.target]} hit by "
        + ",".join(f"U{ids[k]}" for k in x.arrived)
        + f" at {x.when_s:.2f} s"
        for x in struck
    ]
    # A strike that went wrong (over- or under-struck, too slow) rings red.
    colors = [LOST_COLOR if x.problem else IMPACT_COLOR for x in struck]
    rec.static_log(
        IMPACTS,
        rr.LineStrips3D.from_fields(radii=[1.5 * scene.line_radius_m], show_labels=False),
    )
    # Each row holds every ring so far: a struck target stays marked.
    count = np.arange(1, len(rings) + 1)
    rec.temporal(
        IMPACTS,
        np.array([x.when_s for x in struck]),
        rr.LineStrips3D.columns(
            strips=[ring for c in count for ring in rings[:c]],
            labels=[label for c in count for label in labels[:c]],
            colors=np.array([color for c in count for color in colors[:c]], dtype=np.uint8),
        ).partition(lengths=count),
    )


def log_ranges(rec: Recorder, ctx: Context) -> None:
    """Every striker's distance (m) to its target from t = 0 to its end, one series each,
    named ``T3: U19`` in its team's colour, team by team, all in one entity."""
    result, flight, tracks, scene = ctx.result, ctx.flight, ctx.tracks, ctx.scene
    if flight is None:
        return
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    strikers = sorted((j, k) for k, j in enumerate(flight.assignment) if j is not None)
    if not strikers:
        return
    js, ks = (np.array(column) for column in zip(*strikers, strict=True))
    times = np.unique(np.concatenate([tracks.times[k] for k in ks]))
    distance_m = np.linalg.norm(tracks.at(times)[:, ks] - ctx.targets_m[js], axis=2)
    # A series ends at its striker's end (a gap, NaN, in the rows of the others).
    distance_m[times[:, None] > tracks.ends_s()[ks][None, :]] = np.nan
    rec.static_log(
        RANGES,
        rr.SeriesLines(
            colors=scene.palette[js, :3],
            names=[f"T{target_ids[j]}: U{ids[k]}" for j, k in strikers],
            widths=[2.0] * len(strikers),
        ),
    )
    rec.temporal(
        RANGES,
        times,
        rr.Scalars.columns(scalars=distance_m.ravel()).partition(
            lengths=[len(strikers)] * len(times)
        ),
    )
