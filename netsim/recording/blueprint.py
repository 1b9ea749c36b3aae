"""The layout a recording opens on: world | decision phase | flight, fitted to 16:10.

- **World** (left): the 3-D scene, the camera placed so that the scenario's extent fills
  the view (:func:`netsim.recording.camera.fit_camera`).
- **Decision phase** (middle), every plot zoomed to the decision phase: *commits* (one
  marker per UAV at the instant it commits, at the height of its target's id, in its
  target's colour), the UAVs holding each target, the share of UAVs decided and
  assigned, the traffic, and the communication graph.
- **Flight** (right), over the whole run (and a little past its end, so the time cursor
  and the last strike stay in view): the distance of every striker to its target,
  grouped by team, the run's own document (what it was, the verdict first, then its
  problems and strikes; WARN rows are what went wrong), and the log of the run and of
  every protocol note.
"""

from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

from netsim.recording.context import Context
from netsim.recording.decision import FRAMES_SERIES_NAMES
from netsim.recording.palette import BACKGROUND_COLOR
from netsim.recording.paths import (
    COMMITS,
    DECISION_SERIES,
    DECISION_TIMELINE,
    EVENTS,
    FRAMES_SERIES,
    GRAPH,
    KILOBYTES_SERIES,
    RANGES,
    TARGET_SERIES,
    TIMELINE,
    TRAILS,
    VERDICT,
    WORLD,
)
from netsim.recording.scene import GRAPH_EDGE_UNITS, Scene
from netsim.recording.window import (
    CHROME_PX,
    COLUMN_SHARES,
    LEGEND_ROW_PX,
    PLOT_FRAME_PX,
    WINDOW_PX,
)

DECISION_ROWS = (0.16, 0.21, 0.13, 0.2, 0.3)
"""Heights in the decision column: commits, UAVs holding each target, decided / assigned,
traffic (frames, with room for its legend, and kB side by side), communication graph."""

TRAFFIC_COLUMNS = (0.64, 0.36)
"""Widths of the frames and the kB plots in the traffic row."""

FLIGHT_ROWS = (0.38, 0.3, 0.32)
"""Heights in the flight column: distance to target, the run's document (verdict first),
the log of the run and of every protocol note."""

RANGE_TAIL = 0.06
"""The distance plot runs this share of the flight past the last end, so that the last
team's synchronised zero is not drawn on the plot's border."""


def _legend(series: int, row_share: float, corner: str) -> rrb.PlotLegend:
    """A legend in ``corner`` of a plot ``row_share`` of a column tall, if all ``series``
    entries fit in it; else none (a legend too long for its plot is cut off, and the
    series it cuts off cannot be told apart; hovering a line still names it)."""
    height_px = row_share * (WINDOW_PX[1] - CHROME_PX)
    fits = 0 < series <= (height_px - PLOT_FRAME_PX) / LEGEND_ROW_PX
    return rrb.PlotLegend(corner=corner, visible=fits)


def build_blueprint(ctx: Context) -> rrb.Blueprint:
    """World | decision phase | flight (module docstring), on the ``sim_time`` timeline.

    Parameters
    ----------
    ctx : the recording's context (its run, scene and last instant).

    Returns
    -------
    The recording's default blueprint.
    """
    result, scene, end_s = ctx.result, ctx.scene, ctx.end_s
    n_targets = result.scenario.n_targets
    # Trails accumulate: show every segment from the start up to the time cursor.
    history = rrb.VisibleTimeRanges(
        [
            rrb.VisibleTimeRange(
                timeline,
                start=rrb.TimeRangeBoundary.infinite(),
                end=rrb.TimeRangeBoundary.cursor_relative(),
            )
            for timeline in (TIMELINE, DECISION_TIMELINE)
        ]
    )
    camera = scene.camera
    world = rrb.Spatial3DView(
        origin=WORLD,
        name="World (m)",
        eye_controls=rrb.EyeControls3D(
            position=tuple(camera.eye_m), look_target=tuple(camera.look_m), eye_up=(0.0, 0.0, 1.0)
        ),
        background=rrb.Background(kind="SolidColor", color=BACKGROUND_COLOR),
        line_grid=rrb.LineGrid3D(visible=False),
        overrides={TRAILS: history},
    )
    decision_end_s = max(result.sim.end_s, 1e-3)
    zoom = rrb.TimeAxis(
        view_range=rr.TimeRange(
            start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
            end=rrb.TimeRangeBoundary.absolute(seconds=1.05 * decision_end_s),
        )
    )
    commits, holding, shares, traffic, _ = DECISION_ROWS

    def decision_plot(
        origin: str, name: str, row_share: float, series: int, **fields: object
    ) -> rrb.TimeSeriesView:
        # Counts rise from 0 late in the phase: the top left is where no line runs.
        return rrb.TimeSeriesView(
            origin=origin,
            name=name,
            axis_x=zoom,
            plot_legend=_legend(series, row_share, "LeftTop"),
            **fields,  # type: ignore[arg-type]
        )

    decision = rrb.Vertical(
        decision_plot(
            COMMITS,
            "Commits: one per UAV, at its target's id",
            commits,
            # The heights name the targets: no legend needed.
            series=0,
            axis_y=rrb.ScalarAxis(range=(0.5, n_targets + 0.5)),
        ),
        decision_plot(TARGET_SERIES, "UAVs holding each target", holding, n_targets),
        decision_plot(DECISION_SERIES, "Share of UAVs decided / assigned", shares, 2),
        rrb.Horizontal(
            decision_plot(FRAMES_SERIES, "Frames, cumulative", traffic, len(FRAMES_SERIES_NAMES)),
            decision_plot(KILOBYTES_SERIES, "kB sent", traffic, 1),
            column_shares=list(TRAFFIC_COLUMNS),
        ),
        rrb.GraphView(
            origin=GRAPH,
            name="Communication graph",
            visual_bounds=_graph_bounds(scene),
            # The layout is the recording's (graph_layout): no force may move it.
            force_link=rrb.archetypes.ForceLink(enabled=False),
            force_many_body=rrb.archetypes.ForceManyBody(enabled=False),
            force_position=rrb.archetypes.ForcePosition(enabled=False),
            force_collision_radius=rrb.archetypes.ForceCollisionRadius(enabled=False),
            force_center=rrb.archetypes.ForceCenter(enabled=False),
        ),
        row_shares=list(DECISION_ROWS),
        name=f"Decision phase (0-{decision_end_s:.2f} s)",
    )
    strikers = sum(j is not None for j in result.assignment)
    # Every text names its UAV, so the entity-path column would only take room.
    log_columns = rrb.TextLogColumns(text_log_columns=["LogLevel", "Body"])
    flight = rrb.Vertical(
        rrb.TimeSeriesView(
            origin=RANGES,
            name="Distance to target per striker (m), by team",
            # Distances fall from the top left to 0: the top right stays clear.
            plot_legend=_legend(strikers, FLIGHT_ROWS[0], "RightTop"),
            axis_x=rrb.TimeAxis(
                view_range=rr.TimeRange(
                    start=rrb.TimeRangeBoundary.absolute(seconds=0.0),
                    end=rrb.TimeRangeBoundary.absolute(seconds=(1.0 + RANGE_TAIL) * end_s),
                )
            ),
        ),
        rrb.TextDocumentView(
            origin=VERDICT,
            name="Run: verdict, problems, strikes",
            format_options=rrb.archetypes.TextDocumentFormat(word_wrap=True),
        ),
        rrb.TextLogView(origin=EVENTS, name="Log: run and protocol notes", columns=log_columns),
        row_shares=list(FLIGHT_ROWS),
        name="Flight",
    )
    return rrb.Blueprint(
        rrb.Horizontal(world, decision, flight, column_shares=list(COLUMN_SHARES)),
        rrb.TimePanel(timeline=TIMELINE, state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.BlueprintPanel(state="collapsed"),
    )


def _graph_bounds(scene: Scene) -> rrb.VisualBounds2D:
    """The graph view's visible range: the layout's box with room for the nodes' names."""
    margin = 0.6 * GRAPH_EDGE_UNITS
    low = scene.graph_xy.min(axis=0) - margin
    high = scene.graph_xy.max(axis=0) + margin
    return rrb.VisualBounds2D(x_range=(low[0], high[0]), y_range=(low[1], high[1]))
