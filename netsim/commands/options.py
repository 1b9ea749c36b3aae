"""Options shared by the commands that run decisions (``run``, ``sweep``).

These are the knobs a sweep holds fixed while it varies its axes; ``netsim run``
takes the same ones, so one definition (with its unit, default and validation)
serves both.
"""

from __future__ import annotations

import argparse
import math
from typing import Any

from netsim.commands.values import nonempty
from netsim.errors import UserError
from netsim.radio.channel import (
    CAPTURES,
    CW_COUNTINGS,
    MACS,
    MAX_CW_SLOTS,
    MAX_MTU_BYTES,
    MAX_RETRY_LIMIT,
    MAX_TTL,
    RECEPTIONS,
)
from netsim.runner import RunConfig
from netsim.runner.config import RELAYS, TRANSPORTS
from protocol.base import MIN_MTU_BYTES
from protocol.dcsdm_agent import MIN_TIMER_S

DEFAULTS = RunConfig()


def add_fixed_options(p: argparse.ArgumentParser) -> None:
    """Register the channel, time-bound and DCSDM timing options on ``p``."""
    p.add_argument(
        "--latency-per-link",
        action="store_true",
        help="draw latency per reception, not once per frame (slower)",
    )
    p.add_argument(
        "--processing",
        type=float,
        default=DEFAULTS.processing_s,
        metavar="S",
        help="per-hop processing delay in seconds (default %(default)s)",
    )
    p.add_argument(
        "--burst",
        type=nonempty,
        metavar="ge:P_GB:P_BG:LOSS_BAD",
        help="Gilbert-Elliott burst losses (--loss is then the Good-state loss)",
    )
    p.add_argument(
        "--ttl",
        type=int,
        default=DEFAULTS.ttl,
        help=f"hop limit of network flooding, at most {MAX_TTL} (the largest swarm) "
        "(default %(default)s); refused for dcsdm, "
        "dcsdm-vector and cbaa, which send one-hop frames and relay by themselves",
    )
    p.add_argument(
        "--routing",
        default=DEFAULTS.routing,
        choices=("flood", "shortest"),
        help="unicast routing of the network (default %(default)s); refused like --ttl",
    )
    p.add_argument(
        "--until",
        type=float,
        default=DEFAULTS.until_s,
        metavar="S",
        help="simulated-time bound of each decision, seconds (default %(default)s)",
    )
    p.add_argument(
        "--round-timeout",
        type=float,
        default=DEFAULTS.round_timeout_s,
        metavar="S",
        help="DCSDM minimum round timeout, seconds (default %(default)s)",
    )
    p.add_argument(
        "--resend-interval",
        type=float,
        default=DEFAULTS.resend_interval_s,
        metavar="S",
        help="DCSDM first retransmission timeout, before round trips are measured, s "
        "(default %(default)s)",
    )
    p.add_argument(
        "--relay",
        choices=RELAYS,
        default=DEFAULTS.relay,
        help="which DCSDM UAVs forward others' records: all, or only a backbone of relays "
        "chosen from the neighbour lists they exchange (default %(default)s)",
    )
    p.add_argument(
        "--dcsdm-reading",
        type=nonempty,
        default=DEFAULTS.dcsdm_reading,
        metavar="NAME[+NAME...]",
        help="how DCSDM reads the paper's open points: default, or any of invite-eligible, "
        "single-pass, resign, no-tiers, set-aside-most-missing joined by + (docs/readings.md) "
        "(default: default, today's reading)",
    )
    p.add_argument(
        "--transport",
        choices=TRANSPORTS,
        default=DEFAULTS.transport,
        help="when agents put frames on a shared radio (--mac): paced, after an RFC 5148 "
        "jitter that grows with the airtime they measure; or flood, at once, in lockstep "
        "with their neighbours, as before pacing (default %(default)s; the same without --mac)",
    )
    p.add_argument(
        "--static-topology",
        action="store_true",
        help="keep a range topology's (disk:R, knn:K) links of t = 0 while the UAVs fly "
        "(default: the links follow the UAVs, recomputed every 10 ms)",
    )
    p.add_argument(
        "--stale-information",
        action="store_true",
        help="every UAV publishes the gains of its t = 0 position (default: of where it "
        "is when it publishes; DCSDM only, CBAA always bids with those of t = 0)",
    )
    p.add_argument(
        "--no-restrike",
        action="store_true",
        help="survivors do not re-decide when a striker dies in flight (default: they do, "
        "in a restrike wave)",
    )
    p.add_argument(
        "--restrike-detection",
        type=float,
        default=DEFAULTS.restrike_detection_s,
        metavar="S",
        help="seconds a team takes to notice a lost member (default %(default)s)",
    )
    p.add_argument(
        "--mac",
        default=DEFAULTS.mac,
        choices=MACS,
        help="medium access: none (each UAV owns a collision-free radio), aloha, "
        "slotted-aloha, csma (802.11 DCF broadcast); the last three need --bitrate "
        "(default %(default)s)",
    )
    p.add_argument(
        "--slot",
        type=float,
        metavar="S",
        help="slotted ALOHA's slot / CSMA's backoff slot, s (default: an MTU frame's "
        "airtime / 20e-6)",
    )
    p.add_argument(
        "--difs",
        type=float,
        default=DEFAULTS.difs_s,
        metavar="S",
        help="CSMA's DIFS, s; longer than --sifs with --routing shortest, any duration "
        "for broadcasts (default %(default)s)",
    )
    p.add_argument(
        "--cw",
        type=int,
        default=DEFAULTS.cw_slots,
        metavar="SLOTS",
        help="CSMA's contention window, slots, at most --cw-max (default %(default)s)",
    )
    p.add_argument(
        "--sifs",
        type=float,
        default=DEFAULTS.sifs_s,
        metavar="S",
        help="CSMA's SIFS, the gap before a unicast's ACK, s; shorter than --difs when "
        "unicasts are acknowledged (--routing shortest) (default %(default)s)",
    )
    p.add_argument(
        "--ack-bytes",
        type=int,
        default=DEFAULTS.ack_bytes,
        metavar="BYTES",
        help="CSMA's ACK frame, bytes, at most --mtu (default %(default)s)",
    )
    p.add_argument(
        "--retry-limit",
        type=int,
        default=DEFAULTS.retry_limit,
        metavar="N",
        help="CSMA: retransmissions of an unacknowledged unicast before it is given up, at "
        f"most {MAX_RETRY_LIMIT} (802.11's 8-bit counter) (default %(default)s)",
    )
    p.add_argument(
        "--cw-max",
        type=int,
        default=DEFAULTS.cw_max_slots,
        metavar="SLOTS",
        help="CSMA's largest contention window, slots: a retry doubles the window up to "
        f"it; at most {MAX_CW_SLOTS} (21 s of 20 us slots) (default %(default)s)",
    )
    p.add_argument(
        "--cw-counting",
        default=DEFAULTS.cw_counting,
        choices=CW_COUNTINGS,
        help="CSMA's backoff count down: dcf, plain 802.11 DCF (a slot per idle slot after "
        "DIFS; a frame that finds the medium idle goes DIFS later); bianchi, the busy "
        "stretch counts a slot and such a frame goes at once (default %(default)s)",
    )
    p.add_argument(
        "--capture",
        default=DEFAULTS.capture,
        choices=CAPTURES,
        help="the disk model on a shared medium: first, a receiver keeps the frame it "
        "locked on first; none, overlapping receptions are all lost (default %(default)s)",
    )
    p.add_argument(
        "--reception",
        default=DEFAULTS.reception,
        choices=RECEPTIONS,
        help="disk: a graph neighbour hears every frame the loss draw spares; logdistance: "
        "path loss, fading and an SINR threshold too (default %(default)s)",
    )
    for flag, name, unit in (
        ("--tx-power", "tx_power_dbm", "dBm"),
        ("--reference-loss", "reference_loss_db", "dB at 1 m"),
        ("--path-loss-exponent", "path_loss_exponent", "n"),
        ("--noise", "noise_dbm", "dBm"),
        ("--sinr-threshold", "sinr_threshold_db", "dB"),
    ):
        p.add_argument(
            flag,
            type=float,
            default=getattr(DEFAULTS, name),
            metavar=unit.split()[0].upper(),
            help=f"log-distance model: {name.removesuffix('_db').removesuffix('_dbm')} "
            f"({unit}; default %(default)s)",
        )
    p.add_argument(
        "--fading",
        type=nonempty,
        default=DEFAULTS.fading,
        metavar="none|rayleigh|nakagami:M",
        help="fading of the log-distance model, per reception (default %(default)s)",
    )
    p.add_argument(
        "--sensing-range",
        type=float,
        metavar="M",
        help="a shared medium's carrier-sense and interference range, m (needs --mac and "
        "--reception logdistance; default: the graph neighbours)",
    )
    p.add_argument(
        "--mtu",
        type=int,
        default=DEFAULTS.mtu_bytes,
        metavar="BYTES",
        help=f"largest frame on the air, bytes, {MIN_MTU_BYTES}..{MAX_MTU_BYTES} (the largest "
        "IP datagram) (default %(default)s: an IP "
        "MTU; a SiK-class telemetry radio carries about 252)",
    )


def fixed_options(args: argparse.Namespace) -> dict[str, Any]:
    """The validated :class:`RunConfig` fields of :func:`add_fixed_options`."""
    for flag, value in (("--processing", args.processing), ("--until", args.until)):
        if not math.isfinite(value) or value < 0:
            raise UserError(f"{flag} must be a finite number of seconds >= 0, got {value}")
    for flag, value in (
        ("--round-timeout", args.round_timeout),
        ("--resend-interval", args.resend_interval),
    ):
        if not (math.isfinite(value) and value >= MIN_TIMER_S):
            raise UserError(
                f"{flag} must be a finite number of seconds >= {MIN_TIMER_S:g}, got {value}"
            )
    if not MIN_MTU_BYTES <= args.mtu <= MAX_MTU_BYTES:
        raise UserError(f"--mtu must be {MIN_MTU_BYTES} to {MAX_MTU_BYTES} bytes, got {args.mtu}")
    return {
        "latency_per_link": args.latency_per_link,
        "processing_s": args.processing,
        "burst": args.burst,
        "ttl": args.ttl,
        "routing": args.routing,
        "until_s": args.until,
        "round_timeout_s": args.round_timeout,
        "resend_interval_s": args.resend_interval,
        "relay": args.relay,
        "dcsdm_reading": args.dcsdm_reading,
        "transport": args.transport,
        "mtu_bytes": args.mtu,
        "static_topology": args.static_topology,
        "stale_information": args.stale_information,
        "mac": args.mac,
        "slot_s": args.slot,
        "difs_s": args.difs,
        "cw_slots": args.cw,
        "sifs_s": args.sifs,
        "ack_bytes": args.ack_bytes,
        "retry_limit": args.retry_limit,
        "cw_max_slots": args.cw_max,
        "cw_counting": args.cw_counting,
        "reception": args.reception,
        "tx_power_dbm": args.tx_power,
        "reference_loss_db": args.reference_loss,
        "path_loss_exponent": args.path_loss_exponent,
        "noise_dbm": args.noise,
        "sinr_threshold_db": args.sinr_threshold,
        "fading": args.fading,
        "sensing_range_m": args.sensing_range,
        "capture": args.capture,
        "restrike": not args.no_restrike,
        "restrike_detection_s": args.restrike_detection,
    }
