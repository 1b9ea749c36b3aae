"""DCSDM: the rules by hand, the reference solver, the agents on the loopback driver."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from analysis.objective import violations
from netsim.cli import main as cli_main
from protocol.dcsdm import (
    Bid,
    Confirm,
    Phase,
    Reading,
    Rules,
    Variant,
    advance,
    bid_depth,
    bid_table,
    bits,
    competitiveness,
    elect_spokespersons,
    eq20_bid,
    initial_state,
    mask_of,
    own_record,
    round_bound,
    solve_reference,
)
from protocol.dcsdm_agent import DcsdmAgent, DcsdmConfig, _BidTable, decision_bound_s
from protocol.gossip import Frame, Section, SharedRounds, bitmap_bytes, set_bytes, summary_bytes
from protocol.loopback import run_loopback
from protocol.problem import AllocationProblem
from protocol.readings import Passes

NAN = math.nan
VARIANTS = [Variant.PAPER, Variant.VECTOR]
READINGS = [
    Reading.parse(name)
    for name in (
        "default",
        "invite-eligible",
        "single-pass",
        "resign",
        "no-tiers",
        "set-aside-most-missing",
        "invite-eligible+single-pass+resign+no-tiers",
        "invite-eligible+resign+no-tiers+set-aside-most-missing",
    )
]
"""Today's reading, each other choice alone, and every non-default choice together (two
combinations: single-pass sets nothing aside). docs/readings.md."""


@st.composite
def rule_sets(draw) -> Rules:
    """A variant and a reading it takes (``vector`` reads only passes and tiers)."""
    variant = draw(st.sampled_from(VARIANTS))
    reading = draw(st.sampled_from(READINGS))
    if variant is Variant.VECTOR:
        reading = Reading(passes=reading.passes, tiers=reading.tiers, set_aside=reading.set_aside)
    return Rules(variant=variant, reading=reading)


@st.composite
def problems(draw, max_uavs: int = 7, max_targets: int = 4) -> AllocationProblem:
    """Small random problems; gains on a coarse grid so that ties are common."""
    n_u = draw(st.integers(1, max_uavs))
    n_t = draw(st.integers(1, max_targets))
    cells = st.one_of(st.just(NAN), st.integers(-2, 9).map(lambda g: 10.0 * g))
    gain = [[draw(cells) for _ in range(n_t)] for _ in range(n_u)]
    value = [draw(st.sampled_from([100.0, 200.0])) for _ in range(n_t)]
    required = [draw(st.integers(1, 3)) for _ in range(n_t)]
    return AllocationProblem.from_gains(gain, value, required)


def agents_for(
    problem: AllocationProblem, config: DcsdmConfig | None = None, *, shared: bool = True
) -> list[DcsdmAgent]:
    store = SharedRounds()
    return [
        DcsdmAgent(k, problem, config, store if shared else SharedRounds())
        for k in range(problem.n_uavs)
    ]


def solve(gain, value, required, variant=Variant.PAPER, reading="default"):
    problem = AllocationProblem.from_gains(gain, value, required)
    return solve_reference(problem, Rules(variant=variant, reading=Reading.parse(reading)))


# --- Eq. 20 -------------------------------------------------------------------------------


def test_bid_is_eq20_over_the_available_targets():
    row = np.array([90.0, 80.0, NAN, -5.0, 85.0])
    target, score = eq20_bid(row, [0, 1, 2, 3])
    assert target == 0
    assert score == pytest.approx(90.0 * math.cos(80.0 / 90.0), rel=1e-6)
    # Once T0 is taken, the UAV's bid is recomputed over what is left (re-applied Eq. 20).
    target, score = eq20_bid(row, [1, 2, 3, 4])
    assert target == 4 and score == pytest.approx(85.0 * math.cos(80.0 / 85.0), rel=1e-6)
    assert eq20_bid(row, [1]) == (1, pytest.approx(80.0))  # a lone option: x = 0
    assert eq20_bid(row, [2, 3]) == (None, 0.0)  # infeasible or not worth it: no bid


def test_bids_travel_as_float32_and_everyone_compares_the_rounded_value():
    _, score = eq20_bid(np.array([1.0 / 3.0]), [0])
    assert score == float(np.float32(1.0 / 3.0)) and score != 1.0 / 3.0


def test_vector_competitiveness_is_eq20_for_the_best_target_and_cos1_elsewhere():
    scores = competitiveness(np.array([90.0, 80.0, NAN, -5.0]), range(4))
    assert scores.keys() == {0, 1}
    assert scores[0] == pytest.approx(90.0 * math.cos(80.0 / 90.0), rel=1e-6)
    assert scores[1] == pytest.approx(80.0 * math.cos(1.0), rel=1e-6)


def test_vector_election_ties_go_to_the_lower_uav():
    spokes = elect_spokespersons({0: {0: 5.0}, 1: {0: 5.0}, 2: {0: 5.0, 1: 1.0}}, [0, 1])
    assert spokes == {0: 0, 1: 2}


# --- hand-worked cases (derivations in the docstrings) -----------------------------------------


@pytest.mark.parametrize("variant", VARIANTS)
def test_concession_the_paper_describes(variant):
    """Two UAVs, two 1-UAV targets. A = UAV 0: gains (90, 85); B = UAV 1: (80, 10).

    Greedy-by-gain gives T0 to A and leaves B the poor T1 (total 100). Eq. 20:
    C_A = 90 cos(85/90) = 52.7 < C_B = 80 cos(10/80) = 79.4, so B speaks for T0; A
    moves on to T1. Total 165: the UAV with the closer second option concedes.
    """
    assert solve([[90, 85], [80, 10]], [100, 100], [1, 1], variant).assignment == (1, 0)


def test_spokesperson_invites_a_bidder_of_its_target():
    """Three UAVs; T0 (V=200, N=2), T1 (V=100, N=1).

    BID: UAV0 on T0, C = 90 cos(80/90) = 56.7; UAV1 on T0, 95 cos(20/95) = 92.9; UAV2 on T1,
    70 cos(60/70) = 45.8. UAV1 speaks for T0 with UAV0 as its candidate, UAV2 for T1 (filled).
    Nothing is left to bid on. INVITE: UAV1 invites UAV0; REPLY: accept; CONFIRM: all three.
    """
    result = solve([[90, 80], [95, 20], [60, 70]], [200, 100], [2, 1])
    assert result.assignment == (0, 0, 1)
    kinds = [type(r[0]).__name__ for r in result.records]
    assert kinds == ["Bid", "Invitation", "Reply", "Confirm"]


def test_later_rounds_reapply_eq20_over_what_is_still_available():
    """T0, T1, T2 (N = 1 each). UAV0 (100, -, -); UAV1 (90, 60, 55); UAV2 (90, 50, 5).

    Round 1: UAV0 takes T0 (C = 100 beats 70.7 and 76.6). Round 2, the paper's rule: over
    {T1, T2}, UAV1 bids 60 cos(55/60) = 36.5 and UAV2 50 cos(5/50) = 49.8, so UAV2 takes T1
    and UAV1 gets T2 (total 205). The vector variant's fallback bids a cos 1 rank by raw gain:
    UAV1 takes T1 (32.4 > 27.0), UAV2 is left T2 (total 165).
    """
    gain = [[100, NAN, NAN], [90, 60, 55], [90, 50, 5]]
    paper = solve(gain, [100, 100, 100], [1, 1, 1])
    vector = solve(gain, [100, 100, 100], [1, 1, 1], Variant.VECTOR)
    assert paper.assignment == (0, 2, 1)
    assert vector.assignment == (0, 1, 2)
    assert [len(r) for r in paper.records] == [3, 2, 1, 3]  # three BID rounds, one CONFIRM


def test_scarce_uavs_serve_the_high_value_target_first():
    """Three UAVs, T0 (100, N=1), T1 (200, N=2), T2 (100, N=1): sum N = 4 > 3, Eq. 7 applies.

    Tier {T1}: the only option, so C = a: 60, 70, 40 -> UAV1 speaks, invites UAV0 (60), which
    accepts. Tier {T0, T2} with UAV2 left: it bids T0 (50 > 30) and fills it alone; T2 has no
    spokesperson and nobody free: closed. Without tiers UAV0 would have taken T0 (95).
    """
    gain = [[95, 60, 10], [20, 70, 90], [50, 40, 30]]
    problem = AllocationProblem.from_gains(gain, [100, 200, 100], [1, 2, 1])
    result = solve_reference(problem)
    assert result.assignment == (1, 1, 0)
    assert violations(problem, result.assignment) == []


@pytest.mark.parametrize("variant", VARIANTS)
def test_deadlocked_targets_defer_the_lower_priority_one(variant):
    """Two 3-UAV targets, four UAVs: both spokespersons get one partner each and are stuck.

    Epoch 1: UAV0 (76.5) speaks for T0 with candidate UAV2, UAV1 (76.5) for T1 with UAV3;
    both invite, both partners accept, nobody is left: no team is filled, T1 (same value,
    higher number) is deferred. Epoch 2: T0 alone, C = a: UAV0 speaks, invites UAV2 (80) and
    UAV1 (50): filled and confirmed. Epoch 3: one UAV left for T1 (needs 3): closed.
    """
    result = solve([[90, 50], [50, 90], [80, 40], [40, 80]], [200, 200], [3, 3], variant)
    assert result.assignment == (0, 0, 0, None)
    assert (result.rounds, result.epochs) == (8, 3)
    assert result.closed == {1}


# --- the readings of the paper's open points (docs/readings.md) ------------------------------


def test_reading_names_parse_and_print_back():
    every = Reading.parse("no-tiers+resign+single-pass+invite-eligible")
    assert every == Reading(invite="eligible", passes="single", resign=True, tiers=False)
    assert every.name == "invite-eligible+single-pass+resign+no-tiers"
    assert Reading.parse(every.name) == every
    assert Reading.parse("default") == Reading() == Reading.parse("tiers+stay")
    assert Reading().name == "default"
    for reading in READINGS:
        assert Reading.parse(reading.name) == reading


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("two-pass", "unknown DCSDM reading 'two-pass'"),
        ("resign+stay", "two choices for resign"),
        ("single-pass+set-aside-most-missing", "single-pass sets no target aside"),
    ],
)
def test_reading_names_reject_unknown_and_contradictory_choices(text, message):
    with pytest.raises(ValueError, match=message):
        Reading.parse(text)


@pytest.mark.parametrize("name", ["invite-eligible", "resign"])
def test_the_vector_variant_refuses_the_readings_it_cannot_have(name):
    with pytest.raises(ValueError, match="readings of paper only"):
        Rules(variant=Variant.VECTOR, reading=Reading.parse(name))


@pytest.mark.parametrize(
    ("argv", "error"),
    [
        (["--dcsdm-reading", "two-pass"], "--dcsdm-reading two-pass: unknown DCSDM reading"),
        (["--protocol", "cbaa", "--dcsdm-reading", "resign"], "cbaa has none: leave it out"),
        (["--protocol", "dcsdm-vector", "--dcsdm-reading", "resign"], "readings of paper only"),
    ],
)
def test_the_command_line_refuses_a_reading_it_cannot_run_with_one_line(argv, error, capsys):
    assert cli_main(["run", "--scenario", "swarmA", "--no-record", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("netsim: error: ") and error in err
    assert err.count("\n") == 1


def test_a_run_under_a_reading_reaches_that_readings_reference(capsys):
    assert cli_main(["run", "--scenario", "random:8x4:2", "--no-record", "--json"]) == 0
    today = json.loads(capsys.readouterr().out)
    argv = ["run", "--scenario", "random:8x4:2", "--dcsdm-reading", "single-pass"]
    assert cli_main([*argv, "--no-record", "--json"]) == 0
    single = json.loads(capsys.readouterr().out)
    assert single["config"]["dcsdm_reading"] == "single-pass"
    assert single["converged"] and single["reference"]["matches"]
    assert single["benefit"]["G"] < today["benefit"]["G"]


# T0 (200, N=2), T1 (100, N=1). UAV0 (90, 10) bids T0: 90 cos(10/90) = 89.4; UAV1 (60, 80) and
# UAV2 (50, 70) bid T1: 58.5 and 52.7. UAV0 speaks for T0 with no other bidder; UAV1 for T1.
BIDDERS_ONLY = ([[90, 10], [60, 80], [50, 70]], [200, 100], [2, 1])


def test_bidders_only_leaves_a_target_to_the_next_epoch():
    """Today's reading: T0 has no candidate in epoch 1; T1 commits, and in epoch 2 UAV2
    (50 cos 0 = 50) bids on T0, becomes UAV0's candidate and fills it."""
    result = solve(*BIDDERS_ONLY)
    assert result.assignment == (0, 1, 0)
    assert result.epochs == 2


def test_invite_eligible_ranks_every_competing_uav_by_eq20_for_the_target():
    """``invite-eligible``: UAV1 and UAV2 also offer T0, at 60 cos 1 = 32.4 and 50 cos 1 =
    27.0; UAV1 won T1, so UAV0 invites UAV2 and both targets fill in one epoch."""
    result = solve(*BIDDERS_ONLY, reading="invite-eligible")
    assert result.assignment == (0, 1, 0)
    assert result.epochs == 1
    bids = {b.uav: b for b in result.records[0]}
    assert bids[2].offers == ((0, pytest.approx(50 * math.cos(1), rel=1e-6)),)
    assert bids[2].size_bytes == Bid(2, 0, 1, 1.0).size_bytes + 7  # a count, (target, C)
    invitation = result.records[1][0]
    assert (invitation.uav, invitation.target, invitation.invitees) == (0, 0, (2,))


def test_single_pass_closes_what_its_epoch_left_unfilled():
    """``single-pass``: T0 is offered in epoch 1 only, so it stays unstruck."""
    result = solve(*BIDDERS_ONLY, reading="single-pass")
    assert result.assignment == (None, 1, None)
    assert (result.epochs, result.closed) == (1, {0})


def test_a_spokesperson_that_cannot_fill_its_target_resigns_and_competes_on():
    """T0 (200, N=2), T1 and T2 (100, N=1), sum N = N_u = 4 (one tier). Only UAV0 is eligible
    for T0. Round 1: UAV0 wins T0 alone, UAV1 (70) beats UAV2 (60) on T1. Today UAV0 stays
    stuck on T0, UAV2 takes T2 (10) in round 2 and UAV0 ends idle. With ``resign`` UAV0
    gives T0 up at once and outbids UAV2 on T2 in round 2 (50 > 10)."""
    gain = [[90, 80, 50], [NAN, 70, NAN], [NAN, 60, 10], [NAN, NAN, NAN]]
    problem = AllocationProblem.from_gains(gain, [200, 100, 100], [2, 1, 1])
    assert solve_reference(problem).assignment == (None, 1, 2, None)
    rules = Rules(reading=Reading(resign=True))
    state = initial_state(problem.value, problem.required, 4, rules)
    state = advance(state, {k: own_record(state, k, problem.gain[k]) for k in range(4)})
    assert state.resigned == {0: {0}} and state.spokes == {1: 1}
    assert state.contending == {0, 2} and state.available == {0, 2}
    assert own_record(state, 0, problem.gain[0]).target == 2  # never T0 again this epoch
    assert solve_reference(problem, rules).assignment == (2, 1, None, None)


def test_an_epoch_that_commits_nothing_sets_aside_the_target_its_reading_names():
    """Two 3-UAV targets of equal value (one tier), four UAVs, UAV3 eligible for neither.
    Epoch 1: UAV0 speaks for T0 alone (team 1 of 3), UAV1 for T1 with UAV2 (2 of 3);
    nothing fills. Today's rule sets aside T1 (same value, higher index), and epoch 2 fills
    T0 with UAVs 0-2. ``set-aside-most-missing`` sets aside T0 (2 missing against 1), and
    epoch 2 fills T1 instead."""
    gain = [[90, 50], [50, 90], [40, 80], [NAN, NAN]]
    assert solve(gain, [200, 200], [3, 3]).assignment == (0, 0, 0, None)
    most = solve(gain, [200, 200], [3, 3], reading="set-aside-most-missing")
    assert most.assignment == (1, 1, 1, None)


def test_without_tiers_scarce_uavs_go_where_they_bid_best():
    """The case of ``test_scarce_uavs_serve_the_high_value_target_first`` with ``no-tiers``:
    UAV0 takes T0 (95), UAV1 T2 (90), and the 200-value T1 is left (Eq. 7 broken)."""
    gain = [[95, 60, 10], [20, 70, 90], [50, 40, 30]]
    problem = AllocationProblem.from_gains(gain, [100, 200, 100], [1, 2, 1])
    result = solve_reference(problem, Rules(reading=Reading(tiers=False)))
    assert result.assignment == (0, 2, None)
    assert violations(problem, result.assignment, priority=False) == []
    (breach,) = violations(problem, result.assignment)
    assert "target 2" in breach  # T1, the higher-value target, left for lower ones


def test_a_team_member_absent_at_confirmation_releases_the_team():
    """T0 needs 2; UAV1 accepts UAV0's invitation, then its confirmation never comes.

    The team is released, UAV1 is absent, T0 is offered again and UAV0 takes UAV2 instead.
    """
    problem = AllocationProblem.from_gains([[90], [80], [70]], [200], [2])
    state = initial_state(problem.value, problem.required, 3)
    while not state.done:
        records = {k: own_record(state, k, problem.gain[k]) for k in sorted(state.speakers)}
        if state.phase is Phase.CONFIRM and state.epoch == 0:
            assert state.confirming == {0: frozenset({0, 1})}
            del records[1]
        state = advance(state, records)
    assert state.committed == {0: frozenset({0, 2})}
    assert state.absent == {1}
    assert state.epoch == 2


def test_a_rejoin_request_in_a_record_readmits_at_the_next_epoch():
    problem = AllocationProblem.from_gains([[90, 40], [80, 50], [70, 60]], [100, 100], [1, 1])
    state = initial_state(problem.value, problem.required, 3, Rules(max_rejoins=1))
    state = advance(state, {0: own_record(state, 0, problem.gain[0])})  # UAVs 1, 2 silent
    assert state.absent == {1, 2} and state.phase is Phase.CONFIRM
    record = own_record(state, 0, problem.gain[0], rejoin=[1, 2, 0])
    assert isinstance(record, Confirm) and record.rejoin == (1, 2)  # only absent UAVs
    state = advance(state, {0: record})
    assert state.absent == frozenset() and state.rejoined == {1: 1, 2: 1}
    assert state.phase is Phase.BID and state.contending == {1, 2}
    # The budget is spent: a second absence cannot be undone.
    state = advance(state, {1: own_record(state, 1, problem.gain[1])})
    assert state.absent == {2}
    assert own_record(state, 1, problem.gain[1], rejoin=[2]).rejoin == ()


def test_the_bid_table_keeps_k_bids_per_target_and_the_result_is_the_same():
    """K = sum N_j bids per target decide everything, so a copy holding only those (and
    knowing that the others spoke) reaches the state of a copy holding every bid."""
    rng = np.random.default_rng(5)
    gain = rng.uniform(10, 90, size=(30, 3))
    problem = AllocationProblem.from_gains(gain, [200, 100, 100], [2, 1, 1])
    state = initial_state(problem.value, problem.required, 30)
    records = {k: own_record(state, k, problem.gain[k]) for k in range(30)}
    kept = sorted(records.values(), key=lambda b: (b.target, -b.score, b.uav))
    depth = bid_depth(problem.required)
    table = {}
    for bid in kept:
        table.setdefault(bid.target, [])
        if len(table[bid.target]) < depth:
            table[bid.target].append(bid)
    held = {b.uav: b for bids in table.values() for b in bids}
    assert len(held) < 30  # something was pruned
    everyone = advance(state, records)
    pruned = advance(state, held, present=mask_of(range(30)))
    assert pruned.fingerprint == everyone.fingerprint
    assert pruned.spokes == everyone.spokes and pruned.ranking == everyone.ranking
    assert pruned.contending == everyone.contending


@given(
    problem=problems(max_uavs=40, max_targets=4),
    order=st.randoms(use_true_random=False),
    chunks=st.integers(1, 6),
)
@settings(max_examples=150, deadline=None)
def test_a_bid_table_built_a_record_at_a_time_is_the_bid_table(problem, order, chunks):
    """The agents' incremental table (records taken in as frames bring them, in any
    order and batches, some twice) keeps exactly the bids and passes of ``bid_table``."""
    state = initial_state(problem.value, problem.required, problem.n_uavs)
    bucket = {k: own_record(state, k, problem.gain[k]) for k in range(problem.n_uavs)}
    table, passes = bid_table(state, bucket.values())
    authors = list(bucket)
    order.shuffle(authors)
    incremental = _BidTable(state.available, bid_depth(problem.required))
    for i in range(chunks):
        batch = authors[i * len(authors) // chunks : (i + 1) * len(authors) // chunks]
        incremental.fold(mask_of(batch), bucket)
        incremental.fold(mask_of(authors[: (i + 1) * len(authors) // chunks]), bucket)
    assert incremental.offers == {j: [(-b.score, b.uav) for b in bids] for j, bids in table.items()}
    assert incremental.mask == mask_of(b.uav for bids in table.values() for b in bids) | mask_of(
        passes
    )
    assert incremental.folded == mask_of(range(problem.n_uavs))


@given(problem=problems(max_uavs=40, max_targets=4), order=st.randoms(use_true_random=False))
@settings(max_examples=50, deadline=None)
def test_an_incremental_bid_table_keeps_every_bid_that_ranks_its_author_elsewhere(problem, order):
    """``invite-eligible``: a bid with offers can matter on any target, so the agents never
    prune it; bids without offers are pruned as before."""
    rules = Rules(reading=Reading(invite="eligible"))
    state = initial_state(problem.value, problem.required, problem.n_uavs, rules)
    bucket = {k: own_record(state, k, problem.gain[k]) for k in range(problem.n_uavs)}
    authors = list(bucket)
    order.shuffle(authors)
    incremental = _BidTable(state.available, bid_depth(problem.required))
    for k in authors:
        incremental.fold(1 << k, bucket)
    assert mask_of(k for k, b in bucket.items() if b.offers) & ~incremental.mask == 0
    kept = {k: bucket[k] for k in bits(incremental.mask)}
    everyone = advance(state, bucket)
    pruned = advance(state, kept, present=mask_of(range(problem.n_uavs)))
    assert pruned.fingerprint == everyone.fingerprint
    assert (pruned.spokes, pruned.ranking) == (everyone.spokes, everyone.ranking)


@given(st.sets(st.integers(0, 3000), max_size=400))
@settings(max_examples=200, deadline=None)
def test_bits_lists_the_set_bits_in_order(indices):
    """Both ways ``bits`` walks a mask (few bits peeled, many by byte) list it exactly."""
    assert bits(mask_of(indices)) == sorted(indices)


def test_a_uav_with_nothing_left_to_bid_on_stops_competing():
    """UAV 1 is eligible only for T0, which UAV 0 takes; in round 2 it says "no bid" and
    leaves the competition, while UAV 2, beaten on T0, bids on T1."""
    problem = AllocationProblem.from_gains([[90, NAN], [80, NAN], [70, 60]], [100, 100], [1, 1])
    state = initial_state(problem.value, problem.required, 3)
    state = advance(state, {k: own_record(state, k, problem.gain[k]) for k in range(3)})
    assert state.phase is Phase.BID and state.contending == {1, 2}
    records = {k: own_record(state, k, problem.gain[k]) for k in (1, 2)}
    assert records[1].target is None and records[2].target == 1
    state = advance(state, records)
    assert state.contending == frozenset() and state.spokes == {0: 0, 1: 2}


def test_fingerprints_name_the_history():
    problem = AllocationProblem.from_gains([[90, 40], [80, 50]], [100, 100], [1, 1])
    state = initial_state(problem.value, problem.required, 2)
    records = {k: own_record(state, k, problem.gain[k]) for k in range(2)}
    a, b = advance(state, records), advance(state, dict(records))
    assert a.fingerprint == b.fingerprint
    assert advance(state, {0: records[0]}).fingerprint != a.fingerprint


def test_a_single_pass_can_leave_a_high_value_target_to_a_stuck_spokesperson():
    """UAV 5 alone is eligible for T1 (V=200, needs 2), T2 (V=100) and T4 (V=200, needs 1),
    equal gains. It bids on T1 (the lower index), becomes its spokesperson and cannot fill
    it. With epochs, T4 is offered again and UAV 5 takes it; with a single pass the top
    tier's one epoch is spent, so UAV 5 ends on T2 and Eq. 7 is broken as the checker reads
    it (found by the property test above). Resigning mends it."""
    gain = [[NAN] * 4] * 4 + [[10.0, 10.0, NAN, 10.0]]
    problem = AllocationProblem.from_gains(gain, [200, 100, 100, 200], [2, 1, 2, 1])
    decided = {
        name: solve_reference(problem, Rules(reading=Reading.parse(name))).assignment[4]
        for name in ("default", "single-pass", "single-pass+resign")
    }
    assert decided == {"default": 3, "single-pass": 1, "single-pass+resign": 3}
    single = solve_reference(problem, Rules(reading=Reading.parse("single-pass"))).assignment
    assert any("priority (Eq. 7)" in v for v in violations(problem, single))
    assert violations(problem, single, priority=False) == []


# --- properties --------------------------------------------------------------------------


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems(), rules=rule_sets())
def test_reference_passes_the_checker_and_its_round_bound(problem, rules):
    result = solve_reference(problem, rules)
    # Without tiers Eq. 7 is not a rule of the decision, so it may be broken; nor is it
    # kept by a single pass, where a spokesperson stuck on one target of a tier can keep
    # the tier's other target from being offered again (the test below).
    keeps_eq7 = rules.reading.tiers and rules.reading.passes is Passes.EPOCHS
    assert violations(problem, result.assignment, priority=keeps_eq7) == []
    assert result.rounds <= round_bound(problem.n_uavs, problem.n_targets, rules)
    for k, j in enumerate(result.assignment):
        if j is not None:
            assert problem.eligible[k, j]
            assert result.assignment.count(j) == problem.required[j]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    problem=problems(),
    seed=st.integers(0, 2**32 - 1),
    rules=rule_sets(),
    shared=st.booleans(),
)
def test_agents_reach_the_reference_decision_in_any_delivery_order(problem, seed, rules, shared):
    config = DcsdmConfig(variant=rules.variant, reading=rules.reading)
    reference = solve_reference(problem, config.rules)
    agents = agents_for(problem, config, shared=shared)
    run = run_loopback(agents, np.random.default_rng(seed))
    assert run.quiescent and all(run.finished)
    assert run.decisions == reference.assignment
    # Every UAV agrees on the whole decision, not only on its own part, and knows it.
    assert {a.view for a in agents} == {reference.assignment}
    assert not any(a.knows_disagreement for a in agents)
    assert not any(kind == "timeout" for _, _, kind, _ in run.notes)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems(), seed=st.integers(0, 2**32 - 1))
def test_one_store_per_agent_changes_nothing(problem, seed):
    runs = [
        run_loopback(agents_for(problem, shared=shared), np.random.default_rng(seed))
        for shared in (True, False)
    ]
    assert runs[0].decisions == runs[1].decisions
    assert runs[0].transmissions == runs[1].transmissions
    assert runs[0].decision_changes == runs[1].decision_changes


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(problem=problems(), seed=st.integers(0, 2**32 - 1), reading=st.sampled_from(READINGS))
def test_duplicated_and_reordered_deliveries_change_nothing(problem, seed, reading):
    config = DcsdmConfig(reading=reading)
    reference = solve_reference(problem, config.rules).assignment
    run = run_loopback(agents_for(problem, config), np.random.default_rng(seed), duplicate_p=0.5)
    assert run.decisions == reference


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    problem=problems(),
    seed=st.integers(0, 2**32 - 1),
    drop=st.sampled_from([0.3, 0.7, 1.0]),
    reading=st.sampled_from(READINGS),
)
def test_dropped_messages_never_stop_termination(problem, seed, drop, reading):
    config = DcsdmConfig(reading=reading)
    agents = agents_for(problem, config)
    run = run_loopback(agents, np.random.default_rng(seed), drop_p=drop)
    assert run.quiescent and all(run.finished)
    assert run.time_s <= decision_bound_s(problem.n_uavs, problem.n_targets, config)
    # Whatever was lost, no UAV commits to a pair it cannot or should not strike, and a
    # UAV whose view agrees with everyone's holds a structurally valid decision.
    for k, j in enumerate(run.decisions):
        assert j is None or problem.eligible[k, j]
    views = {a.view for a in agents}
    if len(views) == 1:
        assert violations(problem, views.pop(), priority=False) == []


# --- the agent: absence, branches, rejoining ----------------------------------------------------


def test_a_uav_alone_decides_by_itself_after_one_timeout():
    """UAV 0 alone; UAVs 1 and 2 together. T0 (V=200, N=2), T1 (V=100, N=1).

    UAV 0 (gains 50, 40) times out on the others, bids T0 and has nobody to invite; T0 is
    deferred, and alone it takes T1. UAVs 1 and 2 (UAV 0 absent): C_1,T0 = 60 cos(30/60) = 52.7
    < C_2,T0 = 70 cos(20/70) = 67.2, so UAV 2 speaks for T0; in round 2 UAV 1 bids on what is
    left, T1 (C = 30), and fills it alone, so T0's one candidate is busy: T0 stays unfilled
    and is closed. T1 is struck twice: the partition's over-strike.
    """
    problem = AllocationProblem.from_gains([[50, 40], [60, 30], [70, 20]], [200, 100], [2, 1])
    neighbours = {0: [], 1: [2], 2: [1]}
    config = DcsdmConfig(round_timeout_s=0.5)
    agents = agents_for(problem, config)
    run = run_loopback(agents, np.random.default_rng(3), neighbours=neighbours)
    assert all(run.finished) and run.quiescent
    assert run.decisions == (1, 1, None)
    assert agents[0].state.absent == {1, 2}
    assert agents[1].state.absent == {0}
    timeouts = [t for t, uav, kind, _ in run.notes if kind == "timeout"]
    assert timeouts and min(timeouts) == pytest.approx(0.5)


def test_a_uav_whose_record_was_lost_adopts_the_branch_and_rejoins():
    """UAV 3's first bid is lost to everyone: the others close round 0 without it.

    UAV 3 sees their round 1 name a state that left it out, recomputes that state from
    its own records, adopts it, asks to rejoin, and is readmitted at the next epoch. The
    swarm ends on one view, and UAV 3 is part of the decision.
    """
    gain = [[80, 60], [30, 70], [40, 80], [90, 30]]
    problem = AllocationProblem.from_gains(gain, [100, 100], [2, 2])
    agents = agents_for(problem)

    def lost(receiver: int, message) -> bool:
        return message.sender == 3 and any(
            s.round == 0 and s.mask >> 3 & 1 for s in message.sections
        )

    run = run_loopback(agents, np.random.default_rng(0), drop_if=lost)
    assert all(run.finished) and run.quiescent
    assert agents[3].adoptions == 1
    assert {a.view for a in agents} == {(0, 1, 1, 0)}
    assert all(a.state.rejoined == {3: 1} for a in agents)
    kinds = [(uav, kind) for _, uav, kind, _ in run.notes]
    assert (3, "adopt") in kinds and (3, "rejoin") in kinds
    assert not any(a.knows_disagreement for a in agents)


def test_a_finished_swarm_repeats_the_lineage_a_straggler_lost_until_it_adopts():
    """UAV 3's first bid is lost to everyone, and UAV 3 hears nothing of the others' round 1
    until they have all finished; the first lineage each finished UAV sends it is lost too.

    Finished UAVs ignore a pull from another branch, so without a second lineage UAV 3 would
    time its rounds out alone and decide apart from the swarm. Its pulls prompt the finished
    UAVs to send the lineage of the round where the branches parted again; it adopts the
    swarm's branch and ends on its view.
    """
    gain = [[80, 60], [30, 70], [40, 80], [90, 30]]
    problem = AllocationProblem.from_gains(gain, [100, 100], [2, 2])
    agents = agents_for(problem)
    lost_lineage: list[int] = []

    def lost(receiver: int, message: Frame) -> bool:
        if message.sender == 3:
            return any(s.round == 0 and s.mask >> 3 & 1 for s in message.sections)
        if receiver != 3 or agents[3].adoptions:
            return False
        later = [s for s in message.sections if s.round >= 1]
        if not message.done or any(s.speakers is not None for s in later):
            return bool(later)  # nothing of round 1 and after reaches UAV 3 ...
        if later and message.sender not in lost_lineage:
            lost_lineage.append(message.sender)  # ... nor each finished UAV's first lineage
            return True
        return False

    run = run_loopback(agents, np.random.default_rng(0), drop_if=lost)
    assert all(run.finished) and run.quiescent
    assert sorted(lost_lineage) == [0, 1, 2]
    assert agents[3].adoptions == 1
    assert len({a.view for a in agents}) == 1
    assert not any(a.knows_disagreement for a in agents)
    done_s = max(t for t, uav, kind, _ in run.notes if kind == "done" and uav != 3)
    adopt_s = next(t for t, uav, kind, _ in run.notes if kind == "adopt" and uav == 3)
    assert adopt_s - done_s < DcsdmConfig().round_timeout_s  # not after a round timed out


def test_a_straggler_a_finished_swarm_left_out_steps_aside_instead_of_striking_alone():
    """UAVs 0-2 never hear UAV 3 before they finish, so they close round 0 without it; UAV 3
    never gets UAV 0's bid, so it closes round 0 without UAV 0, on a branch of its own.

    The finished UAVs repeat their lineage to it: it adopts the branch that leaves out both
    absentees (which it can compute), finds itself absent there and takes no target. Alone
    on its own branch it would have taken T0, which UAV 0 already strikes. Its view still
    differs from theirs (the swarm finished first), so this is a disagreement, and known.
    """
    gain = [[50, 40], [30, 70], [40, 80], [5, 5]]
    problem = AllocationProblem.from_gains(gain, [100, 100], [1, 1])
    agents = agents_for(problem)

    def lost(receiver: int, message: Frame) -> bool:
        if message.sender == 3:
            return not agents[receiver].finished
        if receiver != 3:
            return False
        if agents[3].state.round == 0 and any(
            s.round == 0 and s.mask & 1 for s in message.sections
        ):
            return True
        return not message.done and any(s.round >= 1 for s in message.sections)

    run = run_loopback(agents, np.random.default_rng(0), drop_if=lost)
    assert all(run.finished) and run.quiescent
    assert agents[3].adoptions == 1 and 3 in agents[3].state.absent
    assert agents[3].decision is None
    assert len({a.view for a in agents[:3]}) == 1
    strikers = [run.decisions.count(j) for j in range(problem.n_targets)]
    assert all(n <= problem.required[j] for j, n in enumerate(strikers))  # nothing over-struck
    # Known where UAV 3's final frame arrives; UAV 3 itself, which learned from UAV 0's late
    # record to wait longer, may finish after the swarm's last final frame.
    assert all(a.knows_disagreement for a in agents[:3])


def test_a_tiny_mtu_fragments_large_records_and_changes_no_decision():
    rng = np.random.default_rng(2)
    problem = AllocationProblem.from_gains(rng.uniform(10, 90, (6, 20)), [100.0] * 20, [1] * 20)
    config = DcsdmConfig(variant=Variant.VECTOR, mtu_bytes=64)
    agents = agents_for(problem, config)
    sizes = []

    def watch(receiver: int, message: Frame) -> bool:
        sizes.append(message.size_bytes)
        return False

    run = run_loopback(agents, np.random.default_rng(1), drop_if=watch)
    assert run.decisions == solve_reference(problem, config.rules).assignment
    assert max(sizes) <= 64
    assert any(m for m in sizes)  # the INFO records (6 + 6 * 20 bytes) had to be split


def test_frame_sizes_count_header_sections_and_records():
    problem = AllocationProblem.from_gains([[50, 40], [60, 30]], [100, 100], [1, 1])
    agent = DcsdmAgent(0, problem)
    agent.start(0.0)
    (frame,) = [a.message for a in agent.on_timer("forward", 0.002) if hasattr(a, "message")]
    (section,) = frame.sections
    (record,) = section.records
    assert isinstance(record, Bid) and record.size_bytes == 3 + 6
    # frame header 12; section header 14 + two 1-byte bitmaps over 2 speakers; the bid
    assert frame.size_bytes == 12 + 14 + 2 + 9


def test_a_set_goes_in_its_shortest_form():
    # 400 speakers: a bitmap is 50 bytes; a list is a u16 count and u16 positions.
    assert set_bytes(0, 400) == 2 and set_bytes(400, 400) == 2  # nobody / everybody
    assert set_bytes(10, 400) == 2 + 20 and set_bytes(395, 400) == 2 + 10
    assert set_bytes(200, 400) == 50
    assert set_bytes(0, 0) == 0


@given(st.integers(1, 600), st.data())
def test_summary_and_table_never_cost_more_than_two_bitmaps(speakers, data):
    covered = data.draw(st.integers(0, 2**speakers - 1))
    table = data.draw(st.integers(0, 2**speakers - 1))
    inside = table & covered
    assert summary_bytes(speakers, covered, None) <= bitmap_bytes(speakers)
    assert summary_bytes(speakers, covered, table) <= 2 * bitmap_bytes(speakers)
    # A table within the summary is a set over the summary's members.
    assert summary_bytes(speakers, covered, inside) - summary_bytes(
        speakers, covered, None
    ) == set_bytes(inside.bit_count(), covered.bit_count())
    if table & ~covered:  # not a subset: a set over every speaker
        assert summary_bytes(speakers, covered, table) - summary_bytes(
            speakers, covered, None
        ) == set_bytes(table.bit_count(), speakers)


def test_a_full_summary_with_a_small_table_is_a_few_bytes():
    # The end of a BID round at 400 UAVs: all accounted for, 40 bids that can matter.
    speakers, table = 400, sum(1 << k for k in range(0, 400, 10))
    section = Section(
        round=1,
        basis=7,
        parent=None,
        excluded=(),
        speakers=speakers,
        covered=2**speakers - 1,
        table=table,
        records=(),
    )
    assert section.size_bytes == 14 + 2 + set_bytes(40, 400)
    assert section.size_bytes < 14 + 2 * bitmap_bytes(speakers)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("round_timeout_s", 1e-4),
        ("resend_interval_s", 0.0),
        ("min_rto_s", math.inf),
        ("forward_delay_s", -1.0),
        ("mtu_bytes", 63),
        ("max_rejoins", -1),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        DcsdmConfig(**{field: value})
