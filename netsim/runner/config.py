"""A run's configuration: every knob of one run (:class:`RunConfig`) and the names it gives.

Every knob of a run is a field of :class:`RunConfig`, with its unit and default; the
digests (:func:`scenario_digest`, :func:`run_digest`) name a scenario's content and a
run, so that files named by them never collide. Checking a configuration is
:mod:`netsim.runner.checks`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from typing import Any

from netsim.errors import UserError
from netsim.radio.channel import ChannelConfig, parse_burst, parse_latency
from protocol.dcsdm import DEFAULT_READING
from protocol.dcsdm_agent import DcsdmConfig, Relay
from scenarios.builtin import get_scenario
from scenarios.loader import dump_scenario
from scenarios.model import Scenario

PROTOCOLS = ("dcsdm", "dcsdm-vector", "cbaa")
"""``dcsdm`` is the paper's exchange, ``dcsdm-vector`` the full-information variant
(``protocol.dcsdm.Variant``), ``cbaa`` the consensus-based auction."""
RELAYS = tuple(r.value for r in Relay)
"""Values of ``RunConfig.relay`` (``protocol.dcsdm_agent.Relay``)."""
TRANSPORTS = ("paced", "flood")
"""Values of ``RunConfig.transport``: ``paced`` jitters and paces every frame on a shared
radio (``protocol.pacing``), ``flood`` sends as the agents did before it (no jitter)."""

ONE_HOP_PROTOCOLS = PROTOCOLS
"""Protocols that send one-hop frames and relay by themselves: the network's flooding
TTL and routing never touch their traffic, so a run refuses those options for them."""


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
    mtu_bytes : largest frame, bytes (default 1500, see ``netsim.radio.channel``).
    round_timeout_s, resend_interval_s : DCSDM agent timing (see ``DcsdmConfig``).
    relay : which DCSDM agents forward others' records: ``all`` (default) or
        ``backbone`` (``protocol.dcsdm_agent``, "Who relays"). DCSDM only.
    dcsdm_reading : how DCSDM reads the paper's open points, a name of
        ``protocol.dcsdm.Reading.parse`` (default ``default``: today's; docs/readings.md).
    transport : when the agents put frames on a shared radio: ``paced`` (default:
        RFC 5148 jitter and a share of the medium, ``protocol.pacing``) or ``flood`` (at
        once, in lockstep with the neighbours, as before). Without a MAC both are the same.
    log_transmissions : keep every frame (for recordings).
    fly : fly the decision afterwards (``netsim.flight.flying``), default True.
    static_topology : keep a range topology's links of t = 0 while the UAVs fly
        (default False: ``disk:R`` and ``knn:K`` follow the positions, ``netsim.swarm.mobility``).
    stale_information : each UAV computes what it publishes from its t = 0 position, as
        before the UAVs moved (default False: from where it is when it publishes). DCSDM
        only: CBAA always bids with the gains of t = 0 (``protocol.cbaa``).
    cuts : ``A-B@T1[:T2]`` specs, links down for a while (1-based UAV ids, seconds).
    jams : ``X,Y,R@T1[:T2]`` specs, circles (metres) in which receptions are lost.
    restrike : survivors re-decide when a striker is lost in flight (default True,
        ``netsim.swarm.mission``).
    restrike_detection_s : how long a team takes to notice a lost member, seconds
        (default 0.5: a few missed 0.1 s heartbeats).
    mac, slot_s, difs_s, cw_slots, sifs_s, ack_bytes, retry_limit, cw_max_slots : medium
        access (``none`` (default), ``aloha``, ``slotted-aloha``, ``csma``), its slot, DIFS
        and contention window, and CSMA's unicast ACK: SIFS, ACK size, retry limit and
        largest window (``netsim.radio.channel``, ``netsim.radio.mac``).
    cw_counting : how CSMA's backoff counts down: ``dcf`` (default, plain 802.11 DCF) or
        ``bianchi`` (the busy stretch counts a slot, and a frame that finds the medium
        idle goes at once).
    reception, tx_power_dbm, reference_loss_db, path_loss_exponent, noise_dbm,
        sinr_threshold_db, fading : the reception model (``disk`` (default) or
        ``logdistance``, ``netsim.radio.reception``) and its knobs.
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


def topology_spec(config: RunConfig, scenario: Scenario) -> str:
    """The run's topology spec: ``--topology`` or the scenario's own, with ``radio`` read
    as the unit disk of the log-distance model's range (``netsim.radio.reception``)."""
    spec = config.topology or scenario.topology
    if spec != "radio":
        return spec
    if config.reception != "logdistance":
        raise UserError("--topology radio needs --reception logdistance (it is that model's range)")
    return f"disk:{config.channel().radio_range_m:.6g}"
