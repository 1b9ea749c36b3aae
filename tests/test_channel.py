"""Channel models: spec parsing, validation, latency statistics, Bernoulli and burst loss."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netsim.errors import UserError
from netsim.radio.channel import (
    ChannelConfig,
    ChannelError,
    ConstantLatency,
    ExponentialLatency,
    GilbertElliott,
    LognormalLatency,
    UniformLatency,
    parse_burst,
    parse_latency,
)


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("const:0.005", ConstantLatency(0.005)),
        ("uniform:0.001:0.01", UniformLatency(0.001, 0.01)),
        ("exp:0.02", ExponentialLatency(0.02)),
        ("lognormal:0.01:0.5", LognormalLatency(0.01, 0.5)),
    ],
)
def test_latency_specs_parse_and_round_trip(spec: str, expected: object) -> None:
    model = parse_latency(spec)
    assert model == expected
    assert parse_latency(model.spec) == model


@pytest.mark.parametrize(
    ("spec", "needle"),
    [
        ("nosuch:1", "latency must be one of"),
        ("const", "needs 1 number"),
        ("uniform:0.1", "needs 2 number"),
        ("const:abc", "non-number"),
        ("const:-1", "const latency S"),
        ("const:nan", "const latency S"),
        ("uniform:0.2:0.1", "LO <= HI"),
        ("exp:0", "exp latency MEAN"),
        ("lognormal:0.01:-1", "SIGMA"),
        ("lognormal:0:1", "MEDIAN"),
    ],
)
def test_bad_latency_specs_say_what_is_wrong(spec: str, needle: str) -> None:
    with pytest.raises(ChannelError, match=needle) as info:
        parse_latency(spec)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, UserError)


def test_loss_message_is_the_documented_one_liner() -> None:
    with pytest.raises(ChannelError) as info:
        ChannelConfig(loss=1.5)
    assert str(info.value) == "loss must be a probability in [0, 1], got 1.5"


@pytest.mark.parametrize(
    ("options", "field"),
    [
        ({"loss": -0.1}, "loss"),
        ({"loss": math.nan}, "loss"),
        ({"processing_s": -1.0}, "processing_s"),
        ({"bitrate_bps": 0.0}, "bitrate_bps"),
        ({"ttl": 0}, "ttl"),
        ({"ttl": 2.5}, "ttl"),
        ({"routing": "ospf"}, "routing"),
        ({"latency": "const:0.1"}, "latency"),
        ({"latency_per_link": "yes"}, "latency_per_link"),
        ({"sifs_s": 60e-6, "routing": "shortest"}, "sifs_s must be shorter than difs_s"),
        ({"ttl": 5001}, "ttl must be an integer in \\[1, 5000\\]"),
        ({"mtu_bytes": 65536}, "mtu_bytes must be an integer in \\[64, 65535\\]"),
        ({"retry_limit": 256}, "retry_limit must be an integer in \\[0, 255\\]"),
        ({"cw_max_slots": 2**21}, "cw_max_slots must be an integer in \\[32, 1048576\\]"),
        ({"ack_bytes": 1501}, "ack_bytes must be an integer in \\[1, 1500\\]"),
        ({"retry_limit": -1}, "retry_limit"),
        ({"cw_max_slots": 16}, "cw_max_slots must be an integer in \\[32, "),
        ({"ack_bytes": 0}, "ack_bytes"),
        ({"cw_counting": "edca"}, "cw_counting must be one of dcf, bianchi"),
        ({"capture": "last"}, "capture must be one of first, none"),
        ({"capture": "none", "reception": "logdistance"}, "--capture is the disk model's rule"),
    ],
)
def test_config_validation_names_the_field(options: dict, field: str) -> None:
    with pytest.raises(ChannelError, match=field):
        ChannelConfig(**options)


def test_burst_spec_parses_and_rejects_bad_input() -> None:
    burst = parse_burst("ge:0.05:0.25:0.9")
    assert burst == GilbertElliott(0.05, 0.25, 0.9)
    assert parse_burst(burst.spec) == burst
    assert burst.bad_fraction == pytest.approx(0.05 / 0.30)
    assert burst.mean_loss(0.1) == pytest.approx((0.25 / 0.30) * 0.1 + (0.05 / 0.30) * 0.9)
    for bad, needle in [
        ("gx:0.1:0.1:1", "ge:P_GB"),
        ("ge:0.1:0.1", "3 number"),
        ("ge:2:0.1:1", "P_GB"),
    ]:
        with pytest.raises(ChannelError, match=needle):
            parse_burst(bad)


@pytest.mark.parametrize(
    "model",
    [
        ConstantLatency(0.005),
        UniformLatency(0.002, 0.012),
        ExponentialLatency(0.01),
        LognormalLatency(0.004, 0.8),
    ],
    ids=lambda m: m.spec,
)
def test_latency_models_have_the_documented_mean(model) -> None:
    samples = model.sample_s(np.random.default_rng(3), 200_000)
    assert samples.min() >= 0.0
    stderr = samples.std() / math.sqrt(samples.size)
    assert abs(samples.mean() - model.mean_s) <= 5 * stderr + 1e-12


def test_lognormal_parameters_are_median_and_log_sigma() -> None:
    model = LognormalLatency(0.004, 0.8)
    samples = model.sample_s(np.random.default_rng(4), 200_000)
    assert np.median(samples) == pytest.approx(0.004, rel=0.01)
    assert np.log(samples).std() == pytest.approx(0.8, rel=0.01)
    assert model.mean_s == pytest.approx(0.004 * math.exp(0.32))


def _loss_sequence(channel: ChannelConfig, draws: int, seed: int, link=(0, 1)) -> np.ndarray:
    process = channel.loss_process(2, np.random.default_rng(seed))
    sender, receiver = link
    return np.array([bool(process.split(sender, [receiver])[1]) for _ in range(draws)])


def _mean_run_length(lost: np.ndarray) -> float:
    """Average length of maximal runs of consecutive losses."""
    edges = np.diff(np.concatenate(([0], lost.astype(int), [0])))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return float((ends - starts).mean())


def test_bernoulli_loss_rate() -> None:
    lost = _loss_sequence(ChannelConfig(loss=0.3), 50_000, seed=5)
    assert abs(lost.mean() - 0.3) < 5 * math.sqrt(0.3 * 0.7 / lost.size)
    # Independent losses: runs are geometric with mean 1 / (1 - p).
    assert _mean_run_length(lost) == pytest.approx(1 / 0.7, rel=0.05)


def test_gilbert_elliott_makes_longer_loss_runs_at_the_same_average_loss() -> None:
    burst = GilbertElliott(p_good_to_bad=0.05, p_bad_to_good=0.2, loss_bad=1.0)
    average = burst.mean_loss(0.0)
    assert average == pytest.approx(0.2)
    bursty = _loss_sequence(ChannelConfig(loss=0.0, burst=burst), 100_000, seed=6)
    independent = _loss_sequence(ChannelConfig(loss=average), 100_000, seed=6)
    assert bursty.mean() == pytest.approx(average, abs=0.02)
    assert independent.mean() == pytest.approx(average, abs=0.01)
    # A Bad spell lasts 1 / P_BG = 5 attempts on average, against 1.25 for Bernoulli.
    assert _mean_run_length(bursty) == pytest.approx(5.0, rel=0.1)
    assert _mean_run_length(independent) == pytest.approx(1.25, rel=0.05)


def test_gilbert_elliott_keeps_one_chain_per_directed_link() -> None:
    # Sticky chains: a shared state would make both directions agree almost always.
    burst = GilbertElliott(p_good_to_bad=0.01, p_bad_to_good=0.01, loss_bad=1.0)
    process = ChannelConfig(burst=burst).loss_process(2, np.random.default_rng(7))
    forward, backward = [], []
    for _ in range(20_000):
        forward.append(bool(process.split(0, [1])[1]))
        backward.append(bool(process.split(1, [0])[1]))
    agreement = np.mean(np.array(forward) == np.array(backward))
    assert 0.3 < np.mean(forward) < 0.7 and 0.3 < np.mean(backward) < 0.7
    assert agreement < 0.8


def test_loss_is_reproducible_and_seed_dependent() -> None:
    channel = ChannelConfig(loss=0.5, burst=GilbertElliott(0.1, 0.3, 0.8))
    a = _loss_sequence(channel, 2000, seed=11)
    assert np.array_equal(a, _loss_sequence(channel, 2000, seed=11))
    assert not np.array_equal(a, _loss_sequence(channel, 2000, seed=12))


def test_split_keeps_receiver_order_and_partitions() -> None:
    process = ChannelConfig(loss=0.5).loss_process(10, np.random.default_rng(8))
    receivers = [1, 3, 4, 7, 9]
    received, lost = process.split(0, receivers)
    assert sorted(received + lost) == receivers
    assert received == sorted(received) and lost == sorted(lost)
    assert ChannelConfig(loss=1.0).loss_process(10, np.random.default_rng(0)).split(
        0, receivers
    ) == (
        [],
        receivers,
    )


def test_sifs_must_undercut_difs_only_where_unicasts_are_acknowledged() -> None:
    """Broadcasts never wait SIFS: a DIFS under it is refused with routing="shortest" only."""
    assert ChannelConfig(mac="csma", bitrate_bps=1e6, difs_s=5e-6).difs_s == 5e-6
    with pytest.raises(ChannelError, match="sifs_s must be shorter than difs_s"):
        ChannelConfig(mac="csma", bitrate_bps=1e6, difs_s=5e-6, routing="shortest")
