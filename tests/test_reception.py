"""Reception against distance (``netsim.radio.reception``): path loss, fading, SINR and capture."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import networkx as nx
import numpy as np
import pytest
import simpy
from scipy.special import gammaincc

from netsim.radio.channel import ChannelConfig, ChannelError, ConstantLatency
from netsim.radio.network import Network
from netsim.radio.reception import ReceptionModel, dbm_to_mw
from netsim.runner import RunConfig, run
from protocol.base import Transmit

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from bench_mac import AIRTIME_S, Frame


def _link(distance_m: float, frames: int, **knobs) -> int:
    """Frames node 0 sends to node 1 at ``distance_m`` (one at a time); how many arrive."""
    env = simpy.Environment()
    where = np.array([[0.0, 0.0, 50.0], [distance_m, 0.0, 50.0]])
    channel = ChannelConfig(latency=ConstantLatency(0.0), reception="logdistance", **knobs)
    got = [0]
    network = Network(
        env,
        nx.path_graph(2),
        channel,
        np.random.default_rng(7),
        lambda _node, _m: got.__setitem__(0, got[0] + 1),
        positions=lambda _t, nodes: where[list(nodes)],
    )
    for uid in range(frames):
        event = env.timeout(uid * 1e-3)
        event.callbacks.append(lambda _e, uid=uid: network.send(0, Transmit(Frame(uid), hops=1)))
    env.run()
    assert network.counters().faded == frames - got[0]
    return got[0]


def test_the_range_is_where_the_mean_snr_meets_the_threshold():
    channel = ChannelConfig(reception="logdistance")
    model = ReceptionModel(channel, np.random.default_rng(0))
    snr_db = model.mean_dbm(np.array([channel.radio_range_m]))[0] - channel.noise_dbm
    assert snr_db == pytest.approx(channel.sinr_threshold_db)
    # 10 n log10(2) dB lost per doubling of the distance: the log-distance law
    near, far = model.mean_dbm(np.array([10.0, 20.0]))
    assert near - far == pytest.approx(10 * channel.path_loss_exponent * math.log10(2))
    assert _link(0.9 * channel.radio_range_m, 200) == 200
    assert _link(1.1 * channel.radio_range_m, 200) == 0


@pytest.mark.parametrize("share", [0.3, 0.7])
def test_rayleigh_fading_succeeds_with_probability_exp_minus_threshold_over_snr(share):
    """Exponential power: P(SNR >= theta) = exp(-theta / mean SNR)."""
    channel = ChannelConfig(reception="logdistance")
    model = ReceptionModel(channel, np.random.default_rng(0))
    distance = share * channel.radio_range_m
    mean_snr = float(dbm_to_mw(model.mean_dbm(np.array([distance]))[0])) / model.noise_mw
    expected = math.exp(-model.threshold / mean_snr)
    got = _link(distance, 20_000, fading="rayleigh") / 20_000
    assert got == pytest.approx(expected, abs=0.01)


def test_nakagami_fading_follows_the_upper_regularised_gamma():
    """Gamma power of shape m, mean 1: P(SNR >= theta) = Q(m, m theta / mean SNR)."""
    channel = ChannelConfig(reception="logdistance")
    model = ReceptionModel(channel, np.random.default_rng(0))
    distance = 0.9 * channel.radio_range_m
    mean_snr = float(dbm_to_mw(model.mean_dbm(np.array([distance]))[0])) / model.noise_mw
    m = 3.0
    expected = float(gammaincc(m, m * model.threshold / mean_snr))
    got = _link(distance, 20_000, fading=f"nakagami:{m:g}") / 20_000
    assert got == pytest.approx(expected, abs=0.01)


def _near_and_far(reception: str, capture: str = "first") -> tuple[Network, list[tuple[int, int]]]:
    """Hub 0; UAV 1 at 10 m and UAV 2 at 200 m send overlapping frames (pure ALOHA), 2's
    first."""
    env = simpy.Environment()
    where = np.array([[0.0, 0.0, 50.0], [10.0, 0.0, 50.0], [-200.0, 0.0, 50.0]])
    channel = ChannelConfig(
        latency=ConstantLatency(0.0),
        bitrate_bps=1e6,
        mac="aloha",
        reception=reception,
        capture=capture,
    )
    heard: list[tuple[int, int]] = []
    network = Network(
        env,
        nx.star_graph(2),
        channel,
        np.random.default_rng(0),
        lambda node, m: heard.append((node, m.uid)),
        positions=lambda _t, nodes: where[list(nodes)],
    )
    network.send(2, Transmit(Frame(2), hops=1))
    later = env.timeout(AIRTIME_S / 3)
    later.callbacks.append(lambda _e: network.send(1, Transmit(Frame(1), hops=1)))
    env.run()
    return network, heard


def test_a_near_sender_captures_the_receiver_a_disk_cannot():
    """By SINR the later, near frame takes the receiver; the disk model keeps the first
    (first-frame capture) or loses both (no capture)."""
    captured, heard = _near_and_far("logdistance")
    assert heard == [(0, 1)]  # 1's frame, 23 dB above 2's, is decoded; 2's is not
    assert captured.counters().collisions == 1
    disk, heard = _near_and_far("disk")
    assert heard == [(0, 2)] and disk.counters().collisions == 1
    disk, heard = _near_and_far("disk", capture="none")
    assert heard == [] and disk.counters().collisions == 2


def test_bad_reception_options_are_refused():
    with pytest.raises(ChannelError, match="needs --reception logdistance"):
        ChannelConfig(fading="rayleigh")
    with pytest.raises(ChannelError, match="fading must be none, rayleigh or nakagami"):
        ChannelConfig(reception="logdistance", fading="nakagami:0.1")
    with pytest.raises(ChannelError, match="path_loss_exponent"):
        ChannelConfig(reception="logdistance", path_loss_exponent=0.0)


def test_the_radio_topology_is_the_models_range_and_moves_with_the_uavs():
    config = RunConfig(reception="logdistance", topology="radio", fly=False)
    result = run(config)
    radius = config.channel().radio_range_m
    assert result.to_json()["channel"]["topology"] == f"disk:{radius:.6g}"
    positions = np.array([u.position_m for u in result.scenario.uavs])
    for a, b in result.graph.edges:
        assert np.linalg.norm(positions[a] - positions[b]) <= radius


def _line_medium(
    xs_m: list[float], edges: list[tuple[int, int]], sensing_range_m: float | None
) -> tuple[simpy.Environment, Network, list]:
    """UAVs on a line at ``xs_m``, linked by ``edges``, on CSMA with log-distance reception
    (no fading, a 150 m range) and, if given, a carrier-sense range."""
    env = simpy.Environment()
    where = np.array([[x, 0.0, 50.0] for x in xs_m])
    channel = ChannelConfig(
        latency=ConstantLatency(0.0),
        bitrate_bps=1e6,
        mac="csma",
        reception="logdistance",
        tx_power_dbm=13.75,  # mean range 150 m
        sensing_range_m=sensing_range_m,
    )
    heard: list = []
    graph = nx.Graph(edges)
    graph.add_nodes_from(range(len(xs_m)))
    network = Network(
        env,
        graph,
        channel,
        np.random.default_rng(0),
        lambda node, m: heard.append((node, m.uid)),
        positions=lambda _t, nodes: where[list(nodes)],
    )
    return env, network, heard


@pytest.mark.parametrize(("sensing_range_m", "decoded"), [(None, []), (250.0, [0, 2])])
def test_a_sensing_range_beyond_the_links_lets_hidden_senders_defer(sensing_range_m, decoded):
    """0 - 1 - 2, 100 m apart, links only to 150 m: 0 and 2 are hidden from each other
    and collide at 1, unless carrier sense reaches 200 m."""
    env, network, heard = _line_medium([0.0, 100.0, 200.0], [(0, 1), (1, 2)], sensing_range_m)
    network.send(0, Transmit(Frame(0), hops=1))
    later = env.timeout(AIRTIME_S / 2)
    later.callbacks.append(lambda _e: network.send(2, Transmit(Frame(2), hops=1)))
    env.run()
    assert sorted(uid for node, uid in heard if node == 1) == decoded
    assert network.counters().collisions == (0 if decoded else 2)


@pytest.mark.parametrize(("sensing_range_m", "decoded"), [(None, True), (200.0, False)])
def test_a_sender_out_of_link_range_still_interferes_within_the_sensing_range(
    sensing_range_m, decoded
):
    """1 at 0 m hears 0 at 100 m; 2 at -160 m is no link of 1's, but its energy reaches
    1 within a 200 m sensing range: SINR (160/100)^2.7 = 5.5 dB, below the 10 dB needed.
    0 and 2, 260 m apart, cannot sense each other."""
    env, network, heard = _line_medium([100.0, 0.0, -160.0], [(0, 1)], sensing_range_m)
    network.send(0, Transmit(Frame(0), hops=1))
    network.send(2, Transmit(Frame(2), hops=1))
    env.run()
    assert ((1, 0) in heard) is decoded
