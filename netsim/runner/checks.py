"""Checking a run's configuration before any work: one clear line for the first bad option."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from netsim.errors import UserError
from netsim.radio.topology import build_topology
from netsim.runner.config import (
    ONE_HOP_PROTOCOLS,
    PROTOCOLS,
    RELAYS,
    TRANSPORTS,
    RunConfig,
    resolve_scenario,
    topology_spec,
)
from netsim.swarm.mission import MAX_DETECTION_S
from netsim.swarm.mobility import (
    parse_cut,
    parse_jam,
)
from protocol.dcsdm import DEFAULT_READING, Reading, Rules, Variant
from scenarios.model import Scenario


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

    :func:`~netsim.runner.wiring.run` calls it first; the commands call it before they prepare any
    output, so that bad input costs one line and no work. The topology is built once here (with a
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
