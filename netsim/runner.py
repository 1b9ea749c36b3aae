"""One run, wired together: scenario -> engagement -> agents on the network -> metrics.

This is the ns-3 "helper" layer: it owns no model of its own. It resolves the
scenario and the topology, builds one protocol agent per UAV, runs
:func:`netsim.simulation.simulate`, and scores what the swarm decided against the
exact optimum and against the protocol's own perfect-information reference.

What "converged" means (:func:`judge`). "Converged" is a claim about the
decision, not the traffic. The simulator stops when every live UAV's agent is
finished and nothing is in flight; the run *converged* only if, in addition,

1. every live UAV holds the same view of the whole decision, and its own decision
   is its entry in that view;
2. every UAV the decision uses was alive when it committed (a UAV killed before
   its commit cannot be in the decision; one killed after it can, and its strike
   is lost in flight);
3. the decision breaks no structural constraint: no target attacked by more or
   fewer than N_j UAVs, no infeasible pair. (Eq. 7's priority is a matter of
   quality, not of structure: it is reported among the violations but does not
   make a decision invalid.)

Every other ending has its own :class:`EndReason`. Under total loss or a partition
each UAV still reaches a final local decision (the protocols guarantee it), but
the swarm has not agreed: ``disagreement``.

Every knob of a run is a field of :class:`RunConfig`, with its unit and default.
One ``numpy.random.Generator`` seeded with ``RunConfig.seed`` makes every random
draw of the run (random topologies first, then the channel), so the same config
gives the same result.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import networkx as nx
import numpy as np

from analysis.objective import Evaluation, evaluate, violations
from analysis.optimum import Optimum, optimal_assignment
from netsim import __version__
from netsim.channel import ChannelConfig, parse_burst, parse_latency
from netsim.engagement import Engagement, compute_engagement
from netsim.errors import UserError
from netsim.flight import FlightResult
from netsim.mission import MAX_DETECTION_S, RestrikeRules, Wave, fly_mission
from netsim.mobility import Cut, Jam, MovingLinks, SwarmMotion, jam_filter, parse_cut, parse_jam
from netsim.outcome import Outcome
from netsim.simulation import SimResult, commit_times_s, simulate
from netsim.topology import build_topology
from protocol.base import Agent
from protocol.cbaa import CbaaAgent, CbaaConfig, filled_assignment, sequential_greedy, slot_targets
from protocol.dcsdm import DEFAULT_READING, Reading, Rules, Variant, solve_reference
from protocol.dcsdm_agent import DcsdmAgent, DcsdmConfig, Relay
from protocol.gossip import SharedRounds
from protocol.pacing import PacingConfig
from protocol.problem import AllocationProblem, Assignment
from scenarios.builtin import get_scenario
from scenarios.loader import dump_scenario
from scenarios.model import Scenario

SCHEMA_VERSION = 4
"""Version of the ``netsim run --json`` document (``docs/run.schema.json``); 2 added the
verdict, the configuration and the provenance keys, 3 the moving swarm (link changes,
jammed receptions, the mobility options, the outcome of the strike), 4 the number of
views within each network component (``agreement.per_component[].views``)."""

PROTOCOLS = ("dcsdm", "dcsdm-vector", "cbaa")
RELAYS = tuple(r.value for r in Relay)
"""Values of ``RunConfig.relay`` (``protocol.dcsdm_agent.Relay``)."""
TRANSPORTS = ("paced", "flood")
"""Values of ``RunConfig.transport``: ``paced`` jitters and paces every frame on a shared
radio (``protocol.pacing``), ``flood`` sends as the agents did before it (no jitter)."""
"""``dcsdm`` is the paper's exchange, ``dcsdm-vector`` the full-information variant
(``protocol.dcsdm.Variant``), ``cbaa`` the consensus-based auction."""

ONE_HOP_PROTOCOLS = PROTOCOLS
"""Protocols that send one-hop frames and relay by themselves: the network's flooding
TTL and routing never touch their traffic, so a run refuses those options for them."""


class EndReason(StrEnum):
    """Why a run ended, judged on its decision (module docstring)."""

    CONVERGED = "converged"
    """Agreed, consistent, alive at commit and structurally valid."""
    DISAGREEMENT = "disagreement"
    """Every live agent finished, but their views differ, or a UAV's own decision is
    not its entry in the common view."""
    INVALID_DECISION = "invalid_decision"
    """Agreed, but the decision breaks a structural constraint or uses a UAV that died
    before it committed."""
    TIME_BOUND = "time_bound"
    """``until_s`` was reached while some live agent was still deciding."""
    STALLED = "stalled"
    """Nothing was left to happen, yet some live agent was unfinished."""
    NO_UAV_ALIVE = "no_uav_alive"
    """Every UAV was killed."""


@dataclass(frozen=True)
class RunConfig:
    """Every knob of one run.

    Parameters
    ----------
    scenario : built-in name (``paper``, ``swarmA``, ``random:50x15:3`` ...), TOML path,
        or a :class:`~scenarios.model.Scenario` object.
    topology : topology spec; None = the scenario's default.
    latency : per-hop latency model, MODEL:PARAMS in seconds (default ``const:0.005``).
    latency_per_link : draw the latency per reception instead of once per frame.
    processing_s : per-hop forwarding delay, seconds (default 0).
    loss : reception loss probability in [0, 1] (default 0).
    burst : Gilbert-Elliott spec ``ge:P_GB:P_BG:LOSS_BAD`` or None.
    bitrate_bps : transmitter bitrate in bit/s, None = infinite.
    ttl : flooding hop limit (default 16).
    routing : unicast routing, ``flood`` or ``shortest``.
    protocol : ``dcsdm`` (default) or ``cbaa``.
    seed : seed of the run's one random generator.
    until_s : simulated-time bound of the decision phase, seconds (default 300).
    kills : ((UAV id, time s), ...): UAVs that die, by their 1-based scenario id.
    mtu_bytes : largest frame, bytes (default 1500, see ``netsim.channel``).
    round_timeout_s, resend_interval_s : DCSDM agent timing (see ``DcsdmConfig``).
    relay : which DCSDM agents forward others' records: ``all`` (default) or
        ``backbone`` (``protocol.dcsdm_agent``, "Who relays"). DCSDM only.
    dcsdm_reading : how DCSDM reads the paper's open points, a name of
        ``protocol.dcsdm.Reading.parse`` (default ``default``: today's; docs/readings.md).
    transport : when the agents put frames on a shared radio: ``paced`` (default:
        RFC 5148 jitter and a share of the medium, ``protocol.pacing``) or ``flood`` (at
        once, in lockstep with the neighbours, as before). Without a MAC both are the same.
    log_transmissions : keep every frame (for recordings).
    fly : fly the decision afterwards (``netsim.flight``), default True.
    static_topology : keep a range topology's links of t = 0 while the UAVs fly
        (default False: ``disk:R`` and ``knn:K`` follow the positions, ``netsim.mobility``).
    stale_information : each UAV computes what it publishes from its t = 0 position, as
        before the UAVs moved (default False: from where it is when it publishes). DCSDM
        only: CBAA always bids with the gains of t = 0 (``protocol.cbaa``).
    cuts : ``A-B@T1[:T2]`` specs, links down for a while (1-based UAV ids, seconds).
    jams : ``X,Y,R@T1[:T2]`` specs, circles (metres) in which receptions are lost.
    restrike : survivors re-decide when a striker is lost in flight (default True,
        ``netsim.mission``).
    restrike_detection_s : how long a team takes to notice a lost member, seconds
        (default 0.5: a few missed 0.1 s heartbeats).
    mac, slot_s, difs_s, cw_slots, sifs_s, ack_bytes, retry_limit, cw_max_slots : medium
        access (``none`` (default), ``aloha``, ``slotted-aloha``, ``csma``), its slot, DIFS
        and contention window, and CSMA's unicast ACK: SIFS, ACK size, retry limit and
        largest window (``netsim.channel``, ``netsim.mac``).
    cw_counting : how CSMA's backoff counts down: ``dcf`` (default, plain 802.11 DCF) or
        ``bianchi`` (the busy stretch counts a slot, and a frame that finds the medium
        idle goes at once).
    reception, tx_power_dbm, reference_loss_db, path_loss_exponent, noise_dbm,
        sinr_threshold_db, fading : the reception model (``disk`` (default) or
        ``logdistance``, ``netsim.reception``) and its knobs.
    sensing_range_m : carrier-sense and interference range of a shared medium, metres
        (default None: the graph neighbours).
    capture : the disk model's rule for overlapping receptions on a shared medium:
        ``first`` (default: the receiver keeps the frame it locked on first) or ``none``
        (all are lost).
    """

    scenario: str | Scenario = "paper"
    topology: str | None = None
    latency: str = "const:0.005"
    latency_per_link: bool = False
    processing_s: float = 0.0
    loss: float = 0.0
    burst: str | None = None
    bitrate_bps: float | None = None
    ttl: int = 16
    routing: str = "flood"
    mtu_bytes: int = 1500
    protocol: str = "dcsdm"
    seed: int = 0
    until_s: float = 300.0
    kills: tuple[tuple[int, float], ...] = ()
    round_timeout_s: float = DcsdmConfig.round_timeout_s
    resend_interval_s: float = DcsdmConfig.resend_interval_s
    relay: str = DcsdmConfig.relay.value
    dcsdm_reading: str = DEFAULT_READING
    transport: str = "paced"
    log_transmissions: bool = False
    fly: bool = True
    static_topology: bool = False
    stale_information: bool = False
    cuts: tuple[str, ...] = ()
    jams: tuple[str, ...] = ()
    restrike: bool = True
    restrike_detection_s: float = 0.5
    mac: str = "none"
    slot_s: float | None = None
    difs_s: float = 50e-6
    cw_slots: int = 32
    sifs_s: float = 10e-6
    ack_bytes: int = 14
    retry_limit: int = 7
    cw_max_slots: int = 1024
    cw_counting: str = "dcf"
    reception: str = "disk"
    tx_power_dbm: float = 20.0
    reference_loss_db: float = 40.0
    path_loss_exponent: float = 2.7
    noise_dbm: float = -95.0
    sinr_threshold_db: float = 10.0
    fading: str = "none"
    sensing_range_m: float | None = None
    capture: str = "first"

    def channel(self) -> ChannelConfig:
        """The channel model this config describes (raises ChannelError on bad values)."""
        return ChannelConfig(
            latency=parse_latency(self.latency),
            latency_per_link=self.latency_per_link,
            processing_s=self.processing_s,
            loss=self.loss,
            burst=parse_burst(self.burst) if self.burst else None,
            bitrate_bps=self.bitrate_bps,
            ttl=self.ttl,
            routing=self.routing,
            mtu_bytes=self.mtu_bytes,
            mac=self.mac,
            slot_s=self.slot_s,
            difs_s=self.difs_s,
            cw_slots=self.cw_slots,
            sifs_s=self.sifs_s,
            ack_bytes=self.ack_bytes,
            retry_limit=self.retry_limit,
            cw_max_slots=self.cw_max_slots,
            cw_counting=self.cw_counting,
            reception=self.reception,
            tx_power_dbm=self.tx_power_dbm,
            reference_loss_db=self.reference_loss_db,
            path_loss_exponent=self.path_loss_exponent,
            noise_dbm=self.noise_dbm,
            sinr_threshold_db=self.sinr_threshold_db,
            fading=self.fading,
            sensing_range_m=self.sensing_range_m,
            capture=self.capture,
        )


@dataclass(frozen=True)
class PartitionReport:
    """What disconnection (or disagreement) did to the decision.

    over_struck / under_struck : target index -> number of UAVs striking it, for
        targets struck by more than N_j, or by some but fewer than N_j.
    decided_alone : UAV indices alone in their network component.
    views : number of distinct final beliefs among live UAVs (1 = agreement).
    knew_disagreement : live UAVs whose agent had evidence that a neighbour ended
        with another view (``knows_disagreement``).
    inconsistent : live UAVs whose own decision is not their entry in the common
        view (only when the views agree).
    per_component : for each component (sorted UAV indices), the assignment its
        members chose, target index -> sorted UAV indices.
    component_views : for each component of ``per_component``, the number of distinct
        views among its live members (0 if none is alive). All ones on a partitioned
        network is the best a swarm can do there: every side agreed within itself.
    """

    over_struck: dict[int, int]
    under_struck: dict[int, int]
    decided_alone: tuple[int, ...]
    views: int
    knew_disagreement: int
    inconsistent: tuple[int, ...]
    per_component: tuple[tuple[tuple[int, ...], dict[int, tuple[int, ...]]], ...]
    component_views: tuple[int, ...]


@dataclass(frozen=True)
class Verdict:
    """How a run ended (:func:`judge`): the reason, and what is wrong, in words."""

    end_reason: EndReason
    problems: tuple[str, ...]

    @property
    def converged(self) -> bool:
        return self.end_reason is EndReason.CONVERGED


@dataclass(frozen=True)
class RunResult:
    """Everything one run produced (see :func:`run`).

    ``assignment`` is the decision the run reports (:func:`decided_assignment`): when
    it converged, the swarm's common decision, including UAVs killed after they
    committed that the swarm still counts (their strike is lost in flight, not their
    place in the decision); otherwise each UAV's own last commitment. Like
    ``reference`` and the arrays of ``engagement``, it is indexed by position in the
    scenario (UAV k, target j, from 0), the protocols' internal numbering;
    :attr:`teams` and :meth:`to_json` give the scenario's ids, as the CLI prints them
    (``problem.uav_ids[k]`` maps one to the other).

    ``flight`` is the mission as flown (restrike waves included, ``netsim.mission``),
    ``outcome`` scores it (``netsim.outcome``), ``waves`` are the restrike waves and
    ``lives`` how each UAV's process ended (all None or empty unless flown); ``motion``
    is where the UAVs were while they made the first decision (``netsim.mobility``).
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
        """One of :class:`EndReason`'s values."""
        return str(self.verdict.end_reason)

    def to_json(self) -> dict[str, Any]:
        """The ``netsim run --json`` document (ids are the scenario's, 1-based)."""
        return run_json(self)


def resolve_scenario(spec: str | Scenario) -> Scenario:
    """The scenario a :class:`RunConfig` names (a Scenario object is taken as it is)."""
    return spec if isinstance(spec, Scenario) else get_scenario(spec)


def scenario_digest(scenario: Scenario) -> str:
    """16 hex digits naming a scenario's content (of its TOML file): an edited copy of a
    built-in differs from it even under the same name."""
    return hashlib.sha256(dump_scenario(scenario).encode()).hexdigest()[:16]


def config_document(config: RunConfig) -> dict[str, Any]:
    """Every option of a run, JSON-ready (the scenario as its name or source path)."""
    doc = {
        f.name: getattr(config, f.name)
        for f in dataclasses.fields(config)
        if f.name not in ("log_transmissions",)
    }
    doc["scenario"] = (
        config.scenario.name if isinstance(config.scenario, Scenario) else config.scenario
    )
    doc["kills"] = [list(kill) for kill in config.kills]
    doc["cuts"], doc["jams"] = list(config.cuts), list(config.jams)
    return doc


def run_digest(config: RunConfig, scenario: Scenario) -> str:
    """8 hex digits naming a run: its options and its scenario's content.

    Two runs with the same digest are the same run (same seed, same result); any
    difference of option or scenario gives another digest, so output files named by it
    never collide.
    """
    doc = config_document(config)
    doc["scenario"] = scenario_digest(scenario)
    doc.pop("fly")
    text = json.dumps(doc, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:8]


def parse_kill(text: str, scenario: Scenario) -> tuple[int, float]:
    """Parse ``UAV@T`` (1-based UAV id, seconds) against a scenario's roster."""
    uav, sep, when = text.partition("@")
    try:
        uav_id, t_s = int(uav), float(when)
    except ValueError:
        uav_id, t_s = -1, math.nan
    if not sep or not math.isfinite(t_s) or t_s < 0:
        raise UserError(f"--kill expects UAV@SECONDS, e.g. 3@1.5, got {text!r}")
    if uav_id not in {u.id for u in scenario.uavs}:
        raise UserError(f"--kill {text}: scenario {scenario.name!r} has no UAV {uav_id}")
    return uav_id, t_s


def check_config(config: RunConfig) -> Scenario:
    """Validate every knob of ``config`` without running it; return its scenario.

    :func:`run` calls it first; the commands call it before they prepare any output, so
    that bad input costs one line and no work. The topology is built once here (with a
    generator of its own, so the run's draws are untouched) to check its spec.

    Raises
    ------
    UserError : (or a subclass: ScenarioError, ChannelError, TopologyError) naming the
        first bad option.
    """
    if config.protocol not in PROTOCOLS:
        raise UserError(
            f"unknown protocol {config.protocol!r} (choose from {', '.join(PROTOCOLS)})"
        )
    if not (math.isfinite(config.until_s) and config.until_s > 0):
        raise UserError(f"--until must be a positive number of seconds, got {config.until_s}")
    if isinstance(config.seed, bool) or not isinstance(config.seed, int) or config.seed < 0:
        raise UserError(f"--seed must be an integer >= 0, got {config.seed!r}")
    check_protocol_options(config, (config.protocol,))
    if config.transport not in TRANSPORTS:
        raise UserError(
            f"--transport must be one of {', '.join(TRANSPORTS)}, got {config.transport!r}"
        )
    config.channel()
    scenario = resolve_scenario(config.scenario)
    ids = {u.id for u in scenario.uavs}
    seen: set[int] = set()
    for uav_id, t_s in config.kills:
        if uav_id not in ids:
            raise UserError(
                f"--kill {uav_id}@{t_s:g}: scenario {scenario.name!r} has no UAV {uav_id}"
            )
        if not (math.isfinite(t_s) and t_s >= 0):
            raise UserError(f"--kill {uav_id}@{t_s}: the time must be a number of seconds >= 0")
        if uav_id in seen:
            raise UserError(f"--kill names UAV {uav_id} twice (a UAV dies once)")
        seen.add(uav_id)
    positions = np.array([u.position_m for u in scenario.uavs], dtype=float)
    build_topology(topology_spec(config, scenario), positions, np.random.default_rng(0))
    for text in config.cuts:
        parse_cut(text, scenario)
    for text in config.jams:
        parse_jam(text)
    if not 0 <= config.restrike_detection_s <= MAX_DETECTION_S:
        raise UserError(
            f"--restrike-detection must be a number of seconds in [0, {MAX_DETECTION_S:g}], "
            f"got {config.restrike_detection_s}"
        )
    return scenario


def check_protocol_options(config: RunConfig, protocols: Sequence[str]) -> None:
    """Refuse an option set away from its default that none of ``protocols`` reads.

    ``netsim run`` asks it of its one protocol (:func:`check_config`), ``netsim sweep`` of
    the protocols of its grid (:func:`analysis.sweep.check_points`), so the two commands
    refuse the same options for the same protocols.

    Raises
    ------
    UserError : naming the options and why they would change nothing.
    """
    defaults = RunConfig()

    def changed(*names: str) -> bool:
        return any(getattr(config, name) != getattr(defaults, name) for name in names)

    who = protocols[0] if len(protocols) == 1 else f"each of {', '.join(protocols)}"
    one_hop = all(p in ONE_HOP_PROTOCOLS for p in protocols)
    if one_hop and changed("ttl", "routing"):
        raise UserError(
            f"--ttl and --routing shape messages the network relays; {who} sends "
            "one-hop frames and relays itself, so they would change nothing: leave them out"
        )
    if config.relay not in RELAYS:
        raise UserError(f"--relay must be one of {', '.join(RELAYS)}, got {config.relay!r}")
    if changed("relay") and not any(p in ("dcsdm", "dcsdm-vector") for p in protocols):
        raise UserError(
            f"--relay chooses which DCSDM agents forward records; {who} has no such "
            "choice: leave it out"
        )
    if changed("dcsdm_reading"):
        if not any(p in ("dcsdm", "dcsdm-vector") for p in protocols):
            raise UserError(f"--dcsdm-reading chooses DCSDM's rules; {who} has none: leave it out")
        for p in protocols:
            if p in ("dcsdm", "dcsdm-vector"):
                dcsdm_rules(p, config.dcsdm_reading)
    if one_hop and changed("sifs_s", "ack_bytes", "retry_limit", "cw_max_slots"):
        raise UserError(
            "--sifs, --ack-bytes, --retry-limit and --cw-max shape CSMA's acknowledged "
            f"unicasts; {who} sends only broadcasts, so they would change "
            "nothing: leave them out"
        )


def topology_spec(config: RunConfig, scenario: Scenario) -> str:
    """The run's topology spec: ``--topology`` or the scenario's own, with ``radio`` read
    as the unit disk of the log-distance model's range (``netsim.reception``)."""
    spec = config.topology or scenario.topology
    if spec != "radio":
        return spec
    if config.reception != "logdistance":
        raise UserError("--topology radio needs --reception logdistance (it is that model's range)")
    return f"disk:{config.channel().radio_range_m:.6g}"


def dcsdm_rules(
    protocol: str, reading: str = DEFAULT_READING, option: str = "--dcsdm-reading "
) -> Rules:
    """The rules of ``dcsdm`` or ``dcsdm-vector`` under the reading named ``reading``.

    Raises
    ------
    UserError : the name is unknown, or a reading the variant cannot have (the message
        is ``option`` followed by ``reading``).
    """
    variant = Variant.VECTOR if protocol == "dcsdm-vector" else Variant.PAPER
    try:
        return Rules(variant=variant, reading=Reading.parse(reading))
    except ValueError as err:
        raise UserError(f"{option}{reading}: {err}") from None


def dcsdm_config(protocol: str, config: RunConfig) -> DcsdmConfig:
    """The DCSDM agent knobs of ``config`` for ``dcsdm`` or ``dcsdm-vector``."""
    rules = dcsdm_rules(protocol, config.dcsdm_reading)
    return DcsdmConfig(
        variant=rules.variant,
        reading=rules.reading,
        mtu_bytes=config.mtu_bytes,
        round_timeout_s=config.round_timeout_s,
        max_round_timeout_s=max(DcsdmConfig.max_round_timeout_s, config.round_timeout_s),
        resend_interval_s=config.resend_interval_s,
        relay=Relay(config.relay),
        pacing=pacing_config(config),
    )


def pacing_config(config: RunConfig) -> PacingConfig:
    """The agents' jitter and pacing for ``config``: active on a shared radio (a MAC)
    with the ``paced`` transport, inactive otherwise (``protocol.pacing``). Before they
    measure any, the agents assume the airtime of a frame of the MTU (under slotted
    ALOHA at least a slot)."""
    if config.mac == "none" or config.transport != "paced":
        return PacingConfig()
    channel = config.channel()
    assert channel.bitrate_bps is not None  # a shared medium needs one (ChannelConfig)
    airtime_s = 8.0 * config.mtu_bytes / channel.bitrate_bps
    if config.mac == "slotted-aloha":
        airtime_s = max(airtime_s, channel.slot_length_s)
    return PacingConfig(shared_medium=True, initial_airtime_s=airtime_s)


def build_agents(
    protocol: str,
    problem: AllocationProblem,
    config: RunConfig,
    gains: Callable[[int, float], np.ndarray] | None = None,
    rng: np.random.Generator | None = None,
) -> list[Agent]:
    """One agent per UAV for ``protocol`` (one of :data:`PROTOCOLS`).

    ``gains(k, t_s)`` is UAV k's gain row at time t (fresh information,
    :meth:`netsim.mobility.SwarmMotion.gain_row`); None: the rows of ``problem``.
    DCSDM reads it for every record it publishes; CBAA bids with the rows of its start
    whatever ``gains`` is (``protocol.cbaa``, "Scores are those of the auction's start").
    ``rng``: the decision's generator; when the agents jitter (:func:`pacing_config`),
    each gets a child of it (``Generator.spawn``, which draws nothing from ``rng``);
    required then.
    """
    pacing = pacing_config(config)
    if pacing.shared_medium and rng is None:
        raise ValueError("agents that jitter need the decision's random generator")
    rngs: list[np.random.Generator | None] = (
        list(rng.spawn(problem.n_uavs))
        if pacing.shared_medium and rng is not None
        else [None] * problem.n_uavs
    )

    def own(k: int) -> Callable[[float], np.ndarray] | None:
        return None if gains is None else functools.partial(gains, k)

    if protocol in ("dcsdm", "dcsdm-vector"):
        dcsdm = dcsdm_config(protocol, config)
        shared = SharedRounds()
        return [
            DcsdmAgent(k, problem, dcsdm, shared, own(k), rngs[k]) for k in range(problem.n_uavs)
        ]
    if protocol == "cbaa":
        cbaa = CbaaConfig(max_time_s=min(CbaaConfig.max_time_s, config.until_s), pacing=pacing)
        return [
            CbaaAgent(k, problem, cbaa, mtu_bytes=config.mtu_bytes, rng=rngs[k])
            for k in range(problem.n_uavs)
        ]
    raise UserError(f"unknown protocol {protocol!r} (choose from {', '.join(PROTOCOLS)})")


def reference_assignment(
    protocol: str, problem: AllocationProblem, reading: str = DEFAULT_READING
) -> Assignment:
    """What ``protocol`` decides with perfect information (its agents' target); DCSDM
    under the reading named ``reading``."""
    if protocol in ("dcsdm", "dcsdm-vector"):
        return solve_reference(problem, dcsdm_rules(protocol, reading)).assignment
    winners = sequential_greedy(problem)
    return filled_assignment(winners, slot_targets(problem.required), problem.n_uavs)


@dataclass(frozen=True, eq=False)
class Decision:
    """One decision of a swarm (:func:`decide`): the run's first, or a restrike wave's.

    ``assignment`` is :func:`decided_assignment`'s; ``motion`` is where the UAVs were
    while they decided, and the source of their fresh gains.
    """

    motion: SwarmMotion
    agents: list[Agent]
    sim: SimResult
    verdict: Verdict
    assignment: Assignment


def decide(
    config: RunConfig,
    scenario: Scenario,
    engagement: Engagement,
    graph: nx.Graph,
    rng: np.random.Generator,
    kills: dict[int, float],
    cuts: tuple[Cut, ...],
    jams: tuple[Jam, ...],
) -> Decision:
    """Let the swarm of ``scenario`` decide over ``graph``, as ``config`` says.

    Parameters
    ----------
    config : the run's knobs (protocol, channel, mobility, time bound).
    scenario, engagement : the world at the decision's start and its gains.
    graph : the communication graph at the start (nodes are UAV indices).
    rng : the decision's random generator.
    kills, cuts, jams : UAV index -> kill time, link cuts and jammers, in seconds from the
        decision's start and by UAV index.

    Returns
    -------
    The :class:`Decision`.
    """
    motion = SwarmMotion(scenario, engagement, fresh_information=not config.stale_information)
    links = MovingLinks(
        topology_spec(config, scenario),
        motion,
        {(min(a, b), max(a, b)) for a, b in graph.edges},
        static=config.static_topology,
        cuts=cuts,
    )
    gains = None if config.stale_information else motion.gain_row
    problem = engagement.problem
    radio = config.reception != "disk"
    agents = build_agents(config.protocol, problem, config, gains, rng)
    sim = simulate(
        agents,
        graph,
        config.channel(),
        rng,
        config.until_s,
        kills,
        log_transmissions=config.log_transmissions,
        links=links,
        jammed=jam_filter(jams, motion) if jams else None,
        # Committed teams fly only where their positions matter: moving links, jammers.
        decided=motion.decided if links.moving or jams or radio else None,
        positions=motion.positions_m if radio else None,
    )
    verdict = judge(problem, agents, sim)
    return Decision(motion, agents, sim, verdict, decided_assignment(agents, sim, verdict))


def run(config: RunConfig) -> RunResult:
    """Simulate one decision, fly it (restrikes included) and score both.

    Parameters
    ----------
    config : every knob of the run.

    Returns
    -------
    RunResult. Bad input raises :class:`UserError` (or a subclass) with one clear line.
    """
    start = time.perf_counter()
    scenario = check_config(config)
    engagement = compute_engagement(scenario)
    problem = engagement.problem
    rng = np.random.default_rng(config.seed)
    positions = np.array([u.position_m for u in scenario.uavs], dtype=float)
    graph = build_topology(topology_spec(config, scenario), positions, rng)
    index = {u.id: k for k, u in enumerate(scenario.uavs)}
    kills = {index[uav_id]: t_s for uav_id, t_s in config.kills}
    cuts = tuple(parse_cut(text, scenario) for text in config.cuts)
    jams = tuple(parse_jam(text) for text in config.jams)
    first = decide(config, scenario, engagement, graph, rng, kills, cuts, jams)
    sim, assignment = first.sim, first.assignment
    optimum = optimal_assignment(problem)
    lost = [k for k, alive in enumerate(sim.alive) if not alive and assignment[k] is None]
    evaluation = evaluate(problem, assignment, optimum.G, lost=lost)
    partition = _partition_report(problem, assignment, first.agents, sim)
    reference = reference_assignment(config.protocol, problem, config.dcsdm_reading)
    mission = None
    if config.fly:
        mission = fly_mission(
            scenario,
            engagement,
            first,
            graph,
            topology_spec(config, scenario),
            config.static_topology,
            kills,
            cuts,
            jams,
            functools.partial(decide, config),
            RestrikeRules(enabled=config.restrike, detection_s=config.restrike_detection_s),
            seed=config.seed,
            planned=frozenset(j for j in reference if j is not None),
        )
    return RunResult(
        config=config,
        scenario=scenario,
        engagement=engagement,
        graph=graph,
        sim=sim,
        assignment=assignment,
        reference=reference,
        optimum=optimum,
        evaluation=evaluation,
        partition=partition,
        verdict=first.verdict,
        flight=None if mission is None else mission.flight,
        outcome=None if mission is None else mission.outcome,
        waves=() if mission is None else mission.waves,
        lives=() if mission is None else mission.lives,
        motion=first.motion,
        wall_s=time.perf_counter() - start,
    )


def judge(problem: AllocationProblem, agents: Sequence[Agent], sim: SimResult) -> Verdict:
    """Decide how a run ended, on its decision (module docstring, "What converged means").

    Parameters
    ----------
    problem : the allocation problem.
    agents : the run's agents, by UAV index, in their final state.
    sim : the simulation result.

    Returns
    -------
    A :class:`Verdict`; ``problems`` says in words what is wrong (ids 1-based).
    """
    uid, tid = problem.uav_ids, problem.target_ids
    live = [k for k, alive in enumerate(sim.alive) if alive]
    if not live:
        return Verdict(EndReason.NO_UAV_ALIVE, ("every UAV was killed",))
    if not sim.converged:
        reason = EndReason(str(sim.end_reason))
        return Verdict(reason, (f"the decision phase ended at the {reason} with UAVs deciding",))
    views = {agents[k].view for k in live}
    if len(views) > 1:
        problem_text = f"{len(views)} different views of the decision"
        within = views_per_component(agents, sim)
        if len(within) > 1 and max(within) <= 1:
            # A split network cannot agree; say that each side did, where it did.
            problem_text += f"; each of the {len(within)} components of t = 0 agreed in itself"
        return Verdict(EndReason.DISAGREEMENT, (problem_text,))
    (view,) = views
    inconsistent = [k for k in live if agents[k].decision != view[k]]
    if inconsistent:
        names = ", ".join(f"UAV {uid[k]}" for k in inconsistent)
        return Verdict(
            EndReason.DISAGREEMENT, (f"{names} committed to other targets than the common view",)
        )
    problems = []
    committed_at_death = sim.decisions
    for k, alive in enumerate(sim.alive):
        if not alive and view[k] is not None and committed_at_death[k] != view[k]:
            problems.append(
                f"UAV {uid[k]} is in the decision for target {tid[view[k]]} but was killed "
                "before it committed"
            )
    problems += violations(problem, view, priority=False)
    if problems:
        return Verdict(EndReason.INVALID_DECISION, tuple(problems))
    return Verdict(EndReason.CONVERGED, ())


def views_per_component(agents: Sequence[Agent], sim: SimResult) -> tuple[int, ...]:
    """The number of distinct views among the live UAVs of each component of t = 0.

    Parameters
    ----------
    agents : the run's agents, by UAV index, in their final state.
    sim : the simulation result (its network's components, and who is alive).

    Returns
    -------
    One count per component of ``sim.network.components``, in that order (0 where no
    member is alive).
    """
    return tuple(
        len({agents[k].view for k in members if sim.alive[k]}) for members in sim.network.components
    )


def decided_assignment(agents: Sequence[Agent], sim: SimResult, verdict: Verdict) -> Assignment:
    """The decision a run reports (``RunResult.assignment``), by UAV index.

    Converged: the swarm's common view. A UAV killed after committing keeps its entry
    when the swarm still counts it (``judge`` checked that its commitment is the view's),
    and drops out when the swarm released its team after it died: its promise was never
    carried out (a UAV promises in the CONFIRM round, before it can know that every
    teammate did). Otherwise there is no common decision, and each UAV's own last
    commitment is reported (what each would fly).
    """
    if verdict.converged:
        live = next(k for k, alive in enumerate(sim.alive) if alive)
        return agents[live].view
    return sim.decisions


def _partition_report(
    problem: AllocationProblem, assignment: Assignment, agents: list[Agent], sim: SimResult
) -> PartitionReport:
    counts = Counter(j for j in assignment if j is not None)
    over = {j: n for j, n in sorted(counts.items()) if n > problem.required[j]}
    under = {j: n for j, n in sorted(counts.items()) if n < problem.required[j]}
    components = sim.network.components
    per_component = []
    for members in components:
        chosen: dict[int, list[int]] = {}
        for k in members:
            if assignment[k] is not None:
                chosen.setdefault(assignment[k], []).append(k)
        per_component.append(
            (tuple(members), {j: tuple(sorted(ks)) for j, ks in sorted(chosen.items())})
        )
    live = [k for k, alive in enumerate(sim.alive) if alive]
    live_views = {agents[k].view for k in live}
    inconsistent: tuple[int, ...] = ()
    if len(live_views) == 1:
        (view,) = live_views
        inconsistent = tuple(k for k in live if agents[k].decision != view[k])
    return PartitionReport(
        over_struck=over,
        under_struck=under,
        decided_alone=tuple(m[0] for m in components if len(m) == 1),
        views=len(live_views),
        knew_disagreement=sum(bool(getattr(agents[k], "knows_disagreement", False)) for k in live),
        inconsistent=inconsistent,
        per_component=tuple(per_component),
        component_views=views_per_component(agents, sim),
    )


COLLISION_WARN_SHARE = 0.5
"""Share of the receptions lost to collisions from which a run warns (:func:`collision_warning`)."""


def collision_warning(receptions: int, collisions: int) -> str | None:
    """The warning for a run whose shared medium lost most receptions to collisions.

    Parameters
    ----------
    receptions : frames that arrived (``SimResult.counters.receptions``).
    collisions : receptions lost to overlapping transmissions (``counters.collisions``).

    Returns
    -------
    ``WARN: ...`` when at least :data:`COLLISION_WARN_SHARE` of the attempted receptions
    collided (a MAC whose frames all overlap, ``--mac aloha`` at a constant latency, say,
    makes every UAV decide on what it knows alone), else None.
    """
    attempts = receptions + collisions
    if not collisions or collisions < COLLISION_WARN_SHARE * attempts:
        return None
    consequence = (
        "no frame was received: every UAV decided alone"
        if not receptions
        else "most UAVs decided on what little they heard"
    )
    return (
        f"WARN: {collisions / attempts:.0%} of receptions collided ({collisions} collisions "
        f"against {receptions} receptions); {consequence}"
    )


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
