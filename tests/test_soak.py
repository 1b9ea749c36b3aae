"""A seeded slice of the soak (``bench/soak.py``): no hang, crash or wrong "converged".

Every run is bounded by simulated time (its ``until_s``, 120 s) and by nothing that
depends on the machine: on a loaded machine the slice takes longer, never fails.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from soak import draw_configs, reproducer, soak_one

from netsim.runner import RunConfig


@pytest.mark.parametrize("config", draw_configs(40, seed=2026), ids=reproducer)
def test_a_random_run_ends_honestly(config):
    outcome = soak_one(config)
    assert outcome.failure == "", f"{outcome.failure}: {outcome.detail}\n{reproducer(config)}"
    # A run that reaches its simulated bound stops there and says so; no other run does.
    assert (outcome.end_reason == "time_bound") == (outcome.end_s == config.until_s)
    assert outcome.events > 0


def test_a_run_at_its_simulated_bound_is_an_honest_ending():
    # The paper's decision takes 0.36 s of simulated time: cut at 0.05 s, it is still going.
    outcome = soak_one(RunConfig(scenario="paper", until_s=0.05, fly=False))
    assert (outcome.failure, outcome.end_reason, outcome.end_s) == ("", "time_bound", 0.05)


def test_the_slice_covers_every_protocol_and_kills_and_loss():
    configs = draw_configs(40, seed=2026)
    assert {c.protocol for c in configs} == {"dcsdm", "dcsdm-vector", "cbaa"}
    assert any(c.kills for c in configs) and any(c.loss == 1.0 for c in configs)
    assert any(c.bitrate_bps for c in configs) and any(c.burst for c in configs)
    assert {c.scenario.split(":")[0] for c in configs} == {"random", "scarce", "constrained"}
    assert any(c.fly for c in configs) and any(c.static_topology for c in configs)
    assert any(c.stale_information for c in configs) and any(c.cuts for c in configs)
    assert any(c.mac != "none" for c in configs)
    assert {c.relay for c in configs if c.protocol != "cbaa"} == {"all", "backbone"}
    assert any(c.reception != "disk" and c.fading != "none" for c in configs)
