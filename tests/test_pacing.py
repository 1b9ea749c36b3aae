"""Jitter and pacing on a shared radio (``protocol.pacing``, ``--transport``)."""

from __future__ import annotations

import numpy as np
import pytest

from netsim.runner import RunConfig, run
from protocol.pacing import Pacer, PacingConfig

STILL = {"static_topology": True, "stale_information": True, "fly": False}


def test_an_inactive_pacer_draws_nothing_and_delays_nothing() -> None:
    rng = np.random.default_rng(7)
    state = rng.bit_generator.state
    pacer = Pacer(PacingConfig(shared_medium=False), rng)
    pacer.handed(0.0)
    pacer.sent(0.5)
    assert pacer.jitter_s(10) == 0.0
    assert pacer.max_jitter_s(10) == 0.0
    assert rng.bit_generator.state == state


def test_maxjitter_follows_the_measured_airtime_and_the_neighbours_within_its_bounds() -> None:
    config = PacingConfig(shared_medium=True, medium_share=0.1, min_jitter_s=0.002)
    pacer = Pacer(config, np.random.default_rng(0))
    assert pacer.max_jitter_s(4) == config.min_jitter_s  # nothing measured yet
    pacer.handed(1.0)
    pacer.handed(1.0005)  # a second hand-over before the radio reports: one sample
    pacer.sent(1.001)
    assert pacer.airtime_s == pytest.approx(0.001)
    assert pacer.max_jitter_s(4) == pytest.approx(5 * 0.001 / 0.1)
    assert pacer.max_jitter_s(9) == pytest.approx(2 * pacer.max_jitter_s(4))
    pacer.handed(2.0)
    pacer.sent(2.005)  # a busier medium: the smoothed airtime moves a quarter of the way
    assert pacer.airtime_s == pytest.approx(0.75 * 0.001 + 0.25 * 0.005)
    pacer.handed(3.0)
    pacer.sent(13.0)
    assert pacer.max_jitter_s(50) == config.max_jitter_s


def test_before_its_first_frame_a_pacer_assumes_the_configured_airtime() -> None:
    config = PacingConfig(shared_medium=True, initial_airtime_s=0.035)
    pacer = Pacer(config, np.random.default_rng(0))
    assert pacer.max_jitter_s(0) == pytest.approx(0.035 / config.medium_share)
    pacer.handed(0.0)
    pacer.sent(0.001)  # the first sample replaces the assumption
    assert pacer.airtime_s == pytest.approx(0.001)


def test_jitter_draws_lie_in_their_window_and_repeat_with_the_seed() -> None:
    def draws(seed: int) -> list[float]:
        pacer = Pacer(PacingConfig(shared_medium=True), np.random.default_rng(seed))
        pacer.handed(0.0)
        pacer.sent(0.001)
        return [pacer.jitter_s(3) for _ in range(200)]

    first = draws(1)
    window = 4 * 0.001 / PacingConfig.medium_share
    assert all(0.0 <= d <= window for d in first)
    assert max(first) > 0.8 * window and min(first) < 0.2 * window
    assert first == draws(1)
    assert first != draws(2)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"medium_share": 0.0},
        {"medium_share": 1.5},
        {"min_jitter_s": -1.0},
        {"min_jitter_s": 2.0, "max_jitter_s": 1.0},
        {"max_jitter_s": float("inf")},
    ],
)
def test_bad_pacing_knobs_are_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(ValueError):
        PacingConfig(**kwargs)


def test_a_pacer_on_a_shared_medium_needs_a_generator() -> None:
    with pytest.raises(ValueError, match="random generator"):
        Pacer(PacingConfig(shared_medium=True))


@pytest.mark.parametrize("mac", ["aloha", "slotted-aloha"])
@pytest.mark.parametrize("protocol", ["dcsdm", "cbaa"])
def test_lockstep_frames_all_collide_and_jitter_lets_the_swarm_reach_its_reference(
    mac: str, protocol: str
) -> None:
    """On paper under ALOHA every UAV sends at the same instants: without jitter every
    reception collides and each UAV decides alone (DCSDM's views differ; CBAA's agree on
    striking nothing); with it they reach the reference."""
    base = RunConfig(protocol=protocol, mac=mac, bitrate_bps=1e6, **STILL)
    flood = run(RunConfig(**{**base.__dict__, "transport": "flood"}))
    assert flood.sim.counters.receptions == 0
    assert flood.sim.counters.collisions > 0
    assert flood.assignment != flood.reference
    paced = run(base)
    assert paced.config.transport == "paced"
    assert paced.verdict.converged
    assert paced.assignment == paced.reference
    assert paced.sim.counters.receptions > paced.sim.counters.collisions


def test_csma_on_a_multi_hop_swarm_reaches_the_reference() -> None:
    """The medium study's kind of world under CSMA at 250 kbit/s (hidden terminals,
    1500-byte frames): a disagreement after 54 s simulated without pacing."""
    result = run(
        RunConfig(scenario="random:50x15", mac="csma", bitrate_bps=250e3, until_s=120.0, **STILL)
    )
    assert result.verdict.converged
    assert result.assignment == result.reference


def test_first_frames_spread_over_slots_and_a_round_waits_for_the_grown_timeout() -> None:
    """Slotted ALOHA with 35 ms slots (252 B at 57.6 kbit/s): a jitter of milliseconds put
    every UAV's first frame in the same slot, two UAVs heard nobody within the 1 s round
    timeout armed before any airtime was measured, decided alone, and the run ended in
    disagreement with three views."""
    result = run(
        RunConfig(
            scenario="random:5x12:702348",
            topology="knn:3",
            bitrate_bps=57600.0,
            mtu_bytes=252,
            seed=1602239475,
            until_s=120.0,
            mac="slotted-aloha",
            **STILL,
        )
    )
    assert result.verdict.converged
    assert not [e for e in result.sim.log if e.kind == "timeout" and e.t_s < 2.0]


def test_without_a_mac_both_transports_are_the_same_run() -> None:
    def counters(transport: str) -> tuple[object, ...]:
        r = run(RunConfig(transport=transport, loss=0.1, bitrate_bps=1e6, **STILL))
        return (r.sim.counters, r.sim.decision_time_s, r.sim.simpy_events, r.assignment)

    assert counters("paced") == counters("flood")


def test_paced_runs_repeat_with_their_seed_and_change_with_it() -> None:
    def frames(seed: int) -> tuple[object, ...]:
        r = run(RunConfig(mac="aloha", bitrate_bps=1e6, seed=seed, **STILL))
        return (r.sim.counters, r.sim.decision_time_s)

    assert frames(3) == frames(3)
    assert frames(3) != frames(4)


def test_a_round_timer_with_less_left_than_a_float_can_add_expires() -> None:
    """At 16.36 s this run's round timer had ``timeout - idle`` left so small that ``now +
    rest == now``: re-armed for it, it fired again at the same instant, 32 million times."""
    result = run(
        RunConfig(
            scenario="scarce:37x4:435313",
            topology="er:0.3",
            latency="uniform:0.001:0.02",
            bitrate_bps=57600.0,
            mtu_bytes=252,
            seed=876960787,
            until_s=120.0,
            kills=((20, 0.947), (23, 0.563), (28, 0.433)),
            mac="aloha",
            relay="backbone",
            fly=False,
        )
    )
    assert result.sim.end_s > 16.37
    assert result.sim.simpy_events < 100_000
