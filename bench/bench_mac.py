"""The shared medium (``netsim.radio.mac``) against the models it must reproduce, and its cost.

Prints, in one run:

1. **ALOHA**: offered load G (frames per frame time, Poisson, from many sources) against
   the throughput S at a sink that hears them all (a star): pure ALOHA against
   ``S = G exp(-2G)``, slotted against ``S = G exp(-G)`` (slot = one frame's airtime),
   both without capture as the textbook has them; pure ALOHA with first-frame capture
   against ``S = G exp(-G)`` (a frame is lost only to one that began before it).
   Sources are many (500) so that the finite population does not bias S.
2. **CSMA**: saturated broadcast on a complete graph of n UAVs (every UAV always has a
   frame), plain DCF (the default) against its renewal model (:func:`dcf_broadcast`) and
   Bianchi's counting against Bianchi's model (IEEE JSAC 2000) with a fixed window
   (m = 0: broadcasts are not acknowledged, so the window never doubles): tau =
   2 / (W + 1), and both a success and a collision occupy the channel for airtime + DIFS.
   Saturated unicast (acknowledged, binary exponential backoff, retry limit), Bianchi's
   counting, against Bianchi's model in its finite-retry form. A lone flood along a
   line: each hop costs airtime + DIFS + a mean backoff of (W - 1) / 2 slots. Two-hop
   floods on a grid: the delivered share and the delay of the nodes one relay reaches
   and of those two hidden relays reach, against their exact model, with and without
   capture.
3. **The 802.11b reference** of issue 27 (ns-3 3.44, DSSS 1 Mbit/s, plain DCF, 2,080 us
   frames, no ACK, Poisson arrivals): one collision domain of 2-40 stations at G = 0.1-4
   and saturated (delivery, S, access delay; the saturated model and the reference's
   quoted points beside), and the hidden terminal A - B - C against 1 - g
   (:func:`hidden_capture_delivery`) and the reference's seven points.
4. **Cost**: the network layer under ``--mac csma`` floods against bare SimPy
   (``bench_network.py``), frames per second over frames per second, and one-hop
   broadcasts, which make the same frames on both sides; and ``paper`` decided
   under CSMA against the same run without a MAC, wall time (goals: >= 0.25x and <= 3x).

Run: ``python bench/bench_mac.py [--frames 50000] [--seconds 10] [--reference-seconds 8]``
(5-6.5 minutes on a loaded two-core machine).
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import networkx as nx
import numpy as np
import simpy
from bench_network import PERIOD_S, Ping, connected_graph, time_bare_flood, time_network

from netsim.radio.channel import ChannelConfig, ConstantLatency
from netsim.radio.network import Network
from netsim.runner import RunConfig, run
from protocol.base import Transmit

BITRATE_BPS = 1e6
FRAME_BYTES = 125
AIRTIME_S = 8 * FRAME_BYTES / BITRATE_BPS  # 1 ms


@dataclass(frozen=True)
class Frame:
    """A frame of traffic; ``uid`` tells its copies apart."""

    uid: int
    size_bytes: int = FRAME_BYTES


def aloha_throughput(
    mac: str, load: float, sources: int, frames: int, seed: int, capture: str = "none"
) -> float:
    """Throughput S (successful frame times per frame time) at the hub of a star.

    ``frames`` frames at Poisson instants of total rate ``load / airtime``, each from a
    source drawn uniformly; S counts the frames the hub received. ``capture`` is the
    disk model's rule (the textbook models have none).
    """
    graph = nx.star_graph(sources)  # node 0 is the hub
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    slot = AIRTIME_S if mac == "slotted-aloha" else None
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac=mac, slot_s=slot, capture=capture
    )
    heard = [0]

    def deliver(node: int, message: Frame) -> None:
        heard[0] += node == 0

    network = Network(env, graph, channel, rng, deliver)
    duration_s = frames * AIRTIME_S / load
    times = np.sort(rng.uniform(0.0, duration_s, frames))
    senders = rng.integers(1, sources + 1, frames)
    for uid, (t_s, k) in enumerate(zip(times.tolist(), senders.tolist(), strict=True)):
        event = env.timeout(t_s)
        event.callbacks.append(
            lambda _e, k=k, uid=uid: network.send(k, Transmit(Frame(uid), hops=1))
        )
    env.run()
    return heard[0] * AIRTIME_S / duration_s


def csma_saturation(n: int, seconds: float, cw: int, seed: int, counting: str = "dcf") -> float:
    """Throughput S of ``n`` saturated CSMA broadcasters on a complete graph over
    ``seconds``: frame times of collision-free frames per second. ``counting`` is the
    backoff's (``ChannelConfig.cw_counting``)."""
    graph = nx.complete_graph(n)
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    channel = ChannelConfig(
        latency=ConstantLatency(0.0),
        bitrate_bps=BITRATE_BPS,
        mac="csma",
        cw_slots=cw,
        cw_counting=counting,
    )
    received: set[int] = set()
    network = Network(env, graph, channel, rng, lambda _node, m: received.add(m.uid))
    uid = itertools.count()
    per_uav = math.ceil(seconds / AIRTIME_S) + 1  # more than it can send: saturated
    for k in range(n):
        for _ in range(per_uav):
            network.send(k, Transmit(Frame(next(uid)), hops=1))
    env.run(until=seconds)
    return len(received) * AIRTIME_S / seconds


def csma_unicast_saturation(
    n: int, seconds: float, seed: int, **knobs: object
) -> tuple[float, float]:
    """``n`` saturated CSMA unicast senders on a complete graph (UAV k to k + 1 mod n,
    acknowledged, ``routing="shortest"``) over ``seconds``: (throughput S in frame
    times of delivered frames per second, share of frames given up). ``knobs`` go to
    ChannelConfig (``retry_limit``, ``cw_max_slots``, ...)."""
    graph = nx.complete_graph(n)
    env = simpy.Environment()
    channel = ChannelConfig(
        latency=ConstantLatency(0.0),
        bitrate_bps=BITRATE_BPS,
        mac="csma",
        routing="shortest",
        **knobs,
    )
    received: set[int] = set()
    network = Network(
        env, graph, channel, np.random.default_rng(seed), lambda _node, m: received.add(m.uid)
    )
    uid = itertools.count()
    per_uav = math.ceil(seconds / AIRTIME_S) + 1  # more than it can send: saturated
    for k in range(n):
        for _ in range(per_uav):
            network.send(k, Transmit(Frame(next(uid)), hops=1, destination=(k + 1) % n))
    env.run(until=seconds)
    counters = network.counters()
    finished = len(received) + counters.unacked
    return len(received) * AIRTIME_S / seconds, counters.unacked / max(finished, 1)


def bianchi_unicast(n: int, channel: ChannelConfig, airtime_s: float) -> tuple[float, float]:
    """Bianchi's saturation throughput of basic-access DCF with binary exponential
    backoff and a retry limit (the finite-retry form of his chain): returns (S, the share
    of frames given up, p^(R+1)).

    A frame's attempt k (k = 0 .. R) draws from a window W_k = min(W 2^k, W_max); per
    frame the expected attempts are sum p^k and the expected backoff slots plus attempt
    slots sum p^k (W_k + 1) / 2, whose ratio is tau, the chance a UAV sends in a slot;
    p = 1 - (1 - tau)^(n - 1), solved by bisection. A success holds the channel for
    T + SIFS + ACK + DIFS, a collision for T + SIFS + ACK + slot (the ACK timeout, after
    which the colliders count again; the others may start after DIFS, a head start the
    model ignores and which makes the simulated throughput a few per cent higher).
    """
    w, w_max, retries = channel.cw_slots, channel.cw_max_slots, channel.retry_limit
    slot_s = channel.slot_length_s
    windows = [min(w << k, w_max) for k in range(retries + 1)]

    def tau_of(p: float) -> float:
        attempts = sum(p**k for k in range(retries + 1))
        slots = sum(p**k * (wk + 1) / 2 for k, wk in enumerate(windows))
        return attempts / slots

    low, high = 0.0, 1.0
    for _ in range(100):
        tau = (low + high) / 2
        p = 1.0 - (1.0 - tau) ** (n - 1)
        if tau_of(p) > tau:
            low = tau
        else:
            high = tau
    tau = (low + high) / 2
    p = 1.0 - (1.0 - tau) ** (n - 1)
    ack_s = 8 * channel.ack_bytes / channel.bitrate_bps
    success_s = airtime_s + channel.sifs_s + ack_s + channel.difs_s
    collision_s = airtime_s + channel.sifs_s + ack_s + slot_s
    busy = 1.0 - (1.0 - tau) ** n
    success = n * tau * (1.0 - tau) ** (n - 1) / busy
    s = (
        success
        * busy
        * airtime_s
        / ((1.0 - busy) * slot_s + busy * success * success_s + busy * (1 - success) * collision_s)
    )
    return s, p ** (retries + 1)


def line_flood_hop_delays(hops: int, floods: int, seed: int) -> np.ndarray:
    """Per-hop delays (s) of ``floods`` floods, one at a time, along a line of ``hops`` hops
    under CSMA: every hop's reception instant minus the previous hop's."""
    graph = nx.path_graph(hops + 1)
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    channel = ChannelConfig(latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma")
    heard: dict[tuple[int, int], float] = {}
    network = Network(
        env, graph, channel, rng, lambda node, m: heard.setdefault((m.uid, node), env.now)
    )
    gap_s = 2.0 * hops * (AIRTIME_S + channel.difs_s + channel.cw_slots * channel.slot_length_s)
    for uid in range(floods):
        event = env.timeout(uid * gap_s)
        event.callbacks.append(
            lambda _e, uid=uid: network.send(0, Transmit(Frame(uid), hops=hops + 1))
        )
    env.run()
    delays = [
        heard[(uid, node)] - heard[(uid, node - 1)]
        for uid in range(floods)
        for node in range(2, hops + 1)
    ]
    return np.array(delays)


def line_hop_delay_s(channel: ChannelConfig) -> float:
    """Expected hop of a lone flood on a line under CSMA: the relay finds the medium busy
    until the frame it relays has ended, so it waits DIFS and a backoff of U{0..W-1} slots,
    then sends for one airtime."""
    return AIRTIME_S + channel.difs_s + (channel.cw_slots - 1) / 2 * channel.slot_length_s


GRID_FRAME_BYTES = 50
"""Frames of the grid check: 400 us at 1 Mbit/s, 20 slots, shorter than the window."""


def grid_two_hop_floods(
    floods: int, seed: int, capture: str = "first"
) -> dict[str, tuple[float, float]]:
    """Two-hop floods from the centre of a 5 x 5 grid (4-neighbour links) under CSMA,
    with the disk model's ``capture`` rule.

    Returns, per class of node -- ``ring1`` (one hop), ``straight`` (two hops along an
    axis: one relay reaches it), ``diagonal`` (two hops diagonally: reached by two relays
    that cannot hear each other) -- the share of (flood, node) pairs delivered and the
    mean delay (s) from the flood's start to its first copy, over delivered pairs.
    """
    side = 5
    graph = nx.convert_node_labels_to_integers(nx.grid_2d_graph(side, side), ordering="sorted")
    centre = (side * side) // 2
    xy = {k: divmod(k, side) for k in graph}
    cx, cy = xy[centre]
    classes: dict[str, list[int]] = {"ring1": [], "straight": [], "diagonal": []}
    for k, (x, y) in xy.items():
        dx, dy = abs(x - cx), abs(y - cy)
        if dx + dy == 1:
            classes["ring1"].append(k)
        elif dx + dy == 2:
            classes["diagonal" if dx == dy else "straight"].append(k)
    env = simpy.Environment()
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma", capture=capture
    )
    heard: dict[tuple[int, int], float] = {}
    network = Network(
        env,
        graph,
        channel,
        np.random.default_rng(seed),
        lambda node, m: heard.setdefault((m.uid, node), env.now),
    )
    gap_s = 10 * (8 * GRID_FRAME_BYTES / BITRATE_BPS + channel.cw_slots * channel.slot_length_s)
    # Flood u starts at (u + 1) gaps: at t = 0 a medium counts as just fallen idle
    # (netsim.radio.mac.Csma), so a frame sent then would back off.
    for uid in range(floods):
        event = env.timeout((uid + 1) * gap_s)
        event.callbacks.append(
            lambda _e, uid=uid: network.send(centre, Transmit(Frame(uid, GRID_FRAME_BYTES), hops=2))
        )
    env.run()
    out = {}
    for name, nodes in classes.items():
        delays = [
            heard[(uid, k)] - (uid + 1) * gap_s
            for uid in range(floods)
            for k in nodes
            if (uid, k) in heard
        ]
        out[name] = (len(delays) / (floods * len(nodes)), float(np.mean(delays)))
    return out


def grid_two_hop_model(channel: ChannelConfig, frame_bytes: int) -> dict[str, tuple[float, float]]:
    """The exact model of :func:`grid_two_hop_floods`: (delivery share, mean delay s).

    The centre's frame finds the medium idle: it goes DIFS later in plain DCF, at once
    with Bianchi's counting (``cw_counting``); the delays below count from then. It
    reaches ring 1 after one airtime ``T``. Each ring-1 relay then waits DIFS and a
    backoff of B ~ U{0..W-1} slots of length s (its medium turned busy with the frame it
    relays), independently: ring-1 nodes are two hops apart and cannot hear each other.
    A straight node hears one relay: delivered, after ``2T + DIFS + E[B] s``. A diagonal
    node hears two relays, hidden from each other. Without capture it decodes one only
    when they do not overlap, |B1 - B2| s >= T (back to back is fine); with first-frame
    capture whenever they begin in different slots, B1 != B2 (it locks on the first);
    its first copy then comes after ``2T + DIFS + min(B1, B2) s``. Over the W^2 equally
    likely pairs this is exact; with T = a whole slots and no capture the delivered share
    is (W - a)(W - a + 1) / W^2, with capture 1 - 1 / W.
    """
    airtime_s = 8 * frame_bytes / channel.bitrate_bps
    slot_s, w = channel.slot_length_s, channel.cw_slots
    hop_s = airtime_s + channel.difs_s
    access_s = channel.difs_s if channel.cw_counting == "dcf" else 0.0
    b = np.arange(w)
    b1, b2 = np.meshgrid(b, b)
    gap_s = airtime_s if channel.capture == "none" else slot_s
    apart = np.abs(b1 - b2) * slot_s >= gap_s - 1e-12
    first = np.minimum(b1, b2)[apart]
    return {
        "ring1": (1.0, access_s + airtime_s),
        "straight": (1.0, access_s + airtime_s + hop_s + (w - 1) / 2 * slot_s),
        "diagonal": (apart.mean(), access_s + airtime_s + hop_s + first.mean() * slot_s),
    }


def bianchi_broadcast(n: int, cw: int, slot_s: float, airtime_s: float, difs_s: float) -> float:
    """Bianchi's saturation throughput with a fixed window ``cw`` (no retries, no ACK)."""
    tau = 2.0 / (cw + 1)
    busy = 1.0 - (1.0 - tau) ** n
    success = n * tau * (1.0 - tau) ** (n - 1) / busy
    occupied = airtime_s + difs_s  # a success and a collision alike
    return success * busy * airtime_s / ((1.0 - busy) * slot_s + busy * occupied)


def dcf_broadcast(n: int, cw: int, slot_s: float, airtime_s: float, difs_s: float) -> float:
    """Saturation throughput of ``n`` plain-DCF broadcasters with a fixed window ``cw``
    (``cw_counting="dcf"``): Bianchi's fixed point with the slot after a busy period not
    counting, and the retransmissions that slot lets through.

    Derivation. Number the slots after a busy period and its DIFS 0, 1, 2, ... A UAV
    whose count down was frozen with c >= 1 slots left sends in slot c (it decrements
    only at the end of an idle slot); one that has just sent draws b ~ U{0 .. W - 1} and
    sends in slot b. So slot 0 holds only the UAVs that have just sent and drew 0, each
    with probability q = 1 / W, and when nobody sends in it, it is one idle slot that
    ends every busy period. Merge it into the busy period: a *group* is a busy period of
    T + DIFS (success or collision alike), the slot-0 busy periods that follow it, and the
    idle slot 0 that closes it. On this chain of virtual slots (idle slots of length s
    and groups) every frozen count down drops by exactly one per virtual slot, as in
    Bianchi's chain; a UAV that sent draws b and sends again after b virtual slots if
    b >= 1, or within the same group if b = 0. The virtual slots between a UAV's first
    attempts of two groups are therefore U{1 .. W - 1}, of mean W / 2, and Bianchi's
    fixed point (m = 0: no window doubling) gives tau = 2 / W per UAV and virtual slot.

    With the decoupling approximation a virtual slot is idle with probability
    (1 - tau)^n, and a group opens with k ~ Binomial(n, tau) senders. Of k senders,
    j ~ Binomial(k, q) send again in slot 0: with j >= 1 another busy period (a success
    if j = 1), then again slot 0 for those j. Its expected extra busy periods f(k) and
    extra successes g(k) solve ``f(k) = sum_j P(j | k) (1 + f(j))`` and
    ``g(k) = P(1 | k) + sum_j P(j | k) g(j)`` (j = 1 .. k; the j = k term is moved
    left). Then

        S = T E[successes] / E[length],
        E[successes] = P(k = 1) + sum_k P(k) g(k),
        E[length] = (1 - tau)^n s + sum_k P(k) ((1 + f(k)) (T + DIFS) + s).

    Against ``cw_counting="bianchi"``, whose busy period counts as a slot, the UAVs
    frozen with one slot left no longer pile into slot 0: fewer collisions from about 20
    UAVs on (S = 0.267 against Bianchi's 0.225 at 40 UAVs, W = 32, T = 2,080 us).
    """
    tau, q = 2.0 / cw, 1.0 / cw
    busy_s = airtime_s + difs_s
    extra_busy = [0.0] * (n + 1)
    extra_success = [0.0] * (n + 1)
    for k in range(1, n + 1):
        again = [math.comb(k, j) * q**j * (1.0 - q) ** (k - j) for j in range(k + 1)]
        extra_busy[k] = (sum(again[j] * (1.0 + extra_busy[j]) for j in range(1, k)) + again[k]) / (
            1.0 - again[k]
        )
        extra_success[k] = (again[1] + sum(again[j] * extra_success[j] for j in range(1, k))) / (
            1.0 - again[k]
        )
    length_s = (1.0 - tau) ** n * slot_s
    successes = 0.0
    for k in range(1, n + 1):
        opens = math.comb(n, k) * tau**k * (1.0 - tau) ** (n - k)
        length_s += opens * ((1.0 + extra_busy[k]) * busy_s + slot_s)
        successes += opens * ((k == 1) + extra_success[k])
    return successes * airtime_s / length_s


REFERENCE_BYTES = 260
"""The issue's 802.11b reference frame: a 236-byte MPDU behind the 192 us long PLCP
preamble and header, 2,080 us at 1 Mbit/s, here 260 bytes at 1 Mbit/s."""
REFERENCE_AIRTIME_S = 8 * REFERENCE_BYTES / BITRATE_BPS
LOADS: tuple[float | None, ...] = (0.1, 0.3, 0.5, 1.0, 2.0, 4.0, None)
"""Offered loads G (frames per frame time, all senders together); None: saturated."""
STATIONS = (2, 5, 10, 20, 40)
"""Senders of the single collision domain."""
REFERENCE_HIDDEN = dict(zip(LOADS, (0.950, 0.848, 0.747, 0.496, 0.127, 0.063, 0.150), strict=True))
"""The issue's reference (ns-3 3.44, 802.11b DSSS 1 Mbit/s, plain DCF, no ACK): the share
of A's and C's broadcasts B decodes in A - B - C, A and C hidden from each other."""
REFERENCE_SINGLE = {(40, None): (0.1065, 0.265), (40, 4.0): (0.0675, 0.269)}
"""The issue's reference on one collision domain, (stations, G): (delivery, S); the
other points it quotes only as agreeing with netsim."""


@dataclass(frozen=True)
class LoadPoint:
    """What the senders of :func:`offered_load` achieved.

    Attributes
    ----------
    delivery : frames decoded by someone over frames offered (saturated: over frames
        sent).
    delivery_se : its standard error, from the means of ten batches of simulated time.
    s : decoded frame times per second.
    access_delay_s : mean time from a frame reaching the head of its sender's queue to
        the start of its transmission.
    """

    delivery: float
    delivery_se: float
    s: float
    access_delay_s: float


def offered_load(
    graph: nx.Graph,
    senders: Sequence[int],
    load: float | None,
    seconds: float,
    seed: int,
    frame_bytes: int = REFERENCE_BYTES,
    **knobs: object,
) -> LoadPoint:
    """Broadcasts of ``frame_bytes`` from ``senders`` under CSMA over ``seconds``: Poisson
    arrivals of ``load`` frames per frame time in all (split evenly), or every sender
    saturated (``load`` None). ``knobs`` go to ChannelConfig (``cw_counting``,
    ``capture``, ...)."""
    env = simpy.Environment()
    rng = np.random.default_rng(seed)
    airtime_s = 8 * frame_bytes / BITRATE_BPS
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma", **knobs
    )
    decoded: dict[int, float] = {}
    ended: dict[int, list[float]] = {k: [] for k in senders}
    network = Network(
        env,
        graph,
        channel,
        rng,
        lambda _node, m: decoded.setdefault(m.uid, env.now),
        transmitted=lambda node: ended[node].append(env.now),
    )
    uid = itertools.count()
    arrivals: dict[int, list[float]] = {}
    if load is None:
        per_sender = math.ceil(seconds / airtime_s) + 1  # more than it can send
        for k in senders:
            arrivals[k] = [0.0] * per_sender
            for _ in range(per_sender):
                network.send(k, Transmit(Frame(next(uid), frame_bytes), hops=1))
    else:
        rate = load / airtime_s / len(senders)
        for k in senders:
            gaps = rng.exponential(1.0 / rate, math.ceil(rate * seconds * 1.2) + 10)
            times = np.cumsum(gaps)
            arrivals[k] = times[times < seconds].tolist()
        for t_s, k in sorted((t, k) for k, times in arrivals.items() for t in times):
            event = env.timeout(t_s)
            event.callbacks.append(
                lambda _e, k=k: network.send(k, Transmit(Frame(next(uid), frame_bytes), hops=1))
            )
    env.run(until=seconds)
    delays = []
    for k in senders:
        free_s = 0.0  # when the sender's previous frame left
        for arrived_s, end_s in zip(arrivals[k], ended[k], strict=False):
            delays.append(end_s - airtime_s - max(arrived_s, free_s))
            free_s = end_s
    # Per batch of simulated time: frames decoded in it over frames offered (or sent) in it.
    batches = 10
    edges = np.linspace(0.0, seconds, batches + 1)
    offered = np.concatenate(
        [arrivals[k] if load is not None else ended[k] for k in senders] or [[]]
    )
    per_batch = np.histogram(list(decoded.values()), edges)[0] / np.maximum(
        np.histogram(offered, edges)[0], 1
    )
    return LoadPoint(
        delivery=len(decoded) / max(len(offered), 1),
        delivery_se=float(np.std(per_batch, ddof=1) / math.sqrt(batches)),
        s=len(decoded) * airtime_s / seconds,
        access_delay_s=float(np.mean(delays)) if delays else math.nan,
    )


def hidden_capture_delivery(load: float | None, channel: ChannelConfig, airtime_s: float) -> float:
    """The share of A's and C's broadcasts that B decodes in A - B - C (A and C hidden from
    each other, the same Poisson load each, ``load`` in all) with first-frame capture:
    1 - g.

    B decodes a frame of A unless it is locked on one of C's when A's begins: A's frames
    start independently of C's, so they find C on the air with the share of time C
    transmits, g = min(G / 2, c), where c = T / (T + DIFS + (W - 1) s / 2) is the share a
    saturated sender keeps (each frame waits DIFS and a mean backoff after the last).
    Once G / 2 > c a sender only gets c / (G / 2) of its frames on the air, so the share
    of those offered is (1 - g) c / (G / 2); saturated (``load`` None), of those sent,
    1 - c.
    """
    cycle_s = airtime_s + channel.difs_s + (channel.cw_slots - 1) / 2 * channel.slot_length_s
    kept = airtime_s / cycle_s
    if load is None:
        return 1.0 - kept
    g = min(load / 2, kept)
    return (1.0 - g) * min(1.0, kept / (load / 2))


def time_bare_csma_flood(
    graph: nx.Graph, floods: int, channel: ChannelConfig, relay: bool = True
) -> tuple[float, int, int, int]:
    """``bench_network``'s flood workload in bare SimPy, on a CSMA skeleton with the event
    structure of ``--mac csma``: a frame that finds the medium idle goes at once; one
    that finds it busy waits until it falls idle, then a backoff timer of DIFS +
    U{0..W-1} slots (and waits again if the medium is busy when it expires); on the air,
    an end-of-airtime event (carrier sense falls) and one reception event. A reception
    collides when another overlaps it at its receiver or the receiver transmits
    meanwhile. No freezing, no post-backoff, no counters, no agents: the least a MAC with
    collisions costs in SimPy. ``relay`` False: one-hop broadcasts (nobody relays), so
    the frames are ``floods`` per node whatever collides.

    Returns (wall seconds, frames, deliveries, events).
    """
    env = simpy.Environment()
    n = graph.number_of_nodes()
    neighbours = [tuple(sorted(graph.adj[v])) for v in range(n)]
    rng = np.random.default_rng(0)
    airtime_s = 8 * Ping(0).size_bytes / channel.bitrate_bps
    latency_s = channel.latency.latency_s
    slot_s, difs_s, window = channel.slot_length_s, channel.difs_s, channel.cw_slots
    draws: list[int] = []
    queues: list[deque[int]] = [deque() for _ in range(n)]
    sending = [False] * n
    transmitting = [False] * n
    sensed = [0] * n  # neighbours on the air
    # Per receiver, its receptions in progress: [receiver, still clean] (the same list
    # objects the frame's arrival reads).
    receiving: list[list[list]] = [[] for _ in range(n)]
    seen: list[set[int]] = [set() for _ in range(n)]
    deferred = [False] * n  # waits for its medium to fall idle
    counts = [0, 0, 0]  # frames, deliveries, events

    def handle(node: int, key: int) -> None:
        """A delivery is handed to someone: the network's host and agent, here nobody."""

    def backoff(node: int) -> None:
        if not draws:
            draws.extend(rng.integers(0, window, 1024).tolist())
        counts[2] += 1
        env.timeout(difs_s + draws.pop() * slot_s, node).callbacks.append(expire)

    def ready(node: int) -> None:
        if sensed[node]:
            deferred[node] = True
        else:
            transmit(node)

    def enqueue(node: int, key: int) -> None:
        queues[node].append(key)
        if not sending[node]:
            sending[node] = True
            ready(node)

    def expire(event: simpy.Event) -> None:
        ready(event.value)

    def transmit(node: int) -> None:
        key = queues[node].popleft()
        counts[0] += 1
        transmitting[node] = True
        for record in receiving[node]:
            record[1] = False  # half duplex
        records = []
        for r in neighbours[node]:
            sensed[r] += 1
            ongoing = receiving[r]
            record = [r, not ongoing and not transmitting[r]]
            for other in ongoing:
                other[1] = False
            ongoing.append(record)
            records.append(record)
        counts[2] += 2
        env.timeout(airtime_s, (node, records)).callbacks.append(ended)
        env.timeout(airtime_s + latency_s, (key, records)).callbacks.append(arrive)

    def ended(event: simpy.Event) -> None:
        node, records = event.value
        transmitting[node] = False
        for record in records:
            r = record[0]
            sensed[r] -= 1
            # Records equal in value are interchangeable: both are no longer clean.
            receiving[r].remove(record)
            if deferred[r] and not sensed[r]:
                deferred[r] = False
                backoff(r)
        if queues[node]:
            ready(node)
        else:
            sending[node] = False

    def arrive(event: simpy.Event) -> None:
        key, records = event.value
        for r, clean in records:
            if clean and key not in seen[r]:
                seen[r].add(key)
                counts[1] += 1
                if relay:
                    enqueue(r, key)
                handle(r, key)

    def originate(event: simpy.Event) -> None:
        node, k = event.value
        key = k * n + node
        seen[node].add(key)
        enqueue(node, key)
        if k + 1 < floods:
            counts[2] += 1
            env.timeout(PERIOD_S, (node, k + 1)).callbacks.append(originate)

    for node in range(n):
        counts[2] += 1
        env.timeout(0.0, (node, 0)).callbacks.append(originate)
    start = time.perf_counter()
    env.run()
    return time.perf_counter() - start, counts[0], counts[1], counts[2]


def count_events(work: Callable[[], object]) -> int:
    """How many events ``work()`` schedules in SimPy (every environment's, counted)."""
    schedule = simpy.Environment.schedule
    calls = [0]

    def counted(self: simpy.Environment, *args: object, **kwargs: object) -> None:
        calls[0] += 1
        schedule(self, *args, **kwargs)

    simpy.Environment.schedule = counted
    try:
        work()
    finally:
        simpy.Environment.schedule = schedule
    return calls[0]


def print_reference_tables(seconds: float) -> None:
    """Section 3 of :func:`main`: the 802.11b reference's single collision domain and
    hidden terminal, ``seconds`` simulated per point."""
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    slot_s, difs_s, cw = channel.slot_length_s, channel.difs_s, channel.cw_slots
    print(
        f"3. the 802.11b reference: {REFERENCE_AIRTIME_S * 1e6:.0f} us frames at 1 Mbit/s, "
        f"plain DCF, first-frame capture, {seconds:g} s per point; G in frames per frame "
        "time, delivery = decoded / offered (saturated: / sent), access delay from the head "
        "of the queue to the air; ref = issue 27's ns-3 3.44 reference, where it quotes one"
    )
    print(
        "   one collision domain (a complete graph); model S: dcf_broadcast, saturated (at a "
        "finite G above it the queues grow and S falls to it as the run goes on)"
    )
    print(
        f"   {'n':>3} {'G':>5} {'delivery':>9} {'S':>7} {'model S':>8} {'delay ms':>9} "
        f"{'ref delivery':>13} {'ref S':>6}"
    )
    for n in STATIONS:
        saturated = dcf_broadcast(n, cw, slot_s, REFERENCE_AIRTIME_S, difs_s)
        for load in LOADS:
            point = offered_load(nx.complete_graph(n), range(n), load, seconds, seed=0)
            model = f"{saturated:>8.4f}" if load is None else f"{'':>8}"
            ref = REFERENCE_SINGLE.get((n, load))
            quoted = f"{ref[0]:>13.4f} {ref[1]:>6.3f}" if ref else f"{'':>13} {'':>6}"
            print(
                f"   {n:>3} {'sat' if load is None else load:>5} {point.delivery:>9.4f} "
                f"{point.s:>7.4f} {model} {1e3 * point.access_delay_s:>9.3f} {quoted}"
            )
    print(
        "   hidden terminal A - B - C (A, C hidden, each G / 2): B's delivery with capture "
        "against 1 - g (hidden_capture_delivery), and without"
    )
    print(
        f"   {'G':>5} {'capture':>8} {'+- se':>7} {'1 - g':>7} {'ref':>6} {'no capture':>11} "
        f"{'delay ms':>9}"
    )
    for load in LOADS:
        point = offered_load(nx.path_graph(3), (0, 2), load, seconds, seed=0)
        none = offered_load(nx.path_graph(3), (0, 2), load, seconds, seed=0, capture="none")
        model = hidden_capture_delivery(load, channel, REFERENCE_AIRTIME_S)
        print(
            f"   {'sat' if load is None else load:>5} {point.delivery:>8.4f} "
            f"{point.delivery_se:>7.4f} {model:>7.4f} {REFERENCE_HIDDEN[load]:>6.3f} "
            f"{none.delivery:>11.4f} {1e3 * point.access_delay_s:>9.3f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--frames", type=int, default=50_000)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--reference-seconds", type=float, default=8.0)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    print("1. ALOHA at a hub of 500 sources, Poisson offered load G")
    print(f"   {'mac':<14} {'capture':<8} {'G':>5} {'S':>7} {'model':>7} {'error':>7}")
    for mac, capture, loads, model in (
        ("aloha", "none", (0.1, 0.25, 0.5, 1.0, 2.0), lambda g: g * math.exp(-2 * g)),
        ("slotted-aloha", "none", (0.1, 0.25, 0.5, 1.0, 2.0), lambda g: g * math.exp(-g)),
        ("aloha", "first", (0.5, 1.0), lambda g: g * math.exp(-g)),
    ):
        for load in loads:
            s = aloha_throughput(mac, load, 500, args.frames, seed=1, capture=capture)
            expect = model(load)
            print(
                f"   {mac:<14} {capture:<8} {load:>5.2f} {s:>7.4f} {expect:>7.4f} "
                f"{s / expect - 1:>+7.1%}"
            )

    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    print(
        f"2. CSMA, saturated broadcast, W = {channel.cw_slots}, {args.seconds:g} s per point: "
        "plain DCF against its renewal model (dcf_broadcast), Bianchi's counting against his"
    )
    print(
        f"   {'n':>4} {'dcf S':>7} {'model':>7} {'error':>7} {'bianchi S':>10} "
        f"{'Bianchi':>8} {'error':>7}"
    )
    for n in (2, 5, 10, 20, 40):
        args_model = (n, channel.cw_slots, channel.slot_length_s, AIRTIME_S, channel.difs_s)
        dcf = csma_saturation(n, args.seconds, channel.cw_slots, seed=0)
        bianchi = csma_saturation(n, args.seconds, channel.cw_slots, seed=0, counting="bianchi")
        expect_dcf, expect = dcf_broadcast(*args_model), bianchi_broadcast(*args_model)
        print(
            f"   {n:>4} {dcf:>7.4f} {expect_dcf:>7.4f} {dcf / expect_dcf - 1:>+7.1%} "
            f"{bianchi:>10.4f} {expect:>8.4f} {bianchi / expect - 1:>+7.1%}"
        )

    print(
        f"   unicast (ACK, retry limit {channel.retry_limit}, window {channel.cw_slots}.."
        f"{channel.cw_max_slots}), saturated, Bianchi's counting against his model with that "
        "retry limit"
    )
    print(f"   {'n':>4} {'S':>7} {'Bianchi':>8} {'error':>7} {'given up':>9} {'model':>9}")
    for n in (2, 5, 10, 20, 50):
        s, given_up = csma_unicast_saturation(n, args.seconds, seed=0, cw_counting="bianchi")
        expect, expect_given_up = bianchi_unicast(n, channel, AIRTIME_S)
        print(
            f"   {n:>4} {s:>7.4f} {expect:>8.4f} {s / expect - 1:>+7.1%} {given_up:>9.2e} "
            f"{expect_given_up:>9.2e}"
        )
    delays = line_flood_hop_delays(30, 50, seed=0)
    expect = line_hop_delay_s(channel)
    print(
        f"   a lone flood along a 30-hop line: {1e6 * delays.mean():.1f} us per hop against "
        f"{1e6 * expect:.1f} us (airtime + DIFS + mean backoff), every hop delivered"
    )

    floods = 2000
    print(
        f"   two-hop floods from the centre of a 5x5 grid ({floods} floods, "
        f"{GRID_FRAME_BYTES}-byte frames): delivered share and mean delay, against the model"
    )
    for capture in ("none", "first"):
        grid = grid_two_hop_floods(floods, seed=0, capture=capture)
        model = grid_two_hop_model(
            ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma", capture=capture), GRID_FRAME_BYTES
        )
        for name, (share, delay_s) in grid.items():
            share_m, delay_m = model[name]
            print(
                f"   capture {capture:<5} {name:<9} {share:>6.3f} ({share_m:.3f})  "
                f"{1e6 * delay_s:>7.1f} us ({1e6 * delay_m:.1f} us)"
            )
    print_reference_tables(args.reference_seconds)
    print("4. cost of the shared medium")
    graph = connected_graph(60, 6.0, seed=1)
    csma = ChannelConfig(latency=ConstantLatency(1e-4), bitrate_bps=BITRATE_BPS, mac="csma")
    ours = bare = skeleton = math.inf
    for _ in range(args.repeat):
        seconds, frames, _ = time_network(graph, csma, 20)
        ours = min(ours, seconds / frames)
        seconds, bare_frames, _ = time_bare_flood(graph, 20, per_link=False, draw=False)
        bare = min(bare, seconds / bare_frames)
        seconds, skeleton_frames, _, skeleton_events = time_bare_csma_flood(graph, 20, csma)
        skeleton = min(skeleton, seconds / skeleton_frames)
    events = count_events(lambda: time_network(graph, csma, 20))
    print(
        f"   floods under csma: {frames} frames, {events / frames:.2f} SimPy events per frame, "
        f"{1e6 * ours:.1f} us per frame"
    )
    print(
        f"   bare-SimPy CSMA skeleton, same floods: {skeleton_frames} frames, "
        f"{skeleton_events / skeleton_frames:.2f} events per frame, {1e6 * skeleton:.1f} us "
        f"per frame: csma keeps {skeleton / ours:.2f}x its rate (goal >= 0.25x)"
    )
    print(
        f"   bare-SimPy flood without a MAC: 1 event per frame, {1e6 * bare:.1f} us per frame: "
        f"csma keeps {bare / ours:.2f}x its rate"
    )
    # Floods relay first copies, so what collides changes how many frames there are;
    # one-hop broadcasts make the same frames on both sides whatever collides.
    ours = skeleton = math.inf
    for _ in range(args.repeat):
        seconds, frames, _ = time_network(graph, csma, 100, hops=1)
        ours = min(ours, seconds / frames)
        seconds, skeleton_frames, _, skeleton_events = time_bare_csma_flood(
            graph, 100, csma, relay=False
        )
        skeleton = min(skeleton, seconds / skeleton_frames)
    events = count_events(lambda: time_network(graph, csma, 100, hops=1))
    print(
        f"   one-hop broadcasts, {frames} frames on both sides: {events / frames:.2f} events "
        f"per frame, {1e6 * ours:.1f} us; the skeleton {skeleton_events / skeleton_frames:.2f}, "
        f"{1e6 * skeleton:.1f} us: csma keeps {skeleton / ours:.2f}x its rate (goal >= 0.25x)"
    )
    walls = {}
    # The default paced transport: without its jitter, under plain DCF, the paper's agents
    # (on the same timers) collide every time and do not decide (netsim.radio.mac).
    for mac in ("none", "csma"):
        config = RunConfig(
            mac=mac,
            bitrate_bps=BITRATE_BPS,
            latency="const:0.0001",
            fly=False,
        )
        best = math.inf
        for _ in range(args.repeat):
            start = time.perf_counter()
            result = run(config)
            best = min(best, time.perf_counter() - start)
        walls[mac] = best
        print(
            f"   paper, --mac {mac}: {result.end_reason} at "
            f"{result.sim.decision_time_s:.3f} s, "
            f"{result.sim.counters.transmissions} frames, "
            f"{result.sim.counters.collisions} collisions, {best:.2f} s wall"
        )
    print(
        f"   paper decides under csma in {walls['csma'] / walls['none']:.2f}x the wall time "
        "of --mac none (goal <= 3x)"
    )


if __name__ == "__main__":
    main()
