"""The shared medium (``netsim.radio.mac``): ALOHA and CSMA against their models, hidden terminals,
half duplex, and a protocol run over it."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import simpy

from netsim.radio.channel import ChannelConfig, ChannelError, ConstantLatency, parse_latency
from netsim.radio.network import Network
from netsim.runner import RunConfig, run
from protocol.base import Transmit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from bench_mac import (
    AIRTIME_S,
    BITRATE_BPS,
    GRID_FRAME_BYTES,
    REFERENCE_AIRTIME_S,
    REFERENCE_HIDDEN,
    Frame,
    aloha_throughput,
    bianchi_broadcast,
    bianchi_unicast,
    csma_saturation,
    csma_unicast_saturation,
    dcf_broadcast,
    grid_two_hop_floods,
    grid_two_hop_model,
    hidden_capture_delivery,
    line_flood_hop_delays,
    line_hop_delay_s,
    offered_load,
)

from netsim.radio.mac import Medium
from netsim.radio.reception import ReceptionModel


@pytest.mark.parametrize("load", [0.5, 1.0])
def test_pure_aloha_reproduces_g_exp_minus_2g(load):
    s = aloha_throughput("aloha", load, sources=500, frames=80_000, seed=1)
    assert s == pytest.approx(load * math.exp(-2 * load), rel=0.02)


@pytest.mark.parametrize("load", [0.5, 1.0])
def test_slotted_aloha_reproduces_g_exp_minus_g(load):
    s = aloha_throughput("slotted-aloha", load, sources=500, frames=80_000, seed=1)
    assert s == pytest.approx(load * math.exp(-load), rel=0.02)


def test_pure_aloha_with_first_frame_capture_reproduces_g_exp_minus_g():
    """With capture a frame is lost only to one that began less than a frame time
    before it: the vulnerable period halves, S = G exp(-G)."""
    s = aloha_throughput("aloha", 1.0, sources=500, frames=80_000, seed=1, capture="first")
    assert s == pytest.approx(math.exp(-1.0), rel=0.02)


@pytest.mark.parametrize("n", [5, 20])
def test_saturated_csma_broadcast_with_bianchi_counting_follows_bianchi(n):
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    s = csma_saturation(n, seconds=8.0, cw=channel.cw_slots, seed=0, counting="bianchi")
    expect = bianchi_broadcast(
        n, channel.cw_slots, channel.slot_length_s, AIRTIME_S, channel.difs_s
    )
    assert s == pytest.approx(expect, rel=0.03)


@pytest.mark.parametrize("n", [2, 5, 10, 20, 40])
def test_saturated_csma_broadcast_with_dcf_counting_follows_its_renewal_model(n):
    """Plain DCF (the default) against its own model (``bench_mac.dcf_broadcast``) within
    3 %, 6 simulated seconds per point; at 40 UAVs it parts from Bianchi's (+18 %)."""
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    s = csma_saturation(n, seconds=6.0, cw=channel.cw_slots, seed=0)
    args = (n, channel.cw_slots, channel.slot_length_s, AIRTIME_S, channel.difs_s)
    assert s == pytest.approx(dcf_broadcast(*args), rel=0.03)
    if n == 40:
        assert s > 1.1 * bianchi_broadcast(*args)


def _first_frame(network: Network, node: int) -> float:
    """When ``node``'s first frame went on the air."""
    return next(r.t_s for r in network.transmission_log() if r.sender == node)


@pytest.mark.parametrize(("counting", "wait_s"), [("dcf", 50e-6), ("bianchi", 0.0)])
def test_a_frame_that_finds_the_medium_idle_waits_difs_in_plain_dcf(counting, wait_s):
    env = simpy.Environment()
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma", cw_counting=counting
    )
    network = Network(
        env, nx.path_graph(2), channel, np.random.default_rng(0), print, log_transmissions=True
    )
    later = env.timeout(1e-3)  # the medium has been idle for longer than DIFS
    later.callbacks.append(lambda _e: network.send(0, Transmit(Frame(0), hops=1)))
    env.run()
    assert _first_frame(network, 0) == pytest.approx(1e-3 + wait_s, abs=1e-12)


def test_a_frame_whose_difs_is_cut_by_a_busy_medium_backs_off():
    """1's frame goes on the air 20 us into 0's DIFS: 0 then draws a backoff (802.11's
    rule), so it goes DIFS and a whole number of slots after 1's frame, not always none."""
    slots = []
    for seed in range(20):
        env = simpy.Environment()
        channel = ChannelConfig(latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma")
        network = Network(
            env,
            nx.complete_graph(2),
            channel,
            np.random.default_rng(seed),
            print,
            log_transmissions=True,
        )
        for node, at_s in ((1, 1e-3), (0, 1e-3 + 30e-6)):
            event = env.timeout(at_s)
            event.callbacks.append(
                lambda _e, node=node, net=network: net.send(node, Transmit(Frame(node), hops=1))
            )
        env.run()
        assert network.counters().collisions == 0
        assert _first_frame(network, 1) == pytest.approx(1e-3 + channel.difs_s, abs=1e-12)
        waited = _first_frame(network, 0) - (_first_frame(network, 1) + AIRTIME_S)
        slot = (waited - channel.difs_s) / channel.slot_length_s
        assert slot == pytest.approx(round(slot), abs=1e-6) and 0 <= round(slot) < channel.cw_slots
        slots.append(round(slot))
    assert len(set(slots)) > 5


def _two_senders(graph: nx.Graph, mac: str, second_at_s: float, capture: str = "none") -> Network:
    """Nodes 0 and 2 each send one frame (at 0 and ``second_at_s``); returns the network."""
    env = simpy.Environment()
    channel = ChannelConfig(
        latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac=mac, capture=capture
    )
    heard: list[tuple[int, int]] = []
    network = Network(
        env,
        graph,
        channel,
        np.random.default_rng(0),
        lambda node, m: heard.append((node, m.uid)),
        log_transmissions=True,
    )
    network.heard = heard  # type: ignore[attr-defined]
    network.send(0, Transmit(Frame(0), hops=1))
    later = env.timeout(second_at_s)
    later.callbacks.append(lambda _e: network.send(2, Transmit(Frame(1), hops=1)))
    env.run()
    return network


def test_hidden_terminals_collide_at_the_node_between_them():
    """0 - 1 - 2: 0 and 2 cannot hear each other, so CSMA cannot keep them apart."""
    net = _two_senders(nx.path_graph(3), "csma", second_at_s=AIRTIME_S / 2)
    assert net.heard == []  # type: ignore[attr-defined]
    assert net.node_counters()[1].collisions == 2
    records = net.transmission_log()
    assert [r.collided for r in records] == [(1,), (1,)]
    assert all(r.receivers == () for r in records)


def test_with_capture_the_node_between_hidden_terminals_keeps_the_first_frame():
    net = _two_senders(nx.path_graph(3), "csma", second_at_s=AIRTIME_S / 2, capture="first")
    first, second = sorted(net.transmission_log(), key=lambda r: r.t_s)
    assert second.t_s - first.t_s < AIRTIME_S  # they overlap at 1
    assert net.heard == [(1, first.sender // 2)]  # type: ignore[attr-defined]
    assert (first.receivers, second.collided) == ((1,), (1,))
    assert net.node_counters()[1].collisions == 1


@pytest.mark.parametrize("load", [0.1, 0.5, 1.0, 2.0, None])
def test_the_hidden_terminal_with_capture_follows_one_minus_g(load):
    """A - B - C at 1 Mbit/s with the reference's 2,080 us frames: B decodes A's frame
    unless it is locked on C's, so the delivered share is 1 - g (``hidden_capture_delivery``)
    within 3 standard errors (ten batches of 20 simulated seconds), and within 0.01 of the
    issue's ns-3 reference."""
    point = offered_load(nx.path_graph(3), (0, 2), load, 20.0, seed=0)
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    expect = hidden_capture_delivery(load, channel, REFERENCE_AIRTIME_S)
    assert abs(point.delivery - expect) <= 3 * point.delivery_se
    assert point.delivery_se < 0.01
    assert point.delivery == pytest.approx(REFERENCE_HIDDEN[load], abs=0.01)
    if load is not None and load >= 2.0:
        none = offered_load(nx.path_graph(3), (0, 2), load, 5.0, seed=0, capture="none")
        # Without capture a backlogged hidden pair loses all but a frame or two.
        assert none.delivery < 0.005


def test_carrier_sense_keeps_neighbours_apart_and_aloha_does_not():
    triangle = nx.complete_graph(3)
    sensed = _two_senders(triangle, "csma", second_at_s=AIRTIME_S / 2)
    assert sensed.counters().collisions == 0
    assert sorted(sensed.heard) == [(0, 1), (1, 0), (1, 1), (2, 0)]  # type: ignore[attr-defined]
    assert sensed.counters().deferrals >= 1
    blind = _two_senders(triangle, "aloha", second_at_s=AIRTIME_S / 2)
    # 1 hears both overlapping; 0 and 2 were transmitting while the other's frame came in.
    assert blind.heard == []  # type: ignore[attr-defined]
    assert blind.counters().collisions == 4
    # With capture 1 keeps the first; half duplex still loses the others.
    captured = _two_senders(triangle, "aloha", second_at_s=AIRTIME_S / 2, capture="first")
    assert captured.heard == [(1, 0)]  # type: ignore[attr-defined]
    assert captured.counters().collisions == 3


def test_a_log_distance_receiver_below_0_db_decodes_one_frame_and_a_later_one_can_take_it():
    """At a -3 dB threshold two overlapping frames can both clear it; the receiver decodes
    one: the later takes it over when it clears the threshold too, else the first stays."""
    channel = ChannelConfig(
        bitrate_bps=BITRATE_BPS, mac="csma", reception="logdistance", sinr_threshold_db=-3.0
    )
    reception = ReceptionModel(channel, np.random.default_rng(0))
    for later_mw, verdicts in ((0.8e-6, ("collided", "ok")), (0.4e-6, ("ok", "collided"))):
        medium = Medium([(1,), (0, 2), (1,)], powers=True)
        _, _, (first,) = medium.start(0, 0.0, AIRTIME_S, 0.0, 1, [1e-6])
        _, _, (second,) = medium.start(2, AIRTIME_S / 2, AIRTIME_S, 0.0, 2, [later_mw])
        got = (medium.verdict(1, 1, first, reception), medium.verdict(1, 2, second, reception))
        assert got == verdicts


def test_frames_that_only_touch_do_not_collide():
    """Back to back (one ends as the next begins), as in slotted ALOHA: both are heard."""
    net = _two_senders(nx.path_graph(3), "aloha", second_at_s=AIRTIME_S)
    assert sorted(net.heard) == [(1, 0), (1, 1)]  # type: ignore[attr-defined]


def test_a_shared_medium_needs_a_bitrate_and_no_per_link_latency():
    with pytest.raises(ChannelError, match="needs a finite --bitrate"):
        ChannelConfig(mac="csma")
    with pytest.raises(ChannelError, match="latency-per-link"):
        ChannelConfig(mac="aloha", bitrate_bps=1e6, latency_per_link=True)
    with pytest.raises(ChannelError, match="mac must be one of"):
        ChannelConfig(mac="tdma", bitrate_bps=1e6)


def test_frames_that_arrive_together_to_an_idle_medium_all_collide_in_plain_dcf():
    """Plain DCF lets a frame that finds the medium idle go DIFS later with no backoff, so
    frames queued at one instant (agents on the same timers) go together and collide at
    every receiver; with Bianchi's counting the first goes at once and the others, which
    sense it, back off (an artefact: carrier sense cannot see a frame of the same instant)."""
    for counting, collided in (("dcf", 5 * 4), ("bianchi", 0)):
        env = simpy.Environment()
        channel = ChannelConfig(
            latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="csma", cw_counting=counting
        )
        network = Network(env, nx.complete_graph(5), channel, np.random.default_rng(0), print)
        later = env.timeout(1e-3)
        for node in range(5):
            later.callbacks.append(
                lambda _e, node=node, net=network: net.send(node, Transmit(Frame(node), hops=1))
            )
        env.run()
        assert network.counters().collisions == collided


def test_dcsdm_over_csma_converges_and_counts_its_collisions():
    """Under plain DCF, agents whose timers fire at the same instants collide every time
    (the test above); the paced transport's jitter (``protocol.pacing``) spreads them."""
    config = RunConfig(
        mac="csma",
        bitrate_bps=1e6,
        latency="const:0.0001",
        fly=False,
        log_transmissions=True,
    )
    result = run(config)
    assert result.converged and result.evaluation.violations == ()
    counters = result.sim.counters
    assert counters.collisions == sum(len(r.collided) for r in result.sim.transmissions) > 0
    assert counters.deferrals > 0 and counters.backoff_s > 0
    assert 0 < result.sim.busy_share < 1
    messages = result.to_json()["messages"]
    assert messages["collisions"] == counters.collisions
    again = run(config)
    assert again.sim.counters == counters  # one seeded generator: the same backoffs


def test_the_medium_follows_the_links_of_the_moment():
    """A link cut before two overlapping frames: the far sender no longer reaches the
    receiver, so it no longer collides there (the medium reads the network's live links)."""
    env = simpy.Environment()
    channel = ChannelConfig(latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="aloha")
    heard: list[tuple[int, int]] = []
    network = Network(
        env,
        nx.complete_graph(3),
        channel,
        np.random.default_rng(0),
        lambda node, m: heard.append((node, m.uid)),
    )
    network.set_links(frozenset({(0, 1), (0, 2)}))  # 1-2 cut
    network.send(0, Transmit(Frame(0), hops=1))
    later = env.timeout(AIRTIME_S / 2)
    later.callbacks.append(lambda _e: network.send(2, Transmit(Frame(2), hops=1)))
    env.run()
    assert (1, 0) in heard  # 2 cannot reach 1 any more
    assert network.node_counters()[1].collisions == 0


def test_a_lone_flood_along_a_line_pays_difs_and_a_mean_backoff_per_hop():
    """Each relay finds the medium busy until the frame it relays ends: DIFS, then a
    backoff of U{0..31} slots, then one airtime; nothing collides, every hop delivers."""
    delays = line_flood_hop_delays(30, 20, seed=0)
    assert len(delays) == 20 * 29
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    assert delays.mean() == pytest.approx(line_hop_delay_s(channel), rel=0.02)
    assert delays.min() >= AIRTIME_S + channel.difs_s - 1e-12
    slots = (delays - AIRTIME_S - channel.difs_s) / channel.slot_length_s
    assert np.allclose(slots, np.round(slots), atol=1e-6)  # whole slots of backoff
    assert slots.max() <= channel.cw_slots - 1 + 1e-6


@pytest.mark.parametrize(("capture", "low", "high"), [("none", 0.1, 0.25), ("first", 0.95, 1.0)])
def test_two_hop_floods_on_a_grid_follow_the_hidden_relay_model(capture, low, high):
    """A node two relays reach, which cannot hear each other, decodes a copy without
    capture only when their backoffs keep them a frame apart (the exact model's share,
    0.152), with capture whenever they begin in different slots (31/32); the delay as the
    model says, while a node one relay reaches always decodes."""
    floods = 1000
    measured = grid_two_hop_floods(floods, seed=3, capture=capture)
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma", capture=capture)
    model = grid_two_hop_model(channel, GRID_FRAME_BYTES)
    for name in ("ring1", "straight"):
        assert measured[name][0] == 1.0
        assert measured[name][1] == pytest.approx(model[name][1], rel=0.02)
    share, delay_s = measured["diagonal"]
    # 4000 pairs, correlated in twos through their shared relay: sd about 0.008.
    assert share == pytest.approx(model["diagonal"][0], abs=0.03)
    assert low < share < high
    assert delay_s == pytest.approx(model["diagonal"][1], rel=0.03)


def _unicast_channel(**knobs: object) -> ChannelConfig:
    """CSMA at 1 Mbit/s with routed, hence acknowledged, unicasts; no latency by default."""
    knobs.setdefault("latency", ConstantLatency(0.0))
    return ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma", routing="shortest", **knobs)


def _unicast_network(graph: nx.Graph, **knobs: object) -> tuple[simpy.Environment, Network, list]:
    """CSMA with acknowledged unicasts on ``graph``; the list collects (t, node, uid)."""
    env = simpy.Environment()
    channel = _unicast_channel(**knobs)
    heard: list[tuple[float, int, int]] = []
    network = Network(
        env,
        graph,
        channel,
        np.random.default_rng(0),
        lambda node, m: heard.append((env.now, node, m.uid)),
        log_transmissions=True,
    )
    return env, network, heard


def test_a_unicast_is_acknowledged_and_the_next_frame_waits_for_the_ack():
    env, network, heard = _unicast_network(nx.path_graph(2))
    for uid in range(2):
        network.send(0, Transmit(Frame(uid), hops=1, destination=1))
    env.run()
    assert [(node, uid) for _t, node, uid in heard] == [(1, 0), (1, 1)]
    counters = network.node_counters()
    assert (counters[1].acks, counters[0].retries, counters[0].unacked) == (1 * 2, 0, 0)
    channel = ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma")
    first, second = network.transmission_log()
    ack_end_s = first.t_s + AIRTIME_S + channel.sifs_s + 8 * channel.ack_bytes / BITRATE_BPS
    # The second frame goes DIFS + a whole number of backoff slots after the ACK ended.
    slots = (second.t_s - ack_end_s - channel.difs_s) / channel.slot_length_s
    assert slots == pytest.approx(round(slots), abs=1e-6)
    assert 0 <= round(slots) < channel.cw_slots
    assert network.in_flight == 0


def test_an_unacknowledged_unicast_is_retried_with_a_growing_window_then_given_up():
    """A dead receiver never ACKs: 1 + retry_limit transmissions, then the frame is
    given up. The k-th retry waits a backoff from a window of W 2^k (over 40 runs, its
    mean within 4 standard errors of (W 2^k - 1) / 2 slots)."""
    gaps: dict[int, list[float]] = {k: [] for k in range(1, 4)}
    for seed in range(40):
        env = simpy.Environment()
        channel = _unicast_channel(retry_limit=3)
        network = Network(
            env,
            nx.path_graph(2),
            channel,
            np.random.default_rng(seed),
            lambda *_: None,
            log_transmissions=True,
        )
        network.kill(1)
        network.send(0, Transmit(Frame(0), hops=1, destination=1))
        env.run()
        c = network.counters()
        assert (c.transmissions, c.retries, c.unacked, c.acks) == (4, 3, 1, 0)
        assert network.in_flight == 0
        times = [r.t_s for r in network.transmission_log()]
        for k in range(1, 4):
            gaps[k].append(times[k] - times[k - 1])
    timeout_s = channel.sifs_s + 8 * channel.ack_bytes / BITRATE_BPS + channel.slot_length_s
    for k in range(1, 4):
        backoff_slots = (np.mean(gaps[k]) - AIRTIME_S - timeout_s) / channel.slot_length_s
        window = channel.cw_slots << k
        assert backoff_slots == pytest.approx((window - 1) / 2, abs=4 * window / math.sqrt(12 * 40))


def test_hidden_unicasts_collide_then_both_get_through_on_retries():
    env, network, heard = _unicast_network(nx.path_graph(3), capture="none")
    network.send(0, Transmit(Frame(0), hops=1, destination=1))
    network.send(2, Transmit(Frame(2), hops=1, destination=1))
    env.run()
    assert sorted(uid for _t, _node, uid in heard) == [0, 2]
    c = network.counters()
    assert c.collisions >= 2 and c.retries >= 1
    assert c.transmissions == 2 + c.retries
    assert (c.unacked, c.acks) == (0, 2)


def test_a_lost_ack_brings_a_retransmission_the_receiver_drops_as_a_copy():
    """With 30 % loss on data and ACKs alike, every frame is delivered at most once, and
    every frame not given up at least once (one given up may have arrived, its ACKs lost)."""
    env, network, heard = _unicast_network(nx.path_graph(2), loss=0.3)
    for uid in range(200):
        network.send(0, Transmit(Frame(uid), hops=1, destination=1))
    env.run()
    uids = [uid for _t, _node, uid in heard]
    c = network.counters()
    assert len(uids) == len(set(uids))
    assert 200 - c.unacked <= len(uids) <= 200
    assert c.duplicates > 20  # ACKs lost: the copies came and were dropped
    assert c.retries > 50 and c.dropped > 50
    assert network.in_flight == 0


def test_a_neighbour_of_the_sender_keeps_off_the_ack_nav():
    """0 sends to 1; 2 hears 0 but not 1. Without the NAV, 2's frame, ready during 0's,
    would go DIFS + backoff after it and could land on the ACK at 0; with it, 2 waits."""
    graph = nx.Graph([(0, 1), (0, 2)])
    for seed in range(20):
        env = simpy.Environment()
        channel = _unicast_channel()
        network = Network(env, graph, channel, np.random.default_rng(seed), lambda *_: None)
        network.send(0, Transmit(Frame(0), hops=1, destination=1))
        later = env.timeout(AIRTIME_S)
        later.callbacks.append(lambda _e, n=network: n.send(2, Transmit(Frame(1), hops=1)))
        env.run()
        c = network.node_counters()
        assert c[0].retries == 0 and c[0].collisions == 0


@pytest.mark.parametrize("n", [5, 20])
def test_saturated_csma_unicast_follows_bianchi_with_a_retry_limit(n):
    s, _given_up = csma_unicast_saturation(n, 4.0, seed=1, cw_counting="bianchi")
    expect, _ = bianchi_unicast(n, ChannelConfig(bitrate_bps=BITRATE_BPS, mac="csma"), AIRTIME_S)
    assert s == pytest.approx(expect, rel=0.03)


def _on_air_log(network: Network) -> list[tuple[int, float, float]]:
    """Record every transmission the medium carries, ACKs included: (node, begin, end)."""
    log: list[tuple[int, float, float]] = []
    start = network._medium.start

    def recorded(node, now, airtime_s, *rest):
        log.append((node, now, now + airtime_s))
        return start(node, now, airtime_s, *rest)

    network._medium.start = recorded  # type: ignore[method-assign]
    return log


def _one_at_a_time(log: list[tuple[int, float, float]]) -> bool:
    by_node: dict[int, list[tuple[float, float]]] = {}
    for node, begin, end in log:
        by_node.setdefault(node, []).append((begin, end))
    return all(
        b2 >= e1 - 1e-12
        for spans in by_node.values()
        for (_b1, e1), (b2, _e2) in zip(sorted(spans), sorted(spans)[1:], strict=False)
    )


@pytest.mark.parametrize("latency_s", [0.0, 1e-4, 5e-3])
def test_a_relay_acks_before_it_relays_whatever_the_latency(latency_s):
    """0 - 1 - 2, a routed unicast 0 -> 2: the relay's ACK comes SIFS after it decodes,
    and its own relay waits for it (once, a latency above DIFS - SIFS let the relay send
    first and its ACK on top of its own frame)."""
    env, network, heard = _unicast_network(nx.path_graph(3), latency=ConstantLatency(latency_s))
    log = _on_air_log(network)
    network.send(0, Transmit(Frame(0), hops=2, destination=2))
    env.run()
    c = network.counters()
    assert [(node, uid) for _t, node, uid in heard] == [(2, 0)]
    assert (c.transmissions, c.retries, c.acks, c.collisions) == (2, 0, 2, 0)
    assert _one_at_a_time(log)


def test_acks_for_frames_shorter_than_sifs_never_overlap_at_their_sender():
    for seed in range(60):
        env = simpy.Environment()
        channel = ChannelConfig(
            latency=ConstantLatency(0.0),
            bitrate_bps=1e8,  # frames shorter than SIFS
            mac="csma",
            routing="shortest",
            slot_s=1e-6,
            ack_bytes=200,
        )
        network = Network(env, nx.path_graph(3), channel, np.random.default_rng(seed), print)
        log = _on_air_log(network)
        network.send(0, Transmit(Frame(0, 20), hops=1, destination=1))
        network.send(2, Transmit(Frame(2, 20), hops=1, destination=1))
        env.run()
        assert _one_at_a_time(log), seed
        assert network.in_flight == 0


@pytest.mark.parametrize("latency", ["uniform:0:0.001", "exp:0.0005"])
def test_with_a_random_latency_the_ack_crosses_the_hop_with_the_frames(latency):
    """The ACK takes the latency its frame took, which the timeout allows for: a lossless
    link never retries."""
    env, network, heard = _unicast_network(nx.path_graph(2), latency=parse_latency(latency))
    for uid in range(100):
        network.send(0, Transmit(Frame(uid), hops=1, destination=1))
    env.run()
    c = network.counters()
    assert len(heard) == 100 and (c.retries, c.unacked, c.duplicates) == (0, 0, 0)


def test_nothing_is_in_flight_only_when_no_retry_can_follow():
    """The simulation ends when agents are done and nothing is in flight: a unicast lost on
    the air still has its timeout and retries to come, so it counts."""
    env, network, heard = _unicast_network(nx.path_graph(2), loss=0.6)
    network.send(0, Transmit(Frame(0), hops=1, destination=1))
    sent_when_idle = None
    while env.peek() < math.inf:
        env.step()
        if network.in_flight == 0 and sent_when_idle is None:
            sent_when_idle = network.counters().transmissions
    assert network.counters().transmissions == sent_when_idle
    assert heard or network.counters().unacked == 1


def test_a_unicast_over_a_link_cut_since_its_route_is_retried_then_given_up():
    env, network, heard = _unicast_network(nx.path_graph(2), retry_limit=2)
    network.send(0, Transmit(Frame(0), hops=1, destination=1))
    network.set_links(frozenset())  # while the frame waits for its backoff
    env.run()
    c = network.counters()
    assert heard == [] and (c.transmissions, c.unacked) == (3, 1)
    # Without acknowledgements, a frame whose next hop is out of reach is unroutable.
    env = simpy.Environment()
    network = Network(
        env,
        nx.path_graph(2),
        ChannelConfig(
            latency=ConstantLatency(0.0), bitrate_bps=BITRATE_BPS, mac="aloha", routing="shortest"
        ),
        np.random.default_rng(0),
        print,
    )
    for uid in range(2):  # the second waits for the first to leave
        network.send(0, Transmit(Frame(uid), hops=1, destination=1))
    network.set_links(frozenset())
    env.run()
    assert network.counters().unroutable == 1


def test_an_agent_hears_once_that_its_frame_left_however_often_it_was_retried():
    env = simpy.Environment()
    channel = _unicast_channel(retry_limit=3)
    told: list[int] = []
    network = Network(
        env, nx.path_graph(2), channel, np.random.default_rng(0), print, transmitted=told.append
    )
    network.kill(1)
    network.send(0, Transmit(Frame(0), hops=1, destination=1))
    env.run()
    assert network.counters().transmissions == 4 and told == [0]


def test_the_nav_counts_one_busy_stretch_once():
    """0 -> 1 unicast on a triangle while 2 waits: data, SIFS and ACK are one busy stretch
    at 2 (the NAV covers the gap), so with Bianchi's counting 2's frozen backoff loses one
    slot across it, not two."""
    for seed in range(10):
        env, network, _heard = _unicast_network(nx.complete_graph(3), cw_counting="bianchi")
        network._mac._rng = np.random.default_rng(seed)
        idles: list[float] = []
        idle = network._mac.idle

        def traced(nodes, idle=idle, idles=idles, env=env):
            if 2 in nodes:
                idles.append(env.now)
            idle(nodes)

        network._mac.idle = traced  # type: ignore[method-assign]
        network.send(0, Transmit(Frame(0), hops=1, destination=1))
        network.send(2, Transmit(Frame(1), hops=1))
        env.run()
        first = network.transmission_log()[0]
        if first.sender != 0:
            continue
        ack_end = first.t_s + AIRTIME_S + 10e-6 + 8 * 14 / BITRATE_BPS
        # 2's medium fell idle once during the exchange: when the ACK (and the NAV) ended.
        assert [t for t in idles if first.t_s < t <= ack_end + 1e-9] == pytest.approx([ack_end])
