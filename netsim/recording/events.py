"""The event log: every protocol note, and the run's own log and document.

- ``/events/uavs``: one text-log row per protocol note of a UAV (bid, spokesperson,
  invite, accept, decline, commit, release, timeout, done) and per kill, each naming
  its UAV (:func:`note_text`); ``timeout`` and ``kill`` are WARN, every other kind INFO.
- ``/events/run``: what the run was; how the decision phase ended (WARN when it did not
  converge or broke a constraint), then one WARN row per problem (an over-filled target,
  disagreeing views, a medium whose receptions mostly collided ...); every strike, one
  row per target, leading with its problem when it has one (WARN when over- or
  under-struck, not struck at all, or below the impact speed); every death in flight;
  each restrike wave and the mission's outcome.
- ``/verdict``: the rows of ``/events/run`` as one markdown document that wraps its
  lines, growing row by row; the verdict comes right after the run's first row, so it
  stays at the top of its view.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from netsim.flight.flying import FlightResult
from netsim.recording.context import Context
from netsim.recording.flight import strikes
from netsim.recording.paths import RUN_EVENTS, UAV_EVENTS, VERDICT
from netsim.recording.stream import Recorder
from netsim.runner import RunResult
from netsim.runner.report import collision_warning

WARN_KINDS = frozenset({"timeout", "kill"})
"""Note kinds logged at WARN level; every other kind is INFO."""


Event = tuple[float, str, str]
"""A run-log row: time (s), text, level."""


def note_text(uav_id: int, kind: str, text: str) -> str:
    """A note's row: ``[bid] UAV 7 bids T2 C=48.9``, led by its UAV where the text does
    not name it first (``[timeout] UAV 7: round 0 (bid) absent: UAV 1``)."""
    if kind == "kill":
        return f"[kill] UAV {uav_id} killed"
    own = f"UAV {uav_id} "
    return f"[{kind}] {text}" if text.startswith(own) else f"[{kind}] UAV {uav_id}: {text}"


def log_uav_notes(rec: Recorder, ctx: Context) -> None:
    """Every protocol note of every UAV, one text-log row each, all in one entity (each
    row names its UAV): an entity per UAV made a large swarm slow to open."""
    log = ctx.result.sim.log
    if not log:
        return
    ids = ctx.result.problem.uav_ids
    rec.temporal(
        UAV_EVENTS,
        np.array([e.t_s for e in log]),
        rr.TextLog.columns(
            text=[note_text(ids[e.uav], e.kind, e.text) for e in log],
            level=["WARN" if e.kind in WARN_KINDS else "INFO" for e in log],
        ),
    )


def run_events(result: RunResult, flight: FlightResult | None) -> list[Event]:
    """The run log's rows in time order: what the run was, how its decision ended and
    each problem; with a flight, deaths in flight, strikes, restrike waves and outcome."""
    events = _run_summary(result)
    if flight is not None:
        events += _flight_events(result, flight) + _mission_events(result)
    events.sort(key=lambda e: e[0])  # stable: same-instant rows keep their order
    return events


def log_run_log(rec: Recorder, ctx: Context) -> None:
    """The run log (:func:`run_events`) as text-log rows, WARN for what went wrong."""
    events = run_events(ctx.result, ctx.flight)
    rec.temporal(
        RUN_EVENTS,
        np.array([e[0] for e in events]),
        rr.TextLog.columns(text=[e[1] for e in events], level=[e[2] for e in events]),
    )


def log_run_document(rec: Recorder, ctx: Context) -> None:
    """The run log as one document that wraps its lines, growing row by row.

    In time order, the run comes first and the decision's verdict and problems next, so
    the verdict stays at the top of its view whatever follows (a text log's table cuts
    long rows and scrolls its early ones away). Before the decision ends it says so.
    """
    events = run_events(ctx.result, ctx.flight)
    decision_end_s = ctx.result.sim.end_s
    lines = [
        f"{'**WARN** ' if level == 'WARN' else ''}`{t_s:.3f} s` {text}"
        for t_s, text, level in events
    ]
    times = sorted({t for t, _, _ in events})
    documents = []
    for t_s in times:
        shown = [line for line, (t, _, _) in zip(lines, events, strict=True) if t <= t_s]
        if t_s < decision_end_s:
            shown.append("deciding ...")
        documents.append("\n\n".join(shown))
    rec.static_log(VERDICT, rr.TextDocument.from_fields(media_type=rr.MediaType.MARKDOWN))
    rec.temporal(VERDICT, np.array(times), rr.TextDocument.columns(text=documents))


def _run_summary(result: RunResult) -> list[Event]:
    """What the run was (at 0); how the decision ended, then each problem (at its end)."""
    sim, config, scenario = result.sim, result.config, result.scenario
    net = sim.network
    diameter = "disconnected" if net.diameter is None else f"diameter {net.diameter}"
    opening = (
        f"{scenario.name}: {scenario.n_uavs} UAVs, {scenario.n_targets} targets; "
        f"{config.protocol} over {config.topology or scenario.topology} "
        f"({net.edges} links, {diameter}); latency {config.latency}, loss {config.loss}, "
        f"seed {config.seed}"
    )
    ev = result.evaluation
    assigned = sum(j is not None for j in result.assignment)
    ratio = "n/a" if ev.ratio is None or math.isnan(ev.ratio) else f"{ev.ratio:.3f}"
    # The run's verdict, not the simulator's: "converged" is a claim about the decision.
    how = "converged" if result.converged else f"DID NOT CONVERGE ({result.end_reason})"
    closing = (
        f"decision {how} at {sim.end_s:.3f} s: {assigned} of {len(result.assignment)} "
        f"UAVs assigned, G/G* = {ratio}, {sim.counters.transmissions} frames, "
        f"{len(sim.link_changes)} link changes"
    )
    # One row per problem: joined into the closing row they would be cut off.
    problems = list(dict.fromkeys([*result.verdict.problems, *ev.violations]))
    counters = sim.counters
    medium = collision_warning(counters.receptions, counters.collisions)
    if medium:
        problems.append(medium.removeprefix("WARN: "))
    return [
        (0.0, opening, "INFO"),
        (sim.end_s, closing, "INFO" if result.converged and not problems else "WARN"),
        *((sim.end_s, problem, "WARN") for problem in problems),
    ]


def _flight_events(result: RunResult, flight: FlightResult) -> list[Event]:
    """Deaths in flight, and one row per target: how it was struck, its problem first."""
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    events: list[Event] = []
    decision_kills = {e.uav for e in result.sim.log if e.kind == "kill"}
    for k, outcome in enumerate(flight.outcome):
        if outcome == "killed" and k not in decision_kills:
            events.append((float(flight.end_time_s[k]), f"UAV {ids[k]} killed in flight", "WARN"))
    for strike in strikes(result, flight):
        tf = flight.targets[strike.target]
        name = f"T{target_ids[strike.target]}"
        if not strike.arrived:
            text = (
                f"{name} NOT STRUCK: 0 of N={strike.need} arrived (planned {strike.when_s:.2f} s)"
            )
            events.append((strike.when_s, text, "WARN"))
            continue
        who = ", ".join(f"U{ids[k]}" for k in strike.arrived)
        problem = f"{strike.problem}: " if strike.problem else ""
        text = (
            f"{name} {problem}hit by {len(strike.arrived)} of N={strike.need} ({who}) at "
            f"{strike.when_s:.2f} s, spread {1000 * tf.arrival_spread_s:.0f} ms, impact >= "
            f"{tf.min_impact_speed_mps:.1f} m/s (needs {tf.required_impact_speed_mps:.1f})"
        )
        events.append((strike.when_s, text, "WARN" if problem else "INFO"))
    return events


def _mission_events(result: RunResult) -> list[Event]:
    """One row per restrike wave (at its start), and the outcome (at the last strike)."""
    ids, target_ids = result.problem.uav_ids, result.problem.target_ids
    events: list[Event] = []
    for wave in result.waves:
        teams: dict[int, list[int]] = {}
        for k, j in wave.assignment:
            teams.setdefault(j, []).append(ids[k])
        chosen = "; ".join(f"T{target_ids[j]}: {sorted(u)}" for j, u in sorted(teams.items()))
        text = (
            f"restrike wave {wave.index} ({wave.cause}): {len(wave.uavs)} UAVs over "
            f"{len(wave.targets)} targets, {wave.end_reason}; {chosen or 'nobody committed'}"
        )
        events.append((wave.start_s, text, "INFO" if wave.end_reason == "converged" else "WARN"))
    outcome = result.outcome
    if outcome is not None:
        lost = [t for t in outcome.targets if t.lost]
        when = outcome.mission_time_s if math.isfinite(outcome.mission_time_s) else 0.0
        text = (
            f"mission: {len(outcome.struck)} of {len(outcome.targets)} targets struck, "
            f"realised G = {outcome.realised_G:.2f}"
            + "".join(f"; T{target_ids[t.target]} lost ({t.reason})" for t in lost)
        )
        events.append((when, text, "WARN" if lost else "INFO"))
    return events
