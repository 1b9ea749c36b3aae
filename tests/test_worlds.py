"""The discriminating world families: `scarce` (Eq. 7 binds), `constrained` (A_ij binds)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_scenarios import assert_random_layout

from netsim.cli import main
from netsim.flight.engagement import compute_engagement
from netsim.flight.plan import REASONS
from scenarios.builtin import (
    CONSTRAINED_DEMAND,
    SCARCE_DEMAND,
    SHARE_RANGE,
    constrained_scenario,
    drawn_demands,
    get_scenario,
    list_builtin,
    random_scenario,
    scarce_scenario,
)
from scenarios.loader import dump_scenario, parse_scenario, scenario_warnings

STUDY_SIZES = ((20, 10), (30, 10), (50, 15))
SEEDS = range(12)


def per_uav_share(scenario):
    return np.array([t.value / t.required for t in scenario.targets])


@pytest.mark.parametrize(("n_uavs", "n_targets"), [(1, 1), (3, 8), (6, 3), *STUDY_SIZES])
def test_scarce_worlds_always_ask_for_more_uavs_than_there_are(n_uavs, n_targets):
    for seed in SEEDS:
        s = scarce_scenario(n_uavs, n_targets, seed)
        total = sum(t.required for t in s.targets)
        assert total == max(n_targets, math.ceil(SCARCE_DEMAND * n_uavs))
        assert total > n_uavs and s.scarce
        assert min(t.required for t in s.targets) >= 1


@pytest.mark.parametrize("family", [scarce_scenario, constrained_scenario])
def test_drawn_targets_pay_unequal_value_per_uav(family):
    for n_uavs, n_targets in STUDY_SIZES:
        for seed in SEEDS:
            s = family(n_uavs, n_targets, seed)
            share = per_uav_share(s)
            # Rounding V_j to a whole number moves V_j / N_j by at most 0.5 / N_j.
            assert share.min() >= SHARE_RANGE[0] - 0.5 and share.max() <= SHARE_RANGE[1] + 0.5
            # Not one value per UAV for all (Table 1), but spread over the range.
            assert share.max() - share.min() > 0.2 * (SHARE_RANGE[1] - SHARE_RANGE[0])
            assert {t.kind for t in s.targets} == {"drawn"}
            assert all(float(t.value).is_integer() for t in s.targets)
    # Table 1's types, by contrast, pay 100 per UAV everywhere.
    assert set(per_uav_share(random_scenario(20, 10, 0))) == {100.0}


def test_drawn_demands_split_the_total_over_the_targets():
    rng = np.random.default_rng(5)
    required, value = drawn_demands(rng, 20, 10, 1.5)
    assert required.sum() == 30 and required.min() >= 1 and value.shape == (10,)
    again = drawn_demands(np.random.default_rng(5), 20, 10, 1.5)
    assert np.array_equal(again[0], required) and np.array_equal(again[1], value)


def test_scarce_keeps_the_random_layout():
    for n_uavs, n_targets in STUDY_SIZES:
        s = scarce_scenario(n_uavs, n_targets, 4)
        assert_random_layout(s)
        assert s.topology == random_scenario(n_uavs, n_targets, 4).topology


def infeasible_shares(n_uavs, n_targets, seeds=SEEDS, **kwargs):
    engagements = [
        compute_engagement(constrained_scenario(n_uavs, n_targets, seed, **kwargs))
        for seed in seeds
    ]
    return np.array([1.0 - e.feasible.mean() for e in engagements]), engagements


@pytest.mark.parametrize(("n_uavs", "n_targets"), STUDY_SIZES)
def test_constrained_worlds_rule_out_a_sizeable_share_of_pairs(n_uavs, n_targets):
    # Every seed `netsim compare` uses by default.
    shares, engagements = infeasible_shares(n_uavs, n_targets, range(50))
    # The stated band (module docstring): mean 20-40 %, every seed 10-65 %.
    assert 0.20 <= shares.mean() <= 0.40
    assert shares.min() >= 0.10 and shares.max() <= 0.65
    # It is the attack constraints that bind (the dive of Eq. 17, the turning circle).
    codes = np.concatenate([e.plans.reason_code.ravel() for e in engagements])
    dive = REASONS.index("dive steeper than max_dive_rad after the pitch-over (Eq. 17)")
    assert np.mean(codes[codes > 0] == dive) > 0.8
    for e in engagements:
        assert e.required.sum() == max(n_targets, math.ceil(CONSTRAINED_DEMAND * n_uavs))
    # The random trials of the same size, by contrast, leave almost every pair feasible.
    feasible = [compute_engagement(random_scenario(n_uavs, n_targets, k)).feasible for k in SEEDS]
    assert 1 - np.mean(feasible) < 0.1


def test_random_trials_keep_the_draws_every_earlier_study_used():
    # Section 5.2's worlds must not change when families are added beside them: these
    # values were drawn before `scarce` and `constrained` existed.
    s = random_scenario(20, 10, 3)
    assert s.uavs[0].position_m == (92.3, -20.3, 50.0)
    assert s.targets[0].position_m[:2] == (90.9, 30.3) and s.targets[0].kind == "B"


def test_constrained_targets_lie_ahead_among_and_behind_the_swarm():
    s = constrained_scenario(50, 15, 0)
    t_y = np.array([t.position_m[1] for t in s.targets])
    u_y = np.array([u.position_m[1] for u in s.uavs])
    assert (t_y < u_y.min()).any() and (t_y > u_y.max()).any()
    assert abs(np.median(t_y) - np.median(u_y)) < 60.0


def test_a_low_altitude_would_not_make_a_constrained_world():
    # What the module docstring claims: at 5 m the Eq. 13 leg is what binds, but it
    # rules out only a few per cent of the pairs.
    shares, engagements = infeasible_shares(20, 10, range(8), altitude_m=5.0)
    assert shares.mean() < 0.10
    codes = np.concatenate([e.plans.reason_code.ravel() for e in engagements])
    eq13 = REASONS.index("straight leg shorter than the acceleration distance (Eq. 13)")
    assert np.mean(codes[codes > 0] == eq13) > 0.5


@pytest.mark.parametrize("family", ["scarce", "constrained"])
def test_family_names_are_reproducible_seeded_and_round_trip(family, tmp_path):
    s = get_scenario(f"{family}:30x10:7")
    assert s.name == f"{family}:30x10:7" and s == get_scenario(f"{family}:30x10:7")
    assert get_scenario(f"{family}:30x10").name == f"{family}:30x10:0"
    assert s.targets != get_scenario(f"{family}:30x10:8").targets
    assert parse_scenario(dump_scenario(s)) == s
    assert scenario_warnings(s) == []


def test_registry_and_listing_show_the_families(capsys):
    entries = {e.name: e for e in list_builtin()}
    assert entries["scarce"].usage == "scarce:NUxNT[:SEED]"
    assert entries["constrained"].usage == "constrained:NUxNT[:SEED]"
    assert main(["scenarios"]) == 0
    rows = {line.split()[0]: line.split() for line in capsys.readouterr().out.splitlines()}
    for family in ("scarce", "constrained"):
        for n_uavs, n_targets in STUDY_SIZES:
            s = get_scenario(f"{family}:{n_uavs}x{n_targets}")
            total = str(sum(t.required for t in s.targets))
            assert rows[f"{family}:{n_uavs}x{n_targets}"][1:5] == [
                str(n_uavs),
                str(n_targets),
                total,
                s.topology,
            ]
