"""Where a recording puts things: its two timelines and its entity paths.

Every entity path of a recording is a constant here, so that the writers, the blueprint
and the tests name the same places. An entity holds one family of things (all UAVs, all
trails, all frames ...), each thing an instance of it, rather than one entity per thing:
the viewer's cost grows with the entities and their rows more than with the instances
(a 200-UAV run with an entity per UAV and per trail took minutes to open).
"""

from __future__ import annotations

APP_ID = "uav-netsim"
TIMELINE = "sim_time"
DECISION_TIMELINE = "decision_time"

WORLD = "/world"
AREA = "/world/area"
TARGETS = "/world/targets"
UAVS = "/world/uavs"
TRAILS = "/world/trails"
TARGET_LABELS = "/world/labels/targets"
UAV_LABELS = "/world/labels/uavs"
VERDICT_LABEL = "/world/labels/verdict"
PROBLEM_LABELS = "/world/labels/problems"
ASSIGNMENTS = "/world/assignments"
IMPACTS = "/world/impacts"
LINKS = "/world/network/links"
FRAMES = "/world/network/frames"
SENDERS = "/world/network/senders"
GRAPH = "/graph"
EVENTS = "/events"
UAV_EVENTS = "/events/uavs"
RUN_EVENTS = "/events/run"
VERDICT = "/verdict"
FRAMES_SERIES = "/metrics/traffic/frames"
KILOBYTES_SERIES = "/metrics/traffic/kilobytes"
DECISION_SERIES = "/metrics/decision"
TARGET_SERIES = "/metrics/targets"
COMMITS = "/metrics/commits"
RANGES = "/metrics/range"
