"""The benchmarks compare like with like: our side and the bare-SimPy baseline do the
same work (frames, first copies handed over, SimPy events), or their ratio means nothing."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from bench_corners import CORNERS, config_of
from bench_mac import BITRATE_BPS, count_events, time_bare_csma_flood
from bench_network import (
    LATENCY_S,
    connected_graph,
    time_bare_flood,
    time_network,
    time_network_alone,
)

from netsim.radio.channel import ChannelConfig, ConstantLatency, ExponentialLatency


@pytest.mark.parametrize(
    ("channel", "per_link", "draw"),
    [
        (ChannelConfig(latency=ConstantLatency(LATENCY_S), ttl=64), False, False),
        (ChannelConfig(latency=ExponentialLatency(LATENCY_S), ttl=64), False, True),
        (
            ChannelConfig(latency=ExponentialLatency(LATENCY_S), latency_per_link=True, ttl=64),
            True,
            True,
        ),
    ],
    ids=["const", "exp-frame", "exp-link"],
)
def test_the_network_benchmark_sides_do_the_same_work(
    channel: ChannelConfig, per_link: bool, draw: bool
) -> None:
    graph = connected_graph(20, 4.0, seed=3)
    floods = 3
    work = {
        "hosted": lambda: time_network(graph, channel, floods),
        "network": lambda: time_network_alone(graph, channel, floods),
        "bare": lambda: time_bare_flood(graph, floods, per_link, draw),
    }
    done = {side: run()[1:] for side, run in work.items()}
    frames = 20 * 20 * floods  # every node relays every flood once
    assert done["hosted"] == done["network"] == done["bare"] == (frames, 19 * 20 * floods)
    # One event per origination, and one per frame (per reception with per-link draws).
    receptions_per_flood = 2 * graph.number_of_edges()
    carried = floods * 20 * receptions_per_flood if per_link else frames
    events = {side: count_events(run) for side, run in work.items()}
    assert events == dict.fromkeys(work, 20 * floods + carried)


def test_one_hop_broadcasts_under_csma_make_the_same_frames_on_both_sides() -> None:
    """The CSMA cost ratio's like-for-like case: the skeleton and the network send the
    same frames, with about the same events per frame (ours add a post-backoff)."""
    graph = connected_graph(20, 4.0, seed=3)
    csma = ChannelConfig(latency=ConstantLatency(1e-4), bitrate_bps=BITRATE_BPS, mac="csma")
    _, frames, delivered = time_network(graph, csma, 10, hops=1)
    _, skeleton_frames, skeleton_delivered, skeleton_events = time_bare_csma_flood(
        graph, 10, csma, relay=False
    )
    assert frames == skeleton_frames == 20 * 10
    events = count_events(lambda: time_network(graph, csma, 10, hops=1))
    assert abs(events / frames - skeleton_events / skeleton_frames) < 0.5
    # Both deliver only clean receptions: fewer than every neighbour of every frame.
    assert 0 < delivered < 10 * 2 * graph.number_of_edges()
    assert 0 < skeleton_delivered < 10 * 2 * graph.number_of_edges()


@pytest.mark.parametrize("corner", CORNERS, ids=[c[0] for c in CORNERS])
def test_each_slow_corner_is_timed_against_its_own_world_without_faults(corner) -> None:
    """The ratio of ``bench_corners.py`` compares like with like: the twin is the corner
    with its kills, cuts and loss taken out, and nothing else."""
    _, world, faults, until_s = corner
    faulted, clean = config_of(f"{world} {faults}", until_s), config_of(world, until_s)
    assert faulted.kills or faulted.cuts
    assert faulted.until_s == clean.until_s == until_s
    assert dataclasses.replace(faulted, kills=(), cuts=(), loss=clean.loss) == clean
