"""The mission (``netsim.swarm.mission``): UAV lives, restrike waves, the flight as one, the
outcome."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from netsim.flight.outcome import DROPPED, OUT_OF_REACH, STRIKER_KILLED, StrikeRules, strike_outcome
from netsim.runner import RunConfig, run
from netsim.swarm.mission import SAMPLE_S

# paper on a complete graph: UAV 2 (a T1 striker) is shot down in flight at 5 s.
KILLED = RunConfig(topology="complete", kills=((2, 5.0),))


@pytest.fixture(scope="module")
def restruck():
    return run(KILLED)


@pytest.fixture(scope="module")
def unanswered():
    return run(dataclasses.replace(KILLED, restrike=False))


def _target(result, target_id):
    return result.scenario.targets[[t.id for t in result.scenario.targets].index(target_id)]


def test_a_restrike_wave_recovers_the_target_of_a_lost_striker(restruck, unanswered):
    doc = restruck.to_json()["outcome"]
    (wave,) = doc["waves"]
    assert wave["cause"].startswith("UAV 2 (T1) killed at 5.00 s")
    assert wave["start_s"] == pytest.approx(5.5)  # detection 0.5 s later, on the 50 ms grid
    assert wave["end_reason"] == "converged" and wave["targets"] == [1]
    assert doc["targets"]["1"]["struck"] and doc["targets_lost"] == 0
    # The wave's strikers flew from where they were at 5.5 s, and arrived after it.
    (team,) = wave["assignment"].values()
    for uav_id in team:
        assert doc["targets"]["1"]["strike_time_s"] > wave["start_s"]
        assert uav_id in doc["targets"]["1"]["arrived"]
    # Without restrikes the target is lost, for the reason it was.
    lost = unanswered.to_json()["outcome"]
    assert lost["waves"] == [] and lost["targets"]["1"]["reason"] == STRIKER_KILLED
    assert lost["targets_lost"] == 1
    value = _target(restruck, 1).value
    assert restruck.outcome.realised_G > unanswered.outcome.realised_G + 0.5 * value


def test_the_mission_flight_is_one_continuous_eq8_flight(restruck):
    """Samples never jump (no UAV teleports between waves), and paths add up."""
    flight = restruck.flight
    limits = restruck.scenario.limits
    xyz = np.stack((flight.x_m, flight.y_m, flight.z_m))
    step = np.linalg.norm(np.diff(xyz, axis=2), axis=0)
    flying = np.isfinite(step)
    assert np.all(step[flying] <= limits.v_max_mps * SAMPLE_S + 1e-6)
    # Nor do headings or speeds: across wave boundaries too, within Eq. 8's limits.
    turn = np.abs(np.angle(np.exp(1j * np.diff(flight.yaw_rad, axis=1))))
    assert np.all(turn[np.isfinite(turn)] <= limits.max_turn_rate_radps * SAMPLE_S + 1e-6)
    accel = np.diff(flight.speed_mps, axis=1) / SAMPLE_S
    ok = np.isfinite(accel)
    assert np.all(accel[ok] <= limits.accel_max_mps2 + 1e-6)
    assert np.all(accel[ok] >= limits.accel_min_mps2 - 1e-6)
    # A UAV's flown path is at least the chords of its samples (and barely more).
    chords = np.nansum(step, axis=1)
    assert np.all(flight.path_m >= chords - 1e-6)
    reserves = [k for k, o in enumerate(flight.outcome) if o == "reserve"]
    for k in reserves:
        v0 = restruck.scenario.uavs[k].speed_mps
        assert flight.path_m[k] == pytest.approx(v0 * flight.end_time_s[k], rel=1e-9)


def test_a_wave_takes_its_uavs_in_the_states_they_were_in(restruck):
    (wave,) = restruck.waves
    flight = restruck.flight
    i = round(wave.start_s / SAMPLE_S)
    for k in wave.uavs:
        assert flight.pitch_rad[k, i] == pytest.approx(0.0, abs=1e-9)  # level: could re-plan
    # A UAV killed before the wave is not in it; the strikers of intact teams are not either.
    assert 1 not in wave.uavs
    intact = {k for k, j in enumerate(restruck.assignment) if j is not None and j != 0}
    assert not intact & set(wave.uavs)


def test_every_uav_ends_its_life_and_the_mission_is_repeatable(restruck):
    assert set(restruck.flight.outcome) <= {"arrived", "killed", "reserve", "time limit"}
    assert restruck.flight.outcome[1] == "killed"
    # Each UAV's SimPy process ended as its flight did; reserves wait to the end.
    expected = tuple(None if o == "reserve" else o for o in restruck.flight.outcome)
    assert restruck.lives == expected
    again = run(KILLED)
    assert json.dumps(again.to_json(), sort_keys=True) == json.dumps(
        restruck.to_json(), sort_keys=True
    )


def test_waves_are_at_most_the_kills_in_flight():
    many = run(RunConfig(topology="complete", kills=((2, 5.0), (3, 5.2), (12, 6.0))))
    assert len(many.waves) <= 3
    assert [w.start_s for w in many.waves] == sorted(w.start_s for w in many.waves)


def test_the_outcome_scores_what_was_flown(restruck):
    """Struck targets against the flight's own arrivals, and realised G from the paths."""
    flight, outcome, scenario = restruck.flight, restruck.outcome, restruck.scenario
    value = 0.0
    for target in outcome.targets:
        if not target.struck:
            continue
        t = scenario.targets[target.target]
        arrivals = [k for k in target.arrived if flight.outcome[k] == "arrived"]
        good = [
            k
            for k in arrivals
            if flight.impact_speed_mps[k]
            >= scenario.detonation_multiple * scenario.uavs[k].speed_mps
            and flight.miss_m[k] <= StrikeRules().miss_m
        ]
        assert len(good) >= t.required
        assert target.strike_time_s == pytest.approx(max(flight.arrival_time_s[good]))
        value += t.value
    strikers = sorted({k for target in outcome.targets for k in target.strikers})
    path = float(np.sum(flight.path_m[strikers]))
    assert outcome.realised_G == pytest.approx(value - scenario.cost_per_m * path)
    assert outcome.mission_time_s == pytest.approx(
        max(t.strike_time_s for t in outcome.targets if t.struck)
    )
    split = outcome.path_deciding_m + outcome.path_loitering_m + outcome.path_striking_m
    assert split == pytest.approx(path)


def test_a_target_no_one_can_reach_any_more_is_out_of_reach(unanswered):
    """``not chosen``, ``dropped``, ``out of reach``: the same unchosen target, in the
    reference decision or not, reachable or not."""
    engagement = unanswered.engagement
    speeds = np.array([u.speed_mps for u in unanswered.scenario.uavs])
    attacks = [
        (j, team.members, team.members) for j, team in unanswered.flight.targets.items() if j != 1
    ]
    b = unanswered.scenario.detonation_multiple
    reachable = np.full(unanswered.scenario.n_targets, 20)

    flight = unanswered.flight
    zero = np.zeros(len(speeds))
    paths = (flight.path_m, zero, zero)

    def score(planned):
        return strike_outcome(engagement, flight, attacks, reachable, planned, paths, speeds, b)

    chosen_not = score(frozenset())
    assert chosen_not.targets[1].reason == "not chosen" and not chosen_not.targets[1].lost
    dropped = score(frozenset({1}))  # the reference takes it: the talk lost it
    assert dropped.targets[1].reason == DROPPED and dropped.targets[1].lost
    reachable[1] = 0
    gone = score(frozenset({1}))
    assert gone.targets[1].reason == OUT_OF_REACH and gone.targets[1].lost


def test_the_summary_tells_the_mission(capsys):
    from netsim.cli import main

    argv = ["run", "--topology", "complete", "--kill", "2@5", "--no-record"]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "outcome: 5 of 5 targets struck" in text
    assert "restrike at 5.50 s (UAV 2 (T1) killed at 5.00 s): 12 UAVs over 1 targets" in text
    assert main([*argv, "--no-restrike"]) == 0
    assert "lost: T1 (striker killed)" in capsys.readouterr().out


def test_found_in_review_a_kill_on_the_grid_a_released_promise_and_two_losses_at_once():
    # A kill time that rounds a wave's start a few ulp below now (once a negative delay).
    grid = run(RunConfig(scenario="swarmA", protocol="cbaa", kills=((2, 3.1),)))
    assert [w.start_s for w in grid.waves] == pytest.approx([3.6])
    # UAV 16 died 1 ns after committing; the swarm re-formed T2 without it: no wave, and the
    # mission flies the swarm's decision, not the dead UAV's stale promise.
    config = RunConfig(
        scenario="random:20x5:7", topology="disk:150", seed=2, kills=((16, 0.035000001),)
    )
    released = run(config)
    assert released.waves == ()
    quiet = run(dataclasses.replace(config, restrike=False))
    assert released.outcome.realised_G == pytest.approx(quiet.outcome.realised_G)
    k = released.problem.uav_ids.index(16)
    assert released.flight.assignment[k] is None
    # Two strikers lost at once: one wave offers both targets, and waves never overlap.
    both = run(RunConfig(scenario="swarmA", protocol="cbaa", kills=((2, 3.0), (3, 3.0))))
    (wave,) = both.waves
    assert len(wave.targets) >= 2
