"""The 3-D world: ground, targets, UAVs, their trails and their names.

``/world`` is in metres, east-north-up (``ViewCoordinates.RIGHT_HAND_Z_UP``).

- ``area``: the ground rectangle holding every start, target and flown point (4 %
  margin).
- ``targets``: static spheres on the ground; the radius grows with sqrt(V) (area ~
  value); each target has its own colour, which every UAV on it wears.
- ``uavs``: one entity, one instance per UAV (instance k is UAV k at every instant, so
  selecting one in the viewer follows that UAV), a row with every UAV's position at each
  instant some UAV has a flown sample, and rows of colours, sizes and hover names
  (``U7>T2``) where a state changes: small and light grey while undecided, large in its
  target's colour once it holds one, smaller still, grey and translucent as a reserve
  (finished without a target), purple once killed. A striker vanishes (radius 0) when it
  hits.
- ``trails``: one entity; each row holds, for every UAV still flying, the segment it
  flew since the row before, in the colour of its state (reserves thin and
  translucent), its class id the UAV's id (the annotation context names it ``U7``, so
  hovering a segment names its UAV). The 3-D view shows every row up to the time cursor
  (a visible time range on this entity), so the trails grow as time runs.
- ``labels/targets`` and ``labels/uavs``: the drawn names, in dark text (the viewer
  draws a 3-D label in its point's colour on a light box, where light colours cannot be
  read). A target's (``T1 A V=200 N=2``, or ``T12`` beyond ``TARGET_NAME_LIMIT``
  targets) sits just south of its impact ring, or north, east or west of it where that
  covers another name (:func:`netsim.recording.scene.target_label_anchors`). A UAV's
  (``U7``, ``U7 killed``) sits just above it while it holds a target (until it hits) or
  once it is killed, except where it would cover a target's name; reserves are not
  named, and beyond ``LABEL_LIMIT`` such UAVs nobody is.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from netsim.recording.context import Context
from netsim.recording.palette import DEAD, GROUND_COLOR, LABEL_TEXT_COLOR, state_style
from netsim.recording.paths import AREA, TARGET_LABELS, TARGETS, TRAILS, UAV_LABELS, UAVS, WORLD
from netsim.recording.scene import LABEL_LIMIT, target_name_places
from netsim.recording.stream import Recorder


def log_ground(rec: Recorder, ctx: Context) -> None:
    """The world's frame and the ground area (static)."""
    scene = ctx.scene
    rec.static_log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP)
    half = 0.5 * (scene.high_m - scene.low_m)
    centre = scene.centre_m
    rec.static_log(
        AREA,
        rr.Boxes3D(
            centers=[[centre[0], centre[1], 0.0]],
            half_sizes=[[half[0], half[1], 0.0]],
            colors=[GROUND_COLOR],
            fill_mode="solid",
        ),
    )


def log_targets(rec: Recorder, ctx: Context) -> None:
    """The targets as spheres, sized by value, with their full names for hovering (static)."""
    targets = ctx.result.scenario.targets
    if not targets:
        return
    names = [f"T{t.id} {t.kind} V={t.value:g} N={t.required}" for t in targets]
    # Names stay on the spheres for hovering; the drawn ones are dark, below the rings.
    rec.static_log(
        TARGETS,
        rr.Points3D(
            ctx.targets_m,
            radii=ctx.scene.target_radius_m,
            colors=ctx.scene.palette,
            labels=names,
            show_labels=False,
        ),
    )


def log_target_names(rec: Recorder, ctx: Context) -> None:
    """The targets' drawn names, in dark text beside their rings (static)."""
    if not ctx.result.scenario.targets:
        return
    drawn, anchors, shown = target_name_places(ctx.result, ctx.scene)
    rec.static_log(
        TARGET_LABELS,
        rr.Points3D(
            anchors[shown],
            radii=0.0,
            colors=[LABEL_TEXT_COLOR],
            labels=[name for name, keep in zip(drawn, shown, strict=True) if keep],
            show_labels=True,
        ),
    )


def uav_label(uav_id: int, state: int, target_ids: Sequence[int] | None) -> str:
    """``U7>T2`` for UAV 7 holding target 2 (``U7`` without ``target_ids``), ``U7 killed``."""
    if state >= 0 and target_ids is not None:
        return f"U{uav_id}>T{target_ids[state]}"
    return f"U{uav_id} killed" if state == DEAD else f"U{uav_id}"


def log_uavs(rec: Recorder, ctx: Context) -> None:
    """Every UAV as an instance of one entity: positions, and state colour, size and name."""
    tracks, states, scene = ctx.tracks, ctx.states, ctx.scene
    ids, target_ids = ctx.result.problem.uav_ids, ctx.result.problem.target_ids
    n = len(ids)
    # The name is for hovering: the drawn names are UAV_LABELS'.
    rec.static_log(UAVS, rr.Points3D.from_fields(show_labels=False))
    times = tracks.sample_times()
    rec.temporal(
        UAVS,
        times,
        rr.Points3D.columns(positions=tracks.at(times).reshape(-1, 3)).partition(
            lengths=[n] * len(times)
        ),
    )
    arrived = np.array(tracks.arrived, dtype=bool)
    style_t = np.unique(np.concatenate((states.change_times(), tracks.ends_s()[arrived])))
    codes = states.all_at(style_t)
    colors, radii = state_style(codes, scene.palette, scene.uav_radius_m)
    # A striker is gone once it hits: its trail ends on the target. (Its instance stays,
    # drawn at radius 0, so that instance k is UAV k in every row.)
    radii[tracks.hit(style_t)] = 0.0
    rec.temporal(
        UAVS,
        style_t,
        rr.Points3D.columns(
            colors=colors.reshape(-1, 4),
            radii=radii.ravel(),
            labels=[
                uav_label(ids[k], int(s), target_ids) for row in codes for k, s in enumerate(row)
            ],
        ).partition(lengths=[n] * len(style_t)),
    )


def log_trails(rec: Recorder, ctx: Context) -> None:
    """Every UAV's flown path as one entity: a row per flown instant, a segment per UAV
    that flew since the row before, in its state's colour, its class id the UAV's id."""
    tracks, scene = ctx.tracks, ctx.scene
    times = tracks.sample_times()
    if len(times) < 2:
        return
    ids = np.asarray(ctx.result.problem.uav_ids)
    pos = tracks.at(times)
    # UAV k flew from row i-1 to row i if it had not ended by row i-1 (its end is one of
    # the instants, so the segments of one UAV tile its flight from 0 to its end).
    flying = times[:-1, None] < tracks.ends_s()[None, :]
    rows, ks = np.nonzero(flying)
    segments = np.stack((pos[rows, ks], pos[rows + 1, ks]), axis=1)
    codes = ctx.states.all_at(times[1:])[rows, ks]
    colors, radii = state_style(codes, scene.palette, scene.line_radius_m)
    rec.static_log(
        TRAILS,
        rr.AnnotationContext([rr.AnnotationInfo(id=int(u), label=f"U{u}") for u in ids]),
        rr.LineStrips3D.from_fields(show_labels=False),
    )
    rec.temporal(
        TRAILS,
        times[1:],
        rr.LineStrips3D.columns(
            strips=segments, colors=colors, radii=radii, class_ids=ids[ks]
        ).partition(lengths=flying.sum(axis=1)),
    )


def log_uav_names(rec: Recorder, ctx: Context) -> None:
    """Dark names above the UAVs that hold a target (until they hit) or were killed,
    left out where they would cover a target's name or another UAV's.

    Nothing when more than :data:`LABEL_LIMIT` UAVs are ever named.
    """
    result, tracks, states, scene = ctx.result, ctx.tracks, ctx.states, ctx.scene
    ids = result.problem.uav_ids
    times = np.unique(np.concatenate((tracks.sample_times(), states.change_times())))
    codes = states.all_at(times)
    named = ((codes >= 0) & ~tracks.hit(times)) | (codes == DEAD)
    if not 0 < named.any(axis=0).sum() <= LABEL_LIMIT:
        return
    # Above the UAV (a target's name is south of it, lower on the view), and left out
    # while it would cover a target's name: a striker over its target is named by colour.
    pos = tracks.at(times) + np.array([0.0, 0.0, 1.6 * scene.uav_radius_m])
    chars = np.array([len(f"U{u}") for u in ids])[None, :] + 7 * (codes == DEAD)
    half_w, half_h = scene.label_half_m(chars, pos)
    xy = scene.screen(pos)
    drawn, anchors, shown = target_name_places(result, scene)
    for j in np.flatnonzero(shown):
        name_xy = scene.screen(anchors[j])
        name_w, name_h = scene.label_half_m(len(drawn[j]), anchors[j])
        named &= (np.abs(xy[..., 0] - name_xy[0]) >= half_w + name_w) | (
            np.abs(xy[..., 1] - name_xy[1]) >= half_h + name_h
        )
    # Nor may two UAV names cover each other (strikers closing on one target): in each
    # row the lower id keeps its name, the other is left to hovering until they part.
    for row in range(len(times)):
        kept: list[int] = []
        for k in np.flatnonzero(named[row]):
            gap = np.abs(xy[row, k] - xy[row, kept])
            if np.any(
                (gap[:, 0] < half_w[row, k] + half_w[row, kept])
                & (gap[:, 1] < half_h[row, k] + half_h[row, kept])
            ):
                named[row, k] = False
            else:
                kept.append(int(k))
    rows, cols = np.nonzero(named)
    rec.static_log(
        UAV_LABELS,
        rr.Points3D.from_fields(radii=[0.0], colors=[LABEL_TEXT_COLOR], show_labels=True),
    )
    rec.temporal(
        UAV_LABELS,
        times,
        rr.Points3D.columns(
            positions=pos[rows, cols],
            # The sphere's colour and arrow tell the target; a short name fits between
            # neighbours 10 m apart on a start line.
            labels=[
                uav_label(ids[k], int(codes[r, k]), None) for r, k in zip(rows, cols, strict=True)
            ],
        ).partition(lengths=named.sum(axis=1)),
    )
