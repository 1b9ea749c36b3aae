"""What one run produced (:class:`RunResult`) and its JSON document (``netsim run --json``).

The document (:func:`run_json`, schema ``docs/run.schema.json``) names UAVs and targets
by the scenario's 1-based ids and holds no wall-clock time, so that the same config gives
the same document.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import networkx as nx

from analysis.objective import Evaluation
from analysis.optimum import Optimum
from netsim.flight.engagement import Engagement
from netsim.flight.flying import FlightResult
from netsim.flight.outcome import Outcome
from netsim.runner.config import (
    RunConfig,
    config_document,
    run_digest,
    scenario_digest,
    topology_spec,
)
from netsim.runner.report import PartitionReport
from netsim.swarm.mission import Wave
from netsim.swarm.mobility import (
    SwarmMotion,
)
from netsim.swarm.simulation import SimResult, commit_times_s
from netsim.swarm.verdict import Verdict
from netsim.version import __version__
from protocol.problem import AllocationProblem, Assignment
from scenarios.model import Scenario

SCHEMA_VERSION = 4
"""Version of the ``netsim run --json`` document (``docs/run.schema.json``); 2 added the
verdict, the configuration and the provenance keys, 3 the moving swarm (link changes,
jammed receptions, the mobility options, the outcome of the strike), 4 the number of
views within each network component (``agreement.per_component[].views``)."""


@dataclass(frozen=True)
class RunResult:
    """Everything one run produced (see :func:`~netsim.runner.wiring.run`).

    ``assignment`` is the decision the run reports
    (:func:`~netsim.swarm.verdict.decided_assignment`): when it converged, the swarm's common
    decision, including UAVs killed after they committed that the swarm still counts (their strike
    is lost in flight, not their place in the decision); otherwise each UAV's own last commitment.
    Like ``reference`` and the arrays of ``engagement``, it is indexed by position in the scenario
    (UAV k, target j, from 0), the protocols' internal numbering; :attr:`teams` and :meth:`to_json`
    give the scenario's ids, as the CLI prints them (``problem.uav_ids[k]`` maps one to the other).

    ``flight`` is the mission as flown (restrike waves included, ``netsim.swarm.mission``),
    ``outcome`` scores it (``netsim.flight.outcome``), ``waves`` are the restrike waves and
    ``lives`` how each UAV's process ended (all None or empty unless flown); ``motion``
    is where the UAVs were while they made the first decision (``netsim.swarm.mobility``).
    """

    config: RunConfig
    scenario: Scenario
    engagement: Engagement
    graph: nx.Graph
    sim: SimResult
    assignment: Assignment
    reference: Assignment
    optimum: Optimum
    evaluation: Evaluation
    partition: PartitionReport
    verdict: Verdict
    flight: FlightResult | None
    outcome: Outcome | None
    waves: tuple[Wave, ...]
    lives: tuple[str | None, ...]
    motion: SwarmMotion
    wall_s: float

    @property
    def problem(self) -> AllocationProblem:
        return self.engagement.problem

    @property
    def teams(self) -> dict[int, list[int]]:
        """The decision by scenario ids, as the CLI and JSON give it: target id -> UAV ids."""
        return {int(t): ids for t, ids in _teams(self.problem, self.assignment).items()}

    @property
    def converged(self) -> bool:
        """True only for an agreed, consistent, valid decision (module docstring)."""
        return self.verdict.converged

    @property
    def end_reason(self) -> str:
        """One of :class:`~netsim.swarm.verdict.EndReason`'s values."""
        return str(self.verdict.end_reason)

    def to_json(self) -> dict[str, Any]:
        """The ``netsim run --json`` document (ids are the scenario's, 1-based)."""
        return run_json(self)


def _teams(problem: AllocationProblem, assignment: Assignment) -> dict[str, list[int]]:
    teams: dict[str, list[int]] = {}
    for k, j in enumerate(assignment):
        if j is not None:
            teams.setdefault(str(problem.target_ids[j]), []).append(problem.uav_ids[k])
    return {t: sorted(ids) for t, ids in sorted(teams.items(), key=lambda item: int(item[0]))}


def run_json(result: RunResult) -> dict[str, Any]:
    """The JSON document of a run; every id is the scenario's 1-based id.

    It holds no wall-clock time, so that the same config gives the same document.
    """
    problem, sim, config = result.problem, result.sim, result.config
    uid, tid = problem.uav_ids, problem.target_ids
    counters = sim.counters
    ev = result.evaluation
    part = result.partition
    # A commit time for each UAV whose last decision is a target (an un-commit is none).
    commit = {
        uid[k]: t
        for k, t in enumerate(commit_times_s(sim))
        if t is not None and sim.decisions[k] is not None
    }
    document = {
        "schema_version": SCHEMA_VERSION,
        "netsim_version": __version__,
        "command_line": None,
        "config": config_document(config),
        "scenario": result.scenario.name,
        "scenario_source": config_document(config)["scenario"],
        "scenario_digest": scenario_digest(result.scenario),
        "run_digest": run_digest(config, result.scenario),
        "protocol": config.protocol,
        "seed": config.seed,
        "channel": {
            "topology": topology_spec(config, result.scenario),
            "latency": config.latency,
            "latency_per_link": config.latency_per_link,
            "processing_s": config.processing_s,
            "loss": config.loss,
            "burst": config.burst,
            "bitrate_bps": config.bitrate_bps,
            "ttl": config.ttl,
            "routing": config.routing,
            "mtu_bytes": config.mtu_bytes,
            "mac": config.mac,
            "slot_s": config.slot_s,
            "difs_s": config.difs_s,
            "cw_slots": config.cw_slots,
            "sifs_s": config.sifs_s,
            "ack_bytes": config.ack_bytes,
            "retry_limit": config.retry_limit,
            "cw_max_slots": config.cw_max_slots,
            "cw_counting": config.cw_counting,
            "reception": config.reception,
            "tx_power_dbm": config.tx_power_dbm,
            "reference_loss_db": config.reference_loss_db,
            "path_loss_exponent": config.path_loss_exponent,
            "noise_dbm": config.noise_dbm,
            "sinr_threshold_db": config.sinr_threshold_db,
            "fading": config.fading,
            "sensing_range_m": config.sensing_range_m,
            "capture": config.capture,
            "static_topology": config.static_topology,
            "stale_information": config.stale_information,
            "cuts": list(config.cuts),
            "jams": list(config.jams),
        },
        "converged": result.converged,
        "end_reason": result.end_reason,
        "problems": list(result.verdict.problems),
        "end_time_s": sim.end_s,
        "decision_time_s": sim.decision_time_s,
        "commit_time_s": {str(k): t for k, t in sorted(commit.items())},
        "messages": {
            "originated": counters.originated,
            "transmissions": counters.transmissions,
            "relays": counters.relays,
            "receptions": counters.receptions,
            "dropped": counters.dropped,
            "duplicates": counters.duplicates,
            "bytes": counters.bytes_sent,
            "max_frame_bytes": counters.max_frame_bytes,
            "jammed": counters.jammed,
            "collisions": counters.collisions,
            "faded": counters.faded,
            "deferrals": counters.deferrals,
            "backoff_s": counters.backoff_s,
            "busy_share": sim.busy_share,
            "acks": counters.acks,
            "retries": counters.retries,
            "unacked": counters.unacked,
        },
        "assignment": _teams(problem, result.assignment),
        "unassigned_uavs": [
            uid[k] for k, j in enumerate(result.assignment) if j is None and sim.alive[k]
        ],
        "killed_uavs": [uid[k] for k, alive in enumerate(sim.alive) if not alive],
        "reference": {
            "assignment": _teams(problem, result.reference),
            "matches": result.assignment == result.reference,
        },
        "optimum": {"assignment": _teams(problem, result.optimum.assignment)},
        "benefit": ev.as_dict()["benefit"],
        "violations": list(ev.violations),
        "agreement": {
            "views": part.views,
            "knew_disagreement": part.knew_disagreement,
            "inconsistent": [uid[k] for k in part.inconsistent],
            "over_struck": {str(tid[j]): n for j, n in part.over_struck.items()},
            "under_struck": {str(tid[j]): n for j, n in part.under_struck.items()},
            "decided_alone": [uid[k] for k in part.decided_alone],
            "per_component": [
                {
                    "uavs": [uid[k] for k in members],
                    "assignment": {str(tid[j]): [uid[k] for k in ks] for j, ks in teams.items()},
                    "views": views,
                }
                for (members, teams), views in zip(
                    part.per_component, part.component_views, strict=True
                )
            ],
        },
        "network": {
            "nodes": sim.network.nodes,
            "edges": sim.network.edges,
            "components": [[uid[k] for k in c] for c in sim.network.components],
            "diameter": sim.network.diameter,
            "link_changes": len(sim.link_changes),
            "links_up": sum(change.up for change in sim.link_changes),
            "links_down": sum(not change.up for change in sim.link_changes),
        },
        "simpy_events": sim.simpy_events,
        "dead_timer_events": sim.dead_timer_events,
    }
    if result.flight is not None:
        document["flight"] = result.flight.metrics()
    if result.outcome is not None:
        document["outcome"] = result.outcome.as_dict(uid, tid)
        document["outcome"]["waves"] = [
            {
                "cause": wave.cause,
                "start_s": wave.start_s,
                "uavs": [uid[k] for k in wave.uavs],
                "targets": [tid[j] for j in wave.targets],
                "end_reason": wave.end_reason,
                "decision_time_s": wave.decision_time_s,
                "assignment": {
                    str(tid[j]): sorted(uid[k] for k, own in wave.assignment if own == j)
                    for j in sorted({j for _, j in wave.assignment})
                },
                "transmissions": wave.transmissions,
                "bytes": wave.bytes_sent,
            }
            for wave in result.waves
        ]
    return document
