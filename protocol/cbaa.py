"""The consensus-based auction (CBAA, Choi, Brunet & How 2009) over target slots.

CBAA is the standard distributed baseline for single-assignment task allocation:
agents alternate an *auction phase* (bid on the best task one can win) and a
*consensus phase* (agree with one's neighbours on the winning bids by a maximum),
and with consistent scores it converges to the centralised sequential-greedy
assignment. Here the tasks are the *slots* of the targets. The module is the
baseline whole (the model, the wire format of a table, the agent and its reference),
a little over 600 lines that read best together.

The model
---------
Target j has N_j slots (slot numbers run target by target: T0's slots first, see
:func:`slot_targets`), each worth V_j / N_j. UAV k's score for every slot of j is
its net gain a_kj = ``problem.gain[k, j]``; it bids only on *eligible* targets
(feasible and a_kj > 0). Each UAV holds at most one slot. A bid is the pair
(a_kj, k) and bids are ordered by their *key* (a_kj, -k): the higher score wins,
equal scores go to the lower UAV number. An empty slot is below every bid.

Each agent keeps a table: per slot the winner it believes in and that winner's
bid. The rules, as the agent applies them:

1. **Consensus (on every message).** A message is the sender's whole table; the
   agent merges it slot by slot, keeping the entry with the greater key. This is
   a maximum, so merging is idempotent, commutative and associative: duplicated,
   reordered and delayed messages change nothing. If the agent's own slot now
   shows another winner it was *outbid*: it releases the slot.
2. **Auction (once per coalesced exchange, never after finishing).** An agent
   without a slot bids on the slot with the best score among those it can
   outbid (score above the winning bid, or equal to it with a lower UAV number);
   among equal scores the lower target number, and within a target the
   *lowest-numbered slot it can outbid*. A slot held by a weaker bidder counts as
   winnable, so a strong late bidder displaces a weak early one, who re-bids.
3. **Outcome (locally, from the agent's own table).** A target counts only if all
   of its slots have a winner; the members of a partly filled target are left
   unassigned (:func:`filled_assignment`).

Why the bids end at the greedy solution. Entries only ever increase, and a full
snapshot that shows UAV k on a new slot also shows its old slot taken by a
stronger bidder, so no table ever lists one UAV on two slots. (A table split over
frames breaks that for a while: a run can show UAV k on its new slot before, or without,
the run that shows its old slot taken. The view then counts k on its latest slot,
:func:`filled_assignment`; the missing run repairs the table when it arrives.) By induction over
the picks of :func:`sequential_greedy` (greedy pick k is locked into every table
within k * D exchanges, D = diameter of the communication graph), every agent's
table equals the greedy table after at most ``K * D`` rounds of synchronous
exchange, K = number of greedy picks <= min(N_u, S) <= S = sum_j N_j slots: the
*slots x diameter* bound, tested with a synchronous-rounds harness (which also
shows K * D is attained: one slot, best bidder at the end of a line). Choosing the
lowest outbiddable slot keeps each target's slots sorted by key, so the converged
table (not just the set of winners) is unique.

Messages and traffic
--------------------
One message kind, :class:`BidTable`: the sender's table, or a run of its slots
when the whole table does not fit in one frame (``mtu_bytes``; partial tables merge
slot by slot like whole ones). Encoding (little-endian, no padding): kind u8 (top
bit: probe), sender u16, first slot u16, slot count u16, then per slot the winner
u16 (0xFFFF = none) and the bid as float64 -- 7 + 10 s bytes for s slots. The bid
travels at full precision because ties are decided by exact equality of scores.

Tables go to neighbours only (``Transmit(destination=None, hops=1)``); a
consensus exchange costs O(N) transmissions (one broadcast per agent whose
table changed) of O(S) bytes each. An agent broadcasts

* at start, if it placed a bid;
* ``coalesce_s`` after its table changed (every merge and its own re-bid within
  the delay go out as one broadcast);
* ``coalesce_s`` after it received a table lacking something it holds, or a
  *probe* (an *answer*: it repairs a neighbour that missed earlier broadcasts, or
  tells a prober what it holds);
* ``repeats`` more times, ``rebroadcast_s`` apart, after each broadcast that
  carried a change (recovers losses without periodic traffic);
* a probe when it is ready to commit (below).

With nothing new, an agent is silent: a converged swarm falls quiet, and a
simulator that waits for "nothing in flight" ends. An agent never queues a table
behind its own: while its radio is busy a broadcast waits, and the table as it is
when the radio frees goes then (``on_transmitted``), so a slow radio carries the
freshest table rather than a backlog of stale ones.

Termination: commit on local consensus
---------------------------------------
CBAA's consensus rule is that the tables agree. An agent therefore commits
(``finished``, its ``decision`` frozen) only when its table has been unchanged
for ``settle_s`` *and* every neighbour it knows has, since the agent's last
change, sent a table equal to its own. When ``settle_s`` passes without that
evidence it probes (broadcasts its table with the probe flag, which every
neighbour answers with its own) and waits ``settle_s / 2`` again; a neighbour
that leaves ``probes`` probes in a row unanswered is taken to be gone (dead or out
of range) and no longer waited for. A table that changes restarts the wait. In a
connected swarm whose tables all stopped changing, neighbours agreeing everywhere
means every table is the same. On a shared radio both waits are at least twice
the agent's MAXJITTER (``protocol.pacing``): an answer to a probe waits for the
probe's jitter and its own. ``max_time_s`` after its start an agent commits
regardless, on every channel: that bound is what makes every run end, and a swarm
cut short by it is reported as not converged when its tables still differ.

Before an agent commits, ``decision`` is None (it has promised nothing); after,
it is the outcome (rule 3) of its table at that moment, and stays so. It then stops
bidding (a later outbid is noted but not acted on, so a UAV that committed too
early can leave its view and its decision apart; the simulator reports it) but
keeps merging, answering and re-broadcasting changes, so the agents still
deciding converge. ``view`` is always the outcome of the current table.

Scores are those of the auction's start
---------------------------------------
A UAV that flies on while it talks sees its gains move, but CBAA's agreement rests on
consistent scores: a table keeps the greatest bid ever made on each slot, so a UAV that
re-bid with a score read later would set a bid of one instant against bids of another. A
re-bid on a score that has moved can outbid a standing bid that was greater when it was
made; the displaced UAV re-bids on its own moved score, and the auction churns instead
of settling. (Measured on the medium study's ``random:50x5:0`` at 50 m,
``analysis.medium``: with a score read at each bid, 8,113 frames and a disagreement
after 15.8 s; with the scores of the start, 1,234 frames and agreement at 2.6 s.) As
CBBA does between its replans, an agent therefore bids with the gain row it starts with,
``problem.gain[uav]``. Fresh information (``netsim.swarm.mobility``) is DCSDM's: each of its
rounds is decided on the records of that round alone, so a record may carry the gains of
its own instant.

Knobs (:class:`CbaaConfig`, seconds of simulated time)
------------------------------------------------------
``coalesce_s`` = 0.002, ``rebroadcast_s`` = 0.05, ``repeats`` = 3,
``settle_s`` = 1.0, ``probes`` = 3, ``max_time_s`` = 20.0.

Notes emitted: ``bid`` (the agent claims a slot), ``outbid`` (it lost its slot),
``commit`` (it finished; the text names its frozen decision).

Knowledge: an agent reads only its own gain row ``problem.gain[uav]``, the
targets' public data (N_j, ids) and the roster (size, ids); it never reads another
UAV's row (it does not keep the problem).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from protocol.base import Action, Message, Note, SetTimer, Transmit
from protocol.pacing import Pacer, PacingConfig
from protocol.problem import AllocationProblem, Assignment

SEND_TIMER = "send"
REPEAT_TIMER = "repeat"
SETTLE_TIMER = "settle"
JITTER_TIMER = "jitter"

_HEADER = struct.Struct("<BHHH")  # kind (top bit: probe), sender, first slot, slot count
_SLOT = struct.Struct("<Hd")  # winner (0xFFFF = none), bid
_NO_WINNER_CODE = 0xFFFF


def slot_targets(required: Sequence[int] | np.ndarray) -> tuple[int, ...]:
    """Target index of every slot: target j owns N_j consecutive slots, T0's first.

    Parameters
    ----------
    required : N_j per target (each >= 1).

    Returns
    -------
    tuple of length sum N_j; entry s is the target of slot s.
    """
    return tuple(j for j, n in enumerate(required) for _ in range(int(n)))


def filled_assignment(
    winners: Sequence[int | None],
    slot_target: Sequence[int],
    n_uavs: int,
    bids: Sequence[float] | None = None,
) -> Assignment:
    """The assignment a slot table stands for, dropping partly filled targets.

    Parameters
    ----------
    winners : winning UAV index per slot (``None``: empty).
    slot_target : target index per slot, as :func:`slot_targets` gives.
    n_uavs : roster size.
    bids : the winning bid per slot. An agent's table can list one UAV on two slots
        while it lacks a run of slots (a table split over frames, one of them lost:
        the run that shows the UAV's old slot taken): given the bids, the UAV counts on
        the slot of its lowest bid (its latest: a UAV bids again only when outbid, on an
        option it ranks lower) and its other slots count as empty. Without them such a
        table is an error.

    Returns
    -------
    One entry per UAV: its target if every slot of that target has a winner, else
    ``None``.

    Raises
    ------
    ValueError if the lengths differ, a winner is not a UAV index, or (without
    ``bids``) a UAV holds two slots.
    """
    if len(winners) != len(slot_target):
        raise ValueError(f"winners has {len(winners)} slots, slot_target {len(slot_target)}")
    if bids is not None:
        latest: dict[int, int] = {}
        for s, k in enumerate(winners):
            if k is not None and (k not in latest or bids[s] < bids[latest[k]]):
                latest[k] = s
        winners = [k if k is None or latest[k] == s else None for s, k in enumerate(winners)]
    full = set(slot_target)
    for k, j in zip(winners, slot_target, strict=True):
        if k is None:
            full.discard(j)
    out: list[int | None] = [None] * n_uavs
    seen: set[int] = set()
    for k, j in zip(winners, slot_target, strict=True):
        if k is None:
            continue
        if not 0 <= k < n_uavs:
            raise ValueError(f"winner {k} is not a UAV index in [0, {n_uavs})")
        if k in seen:
            raise ValueError(f"UAV index {k} holds two slots")
        seen.add(k)
        if j in full:
            out[k] = j
    return tuple(out)


def sequential_greedy(problem: AllocationProblem) -> tuple[int | None, ...]:
    """The centralised sequential-greedy slot table, CBAA's fixed point.

    Repeatedly give the best remaining eligible (UAV, target) pair -- highest net
    gain, then lower UAV index, then lower target index -- among unassigned UAVs
    and targets with an open slot, to that target's lowest open slot.

    Parameters
    ----------
    problem : the allocation problem (all rows are read: this is centralised).

    Returns
    -------
    Winning UAV index per slot (``None``: empty), slots as in :func:`slot_targets`.
    Pass it to :func:`filled_assignment` for the assignment.
    """
    slot_target = slot_targets(problem.required)
    winners: list[int | None] = [None] * len(slot_target)
    open_slots = {j: [s for s, t in enumerate(slot_target) if t == j] for j in set(slot_target)}
    eligible = problem.eligible
    free = set(range(problem.n_uavs))
    while True:
        pairs = [
            (float(problem.gain[k, j]), -k, -j)
            for k in free
            for j in range(problem.n_targets)
            if eligible[k, j] and open_slots[j]
        ]
        if not pairs:
            return tuple(winners)
        _, neg_k, neg_j = max(pairs)
        winners[open_slots[-neg_j].pop(0)] = -neg_k
        free.discard(-neg_k)


@dataclass(frozen=True)
class CbaaConfig:
    """Timing knobs of the CBAA agent (seconds of simulated time).

    coalesce_s : delay between a change (or a lagging neighbour's message) and the
        broadcast that carries it; triggers within it share one broadcast. >= 0.
        Default 0.002.
    rebroadcast_s : spacing of the repeats after a changed broadcast. Default 0.05.
    repeats : number of such repeats (0: none; enough on a lossless channel).
        Default 3.
    settle_s : the agent commits once its table is unchanged this long and its
        neighbours agree (module docstring). Default 1.0.
    probes : unanswered probes in a row after which a neighbour is taken to be gone.
        Default 3.
    max_time_s : hard bound: the agent commits this long after its start at the
        latest. Default 20.0.
    pacing : jitter and pacing on a shared radio (``protocol.pacing``): every table
        then waits a jitter before it goes. Default: a radio of its own, nothing delayed.
    """

    coalesce_s: float = 0.002
    rebroadcast_s: float = 0.05
    repeats: int = 3
    settle_s: float = 1.0
    probes: int = 3
    max_time_s: float = 20.0
    pacing: PacingConfig = field(default_factory=PacingConfig)

    def __post_init__(self) -> None:
        if not self.coalesce_s >= 0.0:
            raise ValueError(f"coalesce_s must be >= 0, got {self.coalesce_s}")
        for name in ("rebroadcast_s", "settle_s", "max_time_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not isinstance(self.repeats, int) or self.repeats < 0:
            raise ValueError(f"repeats must be a non-negative integer, got {self.repeats!r}")
        if not isinstance(self.probes, int) or self.probes < 1:
            raise ValueError(f"probes must be a positive integer, got {self.probes!r}")


@dataclass(frozen=True)
class BidTable:
    """A run of a UAV's slot table: per slot the winner it believes in and the bid.

    Slots ``first .. first + len(winners) - 1``; ``winners[i]`` is a UAV index or
    ``None`` (empty slot, whose bid is 0.0). ``probe`` asks every neighbour to answer
    with its own table.
    """

    sender: int
    winners: tuple[int | None, ...]
    bids: tuple[float, ...]
    first: int = 0
    probe: bool = False

    def __post_init__(self) -> None:
        if len(self.winners) != len(self.bids):
            raise ValueError(f"{len(self.winners)} winners but {len(self.bids)} bids")

    @property
    def size_bytes(self) -> int:
        """Encoded size: 7-byte header plus 10 bytes (u16 winner, f64 bid) per slot."""
        return _HEADER.size + _SLOT.size * len(self.winners)


def slots_per_frame(mtu_bytes: int) -> int:
    """How many slots one :class:`BidTable` frame of at most ``mtu_bytes`` carries."""
    return max(1, (mtu_bytes - _HEADER.size) // _SLOT.size)


def _key(winner: int | None, bid: float) -> tuple[float, int]:
    """Order of entries: higher bid first, then lower UAV index; empty is lowest."""
    return (-math.inf, 0) if winner is None else (bid, -winner)


class _Peer:
    """What an agent knows of one neighbour: agreement since its last change, probes."""

    __slots__ = ("agree", "gone", "unanswered")

    def __init__(self) -> None:
        self.agree = 0  # slots (bit mask) the neighbour sent equal to ours since our change
        self.unanswered = 0
        self.gone = False


def _choices(gain: np.ndarray) -> list[tuple[float, int]]:
    """Eligible targets (finite gain > 0) as (score, target), best first: score
    descending, then lower target index."""
    eligible = np.isfinite(gain) & (np.nan_to_num(gain, nan=0.0) > 0.0)
    options = [(float(gain[j]), int(j)) for j in np.flatnonzero(eligible)]
    return sorted(options, key=lambda c: (-c[0], c[1]))


class CbaaAgent:
    """One UAV running CBAA over target slots (see the module docstring).

    Parameters
    ----------
    uav : this UAV's index (0-based).
    problem : the agent reads only ``gain[uav]`` (its own row), ``required`` and
        ``target_ids`` (public target data) and ``n_uavs``/``uav_ids`` (roster).
    config : timing knobs (default :class:`CbaaConfig`).
    mtu_bytes : largest frame (default 1500); a table that does not fit is sent in
        runs of slots.

    Raises
    ------
    ValueError if ``uav`` is not a roster index or the roster does not fit the
    16-bit winner field.
    """

    def __init__(
        self,
        uav: int,
        problem: AllocationProblem,
        config: CbaaConfig | None = None,
        *,
        mtu_bytes: int = 1500,
        rng: np.random.Generator | None = None,
    ) -> None:
        if not 0 <= uav < problem.n_uavs:
            raise ValueError(f"uav must be in [0, {problem.n_uavs}), got {uav}")
        if problem.n_uavs >= _NO_WINNER_CODE:
            raise ValueError(f"n_uavs must be below {_NO_WINNER_CODE} for the u16 winner field")
        self.uav = uav
        self.config = config or CbaaConfig()
        self._choices = _choices(problem.gain[uav])
        self._slot_target = slot_targets(problem.required)
        self._slots_of = {
            j: [s for s, t in enumerate(self._slot_target) if t == j]
            for j in set(self._slot_target)
        }
        self._all_slots = (1 << len(self._slot_target)) - 1
        self._chunk = slots_per_frame(mtu_bytes)
        self._n_uavs = problem.n_uavs
        self._uav_ids = problem.uav_ids
        self._target_ids = problem.target_ids
        self._winners: list[int | None] = [None] * len(self._slot_target)
        self._bids: list[float] = [0.0] * len(self._slot_target)
        self._slot: int | None = None
        self._finished = False
        self._final: int | None = None
        self._deadline_s = 0.0
        self._send_armed = False
        self._changed = False  # table changed since the last broadcast
        self._repeats_left = 0
        self._probing = False  # the next broadcast asks for answers
        self._peers: dict[int, _Peer] = {}
        self._in_radio = 0  # frames handed to the radio and not yet on the air
        self._held = False  # a table waits for the radio
        self._pacer = Pacer(self.config.pacing, rng)
        self._jitter_armed = False  # a table waits for its jitter (shared radio only)

    # --- the Agent interface -------------------------------------------------------

    @property
    def decision(self) -> int | None:
        """The committed target: None until the agent commits, then frozen."""
        return self._final

    @property
    def finished(self) -> bool:
        return self._finished

    @property
    def winners(self) -> tuple[int | None, ...]:
        """This agent's belief of the winning UAV index per slot (``None``: empty)."""
        return tuple(self._winners)

    @property
    def view(self) -> tuple[int | None, ...]:
        """The agent's belief about the whole decision: the outcome of its table."""
        return filled_assignment(self._winners, self._slot_target, self._n_uavs, self._bids)

    @property
    def bids(self) -> tuple[float, ...]:
        """This agent's belief of the winning bid per slot (0.0 where empty)."""
        return tuple(self._bids)

    @property
    def knows_disagreement(self) -> bool:
        """Finished, and a neighbour's last table or its own frozen decision differs."""
        if not self._finished:
            return False
        disagree = any(p.agree != self._all_slots for p in self._peers.values() if not p.gone)
        return disagree or self._final != self.view[self.uav]

    def start(self, now_s: float) -> list[Action]:
        self._deadline_s = now_s + self.config.max_time_s
        actions = self._auction(now_s)
        if not self._changed:  # nothing worth a bid: stay silent until others speak
            return [self._settle_timer(now_s)]
        return actions + self._broadcast(now_s)

    def on_message(self, message: Message, now_s: float) -> list[Action]:
        if not isinstance(message, BidTable):
            raise TypeError(f"CBAA agent got a foreign message {type(message).__name__}")
        first, count = message.first, len(message.winners)
        if first < 0 or first + count > len(self._winners):
            raise ValueError(
                f"BidTable from UAV index {message.sender} covers slots {first}..."
                f"{first + count - 1}, the table has {len(self._winners)}"
            )
        if message.sender == self.uav:
            return []
        changed = lacking = False
        winners, bids = self._winners, self._bids
        end = first + count
        # Most tables a neighbour sends agree with ours slot for slot: two C-level
        # comparisons settle those, and within a table equal entries skip the key order.
        if tuple(winners[first:end]) != message.winners or tuple(bids[first:end]) != message.bids:
            for s, k, bid in zip(range(first, end), message.winners, message.bids, strict=True):
                w = winners[s]
                if k == w and (k is None or bid == bids[s]):
                    continue
                theirs, mine = _key(k, bid), _key(w, bids[s])
                if theirs > mine:
                    winners[s], bids[s] = k, bid
                    changed = True
                elif mine > theirs:
                    lacking = True
        actions: list[Action] = []
        if self._slot is not None and self._winners[self._slot] != self.uav:
            s, self._slot = self._slot, None
            by = self._winners[s]
            assert by is not None  # a slot entry never becomes empty again
            actions.append(
                Note(
                    "outbid",
                    f"{self._me()} outbid on {self._slot_name(s)} by UAV {self._uav_ids[by]}"
                    f" ({self._bids[s]:.1f})",
                )
            )
        peer = self._peers.setdefault(message.sender, _Peer())
        peer.unanswered, peer.gone = 0, False
        if changed:
            self._changed = True
            for other in self._peers.values():
                other.agree = 0
            if not self._finished:
                actions.append(self._settle_timer(now_s))
        chunk = ((1 << count) - 1) << first
        peer.agree = peer.agree | chunk if not lacking else peer.agree & ~chunk
        if (changed or lacking or message.probe) and not self._send_armed:
            self._send_armed = True
            actions.append(SetTimer(SEND_TIMER, self.config.coalesce_s))
        return actions

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        if key == SEND_TIMER:
            self._send_armed = False
            return self._auction(now_s) + self._broadcast(now_s)
        if key == REPEAT_TIMER:
            return self._repeat(now_s)
        if key == SETTLE_TIMER:
            return self._settle(now_s)
        if key == JITTER_TIMER:
            self._jitter_armed = False
            return self._transmit(now_s, jittered=True)
        raise ValueError(f"unknown timer {key!r}")

    # --- auction, broadcast, termination --------------------------------------------------

    def _auction(self, now_s: float) -> list[Action]:
        """Rule 2: if free and still deciding, claim the best slot it can outbid."""
        if self._finished or self._slot is not None:
            return []
        for score, j in self._choices:
            mine = (score, -self.uav)
            for s in self._slots_of[j]:
                if mine > _key(self._winners[s], self._bids[s]):
                    self._winners[s], self._bids[s] = self.uav, score
                    self._slot = s
                    self._changed = True
                    for peer in self._peers.values():
                        peer.agree = 0
                    note = Note("bid", f"{self._me()} bids {score:.1f} on {self._slot_name(s)}")
                    return [note, self._settle_timer(now_s)]
        return []

    def _broadcast(self, now_s: float) -> list[Action]:
        """Send the table; a broadcast carrying a change starts a cycle of repeats."""
        actions: list[Action] = self._transmit(now_s)
        if self._changed:
            self._changed = False
            self._repeats_left = self.config.repeats
            if self._repeats_left:
                actions.append(SetTimer(REPEAT_TIMER, self.config.rebroadcast_s))
        return actions

    def _repeat(self, now_s: float) -> list[Action]:
        if self._repeats_left == 0:
            return []
        self._repeats_left -= 1
        actions: list[Action] = self._transmit(now_s)
        if self._repeats_left:
            actions.append(SetTimer(REPEAT_TIMER, self.config.rebroadcast_s))
        return actions

    def on_transmitted(self, now_s: float) -> list[Action]:
        """The radio took our last frame: if a table waited for it, send it now (on a
        shared radio, after a jitter)."""
        self._in_radio -= 1
        if self._in_radio == 0:
            self._pacer.sent(now_s)
        if self._in_radio == 0 and self._held:
            self._held = False
            return self._transmit(now_s)
        return []

    def _transmit(self, now_s: float, *, jittered: bool = False) -> list[Action]:
        """The whole table, in runs of slots that fit one frame each.

        Never while earlier frames still wait for the radio: then the table (as it is
        by the time the radio is free) goes when it is, so a slow radio carries one
        table per agent at a time instead of a growing queue of stale ones. On a shared
        radio the table goes only after a jitter (``protocol.pacing``), as it is then.
        """
        if self._in_radio:
            self._held = True
            return []
        if self._pacer.active and not jittered:
            if self._jitter_armed:
                return []
            self._jitter_armed = True
            live = sum(not p.gone for p in self._peers.values())
            return [SetTimer(JITTER_TIMER, self._pacer.jitter_s(live))]
        self._pacer.handed(now_s)
        probe, self._probing = self._probing, False
        self._in_radio = -(-len(self._winners) // self._chunk)
        return [
            Transmit(
                BidTable(
                    self.uav,
                    tuple(self._winners[first : first + self._chunk]),
                    tuple(self._bids[first : first + self._chunk]),
                    first=first,
                    probe=probe,
                ),
                destination=None,
                hops=1,
            )
            for first in range(0, len(self._winners), self._chunk)
        ]

    def _settle_timer(self, now_s: float, wait_s: float | None = None) -> SetTimer:
        """(Re-)arm the one termination timer, capped at the deadline.

        On a shared radio the wait is at least the time a neighbour's answer can take
        (``Pacer.answer_floor_s``): a probe answered after our own jitter and the
        neighbour's must not count as unanswered, or a live neighbour is taken to be
        gone and the agent commits on a table the swarm has not settled."""
        wait_s = self.config.settle_s if wait_s is None else wait_s
        if self._pacer.active:
            live = sum(not p.gone for p in self._peers.values())
            wait_s = max(wait_s, self._pacer.answer_floor_s(live))
        return SetTimer(SETTLE_TIMER, max(min(wait_s, self._deadline_s - now_s), 0.0))

    def _settle(self, now_s: float) -> list[Action]:
        """The table has been stable: commit if the neighbours agree, else probe them."""
        if self._finished:
            return []
        if now_s < self._deadline_s:
            waiting = [p for p in self._peers.values() if not p.gone and p.agree != self._all_slots]
            for peer in waiting:
                peer.unanswered += 1
                peer.gone = peer.unanswered > self.config.probes
            if any(not p.gone for p in waiting):
                self._probing = True
                return [*self._transmit(now_s), self._settle_timer(now_s, self.config.settle_s / 2)]
        return self._finish()

    def _finish(self) -> list[Action]:
        self._final = self._outcome()
        self._finished = True
        if self._final is not None:
            text = f"{self._me()} commits to T{self._target_ids[self._final]}"
        elif self._slot is not None:
            j = self._slot_target[self._slot]
            text = f"{self._me()} commits to no target: T{self._target_ids[j]} is partly filled"
        else:
            text = f"{self._me()} commits to no target"
        return [Note("commit", text)]

    # --- helpers ----------------------------------------------------------------------------

    def _outcome(self) -> int | None:
        return self.view[self.uav]

    def _me(self) -> str:
        return f"UAV {self._uav_ids[self.uav]}"

    def _slot_name(self, s: int) -> str:
        j = self._slot_target[s]
        return (
            f"T{self._target_ids[j]} slot {s - self._slots_of[j][0] + 1}/{len(self._slots_of[j])}"
        )
