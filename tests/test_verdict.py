""" "Converged" is a claim about the decision: the verdict, and the cases that once lied."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from analysis.objective import violations
from netsim.radio.channel import ChannelConfig
from netsim.runner import RunConfig, run
from netsim.swarm.simulation import simulate
from netsim.swarm.verdict import EndReason, judge
from protocol.base import Action, Message, SetTimer
from protocol.problem import AllocationProblem

# T0 needs 2 UAVs, T1 needs 1; every pair feasible.
PROBLEM = AllocationProblem.from_gains([[9, 5], [8, 4], [7, 6]], [200, 100], [2, 1])


class Fixed:
    """An agent that holds a given decision and view from the start."""

    def __init__(self, uav, decision, view, finished=True):
        self.uav, self.decision, self.view, self.finished = uav, decision, view, finished

    def start(self, now_s: float) -> list[Action]:
        return [] if self.finished else [SetTimer("never", 1e9)]

    def on_message(self, message: Message, now_s: float) -> list[Action]:
        return []

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        return []


def verdict(views, decisions=None, kills=None, finished=True, until_s=5.0):
    decisions = decisions or [view[k] for k, view in enumerate(views)]
    agents = [
        Fixed(k, d, v, finished) for k, (d, v) in enumerate(zip(decisions, views, strict=True))
    ]
    sim = simulate(
        agents, nx.complete_graph(3), ChannelConfig(), np.random.default_rng(0), until_s, kills
    )
    return judge(PROBLEM, agents, sim)


GOOD = (0, 0, 1)


def test_an_agreed_valid_decision_converged():
    result = verdict([GOOD] * 3)
    assert result.end_reason is EndReason.CONVERGED and result.problems == ()


def test_different_views_are_a_disagreement():
    result = verdict([GOOD, GOOD, (0, 0, None)])
    assert result.end_reason is EndReason.DISAGREEMENT
    assert "2 different views" in result.problems[0]


def test_a_uav_committed_elsewhere_than_the_common_view_is_a_disagreement():
    result = verdict([GOOD] * 3, decisions=[0, 0, None])
    assert result.end_reason is EndReason.DISAGREEMENT
    assert "UAV 3" in result.problems[0]


def test_an_agreed_over_filled_target_is_an_invalid_decision():
    result = verdict([(0, 0, 0)] * 3)
    assert result.end_reason is EndReason.INVALID_DECISION
    assert any("over-filled" in p for p in result.problems)


def test_a_decision_that_needs_a_uav_killed_before_it_committed_is_invalid():
    # UAV 1 dies at t = 0, before it could commit; the others still count it in T0.
    result = verdict([GOOD] * 3, decisions=[None, 0, 1], kills={0: 0.0})
    assert result.end_reason is EndReason.INVALID_DECISION
    assert "UAV 1 is in the decision for target 1 but was killed" in result.problems[0]


def test_time_bound_and_no_uav_alive_have_their_own_reasons():
    assert verdict([GOOD] * 3, finished=False, until_s=1.0).end_reason is EndReason.TIME_BOUND
    gone = verdict([GOOD] * 3, kills={0: 0.0, 1: 0.0, 2: 0.0})
    assert gone.end_reason is EndReason.NO_UAV_ALIVE


# --- the reproducers of the soak that found wrong "converged" results ------------------------


def test_a_spokesperson_killed_after_inviting_never_leaves_its_team_short():
    """Once: `--kill 8@0.039` converged with "target 1 attacked but under-filled"."""
    for t_s in (0.02, 0.039, 0.06, 0.1):
        result = run(RunConfig(scenario="paper", kills=((8, t_s),), fly=False))
        assert result.converged, (t_s, result.verdict.problems)
        assert violations(result.problem, result.assignment, priority=False) == []
        uav8 = result.problem.uav_ids.index(8)
        assert result.assignment[uav8] is None  # killed before its commit


def test_a_promise_released_after_its_maker_died_is_not_reported_as_the_decision():
    """Soak of 2000 runs, once: converged, yet "target 1 attacked but under-filled: 1 of 2".

    UAV 7 confirmed (promised) T1 at 0.135 s with partner 3, who had died at 0.096 s; the
    swarm released the team, but UAV 7 died at 0.592 s before it learned so. The swarm's
    decision is valid; the report used to show UAV 7's stale promise, and Eq. 7 counted
    the dead UAVs as free."""
    result = run(
        RunConfig(
            scenario="random:7x5:453895",
            latency="lognormal:0.01:0.5",
            bitrate_bps=250000.0,
            seed=1485931824,
            until_s=120.0,
            kills=((2, 0.472), (3, 0.096), (7, 0.592)),
            fly=False,
        )
    )
    assert result.converged
    uav7 = result.problem.uav_ids.index(7)
    assert result.sim.decisions[uav7] is not None  # it did promise ...
    assert result.assignment[uav7] is None  # ... but the swarm's decision does not count it
    assert result.evaluation.violations == ()
    assert result.to_json()["violations"] == []


def test_a_lineage_naming_many_absentees_never_overflows_the_mtu():
    """Soak, once: "a 287-byte Frame exceeds the 252-byte MTU" (86 % loss, 44 UAVs: the
    section saying how a branch arose names every absentee, and was not budgeted)."""
    result = run(
        RunConfig(
            scenario="random:44x11:35254",
            topology="grid",
            protocol="dcsdm-vector",
            latency="uniform:0.001:0.02",
            loss=0.864,
            bitrate_bps=57600.0,
            mtu_bytes=252,
            seed=1986617720,
            until_s=120.0,
            fly=False,
        )
    )
    assert result.sim.counters.max_frame_bytes <= 252
    assert result.end_reason in {str(r) for r in EndReason}


def test_cbaa_on_a_lossy_ring_never_claims_an_invalid_decision():
    """Once: converged with T7 over-filled 3 of 2 (CBAA judged its bid tables, not its
    frozen decisions)."""
    result = run(
        RunConfig(
            scenario="random:34x7:873703",
            topology="ring",
            protocol="cbaa",
            loss=0.467,
            seed=1249163629,
            fly=False,
        )
    )
    if result.converged:
        assert violations(result.problem, result.assignment, priority=False) == []
    assert result.end_reason in {str(r) for r in EndReason}


@pytest.mark.parametrize("bitrate", [1e6, 250e3, 57.6e3])
def test_dcsdm_reaches_the_reference_decision_on_slow_radios(bitrate):
    """Once: at 250 kbit/s DCSDM queued 38,979 frames and did not converge."""
    result = run(RunConfig(scenario="paper", bitrate_bps=bitrate, fly=False))
    assert result.converged and result.assignment == result.reference
    assert (
        result.sim.counters.transmissions < 2 * run(RunConfig(fly=False)).sim.counters.transmissions
    )


def test_transmissions_hardly_grow_with_latency():
    """Once: 28x more frames at 0.5 s per hop, resends ran on a fixed interval."""
    fast, slow = (
        run(
            RunConfig(
                scenario="paper",
                latency=f"const:{s}",
                fly=False,
                static_topology=True,
                stale_information=True,
            )
        )
        for s in (0.005, 0.5)
    )
    assert fast.converged and slow.converged and slow.assignment == fast.assignment
    assert slow.sim.counters.transmissions <= 2 * fast.sim.counters.transmissions


def test_frames_respect_the_mtu():
    for mtu in (64, 252, 1500):
        result = run(RunConfig(scenario="random:30x10:1", mtu_bytes=mtu, loss=0.1, fly=False))
        assert 0 < result.sim.counters.max_frame_bytes <= mtu
        assert result.converged and result.assignment == result.reference
    doc = result.to_json()
    assert doc["messages"]["max_frame_bytes"] == result.sim.counters.max_frame_bytes
