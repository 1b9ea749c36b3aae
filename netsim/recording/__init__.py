"""One run as a Rerun recording: the world, the network at work, the decision, the flight.

A recording is one ``.rrd`` file that ``rerun FILE.rrd`` (or ``netsim view FILE.rrd``)
opens on a ready-made layout (``docs/recording/README.md`` shows it).
:func:`write_recording` writes it.

Two timelines
-------------
``sim_time`` (a duration, in simulated seconds) holds everything. The decision phase and
the flight share it: the flight's t = 0 is the decision phase's t = 0, and a UAV starts
its strike when it commits (:mod:`netsim.flight`), so a slow decision shows as a late
strike. The decision phase is short next to the flight (0.1-1.2 s of 10-20 s), so
``decision_time`` holds the same rows again, but only those up to the end of the decision
phase: pick it in the time panel's timeline menu and the scrubber spans the decision
alone. Values on both timelines are the same instants.

The package, one idea a module
------------------------------
What is drawn, each module documenting the entities it writes (their paths are in
:mod:`~netsim.recording.paths`):

- :mod:`~netsim.recording.world`: ground, targets, UAVs, trails and their names.
- :mod:`~netsim.recording.network`: links and frames on the map, the communication graph.
- :mod:`~netsim.recording.decision`: traffic, progress, holders and commits as series.
- :mod:`~netsim.recording.flight`: assignment arrows, impact rings, distance to target.
- :mod:`~netsim.recording.events`: protocol notes, the run log and its document.
- :mod:`~netsim.recording.marks`: what went wrong, in red on the map.
- :mod:`~netsim.recording.blueprint`: the layout the viewer opens on.

What they draw from: :mod:`~netsim.recording.history` (flown tracks and UAV states over
time), :mod:`~netsim.recording.scene` (sizes, where names go), :mod:`~netsim.recording.camera`
(the 3-D eye), :mod:`~netsim.recording.graph_layout` (the graph view's layout),
:mod:`~netsim.recording.palette` (colours), :mod:`~netsim.recording.window` (the window
it is laid out for), gathered in :mod:`~netsim.recording.context`.
:mod:`~netsim.recording.writer` runs one writer per entity family over a
:mod:`~netsim.recording.stream` that batches every row.

Choices where nothing else decides
----------------------------------
- **One entity per family.** All UAVs are instances of one entity, all trail segments of
  another, with a row per instant holding every instance, never an entity per UAV: the
  viewer's cost grows with entities and rows, and a 200-UAV run with an entity per UAV
  and per trail took minutes to open. Instance k of ``/world/uavs`` is UAV k throughout.
- **Batched logging.** Every temporal entity is written by one ``send_columns`` call per
  timeline set, never one ``log`` per sample: a 50-UAV run with its flight records in
  well under a second. Only static data goes through ``log``. Every call is strict: a bad
  logging call raises instead of warning.
- **Between samples.** Positions at other instants (a frame's sender at its time, an
  arrow's tail, a label, the UAVs at another UAV's exact end) are linear interpolations
  of the flown samples; before its first sample a UAV is at its first sample, after its
  last at its last. Without a flight, UAVs stay at their start positions.
- **Recording id.** By default a UUID derived from the run's configuration and whether a
  flight is included, so the same run recorded twice is the same recording to Rerun
  (which merges recordings by id) and a file's identity does not depend on the clock.
"""

from netsim.recording.blueprint import RANGE_TAIL
from netsim.recording.camera import (
    CAMERA_ELEVATIONS_DEG,
    CAMERA_MARGIN,
    Camera,
    fit_camera,
    outline_mask,
)
from netsim.recording.decision import FRAMES_SERIES_NAMES
from netsim.recording.graph_layout import graph_layout, stress_layout
from netsim.recording.network import ARC_POINTS, FRAME_FLASH_S, LINK_REDRAW_S, arcs
from netsim.recording.palette import target_colors
from netsim.recording.paths import (
    APP_ID,
    AREA,
    ASSIGNMENTS,
    COMMITS,
    DECISION_SERIES,
    DECISION_TIMELINE,
    EVENTS,
    FRAMES,
    FRAMES_SERIES,
    GRAPH,
    IMPACTS,
    KILOBYTES_SERIES,
    LINKS,
    PROBLEM_LABELS,
    RANGES,
    RUN_EVENTS,
    SENDERS,
    TARGET_LABELS,
    TARGET_SERIES,
    TARGETS,
    TIMELINE,
    TRAILS,
    UAV_EVENTS,
    UAV_LABELS,
    UAVS,
    VERDICT,
    VERDICT_LABEL,
    WORLD,
)
from netsim.recording.scene import GRAPH_EDGE_UNITS, LABEL_LIMIT, target_label_anchors
from netsim.recording.window import VIEW_FOV_Y_DEG, world_view_aspect
from netsim.recording.writer import RecordingStats, write_recording

__all__ = [
    "APP_ID",
    "ARC_POINTS",
    "AREA",
    "ASSIGNMENTS",
    "CAMERA_ELEVATIONS_DEG",
    "CAMERA_MARGIN",
    "COMMITS",
    "DECISION_SERIES",
    "DECISION_TIMELINE",
    "EVENTS",
    "FRAMES",
    "FRAMES_SERIES",
    "FRAMES_SERIES_NAMES",
    "FRAME_FLASH_S",
    "GRAPH",
    "GRAPH_EDGE_UNITS",
    "IMPACTS",
    "KILOBYTES_SERIES",
    "LABEL_LIMIT",
    "LINKS",
    "LINK_REDRAW_S",
    "PROBLEM_LABELS",
    "RANGES",
    "RANGE_TAIL",
    "RUN_EVENTS",
    "SENDERS",
    "TARGETS",
    "TARGET_LABELS",
    "TARGET_SERIES",
    "TIMELINE",
    "TRAILS",
    "UAVS",
    "UAV_EVENTS",
    "UAV_LABELS",
    "VERDICT",
    "VERDICT_LABEL",
    "VIEW_FOV_Y_DEG",
    "WORLD",
    "Camera",
    "RecordingStats",
    "arcs",
    "fit_camera",
    "graph_layout",
    "outline_mask",
    "stress_layout",
    "target_colors",
    "target_label_anchors",
    "world_view_aspect",
    "write_recording",
]
