"""The swarm moves while it talks (``netsim.swarm.mobility``): links, link faults, fresh gains."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from netsim.flight.engagement import compute_engagement
from netsim.radio.topology import range_edges
from netsim.runner import RunConfig, run
from netsim.swarm.mobility import LINK_STEP_S, SwarmMotion
from scenarios.builtin import get_scenario


def _edges_after(result, t_s: float) -> set[tuple[int, int]]:
    """The links at ``t_s`` rebuilt from the graph of t = 0 and the logged changes."""
    edges = {(min(a, b), max(a, b)) for a, b in result.graph.edges}
    for change in result.sim.link_changes:
        if change.t_s <= t_s:
            (edges.add if change.up else edges.discard)((change.a, change.b))
    return edges


@pytest.fixture(scope="module")
def slow_paper():
    """paper at 0.5 s per hop: the swarm flies for tens of seconds while it decides."""
    return run(RunConfig(latency="const:0.5", log_transmissions=True))


def test_range_links_follow_the_uavs_on_a_10_ms_grid(slow_paper):
    changes = slow_paper.sim.link_changes
    assert changes, "committed teams fly off: links must break"
    assert all(c.a < c.b for c in changes)
    for change in changes:
        ticks = change.t_s / LINK_STEP_S
        assert abs(ticks - round(ticks)) < 1e-6
    motion = slow_paper.motion
    spec = slow_paper.scenario.topology
    # At every instant with a change, the logged links are the spec's at the positions then.
    for t_s in sorted({c.t_s for c in changes}):
        assert _edges_after(slow_paper, t_s) == set(range_edges(spec, motion.positions_m(t_s)))
    doc = slow_paper.to_json()["network"]
    assert doc["link_changes"] == len(changes) == doc["links_up"] + doc["links_down"]


def test_frames_reach_exactly_the_neighbours_of_the_moment(slow_paper):
    """A frame goes to the sender's neighbours when it goes on the air, in the moved graph."""
    records = slow_paper.sim.transmissions
    for record in records[:: max(1, len(records) // 300)]:
        s = record.sender
        edges = _edges_after(slow_paper, record.t_s)
        neighbours = {b if a == s else a for a, b in edges if s in (a, b)}
        assert set(record.receivers) | set(record.lost) == neighbours


def test_static_topology_and_fixed_topologies_never_change():
    still = run(RunConfig(latency="const:0.5", static_topology=True, fly=False))
    assert still.sim.link_changes == () and still.converged
    fixed = run(RunConfig(scenario="swarmA", latency="const:0.5", fly=False))
    assert fixed.sim.link_changes == ()


def test_a_committed_team_is_flown_in_the_graph_from_its_commits(slow_paper):
    """Positions of a team after it is complete are its flight's, not straight-line ones."""
    motion = slow_paper.motion
    assert motion.teams_flown
    t_s, _, members = motion.teams_flown[0]
    flight = slow_paper.flight
    later = t_s + 3.0
    i = round(later / (flight.t_s[1] - flight.t_s[0]))
    flown = np.stack((flight.x_m[:, i], flight.y_m[:, i], flight.z_m[:, i]), axis=1)
    got = motion.positions_m(flight.t_s[i], members)
    # The graph's positions are the mission flight's (the same integrator, the same inputs).
    assert np.allclose(got, flown[list(members)], atol=1e-6)
    straight = motion.positions_m(0.0, members) + later * np.array([0.0, 10.0, 0.0])
    assert np.min(np.linalg.norm(got - straight, axis=1)) > 1.0


def test_a_cut_link_carries_nothing_while_it_is_down():
    cut = run(
        RunConfig(
            scenario="random:8x3:1",
            topology="line",
            cuts=("4-5@0",),
            log_transmissions=True,
            fly=False,
        )
    )
    left, right = set(range(4)), set(range(4, 8))
    for record in cut.sim.transmissions:
        side = left if record.sender in left else right
        assert set(record.receivers) | set(record.lost) <= side
    assert not cut.converged  # two halves decide apart
    brief = run(RunConfig(scenario="random:8x3:1", topology="line", cuts=("4-5@0:0.2",), fly=False))
    whole = run(RunConfig(scenario="random:8x3:1", topology="line", fly=False))
    assert brief.converged and whole.converged
    assert brief.sim.decision_time_s > whole.sim.decision_time_s


def test_a_jammer_silences_the_uavs_inside_it_and_leaves_the_other_draws_alone():
    scenario = get_scenario("paper")
    x, y, _ = scenario.uavs[0].position_m
    jammed = run(RunConfig(loss=0.2, jams=(f"{x},{y},5@0",), log_transmissions=True, fly=False))
    assert jammed.sim.counters.jammed > 0
    inside = 0
    for record in jammed.sim.transmissions:
        hearers = (*record.receivers, *record.lost)
        where = jammed.motion.positions_m(record.t_s, hearers)
        near = np.hypot(where[:, 0] - x, where[:, 1] - y) <= 5.0
        for k, jam in zip(hearers, near, strict=True):
            assert not (jam and k in record.receivers)  # nobody inside hears anything
            inside += bool(jam)
    # UAV 1 starts at the centre and flies out of the circle at 10 m/s after 0.5 s
    assert 0 < jammed.sim.counters.jammed <= inside
    # A jammer far away from everybody jams nothing, and the run is the run without it.
    far = run(RunConfig(loss=0.2, jams=("5000,5000,5@0",), fly=False))
    plain = run(RunConfig(loss=0.2, fly=False))
    assert far.sim.counters == plain.sim.counters
    assert far.assignment == plain.assignment


def test_fresh_gains_are_those_of_the_moved_uav():
    scenario = get_scenario("random:20x6:2")
    engagement = compute_engagement(scenario)
    motion = SwarmMotion(scenario, engagement)
    assert np.array_equal(motion.gain_row(3, 0.0), engagement.gain[3], equal_nan=True)
    t_s = 4.0
    moved = dataclasses.replace(
        scenario,
        uavs=tuple(
            dataclasses.replace(
                u,
                position_m=(
                    u.position_m[0] + u.speed_mps * t_s * math.cos(u.yaw_rad),
                    u.position_m[1] + u.speed_mps * t_s * math.sin(u.yaw_rad),
                    u.position_m[2],
                ),
            )
            for u in scenario.uavs
        ),
    )
    later = compute_engagement(moved).gain
    for k in range(scenario.n_uavs):
        # Fresh information only takes pairs away (the decision stays in the t = 0 problem).
        expected = np.where(np.isfinite(engagement.gain[k]), later[k], np.nan)
        assert np.allclose(motion.gain_row(k, t_s), expected, equal_nan=True)
    stale = SwarmMotion(scenario, engagement, fresh_information=False)
    assert np.array_equal(stale.gain_row(3, t_s), engagement.gain[3], equal_nan=True)


@pytest.mark.parametrize("commit_s", [0.35, 0.41, 0.7, 0.3])
def test_a_team_whose_first_commit_falls_on_the_sample_grid_flies(commit_s):
    """floor(0.35 / 0.01) * 0.01 exceeds 0.35 by an ulp: the flight must start before the
    first commit, never after it (a sweep point crashed on exactly this)."""
    scenario = get_scenario("random:8x3:0")
    motion = SwarmMotion(scenario, compute_engagement(scenario))
    team = [k for k in range(scenario.n_uavs) if np.isfinite(motion.gain_row(k, 0.0)[0])]
    required = scenario.targets[0].required
    assert len(team) >= required
    for k in team[:required]:
        motion.decided(k, 0, commit_s)
    assert motion.teams_flown and motion.teams_flown[0][1] == 0
    later = motion.positions_m(commit_s + 0.5, team[:required])
    assert np.all(np.isfinite(later))


def test_cbaa_bids_with_the_scores_of_its_start_while_dcsdm_reads_fresh_ones():
    """Gains move on this slow channel (DCSDM's bids differ with fresh information), but a
    CBAA run is the same with or without it: its consensus needs scores that hold still."""
    world = {"scenario": "random:12x4:1", "latency": "const:0.3", "static_topology": True}
    runs = {
        (protocol, stale): run(RunConfig(protocol=protocol, stale_information=stale, **world))
        for protocol in ("dcsdm", "cbaa")
        for stale in (False, True)
    }

    def bids(result):
        return [e.text for e in result.sim.log if e.kind == "bid"]

    assert bids(runs["dcsdm", False]) != bids(runs["dcsdm", True])
    fresh, stale = runs["cbaa", False], runs["cbaa", True]
    assert fresh.converged and fresh.assignment == stale.assignment
    assert bids(fresh) == bids(stale)
    assert fresh.sim.counters.transmissions == stale.sim.counters.transmissions


def test_fresh_information_changes_what_is_published_but_keeps_decisions_valid():
    fresh = run(RunConfig(latency="const:0.3", static_topology=True))
    stale = run(RunConfig(latency="const:0.3", static_topology=True, stale_information=True))
    assert fresh.converged and stale.converged
    assert fresh.evaluation.violations == ()
    bids = [e.text for e in fresh.sim.log if e.kind == "bid"]
    assert bids != [e.text for e in stale.sim.log if e.kind == "bid"]
    # Flying on costs path in both; the fresher plan flies less of it.
    assert fresh.outcome.realised_G > stale.outcome.realised_G
