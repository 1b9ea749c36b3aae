"""DCSDM made precise: the rounds, the records, and the reference solver.

The paper (section 4.2, Fig. 6) gives DCSDM as prose: information update,
spokesperson competition (Eq. 20), invitation, accept-the-best-invitation. It
leaves the message protocol open. This module fixes it as a *replicated public
state machine* advanced in rounds:

* every round, some UAVs (the round's *speakers*, a function of the public state)
  each publish one :class:`Record` computed from the public state and their own
  private gain row;
* every UAV that has the round's records applies the same pure transition
  :func:`advance` to its copy of the public state.

The reference solver (:func:`solve_reference`) runs exactly that loop with every
record in hand; the protocol agent (``protocol.dcsdm_agent``) runs it with the
records it has received. On a perfect channel both therefore reach the same
decision by construction, and under loss, delay or partition the agents' copies
drift apart in ways the simulator can measure. Every state carries a
``fingerprint`` that names the whole history that produced it, so two copies with
equal fingerprints are equal, and a record computed on one copy is never applied
to another (the agent tags records with the fingerprint of their round's state).

Notation: UAV k, target j (indices; lower index = smaller number = wins ties).
a_kj = ``problem.gain[k, j]``; a pair is *eligible* when it is feasible and
a_kj > 0 (see "Eligibility" below). O is the set of targets open in the current
epoch; a target of O is *available* while it has no spokesperson.

Two variants (:class:`Variant`)
-------------------------------
``paper`` (the default) is the exchange the paper describes: in every
competition round each UAV still competing broadcasts one bid, its Eq. 20
competitiveness for its best available target, recomputed over what is still
available; spokespersons invite from the UAVs that bid on their target; invitees
reply. ``vector`` is this project's first version: one record per UAV and epoch
carries its competitiveness for *every* open target (C = a cos 1 for all but its
best), and the whole competition is then computed locally. Since C / cos 1 = a,
that record reveals the UAV's whole gain row, so the later rounds add no
information; it stays as a named option because it shows what that full
information buys (docs/protocol.md, "Variants").

The rules, as numbered steps
----------------------------
These are today's reading of the paper (:class:`Reading`'s defaults); the other
readings change the steps marked [reading], as :class:`Reading` says, and
docs/readings.md measures what each changes.

1. **Tiers (Eq. 7)** [reading ``tiers``]. If sum N_j > N_u (public: targets and roster are known to
   all), targets are taken in tiers of equal value V_j, highest first: a tier is
   finished before the next is opened, so scarce UAVs serve higher-value targets
   first. Otherwise all targets form one tier.
2. **Spokesperson competition** (``paper``: rounds BID). Every free UAV competes.
   In each BID round every competing UAV k publishes a :class:`Bid`: with j its
   best eligible available target and j* its second best (net gain descending,
   then lower index), ``C = a_kj cos(x)``, ``x = a_kj* / a_kj`` (x = 0 when j is its
   only option) -- Eq. 20 over what is still available -- or "no bid" when it has
   no eligible available target. For each target drawing bids, the highest bid
   wins (ties: lower UAV number): the winner is its spokesperson (a member,
   committed to it for the epoch) and the other bidders, in bid order, are its
   *candidates* [reading ``invite``]. Winners and UAVs without a bid stop competing
   [reading ``resign``]; losers compete in
   the next round. The competition ends when nobody competes or no open target is
   available. Only the best K = sum_j N_j bids on each target count
   (:func:`bid_table`; "Why K bids" below), so relays need not forward the others.
   Scores travel as float32 (4 bytes), and everybody, the author included,
   compares the rounded value, so ties are decided identically.
   (``vector``: one round INFO instead; each free UAV publishes
   ``C_kj = a_kj cos(x_kj)`` for every eligible open j, ``x_kj = clip(max_{l != j}
   a_kl / a_kj, 0, 1)``, and the same competition runs locally on those scores
   with every fallback bid at x = 1; a target with fewer than N_j eligible free
   UAVs is closed for good, and j's candidates are all free UAVs eligible for j.)
3. **Invitation (round INVITE).** The spokesperson of each unfilled target j
   invites the ``N_j - |team|`` first *candidates* that are free, neither a
   spokesperson nor a member of any target, and have not declined j.
4. **Reply (round REPLY).** Each invited UAV accepts the invitation of greatest
   own net gain a_kj (ties: lower target index) and declines the others;
   accepting makes it a member for the rest of the epoch.
5. Steps 3-4 repeat while some unfilled target with a present spokesperson has
   candidates (re-invitation after refusals).
6. **Confirmation (round CONFIRM).** Every member of every filled team publishes
   a :class:`Confirm`: its promise to strike. This is the instant the UAV
   commits. A team whose members all confirmed is committed for good; a team with
   a member found absent is released and its target re-offered in the next epoch
   (a spokesperson or invitee that died after the invitations therefore never
   leaves a team short).
7. **Epoch end (local)** [readings ``passes``, ``set_aside``]. Members of unfilled
   teams are released. If the epoch committed at least one target, targets
   deferred earlier in this tier are reopened. Otherwise, if some UAV was found
   absent during the epoch, the same targets are offered again (the pool changed).
   Otherwise the lowest-priority open target (lowest V, then highest index) is
   *set aside*: deferred if other
   targets are open, closed for good if it was alone (it cannot be filled). When
   no target is open, deferred ones are reopened, else the next tier starts, else
   the decision is complete (phase DONE). No free UAVs left also ends it.

Absence and rejoining
---------------------
A UAV whose record a round expected but did not get (the agent's round timer
expired) is *absent* from then on: it is no longer waited for, invited or
counted. An absent UAV that is still alive learns that it was left out (the agent
does, see ``protocol.dcsdm_agent``) and broadcasts a :class:`JoinRequest`;
speakers copy the requests they have heard into the ``rejoin`` field of their own
records, and at the next epoch start the UAVs requested in the records of any
round of the epoch are free again. A UAV rejoins at most ``max_rejoins`` times
(:class:`Rules`), which bounds the run. In the reference solver nobody is ever
absent.

Why K bids per target
---------------------
Every bid on target j comes from the one BID round in which j got its
spokesperson (before it, j drew no bid; after it, j is not available). Follow j's
candidates down its ranking during the epoch: the spokesperson invites the first
``N_j - |team|`` that are still free, not busy and have not declined j. A candidate
above the deepest one ever invited was skipped because it is the spokesperson of
another target (at most N_t - 1 of them), a member of another target (at most
sum_{i != j} (N_i - 1); a UAV that declined j accepted another target, so it is one
of these), or invited to j itself (at most N_j - 1). Hence no invitation reaches
below rank ``sum_i N_i - 1`` of the candidates, and the winner plus that many are
the K = sum_i N_i bids that matter: on a fault-free run, the decision with only them
is the decision with all bids. (With UAVs found absent a target can run out of
candidates sooner; the epoch rules then offer it again, identically on every copy,
since every copy keeps the same K.)

Eligibility
-----------
A UAV bids, and is invited, only where a_kj > 0. Eq. 20's competitiveness is "not
less than 0" and the paper's UAV "judges whether the target is worth attacking":
a UAV does not volunteer for a strike that costs more than its share V_j / N_j.
This is individual rationality, and it can leave value on the table: a two-UAV
target with shares 90 and -10 pays 80 as a team but is never formed. The exact
optimum (``analysis.optimum``) has no such rule, so the gap shows up in G/G*
(docs/protocol.md, "Variants").

Termination and the round bound
-------------------------------
Each round is one call of :func:`advance`. *Epochs.* Let Phi = number of targets
committed or closed. An epoch commits a target (Phi grows), or finds a UAV absent,
or releases one target. Absences are at most ``A = N_u (1 + max_rejoins)`` in a
run (a UAV is free again only by rejoining). Releases between two growths of Phi
are at most the number m of targets still in play (each one shrinks the open set
and a lone open target is closed rather than deferred), so the epochs number at
most ``N_t (N_t + 1) / 2 + A``. *Rounds per epoch.* At most N_t + 1 BID rounds
(each round with a bid gives an available target a spokesperson; a round without
one ends the competition), or one INFO round; then INVITE/REPLY pairs, in each of
which every still-inviting target invites a candidate it never invited before
and stops inviting for good once it stops, so at most N_u pairs; then one CONFIRM
round. Hence **rounds <= (N_t (N_t + 1) / 2 + A) (N_t + 3 + 2 N_u)**
(:func:`round_bound`). With reading ``resign`` a BID round may also end in
resignations, each one a (UAV, target) pair given up for the epoch, so an epoch has
at most N_u N_t more BID rounds, and the bound adds N_u N_t to the second factor.
In practice a decision takes a few epochs (docs/protocol.md).

Where the parts live
--------------------
The rules' parameters (:class:`Rules`, :class:`Variant`, :class:`Reading`) are
:mod:`protocol.readings`; the records and their sizes on the wire are
:mod:`protocol.dcsdm_records`. This module keeps the state, the speakers' records, the
transitions and the reference solver together, long as it is: they are the numbered
steps above made code, and each step is read across all four.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from functools import cached_property

import numpy as np

from protocol.dcsdm_records import (
    Bid,
    Competitiveness,
    Confirm,
    Invitation,
    Record,
    Reply,
)
from protocol.problem import AllocationProblem, Assignment
from protocol.readings import DEFAULT_READING as DEFAULT_READING  # re-exported
from protocol.readings import Invite, Passes, Rules, SetAside, Variant
from protocol.readings import Reading as Reading  # re-exported


class Phase(StrEnum):
    """What the current round is for."""

    BID = "bid"
    INFO = "info"
    INVITE = "invite"
    REPLY = "reply"
    CONFIRM = "confirm"
    DONE = "done"


def _float32(x: float) -> float:
    """``x`` as it survives a float32 field on the wire."""
    return float(np.float32(x))


_RECORD_FOR_PHASE = {
    Phase.BID: Bid,
    Phase.INFO: Competitiveness,
    Phase.INVITE: Invitation,
    Phase.REPLY: Reply,
    Phase.CONFIRM: Confirm,
}


def mask_of(uavs: Iterable[int]) -> int:
    """The bit mask with bit k set for every UAV index k in ``uavs``."""
    mask = 0
    for k in uavs:
        mask |= 1 << k
    return mask


_BYTE_BITS = tuple(tuple(i for i in range(8) if b >> i & 1) for b in range(256))
# Row i holds, for every byte value, the indices its set bits stand for at byte i of a
# mask. Grown on demand to the widest mask seen; a memo of constants, never changed.
_BIT_ROWS: list[tuple[tuple[int, ...], ...]] = []
_FEW_BITS = 16  # up to this many set bits, peeling the lowest one off is quicker


def bits(mask: int) -> list[int]:
    """The UAV indices whose bits are set in ``mask`` (>= 0), ascending."""
    if mask & (mask - 1) == 0:  # zero or one bit: the common case on the hot path
        return [mask.bit_length() - 1] if mask else []
    if mask.bit_count() <= _FEW_BITS:
        out = []
        while mask:
            low = mask & -mask
            out.append(low.bit_length() - 1)
            mask ^= low
        return out
    data = mask.to_bytes((mask.bit_length() + 7) // 8, "little")
    while len(_BIT_ROWS) < len(data):
        base = 8 * len(_BIT_ROWS)
        _BIT_ROWS.append(tuple(tuple(base + i for i in row) for row in _BYTE_BITS))
    out = []
    for row, byte in zip(_BIT_ROWS, data, strict=False):  # rows may be more
        if byte:
            out += row[byte]
    return out


@dataclass(frozen=True, eq=False)
class PublicState:
    """Everything every UAV knows in common. Never mutated: :func:`advance` copies.

    Target sets hold target indices, UAV sets UAV indices. The per-epoch tables
    (``contending`` .. ``confirming``) are emptied at every epoch start; ``elected``
    keeps the latest election's spokespersons past the end of its epoch, for reports.
    ``fingerprint`` names the history that produced the state (module docstring).
    ``resigned`` (reading ``resign``): uav -> the targets it resigned from this epoch.
    """

    rules: Rules
    value: tuple[float, ...]
    required: tuple[int, ...]
    round: int
    phase: Phase
    epoch: int
    open: frozenset[int]
    deferred: frozenset[int]
    closed: frozenset[int]
    tiers: tuple[frozenset[int], ...]
    committed: Mapping[int, frozenset[int]]
    free: frozenset[int]
    absent: frozenset[int]
    fingerprint: int
    rejoined: Mapping[int, int] = field(default_factory=dict)
    pending_rejoin: frozenset[int] = frozenset()
    absent_this_epoch: bool = False
    contending: frozenset[int] = frozenset()
    scores: Mapping[int, Mapping[int, float]] = field(default_factory=dict)
    spokes: Mapping[int, int] = field(default_factory=dict)
    ranking: Mapping[int, tuple[int, ...]] = field(default_factory=dict)
    members: Mapping[int, frozenset[int]] = field(default_factory=dict)
    declined: Mapping[int, frozenset[int]] = field(default_factory=dict)
    invitations: Mapping[int, tuple[int, ...]] = field(default_factory=dict)
    confirming: Mapping[int, frozenset[int]] = field(default_factory=dict)
    elected: Mapping[int, int] = field(default_factory=dict)
    resigned: Mapping[int, frozenset[int]] = field(default_factory=dict)

    @cached_property  # read on every frame an agent takes in
    def done(self) -> bool:
        return self.phase is Phase.DONE

    # Derived tables, computed once per state (a state is never mutated).
    @cached_property
    def available(self) -> frozenset[int]:
        """Open targets without a spokesperson (what a BID round competes for)."""
        return self.open - self.spokes.keys()

    @cached_property
    def candidates(self) -> dict[int, tuple[int, ...]]:
        """Step 3's candidates, in order, for each target that has a spokesperson."""
        busy = set(self.spokes.values()).union(*self.members.values())
        ranked = {}
        for j in self.spokes:
            refused = self.declined.get(j, frozenset())
            ranked[j] = tuple(
                k for k in self.ranking[j] if k in self.free and k not in busy and k not in refused
            )
        return ranked

    @cached_property
    def inviting(self) -> tuple[int, ...]:
        """Unfilled targets whose (present) spokesperson still has candidates."""
        return tuple(
            j
            for j in sorted(self.spokes)
            if self.spokes[j] in self.free
            and _team_size(self, j) < self.required[j]
            and self.candidates[j]
        )

    @cached_property
    def speakers(self) -> frozenset[int]:
        """UAVs whose record the current round waits for."""
        if self.phase is Phase.BID:
            return self.contending
        if self.phase is Phase.INFO:
            return self.free
        if self.phase is Phase.INVITE:
            return frozenset(self.spokes[j] for j in self.inviting)
        if self.phase is Phase.REPLY:
            return frozenset().union(*self.invitations.values()) & self.free
        if self.phase is Phase.CONFIRM:
            return frozenset().union(*self.confirming.values())
        return frozenset()

    @cached_property
    def speaker_mask(self) -> int:
        """:attr:`speakers` as a bit mask (bit k: UAV k)."""
        return mask_of(self.speakers)

    @cached_property
    def _team_of(self) -> dict[int, int]:
        return {k: j for j, team in self.committed.items() for k in team}

    def target_of(self, uav: int) -> int | None:
        """The target ``uav`` is committed to, or None."""
        return self._team_of.get(uav)

    def promised_target(self, uav: int) -> int | None:
        """The target ``uav`` has promised to strike: committed, or confirming now."""
        committed = self._team_of.get(uav)
        if committed is not None or self.phase is not Phase.CONFIRM:
            return committed
        for j, team in self.confirming.items():
            if uav in team:
                return j
        return None


def initial_state(
    value: Iterable[float], required: Iterable[int], n_uavs: int, rules: Rules | None = None
) -> PublicState:
    """The public state before the first round (public data only)."""
    rules = rules or Rules()
    value = tuple(float(v) for v in value)
    required = tuple(int(n) for n in required)
    targets = range(len(value))
    if rules.reading.tiers and sum(required) > n_uavs:
        levels = sorted(set(value), reverse=True)
        tiers = tuple(frozenset(j for j in targets if value[j] == v) for v in levels)
    else:
        tiers = (frozenset(targets),)
    state = PublicState(
        rules=rules,
        value=value,
        required=required,
        round=0,
        phase=Phase.DONE,
        epoch=0,
        open=frozenset(),
        deferred=frozenset(),
        closed=frozenset(),
        tiers=tiers,
        committed={},
        free=frozenset(range(n_uavs)),
        absent=frozenset(),
        fingerprint=hash(
            (str(rules.variant), rules.max_rejoins, rules.reading.name, value, required, n_uavs)
        ),
    )
    return _next_epoch(state, round_=0, epoch=0)


def round_bound(n_uavs: int, n_targets: int, rules: Rules | None = None) -> int:
    """Upper bound on the number of rounds of any run (module docstring)."""
    rules = rules or Rules()
    absences = n_uavs * (1 + rules.max_rejoins)
    epochs = n_targets * (n_targets + 1) // 2 + absences
    resignations = n_uavs * n_targets if rules.reading.resign else 0
    return epochs * (n_targets + 3 + 2 * n_uavs + resignations)


# --- what a UAV says ---------------------------------------------------------------


def _eligible_by_gain(gain_row: np.ndarray, options: Iterable[int]) -> list[int]:
    """Eligible ``options`` (finite, a > 0), best first: gain descending, then index."""
    return sorted(
        (j for j in options if math.isfinite(gain_row[j]) and gain_row[j] > 0.0),
        key=lambda j: (-gain_row[j], j),
    )


def eq20_bid(gain_row: np.ndarray, available: Iterable[int]) -> tuple[int | None, float]:
    """Step 2's bid: the best eligible available target and its Eq. 20 competitiveness.

    Parameters
    ----------
    gain_row : (N_t,) net gains a_kj of the UAV (NaN where infeasible).
    available : targets still without a spokesperson.

    Returns
    -------
    (target, C) with C = a_best cos(a_second / a_best) rounded to float32 (x = 0 with
    no second option), or (None, 0.0) when no available target is eligible.
    """
    ranked = _eligible_by_gain(gain_row, available)
    if not ranked:
        return None, 0.0
    best = ranked[0]
    x = gain_row[ranked[1]] / gain_row[best] if len(ranked) > 1 else 0.0
    return best, _float32(gain_row[best] * math.cos(x))


def competitiveness(gain_row: np.ndarray, options: Iterable[int]) -> dict[int, float]:
    """The ``vector`` variant's C_kj over the eligible ``options`` of one UAV (step 2).

    Parameters
    ----------
    gain_row : (N_t,) net gains a_kj of the UAV (NaN where infeasible).
    options : candidate target indices (open targets).

    Returns
    -------
    dict target -> C_kj (float32 values), only for eligible targets (finite, a_kj > 0):
    Eq. 20 for the best target, x = 1 for the others.
    """
    eligible = _eligible_by_gain(gain_row, options)
    result = {}
    for rank, j in enumerate(eligible):
        # The best alternative to j is the UAV's best target, or its second best for the best.
        other = eligible[1] if rank == 0 and len(eligible) > 1 else eligible[0]
        x = 0.0 if other == j else min(1.0, gain_row[other] / gain_row[j])
        result[j] = _float32(gain_row[j] * math.cos(x))
    return result


def own_record(
    state: PublicState, uav: int, gain_row: np.ndarray, rejoin: Iterable[int] = ()
) -> Record | None:
    """The record ``uav`` publishes in the current round, or None if it is not a speaker.

    Uses only the public state and the UAV's own gain row. ``rejoin`` lists the
    absent UAVs whose :class:`JoinRequest` the author has heard; only those the state
    can still readmit are copied into the record.
    """
    if uav not in state.speakers:
        return None
    asks = tuple(
        sorted(
            k
            for k in set(rejoin)
            if k in state.absent
            and k not in state.pending_rejoin
            and state.rejoined.get(k, 0) < state.rules.max_rejoins
        )
    )
    r = state.round
    if state.phase is Phase.BID:
        options = sorted(state.available - state.resigned.get(uav, frozenset()))
        target, score = eq20_bid(gain_row, options)
        offers = ()
        if state.rules.reading.invite is Invite.ELIGIBLE and target is not None:
            offers = tuple(
                (j, c) for j, c in sorted(competitiveness(gain_row, options).items()) if j != target
            )
        return Bid(uav, r, target, score, asks, offers)
    if state.phase is Phase.INFO:
        scores = competitiveness(gain_row, sorted(state.open))
        return Competitiveness(uav, r, tuple(sorted(scores.items())), asks)
    if state.phase is Phase.INVITE:
        target = next(j for j in state.inviting if state.spokes[j] == uav)
        need = state.required[target] - _team_size(state, target)
        return Invitation(uav, r, target, state.candidates[target][:need], asks)
    if state.phase is Phase.REPLY:
        offers = sorted(j for j, team in state.invitations.items() if uav in team)
        # A gain can have become NaN since the bid (fresh information: the target slipped
        # out of reach): such an offer ranks last; a reply accepts one offer all the same.
        accepted = min(
            offers, key=lambda j: (-gain_row[j] if math.isfinite(gain_row[j]) else math.inf, j)
        )
        return Reply(uav, r, accepted, tuple(j for j in offers if j != accepted), asks)
    target = next(j for j, team in state.confirming.items() if uav in team)
    return Confirm(uav, r, target, asks)


# --- the transition ------------------------------------------------------------------


def advance(
    state: PublicState, records: Mapping[int, Record], present: int | None = None
) -> PublicState:
    """Apply one round: the records received for it -> the next public state.

    Parameters
    ----------
    state : the state of the round.
    records : uav -> record. Records from UAVs the round did not expect, or of the
        wrong kind or round, are ignored.
    present : bit mask of the speakers accounted for (default: those with a valid
        record). In a BID round a copy may hold only the records that can matter
        (:func:`bid_table`: the best K bids per target and every "no bid") and still
        know that the others spoke; every speaker not present is found absent.

    Returns
    -------
    The next state. Its fingerprint is derived from this state's and ``present``,
    which fix the result (a BID round uses only the :func:`bid_table` of the
    present speakers' bids), so equal inputs give equal fingerprints on every copy.
    """
    if state.done:
        return state
    kind = _RECORD_FOR_PHASE[state.phase]
    valid = {
        k: r
        for k, r in records.items()
        if k in state.speakers and isinstance(r, kind) and r.round == state.round
    }
    present_mask = mask_of(valid) if present is None else present & state.speaker_mask
    if mask_of(valid) & ~present_mask:
        raise ValueError("a record was given for a speaker that is not present")
    fingerprint = hash((state.fingerprint, state.round, present_mask))
    missing = state.speakers - frozenset(bits(present_mask))
    asks = {k for r in valid.values() for k in r.rejoin}
    readmit = frozenset(
        k for k in asks if k in state.absent and state.rejoined.get(k, 0) < state.rules.max_rejoins
    )
    if missing or readmit - state.pending_rejoin:
        state = replace(
            state,
            absent=state.absent | missing,
            free=state.free - missing,
            absent_this_epoch=state.absent_this_epoch or bool(missing),
            pending_rejoin=state.pending_rejoin | readmit,
        )
    step = {
        Phase.BID: _after_bid,
        Phase.INFO: _after_info,
        Phase.INVITE: _after_invite,
        Phase.REPLY: _after_reply,
        Phase.CONFIRM: _after_confirm,
    }[state.phase]
    return replace(step(state, valid), fingerprint=fingerprint)


def bid_depth(required: Sequence[int]) -> int:
    """K = sum N_j: how many bids per target a BID round keeps (module docstring)."""
    return int(sum(required))


def bid_table(
    state: PublicState, bids: Iterable[Record]
) -> tuple[dict[int, list[Bid]], frozenset[int]]:
    """The bids that can matter, and who has nothing to bid on.

    Parameters
    ----------
    state : a state in phase BID.
    bids : records of its round (records of other rounds are ignored).

    Returns
    -------
    (table, passes): per available target the best K bids on it (K = :func:`bid_depth`),
    best first by (score desc, UAV asc); and the UAVs whose record is no bid (a bid on a
    target that is not available counts as none).
    """
    depth = bid_depth(state.required)
    available = state.available
    table: dict[int, list[Bid]] = {}
    passes = set()
    for record in bids:
        if not isinstance(record, Bid) or record.round != state.round:
            continue
        if record.target in available:
            table.setdefault(record.target, []).append(record)
        else:
            passes.add(record.uav)
    for offers in table.values():
        offers.sort(key=lambda b: (-b.score, b.uav))
        del offers[depth:]
    return table, frozenset(passes)


def _after_bid(state: PublicState, records: Mapping[int, Bid]) -> PublicState:
    table, passes = bid_table(state, records.values())
    reading = state.rules.reading
    spokes = dict(state.spokes)
    ranking = dict(state.ranking)
    resigned = dict(state.resigned)
    winners = {j: ordered[0].uav for j, ordered in table.items()}
    elected_now = frozenset(winners.values())
    for j, ordered in table.items():
        if reading.invite is Invite.ELIGIBLE:
            ranked = _eligible_ranking(j, ordered, records.values(), bid_depth(state.required))
        else:
            ranked = tuple(b.uav for b in ordered[1:])
        if reading.resign:
            others = [k for k in ranked if k not in elected_now]
            if len(others) < state.required[j] - 1:
                # It cannot fill j this epoch: it resigns and competes on (module docstring).
                k = winners.pop(j)
                resigned[k] = resigned.get(k, frozenset()) | {j}
                continue
        spokes[j] = winners[j]
        ranking[j] = ranked
    # A UAV with nothing left to bid on stops competing (what is available only shrinks);
    # every other one that did not win (or resigned) bids again.
    contending = (state.contending & state.free) - set(winners.values()) - passes
    state = replace(
        state,
        spokes=spokes,
        ranking=ranking,
        elected=spokes,
        resigned=resigned,
        contending=frozenset(contending),
        round=state.round + 1,
    )
    if table and contending and state.available:
        return state  # another BID round
    return _invite_or_confirm(state)


def _eligible_ranking(
    target: int, ordered: Sequence[Bid], records: Iterable[Bid], depth: int
) -> tuple[int, ...]:
    """Reading ``invite-eligible``: the ranking of ``target``, the bids on it (``ordered``,
    its winner first) and the offers for it of the round's other bids, by C desc then UAV,
    winner left out, ``depth - 1`` long (as the bids alone: module docstring, "Why K bids").
    """
    entries = [(b.score, b.uav) for b in ordered[1:]]
    entries += [
        (c, r.uav)
        for r in records
        if isinstance(r, Bid) and r.target != target
        for j, c in r.offers
        if j == target
    ]
    entries.sort(key=lambda e: (-e[0], e[1]))
    return tuple(k for _, k in entries[: depth - 1])


def _after_info(state: PublicState, records: Mapping[int, Competitiveness]) -> PublicState:
    records = {k: r for k, r in records.items() if k in state.free}
    scores = {k: r.table for k, r in records.items()}
    # Every UAV eligible for j by competitiveness (ties: lower UAV), once per epoch.
    ranking = {
        j: tuple(
            sorted((k for k, s in scores.items() if j in s), key=lambda k, j=j: (-scores[k][j], k))
        )
        for j in state.open
    }
    open_ = set(state.open)
    closed = set(state.closed)
    for j in sorted(open_):
        if len(ranking[j]) < state.required[j]:
            open_.discard(j)
            closed.add(j)
    if not open_:
        return _next_epoch(
            replace(state, open=frozenset(), closed=frozenset(closed), elected={}),
            state.round + 1,
            state.epoch + 1,
        )
    preferences = {k: r.preference for k, r in records.items()}
    spokes = elect_spokespersons(scores, open_, preferences)
    ranking = {j: tuple(k for k in ranking[j] if k != spokes[j]) for j in spokes}
    state = replace(
        state,
        open=frozenset(open_),
        closed=frozenset(closed),
        scores=scores,
        ranking=ranking,
        spokes=spokes,
        elected=spokes,
        round=state.round + 1,
    )
    return _invite_or_confirm(state)


def _after_invite(state: PublicState, records: Mapping[int, Invitation]) -> PublicState:
    invitations = {}
    for j in state.inviting:
        record = records.get(state.spokes[j])
        if record is not None and record.target == j:
            allowed = set(state.candidates[j])
            invitations[j] = tuple(k for k in record.invitees if k in allowed)
    state = replace(state, invitations=invitations, round=state.round + 1)
    if not any(invitations.values()):
        return _confirm_or_end(state)
    return replace(state, phase=Phase.REPLY)


def _after_reply(state: PublicState, records: Mapping[int, Reply]) -> PublicState:
    members = {j: set(team) for j, team in state.members.items()}
    declined = {j: set(team) for j, team in state.declined.items()}
    for j, invitees in state.invitations.items():
        for k in invitees:
            record = records.get(k)
            if record is not None and record.accepted == j:
                members.setdefault(j, set()).add(k)
            else:
                declined.setdefault(j, set()).add(k)
    state = replace(
        state,
        members={j: frozenset(t) for j, t in members.items()},
        declined={j: frozenset(t) for j, t in declined.items()},
        invitations={},
        round=state.round + 1,
    )
    return _invite_or_confirm(state)


def _invite_or_confirm(state: PublicState) -> PublicState:
    if state.inviting:
        return replace(state, phase=Phase.INVITE)
    return _confirm_or_end(state)


def _confirm_or_end(state: PublicState) -> PublicState:
    """Step 6: ask every filled team to confirm, or end the epoch if none is filled."""
    filled = {
        j: frozenset({state.spokes[j]}) | state.members.get(j, frozenset())
        for j in sorted(state.spokes)
        if state.spokes[j] in state.free and _team_size(state, j) == state.required[j]
    }
    if not filled:
        return _end_epoch(state, committed_now={})
    return replace(state, phase=Phase.CONFIRM, confirming=filled)


def _after_confirm(state: PublicState, records: Mapping[int, Confirm]) -> PublicState:
    confirmed = {
        j: team
        for j, team in state.confirming.items()
        if all(k in records and records[k].target == j for k in team)
    }
    return _end_epoch(replace(state, round=state.round + 1), committed_now=confirmed)


def _end_epoch(state: PublicState, committed_now: Mapping[int, frozenset[int]]) -> PublicState:
    """Step 7: commit confirmed teams, release the rest, re-offer, defer or close."""
    committed = dict(state.committed)
    committed.update(committed_now)
    taken = frozenset().union(*committed_now.values())
    open_ = set(state.open) - committed_now.keys()
    deferred = set(state.deferred)
    closed = set(state.closed)
    if state.rules.reading.passes is Passes.SINGLE:
        if not state.absent_this_epoch:
            closed |= open_  # offered once: what this epoch left unfilled stays so
            open_.clear()
    elif committed_now:
        open_ |= deferred
        deferred.clear()
    elif not state.absent_this_epoch and open_:
        if state.rules.reading.set_aside is SetAside.MOST_MISSING:
            missing = {j: state.required[j] - _team_size(state, j) for j in open_}
            aside = max(open_, key=lambda j: (missing[j], -state.value[j], j))
        else:
            aside = max(open_, key=lambda j: (-state.value[j], j))
        open_.discard(aside)
        (deferred if open_ else closed).add(aside)
    state = replace(
        state,
        committed=committed,
        free=state.free - taken,
        open=frozenset(open_),
        deferred=frozenset(deferred),
        closed=frozenset(closed),
    )
    return _next_epoch(state, state.round, state.epoch + 1)


def _next_epoch(state: PublicState, round_: int, epoch: int) -> PublicState:
    """Readmit requested UAVs, open the next epoch's targets, or finish."""
    free, absent, rejoined = state.free, state.absent, dict(state.rejoined)
    for k in state.pending_rejoin:
        rejoined[k] = rejoined.get(k, 0) + 1
    free, absent = free | state.pending_rejoin, absent - state.pending_rejoin
    open_, deferred, tiers = state.open, state.deferred, state.tiers
    if not open_ and deferred:
        open_, deferred = deferred, frozenset()
    while not open_ and tiers:
        open_, tiers = tiers[0], tiers[1:]
    if open_ and free:
        phase = Phase.BID if state.rules.variant is Variant.PAPER else Phase.INFO
        closed = state.closed
    else:
        phase = Phase.DONE
        closed = state.closed | open_ | deferred | frozenset().union(*tiers)
        open_, deferred, tiers = frozenset(), frozenset(), ()
    return replace(
        state,
        round=round_,
        phase=phase,
        epoch=epoch,
        open=open_,
        deferred=deferred,
        closed=closed,
        tiers=tiers,
        free=free,
        absent=absent,
        rejoined=rejoined,
        pending_rejoin=frozenset(),
        absent_this_epoch=False,
        contending=free if phase is Phase.BID else frozenset(),
        resigned={},
        scores={},
        spokes={},
        ranking={},
        members={},
        declined={},
        invitations={},
        confirming={},
    )


# --- local computations on the public state ---------------------------------------


def elect_spokespersons(
    scores: Mapping[int, Mapping[int, float]],
    open_targets: Iterable[int],
    preferences: Mapping[int, Sequence[int]] | None = None,
) -> dict[int, int]:
    """The ``vector`` variant's local competition: the spokesperson of every open target.

    Parameters
    ----------
    scores : uav -> (target -> C_kj), the INFO records of one epoch.
    open_targets : targets competed for.
    preferences : optional uav -> its targets sorted by (C desc, index), if known.

    Returns
    -------
    dict target -> spokesperson UAV, for every open target that draws a bid.
    """
    open_set = set(open_targets)
    if preferences is None:
        preferences = {k: sorted(s, key=lambda j, s=s: (-s[j], j)) for k, s in scores.items()}
    prefs = preferences
    # A pointer walks each UAV's preference past targets that are closed or got a
    # spokesperson, so the whole election is O(N_u * N_t).
    pointer = dict.fromkeys(prefs, 0)
    owner: dict[int, int] = {}
    contenders = sorted(prefs)
    while contenders:
        bids: dict[int, tuple[float, int]] = {}
        still = []
        for k in contenders:
            p, i = prefs[k], pointer[k]
            while i < len(p) and (p[i] in owner or p[i] not in open_set):
                i += 1
            pointer[k] = i
            if i == len(p):
                continue
            still.append(k)
            j = p[i]
            bid = (scores[k][j], -k)
            if j not in bids or bid > bids[j]:
                bids[j] = bid
        if not bids:
            break
        winners = set()
        for j, (_, neg_k) in bids.items():
            owner[j] = -neg_k
            winners.add(-neg_k)
        contenders = [k for k in still if k not in winners]
    return owner


def _team_size(state: PublicState, j: int) -> int:
    if j not in state.spokes or state.spokes[j] not in state.free:
        return 0
    return 1 + len(state.members.get(j, ()))


# --- the reference solver ---------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceResult:
    """Outcome of :func:`solve_reference`.

    ``assignment[k]`` is UAV k's target index or None; ``rounds`` and ``epochs``
    count what the protocol needs on a perfect network; ``records`` lists every
    record of the run, round by round (what must cross the network at the least).
    """

    assignment: Assignment
    rounds: int
    epochs: int
    closed: frozenset[int]
    records: tuple[tuple[Record, ...], ...]


def solve_reference(problem: AllocationProblem, rules: Rules | None = None) -> ReferenceResult:
    """DCSDM with perfect, instantaneous information.

    Runs the rounds of this module with every UAV's record in hand, which is the
    decision the protocol agents must reach on a perfect channel.

    Parameters
    ----------
    problem : the gains, feasibility, values and required counts.
    rules : the variant and rejoin budget (default :class:`Rules`).

    Returns
    -------
    ReferenceResult
    """
    rules = rules or Rules()
    state = initial_state(problem.value, problem.required, problem.n_uavs, rules)
    bound = round_bound(problem.n_uavs, problem.n_targets, rules)
    rounds: list[tuple[Record, ...]] = []
    while not state.done:
        if state.round > bound:  # pragma: no cover - the proof says this cannot happen
            raise RuntimeError(f"DCSDM exceeded its round bound {bound}")
        records = {k: own_record(state, k, problem.gain[k]) for k in sorted(state.speakers)}
        rounds.append(tuple(records.values()))
        state = advance(state, records)
    return ReferenceResult(
        assignment=assignment_of(state, problem.n_uavs),
        rounds=state.round,
        epochs=state.epoch,
        closed=state.closed,
        records=tuple(rounds),
    )


def assignment_of(state: PublicState, n_uavs: int) -> Assignment:
    """The committed targets of a public state as an assignment tuple."""
    result: list[int | None] = [None] * n_uavs
    for j, team in state.committed.items():
        for k in team:
            result[k] = j
    return tuple(result)
