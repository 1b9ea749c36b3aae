"""The DCSDM protocol agent: one UAV's side of the rounds of ``protocol.dcsdm``.

Each agent keeps its own copy of the public state and advances it with
:func:`protocol.dcsdm.advance` whenever it has accounted for every speaker of the
current round, or when the round's timer expires (missing speakers become absent).
The agent knows only its own gain row, the targets' public data (V_j, N_j, ids) and
the roster size; it learns everything else from frames (``protocol.gossip``). Its knobs
are :class:`~protocol.dcsdm_config.DcsdmConfig`, the rule of who relays is
:mod:`protocol.relay`, and what it remembers of rounds and neighbours is
:mod:`protocol.dcsdm_memory`.

When it sends
-------------
Frames go to neighbours only (``Transmit(hops=1)``) and every agent forwards what
it learns, so a round's records flood the swarm. An agent builds a frame at the
moment its radio can take one, never queues a second behind it (it waits for
``on_transmitted``), and puts in it what is worth sending *now*:

* **push**: records of the rounds it has entered that it holds and has never sent
  (its own at round entry; in a BID round only bids that can matter),
  ``forward_delay_s`` after learning something, so that what arrives together
  leaves together: a flood, each record leaving each UAV once. (Skipping the first
  push of a record that every neighbour already advertised would save frames, but an
  agent knows only the neighbours it has heard, so it cannot tell "every
  neighbour".) Each pushed record is repeated once, a round trip later, unless every
  neighbour heard in its round has it by then. A summary that grew without new
  records (a BID round's coverage) waits half a round trip for more growth before it
  is worth a frame.
* **pull**: it broadcasts its summary with the flag ``pull`` a round trip after a
  neighbour's summary showed records of its round that it lacks, if it still lacks
  them (another neighbour's push may have been on its way), and, while its round is
  incomplete, every retransmission timeout (RTO); the RTO follows measured round
  trips (the time until a neighbour's summary shows the agent's own record), is at
  least ``min_rto_s`` and doubles after a pull that brought nothing (twice at most,
  and never beyond ``max_rto_s`` or an eighth of the round timeout or of
  ``patience_s``): a congested channel, whose queues show in the round trips, is
  asked less often, not more;
* **answer**: to a neighbour's pull, or to a summary that still lacks records the
  agent sent more than a round trip ago (a lost frame, not one in flight), the
  records it lacks; a neighbour lagging behind gets its round and the rounds after
  it, from the agent's history, as far as they fit.

Who relays
----------
With ``relay="all"`` (the default) every agent forwards every record it learns: a
record leaves each UAV once, and on a dense range graph each UAV hears it from all its
neighbours (16 at 1,000 UAVs on the family's default graph). With ``relay="backbone"``
an agent forwards others' records only while it is a *relay*: when no connected set of
its neighbours of higher priority (more neighbours, then the higher index) reaches all
of its neighbours (:func:`covered_by_higher`, Wu and Dai's coverage condition). On one
graph the relays form a connected dominating set, so what they forward reaches every
UAV. An agent learns the graph from the *neighbour lists* its neighbours put in their
frames (whom they heard in the last ``neighbour_window_s`` or four RTOs, sent when it
changes and every half window). It relays while it lacks a neighbour's list, and for two
retransmission timeouts after it starts or first hears a new neighbour (until then
others may be unheard, and only it may reach them). A non-relay still sends its own records, pulls,
answers and final frames, but no other record and no summary that grew on its own; it
answers a pull only with its own record, unless the same pull comes again (the
puller's summary has not grown since its last one): then every neighbour answers, so a
UAV that a stale list left without a relay is not stranded. On ``random:300x30:0`` at
10 % loss about a third of the UAVs relay, and the decision takes half the frames
(52,525 rather than 103,008) and 1.50 s rather than 1.14 s.

On a shared radio
-----------------
Where neighbours share one channel (``DcsdmConfig.pacing``, set by the simulator for a
MAC other than ``none`` with the ``paced`` transport) every frame the agent asks for --
the first of a round, a forward, a pull, an answer, a final frame, and the one that
waited for a busy radio -- goes after ``forward_delay_s`` plus a jitter drawn from
``U[0, MAXJITTER]`` (RFC 5148), MAXJITTER growing with the neighbours heard and the
airtime the agent measures of its own frames (``protocol.pacing``). Without it, UAVs
that enter a round together send together and, under ALOHA, every frame collides. The
timers that wait for a neighbour's answer (the round trip of repeats and checks, the
RTO, and through it the round timeout) are held at or above twice MAXJITTER: an answer
can take our jitter and the neighbour's. On a radio of its own (``mac = "none"``)
nothing of this applies and the agent sends as described above.

Records of rounds the agent has not reached are kept but not forwarded (their
state is unknown, so they could not be pruned). A record too large for one frame
goes as fragments (``protocol.gossip.Fragment``). Once finished, an agent sends
a final frame with the fingerprint of its decision (and repeats it
:data:`FINAL_REPEATS` times) and afterwards only answers pulls, so a converged
swarm falls silent.

Rounds, timeouts, absence
-------------------------
A round ends when the agent has accounted for every speaker, or after a *round
timeout* T in which nothing new of that round arrived (an inactivity timeout: a
slow network still delivering is waited for, a silent one is not), unless a
missing speaker was itself heard from within the last T (a new record of it, of
any round): it is then alive and behind -- on a long line the far end can enter a
round two network crossings after the near end -- or a neighbour's summary accounts
for it, or a neighbour is already past the round (its records exist; a lossy
channel is slow to deliver them): the wait is then extended, up to
``patience_s`` after the round began. T adapts to the
network: ``T = clip(max(round_timeout_s, timeout_multiple * slowest, 8 * RTO once a
round trip is measured, 8 * the jitter floor on a shared radio), round_timeout_s,
max_round_timeout_s)``, where *slowest* is the longest round seen to complete or, if
later, the longest after its start that a record of a speaker we had found absent
arrived: that timeout was spurious, and the next waits longer (the Eifel
algorithm's lesson, RFC 3522: learn from a timeout the network proved too short).
A round has at most N_u speakers, each new one re-arms the timeout and an extension
ends ``patience_s`` after the round began, so it lasts at most
``(N_u + 2) * max_round_timeout_s``, and the rounds are at most
:func:`protocol.dcsdm.round_bound` whatever is lost: every agent is finished within
:func:`decision_bound_s` of its start, alone in its component or not.

Branches. Frames name the state of their round by fingerprint, so a copy that
closed a round with a different set of speakers is recognised (it is on another
*branch*) and its records are never mixed into this one. When a neighbour's branch
left out speakers that this copy included -- the typical case: this UAV's own
record was lost to everyone and the others closed the round without it -- and the
agent is not finished, it recomputes the branch that leaves out both copies'
absentees (``_try_adopt``) from its own records and adopts it; every copy that
meets it does the same, so the swarm converges on one branch. (Leaving a speaker
out, not waiting for it, is the rule every copy can apply alone: including a record
needs the record. The price is that one impatient copy can cost a UAV its place
until the next epoch.) Every section carries its *lineage* (the state it
arose from and the speakers left out); a neighbour seen behind us on another branch
is sent ours for its round once, as a section with nothing else. A finished agent
answers only pulls from its own branch, so it also repeats to a straggler still
deciding on another branch the lineage of the round where the straggler's branch
left its own (the only one it can use, however far it went on alone), whenever the
straggler's frames reach it, a retransmission timeout apart and then at doubling
gaps: one lost section must not strand a UAV (one with two neighbours on a fading
channel once decided alone for 30 s). An agent that finds itself absent asks to
rejoin (its frames carry a join request); speakers copy the request into their
records and the state readmits it at the next epoch. Any other difference is
noted and makes ``knows_disagreement`` true; so does a neighbour's final frame
naming a different decision.

Notes emitted: ``bid``, ``spokesperson``, ``invite``, ``accept``, ``decline``,
``confirm``, ``commit``, ``release``, ``timeout``, ``adopt``, ``rejoin``, ``done``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from protocol.base import Action, Message, Note, SetTimer, Transmit
from protocol.dcsdm import (
    Phase,
    PublicState,
    assignment_of,
    bid_depth,
    bid_table,
    bits,
    initial_state,
    mask_of,
    own_record,
)
from protocol.dcsdm_config import MIN_TIMER_S as MIN_TIMER_S  # netsim's options read it here
from protocol.dcsdm_config import DcsdmConfig
from protocol.dcsdm_config import decision_bound_s as decision_bound_s  # the tests read it here
from protocol.dcsdm_memory import _BidTable, _Knowledge, _Neighbour
from protocol.dcsdm_records import Bid, Competitiveness, Confirm, Invitation, Record, Reply
from protocol.gossip import (
    DONE_BYTES,
    FRAME_HEADER_BYTES,
    JOIN_BYTES,
    SECTION_HEADER_BYTES,
    WIRE_MASK,
    Fragment,
    Frame,
    RttEstimator,
    Section,
    SharedRounds,
    fragment_count,
    list_bytes,
    summary_bytes,
)
from protocol.pacing import Pacer
from protocol.problem import AllocationProblem
from protocol.relay import Relay, covered_by_higher

FINAL_REPEATS = 2
"""How many more times a finished agent repeats its final frame (RTO, then 2 RTO, apart)."""


TIMER_SLACK_S = 1e-9
"""A timer re-armed for the rest of a wait shorter than this counts as expired: ``now +
rest`` can round back to ``now``, and the timer would fire again at the same instant, for
ever (a run livelocked so at 16.36 s, 32 million expiries in)."""


RELAY_REFRESH_S = 0.01
"""How long an agent's relay decision stands before it is made again, seconds: the
simulator's range links move in steps of this size."""


class DcsdmAgent:
    """One UAV running DCSDM (see the module docstring).

    It reads best whole, long as it is: it is one state machine whose handlers (a frame
    in, a timer, the radio free) share one set of fields, and each sending rule of the
    module docstring is read across all of them.

    Parameters
    ----------
    uav : this UAV's index.
    problem : the agent reads only ``gain[uav]`` (its own row) and the public target
        data (value, required, ids) and roster size.
    config : knobs (default :class:`DcsdmConfig`).
    shared : the run's :class:`~protocol.gossip.SharedRounds` (default: one of its
        own; sharing changes nothing but the cost).
    gains : ``gains(t_s)``, the UAV's gain row at time ``t_s``, read whenever it
        computes a record of its own (fresh information: the simulator's UAVs move
        while they talk); default: ``problem.gain[uav]`` throughout.
    rng : the agent's random generator, drawn from only for the jitter of a shared
        radio (``config.pacing``), where it is required.
    """

    def __init__(
        self,
        uav: int,
        problem: AllocationProblem,
        config: DcsdmConfig | None = None,
        shared: SharedRounds | None = None,
        gains: Callable[[float], np.ndarray] | None = None,
        rng: np.random.Generator | None = None,
    ) -> None:
        self.uav = uav
        self.config = config or DcsdmConfig()
        self._pacer = Pacer(self.config.pacing, rng)
        self._shared = shared if shared is not None else SharedRounds()
        self._gain = problem.gain[uav].copy()
        self._gains = gains
        self._n_uavs = problem.n_uavs
        self._uav_ids = problem.uav_ids
        self._target_ids = problem.target_ids
        self._depth = bid_depth(problem.required)
        self._state = initial_state(
            problem.value, problem.required, problem.n_uavs, self.config.rules
        )
        self._chain: dict[int, PublicState] = {self._state.round: self._state}
        self._present: dict[int, int] = {}
        self._know: dict[tuple[int, int], _Knowledge] = {}
        self._cur_state: PublicState | None = None  # the state ``_cur`` belongs to
        self._cur = _Knowledge()
        # (round, basis) -> bid table, for the current round and the one before (late
        # records of it still arrive). Older ones keep only (folded, mask), and are
        # rebuilt if records of their round still come.
        self._tables: dict[tuple[int, int], _BidTable] = {}
        self._old_tables: dict[tuple[int, int], tuple[int, int]] = {}
        self._pieces: dict[tuple[int, int, int], set[int]] = {}
        # Summaries not yet taken over: (round, basis) -> sender -> (covered, table), taken
        # over once we account for every bid of that table (``_take_summaries``).
        self._waiting: dict[tuple[int, int], dict[int, tuple[int, int]]] = {}
        self._fragments_out: list[Fragment] = []
        self._neighbours: dict[int, _Neighbour] = {}
        self._answers: dict[int, tuple[int, int, int]] = {}  # puller -> (round, basis, covered)
        self._push_rounds: set[int] = set()  # rounds of our branch with records to push
        self._lineage_sent: set[int] = set()  # rounds whose lineage we sent to a stray neighbour
        self._pushed_s: dict[int, float] = {}  # round -> last time we sent records of it
        # round -> [(time, records first sent then)]: each is repeated once, a round trip
        # later, unless every neighbour heard in that round has them by then.
        self._repeats: dict[int, list[tuple[float, int]]] = {}
        self._advertised: dict[int, int] = {}  # round of our branch -> summary last sent
        self._joins_heard: set[int] = set()
        self._joins_sent: set[int] = set()
        self._rtt = RttEstimator(
            self.config.resend_interval_s, self.config.min_rto_s, self.config.max_rto_s
        )
        self._probe: tuple[int, int, float] | None = None  # own record pushed: (round, basis, t)
        self._tx_busy = self._want = self._forward_armed = False
        self._repeat_armed = False
        self._summary_armed = False
        self._check_armed = False
        self._finals_left = 0
        self._pull_due = self._final_due = False
        self._round_start_s = 0.0
        self._progress_s = 0.0  # last time our round gained coverage (or began)
        self._rto_armed = False
        self._longest_round_s = 0.0
        self._started_s: dict[int, float] = {}  # round of our chain -> when we entered it
        self._late_s = 0.0  # the latest a record of a speaker we found absent arrived
        self._heard_s: dict[int, float] = {}  # UAV -> last time a new record of it arrived
        self._relay = True  # do we forward others' records ("Who relays")
        self._relay_s = -math.inf  # when that was last decided
        self._met_s = 0.0  # when we started, or first heard our newest neighbour
        self._listed: int | None = None  # the neighbour list we last sent, and when
        self._listed_s = -math.inf
        self.adoptions = 0
        """How often this agent adopted a neighbour's branch."""

    # --- the Agent interface -------------------------------------------------------

    @property
    def decision(self) -> int | None:
        return self._state.promised_target(self.uav)

    @property
    def finished(self) -> bool:
        return self._state.done

    @property
    def view(self) -> tuple[int | None, ...]:
        """The committed teams this agent believes in, as an assignment."""
        return assignment_of(self._state, self._n_uavs)

    @property
    def state(self) -> PublicState:
        """This agent's copy of the public state (read-only view for reports)."""
        return self._state

    @property
    def relaying(self) -> bool:
        """Does this agent forward others' records now (always, with ``relay="all"``)?"""
        return self._relay

    @property
    def knows_disagreement(self) -> bool:
        """True if a neighbour was last seen on another branch or with another decision."""
        return any(n.foreign for n in self._neighbours.values())

    def start(self, now_s: float) -> list[Action]:
        self._met_s = now_s
        return self._enter_round(now_s)

    def on_message(self, message: Message, now_s: float) -> list[Action]:
        return self.on_messages((message,), now_s)

    def on_messages(self, messages: Sequence[Message], now_s: float) -> list[Action]:
        """Take in every frame that arrived at ``now_s``, then react once.

        Equivalent to taking them one by one (records are kept by round and state, so
        the order does not matter), but the round bookkeeping and the decision to send
        run once for the batch.
        """
        state = self._state
        current = self._current()
        before = current.covered
        wanted = grew = False
        actions: list[Action] = []
        for message in messages:
            if not isinstance(message, Frame) or message.sender == self.uav:
                continue
            w, g = self._take_in(message, now_s, actions)
            wanted |= w
            grew |= g
        if self._state is state and not state.done:
            if self._complete():
                self._longest_round_s = max(self._longest_round_s, now_s - self._round_start_s)
                actions += self._finish_round(now_s)
            elif current.covered != before:
                self._rtt.reset()
                self._progress_s = now_s  # the queued RTO, when it fires, waits from here
                actions.append(SetTimer("round", self._timeout_s()))
        if wanted:
            actions += self._request_send()
        elif grew and not self._summary_armed and self._any_summary_news():
            # Only our summary grew: let it grow some more before it is worth a frame.
            self._summary_armed = True
            actions.append(SetTimer("summary", max(self.config.forward_delay_s, self._rtt_s() / 2)))
        return actions

    def _take_in(self, message: Frame, now_s: float, actions: list[Action]) -> tuple[bool, bool]:
        """Merge one frame; (something to send, our coverage grew)."""
        neighbour = self._neighbours.get(message.sender)
        if neighbour is None:
            neighbour = self._neighbours[message.sender] = _Neighbour()
            self._met_s = now_s
        self._heard_s[message.sender] = now_s
        neighbour.heard_s = now_s
        if message.neighbours is not None:
            neighbour.listed = mask_of(message.neighbours)
        neighbour.round, neighbour.basis = message.round, message.basis
        neighbour.done, neighbour.decision = message.done, message.decision
        wanted = grew = False
        for k in message.joins:
            if k not in self._joins_heard:
                self._joins_heard.add(k)
                wanted = True
        for section in message.sections:
            new, more = self._merge(section, message.sender, now_s)
            wanted |= new
            grew |= more
            if section.round == message.round and section.basis == message.basis:
                neighbour.covered = section.covered or 0
                neighbour.table = section.table
        for piece in message.fragments:
            wanted |= self._merge_piece(piece)
        actions += self._check_branch(message, neighbour, now_s)
        wanted |= self._lineage_due(neighbour, now_s) is not None
        self._sample_rtt(neighbour, now_s)
        again = False
        if message.pull:
            pulled = (message.round, message.basis, neighbour.covered)
            again, neighbour.pulled = pulled == neighbour.pulled, pulled
        if not neighbour.foreign and self._lacks(message, neighbour, now_s, again):
            self._answers[message.sender] = (message.round, message.basis, neighbour.covered)
            wanted = True
        if not self._check_armed and self._missing_from(neighbour):
            # It holds what we lack; another neighbour's push may still be on its way, so
            # look again a round trip later and ask then (not at the next timeout).
            self._check_armed = True
            actions.append(SetTimer("check", self._rtt_s()))
        return wanted, grew

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        if key == "forward":
            self._forward_armed = False
            return self._send_now(now_s)
        if key == "repeat":
            self._repeat_armed = False
            return self._request_send()
        if key == "check":
            self._check_armed = False
            if any(self._missing_from(n) for n in self._neighbours.values()):
                self._pull_due = True
                return self._request_send()
            return []
        if key == "summary":
            self._summary_armed = False
            return self._request_send() if self._any_summary_news() else []
        if key == "final":
            # The final frame tells stragglers the round is over elsewhere: say it again.
            if self._finals_left <= 0:
                return []
            self._finals_left -= 1
            self._final_due = True
            return [*self._request_send(), SetTimer("final", 2 * self._rto_s())]
        if key == "rto":
            self._rto_armed = False
            if self._state.done:
                return []
            wait_s = self._progress_s + self._rto_s() - now_s
            if wait_s > TIMER_SLACK_S:
                # Progress since it was armed: no pull yet. (Re-arming one timer later,
                # never earlier, leaves no dead expiry in the simulator's queue.)
                return self._arm_rto(wait_s)
            self._pull_due = True
            self._rtt.back_off()
            return [*self._arm_rto(self._rto_s()), *self._request_send()]
        if self._state.done:
            return []
        if key == "round":
            missing = bits(self._state.speaker_mask & ~self._current().covered)
            timeout_s = self._timeout_s()
            idle_s = now_s - self._progress_s
            if self._pacer.active and timeout_s - idle_s > TIMER_SLACK_S:
                # The timeout grew since it was armed (the jitter floor follows the airtime
                # measured meanwhile): the round has not been idle that long yet.
                return [SetTimer("round", timeout_s - idle_s)]
            if now_s - self._round_start_s < self.config.patience_s and (
                self._not_absent(missing, now_s, timeout_s)
            ):
                return [SetTimer("round", timeout_s)]
            names = ", ".join(f"UAV {self._uav_ids[k]}" for k in missing)
            note = Note(
                "timeout", f"round {self._state.round} ({self._state.phase}) absent: {names}"
            )
            return [note, *self._finish_round(now_s)]
        raise ValueError(f"unknown timer {key!r}")

    def on_transmitted(self, now_s: float) -> list[Action]:
        """The radio is free again: send what accumulated while it was busy (on a shared
        radio after a jitter, so that a backlog does not leave in a burst)."""
        self._tx_busy = False
        self._pacer.sent(now_s)
        if self._want:
            self._want = False
            return self._request_send() if self._pacer.active else self._send_now(now_s)
        return []

    # --- knowledge ---------------------------------------------------------------------

    def _know_of(self, round_: int, basis: int) -> _Knowledge:
        knowledge = self._know.get((round_, basis))
        if knowledge is None:
            knowledge = self._know[(round_, basis)] = _Knowledge()
        return knowledge

    def _current(self) -> _Knowledge:
        state = self._state
        if self._cur_state is not state:
            self._cur_state = state
            self._cur = self._know_of(state.round, state.fingerprint)
        return self._cur

    def _complete(self) -> bool:
        mask = self._state.speaker_mask
        return self._current().covered & mask == mask

    def _merge(self, section: Section, sender: int, now_s: float) -> tuple[bool, bool]:
        """Take in one section: (it brought records to forward, our coverage grew)."""
        self._shared.intern_section(section)
        key = (section.round, section.basis)
        knowledge = self._know.get(key)
        if knowledge is None:
            knowledge = self._know[key] = _Knowledge()
        before = knowledge.covered
        new = section.mask & ~knowledge.known
        state = self._state
        is_current = section.round == state.round and section.basis == state.fingerprint
        if new:
            for k in bits(new):
                self._heard_s[k] = now_s  # a new record of k: k was alive lately
            knowledge.known |= new
            knowledge.covered |= new
            if is_current:
                self._push_rounds.add(section.round)
                if state.phase is Phase.BID:
                    self._add_bids()
        if section.table is not None:
            news = section.covered & ~knowledge.covered
            if news:
                waiting = self._waiting.setdefault(key, {})
                held = waiting.get(sender)
                if held is None or held[0] & ~section.covered == 0:  # a summary only grows
                    waiting[sender] = (section.covered, section.table)
            if news or new:  # (new bids can let an earlier summary through)
                self._take_summaries(key, knowledge)
        grew = knowledge.covered != before
        if grew:
            ours = self._chain.get(section.round)
            if ours is not None and ours.fingerprint == section.basis:
                self._push_rounds.add(ours.round)  # our summary grew: news for our neighbours
                present = self._present.get(ours.round)
                if present is not None and knowledge.covered & ours.speaker_mask & ~present:
                    # A speaker we closed the round without had spoken: our timeout was
                    # too short for this network. Learn from it (Eifel's spurious timeout).
                    late_s = now_s - self._started_s[ours.round]
                    self._late_s = max(self._late_s, late_s)
        # A non-relay forwards no one's records: what it learned is no reason to send.
        return bool(new) and is_current and self._relay, grew

    def _take_summaries(self, key: tuple[int, int], knowledge: _Knowledge) -> None:
        """Take over every waiting summary whose bid table we account for.

        The sender accounts for a bidder b by holding b's bid or K better ones, all in
        its table; we account for each bid e of its table by holding e or K bids better
        than e. Either way we hold b's bid or K better ones: whatever the sender accounted
        for is accounted for here (``protocol.gossip``, "table"). A summary that came
        before what backs it (frames overtake each other) waits, and taking one over can
        let another through, so this repeats until nothing changes.
        """
        waiting = self._waiting.get(key)
        while waiting:
            taken = [s for s, (_, table) in waiting.items() if table & ~knowledge.covered == 0]
            if not taken:
                return
            for sender in taken:
                knowledge.covered |= waiting.pop(sender)[0]

    def _merge_piece(self, piece: Fragment) -> bool:
        key = (piece.round, piece.basis, piece.record.uav)
        knowledge = self._know_of(piece.round, piece.basis)
        if knowledge.known >> piece.record.uav & 1:
            return False
        got = self._pieces.setdefault(key, set())
        got.add(piece.index)
        if len(got) < piece.count:
            return False
        del self._pieces[key]
        self._shared.intern(piece.round, piece.basis, piece.record)
        bit = 1 << piece.record.uav
        knowledge.known |= bit
        knowledge.covered |= bit
        self._take_summaries((piece.round, piece.basis), knowledge)
        current = (piece.round, piece.basis) == (self._state.round, self._state.fingerprint)
        if current:
            self._push_rounds.add(piece.round)
            if self._state.phase is Phase.BID:
                self._add_bids()
        return current

    def _bid_table(self, state: PublicState, known: int) -> int:
        """The bid-table mask of a BID round of our branch, once the records of ``known``
        (a superset of those taken in before) are taken in."""
        key = (state.round, state.fingerprint)
        table = self._tables.get(key)
        if table is None:
            old = self._old_tables.get(key)
            if old is not None and old[0] == known:
                return old[1]
            table = self._tables[key] = _BidTable(state.available, self._depth)
        if known & ~table.folded:
            table.fold(known, self._shared.get(*key))
        return table.mask

    def _add_bids(self) -> None:
        """Fold the bids of the current BID round held but not yet in its bid table."""
        self._bid_table(self._state, self._current().known)

    def _forwardable(self, round_: int) -> int:
        """Records of a round of our branch worth forwarding: the bid table, or all held."""
        state = self._chain[round_]
        known = self._know_of(round_, state.fingerprint).known
        if state.phase is not Phase.BID:
            return known
        return self._bid_table(state, known)

    def _unsent(self, round_: int) -> int:
        """Records of ``round_`` this agent holds, would forward, and has never sent."""
        knowledge = self._know_of(round_, self._chain[round_].fingerprint)
        unsent = self._forwardable(round_) & ~knowledge.sent
        return unsent if self._relay else unsent & 1 << self.uav

    def _summary_news(self, round_: int) -> bool:
        """Has our summary of ``round_`` grown since we last sent it?

        In a BID round coverage can grow without new records (a neighbour's summary
        was taken over, or a UAV said it has no bid), and only the summary carries it on:
        the relays' summaries (a non-relay's never counts as news).
        """
        if not self._relay:
            return False
        state = self._chain[round_]
        covered = self._know_of(round_, state.fingerprint).covered & state.speaker_mask
        return self._advertised.get(round_) != covered

    def _pushable(self) -> bool:
        """Is there a record of one of our rounds still to send?"""
        for round_ in list(self._push_rounds):
            if round_ not in self._chain:
                self._push_rounds.discard(round_)
            elif self._unsent(round_):
                return True
            elif not (self._repeats.get(round_) or self._summary_news(round_)):
                self._push_rounds.discard(round_)  # pending repeats or news keep it
        return False

    def _any_summary_news(self) -> bool:
        return any(r in self._chain and self._summary_news(r) for r in self._push_rounds)

    def _not_absent(self, missing: list[int], now_s: float, timeout_s: float) -> bool:
        """Evidence that the speakers we miss have spoken, so the round should wait.

        A missing speaker was heard from lately (it is alive and behind); a neighbour's
        summary of this round accounts for one of them (the record exists, a lossy
        channel is slow to deliver it); or a neighbour is past the round.
        """
        state = self._state
        if any(now_s - self._heard_s.get(k, -math.inf) < timeout_s for k in missing):
            return True
        wanted = mask_of(missing)
        for n in self._neighbours.values():
            if n.round > state.round:
                return True
            if (n.round, n.basis) == (state.round, state.fingerprint) and n.covered & wanted:
                return True
        return False

    def _missing_from(self, neighbour: _Neighbour) -> bool:
        """Does a neighbour in our round hold records of it that we lack?"""
        state = self._state
        if state.done or (neighbour.round, neighbour.basis) != (state.round, state.fingerprint):
            return False
        holds = neighbour.covered if neighbour.table is None else neighbour.table
        return bool(holds & ~self._current().covered)

    def _lacks(self, frame: Frame, neighbour: _Neighbour, now_s: float, again: bool) -> bool:
        """Should we answer this neighbour with records of its round?

        When it pulls: always, as a relay or when it pulls ``again`` with the same
        summary; as a non-relay, when it lacks our own record. Otherwise when its
        summary lacks records we sent more than a round trip ago: frames crossing in
        flight cannot explain that, a lost frame can, and answering at once beats
        waiting for its retransmission timeout.
        """
        ours = self._chain.get(frame.round)
        ours_held = ours is not None and ours.fingerprint == frame.basis
        if frame.pull:
            if self._relay or again:
                return True
            known = self._know_of(frame.round, frame.basis).known if ours_held else 0
            return bool(known >> self.uav & 1) and not neighbour.covered >> self.uav & 1
        if frame.done or not ours_held:
            return False
        sent_s = self._pushed_s.get(frame.round)
        rtt_s = self._rtt.srtt_s if self._rtt.srtt_s is not None else self._rtt.initial_s
        if sent_s is None or now_s - sent_s <= rtt_s:
            return False
        sent = self._know_of(frame.round, frame.basis).sent
        return bool(self._forwardable(frame.round) & sent & ~neighbour.covered)

    # --- branches ----------------------------------------------------------------------

    def _check_branch(self, frame: Frame, neighbour: _Neighbour, now_s: float) -> list[Action]:
        """Is the sender on this agent's branch? Adopt its branch if it should."""
        if self._state.done and frame.done:
            neighbour.foreign = frame.decision != self._decision_fingerprint()
            return []
        adopted = None
        for section in frame.sections:
            mine = self._chain.get(section.round)
            forked = mine is not None and mine.fingerprint != section.basis
            if forked and section.parent is not None:
                prev = self._chain.get(section.round - 1)
                fork = (section.round, section.parent)
                if prev is not None and prev.fingerprint == fork[1] and fork != neighbour.fork:
                    neighbour.fork, neighbour.lineage_gap_s = fork, 0.0
            closed_ours = mine is None and section.round == self._state.round + 1
            if (forked or closed_ours) and self._try_adopt(section):
                adopted = section.round
                break
        mine = self._chain.get(frame.round)
        if mine is None:
            # Ahead of us (fine) or, if we are finished, on a branch we never took.
            neighbour.foreign = self._state.done and frame.round > self._state.round
        else:
            neighbour.foreign = mine.fingerprint != frame.basis
        if adopted is None:
            return []
        self.adoptions += 1
        text = f"UAV {self._uav_ids[self.uav]} adopts the branch of round {adopted}"
        if self.uav in self._state.absent:
            text += " (it was found absent)"
        return [Note("adopt", text), *self._enter_round(now_s)]

    def _try_adopt(self, section: Section) -> bool:
        """Move to the sender's branch, or to one both copies can agree on, if we should.

        ``section`` names the sender's state of its round and how it arose: from the
        state of the round before (``parent``) with the speakers ``theirs`` present.

        * If we are still in that round, we take its closing when it used exactly the
          speakers we account for: timing out now, we would close it the same way.
          (If it used a record we lack, we fetch that first; if it left out a speaker
          we hold, we keep waiting: a neighbour cut off for a while must not make us
          forget the others.)
        * If we closed that round with ``mine``, both copies can compute the branch of
          ``mine & theirs`` from records they hold, so adopting it is how every copy
          converges (a copy on it adopts nothing further). It is refused when it would
          leave out several speakers and most of those we heard: two halves of a
          healed partition each left the other out, and their intersection is nobody.
        """
        if self._state.done or section.parent is None:
            return False
        prev = self._chain.get(section.round - 1)
        if prev is None or prev.fingerprint != section.parent:
            return False
        theirs = prev.speaker_mask & ~mask_of(section.excluded)
        if prev is self._state:
            mine = self._current().covered & prev.speaker_mask
            if theirs != mine or theirs == prev.speaker_mask:
                return False  # (all present: that is just completing the round)
            target = theirs
        else:
            mine = self._present.get(prev.round)
            if mine is None:
                return False
            target = mine & theirs
            removed = (mine & ~target).bit_count()
            if target == mine or (removed > 1 and 2 * target.bit_count() <= mine.bit_count()):
                return False
        known = self._know_of(prev.round, prev.fingerprint).known
        if prev.phase is Phase.BID and not self._exact_without(prev, known & mine, mine & ~target):
            return False
        state = self._shared.advance(prev, target, known & target)
        for r in [r for r in self._chain if r >= state.round]:
            del self._chain[r]
        self._push_rounds = {r for r in self._push_rounds if r < state.round}
        self._advertised = {r: c for r, c in self._advertised.items() if r < state.round}
        self._lineage_sent = {r for r in self._lineage_sent if r < state.round}
        self._repeats = {r: q for r, q in self._repeats.items() if r < state.round}
        self._pushed_s = {r: t for r, t in self._pushed_s.items() if r < state.round}
        self._started_s = {r: t for r, t in self._started_s.items() if r < state.round}
        self._present[prev.round] = target
        self._chain[state.round] = state
        self._state = state
        return True

    def _exact_without(self, state: PublicState, known: int, removed: int) -> bool:
        """Can the bid table still be computed exactly once ``removed`` are left out?"""
        bucket = self._shared.get(state.round, state.fingerprint)
        table, _ = bid_table(state, (bucket[k] for k in bits(known) if k in bucket))
        return all(
            len(offers) < self._depth or not any(removed >> b.uav & 1 for b in offers)
            for offers in table.values()
        )

    def _decision_fingerprint(self) -> int:
        return hash(self.view) & WIRE_MASK

    # --- rounds ------------------------------------------------------------------------

    def _timeout_s(self) -> float:
        """The current round timeout (module docstring, "Rounds, timeouts, absence")."""
        c = self.config
        measured = 0.0 if self._rtt.srtt_s is None else 8.0 * self._rtt.base_s
        slowest_s = max(self._longest_round_s, self._late_s)
        learned = max(c.timeout_multiple * slowest_s, measured, 8.0 * self._jitter_floor_s())
        return min(c.max_round_timeout_s, max(c.round_timeout_s, learned))

    def _rto_s(self) -> float:
        """The retransmission timeout, kept below an eighth of the round timeout or of
        ``patience_s``, whichever is shorter: a round timeout that grew on a slow
        network must not slow the repair that keeps its rounds from timing out (at
        200 ms per hop and 50 % loss on ``paper`` an RTO allowed to grow with it turned
        a decision of 21 s into a disagreement at 139 s)."""
        cap_s = min(self._timeout_s(), self.config.patience_s) / 8.0
        return max(self.config.min_rto_s, self._jitter_floor_s(), min(self._rtt.rto_s, cap_s))

    def _jitter_floor_s(self) -> float:
        """The longest a neighbour's answer can take on a shared radio
        (``Pacer.answer_floor_s``); 0 on a radio of our own. A round trip sampled
        under jitter varies from 0 to this, and the samples are clipped at twice their
        recent minimum (``RttEstimator.sample``), so the timers built on them are held
        at or above it: a pull sooner than an answer can come only adds traffic."""
        return self._pacer.answer_floor_s(len(self._neighbours))

    def _finish_round(self, now_s: float) -> list[Action]:
        """Advance past the current round with what it accounted for, then enter the next."""
        return self._advance() + self._enter_round(now_s)

    def _advance(self) -> list[Note]:
        before = self._state
        knowledge = self._current()
        present = knowledge.covered & before.speaker_mask
        self._state = self._shared.advance(before, present, knowledge.known)
        self._present[before.round] = present
        self._chain[self._state.round] = self._state
        # A readmitted UAV's request is spent: a later absence needs a new one.
        readmitted = {k for k in self._joins_heard if k not in self._state.absent}
        self._joins_heard -= readmitted
        self._joins_sent -= readmitted
        return self._notes_after(before)

    def _enter_round(self, now_s: float) -> list[Action]:
        """Publish this UAV's record for the new round; chain through complete rounds."""
        actions: list[Action] = []
        while True:
            state = self._state
            for key in [key for key in self._tables if key[0] < state.round - 1]:
                table = self._tables.pop(key)
                self._old_tables[key] = (table.folded, table.mask)
            if state.done:
                text = (
                    "no target" if self.decision is None else f"T{self._target_ids[self.decision]}"
                )
                actions.append(Note("done", f"UAV {self._uav_ids[self.uav]} final: {text}"))
                self._final_due = True
                self._finals_left = FINAL_REPEATS
                return [*actions, *self._request_send(), SetTimer("final", self._rto_s())]
            knowledge = self._current()
            self._push_rounds.add(state.round)
            self._started_s[state.round] = now_s
            gain = self._gain if self._gains is None else self._gains(now_s)
            record = own_record(state, self.uav, gain, self._joins_heard)
            if record is not None:
                self._shared.intern(state.round, state.fingerprint, record)
                knowledge.known |= 1 << self.uav
                knowledge.covered |= 1 << self.uav
                self._probe = (state.round, state.fingerprint, now_s)
                actions += self._notes_for(record)
            if state.phase is Phase.BID:
                self._add_bids()
            if not self._complete():
                break
            actions += self._advance()
        self._round_start_s = self._progress_s = now_s
        self._rtt.reset()
        return [
            *actions,
            SetTimer("round", self._timeout_s()),
            *([] if self._rto_armed else self._arm_rto(self._rto_s())),
            *self._request_send(),
        ]

    def _arm_rto(self, delay_s: float) -> list[Action]:
        self._rto_armed = True
        return [SetTimer("rto", delay_s)]

    def _sample_rtt(self, neighbour: _Neighbour, now_s: float) -> None:
        """A neighbour's summary that shows our own record closes a round trip."""
        if self._probe is None:
            return
        round_, basis, sent_s = self._probe
        if (neighbour.round, neighbour.basis) == (round_, basis) and (
            neighbour.covered >> self.uav & 1
        ):
            self._rtt.sample(now_s - sent_s)
            self._probe = None

    # --- frames ------------------------------------------------------------------------

    def _request_send(self) -> list[Action]:
        if self._tx_busy:
            self._want = True
            return []
        if self._forward_armed:
            return []
        self._forward_armed = True
        delay_s = self.config.forward_delay_s
        if self._pacer.active:
            delay_s += self._pacer.jitter_s(len(self._neighbours))
        return [SetTimer("forward", delay_s)]

    def _send_now(self, now_s: float) -> list[Action]:
        frame = self._build_frame(now_s)
        if frame is None:
            return []
        self._tx_busy = True
        self._pacer.handed(now_s)
        actions: list[Action] = [Transmit(frame, destination=None, hops=1)]
        pending = [queue[0][0] for queue in self._repeats.values() if queue]
        if pending and not self._repeat_armed:
            self._repeat_armed = True
            actions.append(SetTimer("repeat", max(0.0, min(pending) + self._rtt_s() - now_s)))
        return actions

    def _rtt_s(self) -> float:
        """The smoothed round trip, or the first timeout before any was measured (at
        least the jitter floor, :meth:`_jitter_floor_s`)."""
        rtt_s = self._rtt.srtt_s if self._rtt.srtt_s is not None else self._rtt.initial_s
        return max(rtt_s, self._jitter_floor_s())

    def _due_repeats(self, round_: int, now_s: float) -> int:
        """Records of ``round_`` first sent a round trip ago that a neighbour may lack."""
        queue = self._repeats.get(round_)
        if not queue:
            return 0
        due = 0
        horizon = now_s - self._rtt_s()
        while queue and queue[0][0] <= horizon:
            due |= queue.pop(0)[1]
        return due & self._forwardable(round_) & ~self._heard_neighbours_have(round_)

    def _heard_neighbours_have(self, round_: int) -> int:
        """Records of ``round_`` every neighbour heard from holds (-1: no neighbour lacks any).

        Only a repeat is skipped on this evidence: the first push always goes, since a
        neighbour never heard from may lack anything.
        """
        basis = self._chain[round_].fingerprint
        have = -1
        for n in self._neighbours.values():
            if n.foreign or n.round > round_:
                continue  # on another branch, or past the round: it needs nothing of it
            if (n.round, n.basis) != (round_, basis):
                return 0  # behind: it lacks everything of the round
            have &= n.covered
        return have

    def _neighbour_list(self, now_s: float) -> int | None:
        """With backbone relaying, decide again (if due) whether we relay, and return the
        neighbour list a frame built now should carry (None: none is due).

        A neighbour counts as one if heard within ``neighbour_window_s`` or four RTOs,
        whichever is longer. A neighbour still deciding sends a frame at least every RTO
        or so (a pull while its round is incomplete, its record when it enters the next),
        and on a shared radio the RTO follows the jitter: a shorter window forgets live
        neighbours between their frames, and an agent that forgets a neighbour may find
        itself covered and stop relaying what only it can carry to that neighbour.
        """
        if self.config.relay is Relay.ALL:
            return None
        rto_s = self._rto_s()
        window_s = max(self.config.neighbour_window_s, 4.0 * rto_s)
        mine = mask_of(k for k, n in self._neighbours.items() if now_s - n.heard_s <= window_s)
        if now_s - self._relay_s >= RELAY_REFRESH_S:
            self._relay_s = now_s
            lists = {k: self._neighbours[k].listed for k in bits(mine)}
            # Until two RTOs have passed since the last new neighbour, others may be
            # unheard yet: covered by the ones we know, we could be the only way to them.
            self._relay = now_s - self._met_s < 2.0 * rto_s or not covered_by_higher(
                self.uav, mine, lists
            )
        if mine == self._listed and now_s - self._listed_s < window_s / 2:
            return None
        return mine

    def _build_frame(self, now_s: float) -> Frame | None:
        state = self._state
        done = state.done
        heard = self._neighbour_list(now_s)
        listed = None if heard is None else tuple(bits(heard))
        budget = self.config.mtu_bytes - FRAME_HEADER_BYTES - (DONE_BYTES if done else 0)
        budget -= list_bytes(listed)
        # Pieces of a record too large for a frame go first: they were cut to fit a frame
        # with nothing else in it, and they hold up the record's whole round.
        fragments = []
        while self._fragments_out and self._fragments_out[0].size_bytes <= budget:
            piece = self._fragments_out.pop(0)
            fragments.append(piece)
            budget -= piece.size_bytes
        asking = self._asking_to_rejoin()
        joins = sorted(self._joins_heard - self._joins_sent - {self.uav})
        if asking:
            joins.insert(0, self.uav)
        joins = tuple(joins[: max(0, budget // JOIN_BYTES)])
        asking = asking and self.uav in joins
        budget -= JOIN_BYTES * len(joins)
        sections: list[Section] = []
        answered: set[int] = set()
        stale: set[int] = set()
        news = False
        # Lagging neighbours that asked, from our history of rounds.
        for puller, (round_, basis, covered) in sorted(self._answers.items()):
            ours = self._chain.get(round_)
            if round_ >= state.round or ours is None or ours.fingerprint != basis:
                if round_ != state.round:
                    stale.add(puller)  # ahead of us or on another branch: nothing to give
                continue
            # It will need the rounds after its own too: send them while they fit.
            for later in range(round_, state.round):
                holds = covered if later == round_ else 0
                section = self._section(
                    later,
                    self._chain[later].fingerprint,
                    want=self._forwardable(later) & ~holds,
                    budget=budget,
                )
                if section is None:
                    break
                sections.append(section)
                budget -= section.size_bytes
            answered.add(puller)
        # Neighbours behind us on another branch: how our branch left theirs, so that the
        # one that should adopt the other can (``_try_adopt``): the lineage of its round,
        # once; and, once we are finished, the lineage it can use, while it stays behind.
        lineages: set[int] = set()
        for n in self._neighbours.values():
            first = (
                n.foreign
                and n.round < state.round
                and n.round in self._chain
                and n.round not in self._lineage_sent
            )
            round_ = n.round if first else self._lineage_due(n, now_s)
            if round_ is None:
                continue
            if round_ not in lineages:
                # Its size grows with the absentees it names: it may not fit this frame.
                lineage = self._lineage(round_)
                if lineage.size_bytes > budget:
                    continue
                lineages.add(round_)
                sections.append(lineage)
                budget -= lineage.size_bytes
                news = True
            if first:
                self._lineage_sent.add(round_)
            if n.fork is not None and round_ == n.fork[0] and done:
                n.lineage_s = now_s
                n.lineage_gap_s = min(
                    self.config.patience_s, max(self._rto_s(), 2.0 * n.lineage_gap_s)
                )
        # Our own rounds: unsent records, and what pullers in those rounds lack; the
        # current round always, for its summary.
        rounds = self._push_rounds if done else self._push_rounds | {state.round}
        for round_ in sorted(rounds):
            ours = self._chain.get(round_)
            if ours is None:
                continue
            extra = 0
            for puller, (r, basis, covered) in self._answers.items():
                if r == round_ and basis == ours.fingerprint:
                    extra |= self._forwardable(round_) & ~covered
                    answered.add(puller)
            unsent = self._unsent(round_)
            want = unsent | extra | self._due_repeats(round_, now_s)
            fresh = self._summary_news(round_)
            if not (want or fresh or round_ == state.round):
                continue
            section = self._section(round_, ours.fingerprint, want=want, budget=budget)
            if section is not None:
                first = section.mask & unsent
                if first:
                    self._repeats.setdefault(round_, []).append((now_s, first))
                news |= fresh
                sections.insert(0, section) if round_ == state.round else sections.append(section)
                budget -= section.size_bytes
        # Our own join request rides along; alone it is not worth a frame.
        carries = (
            any(s.records for s in sections)
            or fragments
            or len(joins) > asking
            or news
            or answered  # a puller needs our summary even when it holds all our records
        )
        for puller in stale:
            del self._answers[puller]
        if not (carries or self._pull_due or self._final_due):
            return None
        for section in sections:
            if section.covered is not None and self._chain.get(section.round) is not None:
                self._advertised[section.round] = section.covered
            if section.records:
                self._pushed_s[section.round] = now_s
        for puller in answered:
            del self._answers[puller]
        if heard is not None:
            self._listed, self._listed_s = heard, now_s
        self._joins_sent.update(k for k in joins if k != self.uav)
        frame = Frame(
            sender=self.uav,
            round=state.round,
            basis=state.fingerprint,
            pull=self._pull_due and not done,
            done=done,
            decision=self._decision_fingerprint() if done else None,
            joins=joins,
            sections=tuple(sections),
            fragments=tuple(fragments),
            neighbours=listed,
        )
        self._pull_due = self._final_due = False
        if self._pushable() or self._fragments_out or self._answers:
            self._want = True
        return frame

    def _section(self, round_: int, basis: int, *, want: int, budget: int) -> Section | None:
        """A section for one round of our branch with the records in ``want``, to ``budget``.

        Records that do not fit wait for the next frame; one too large for any frame
        is queued as fragments.
        """
        state = self._chain[round_]
        knowledge = self._know_of(round_, basis)
        pruned = state.phase is Phase.BID
        prev = self._chain.get(round_ - 1)
        parent = None if prev is None else prev.fingerprint
        present = self._present.get(round_ - 1)
        excluded = (
            () if prev is None or present is None else tuple(bits(prev.speaker_mask & ~present))
        )
        n_speakers = len(state.speakers)
        covered = knowledge.covered & state.speaker_mask
        table = self._forwardable(round_) if pruned else None
        header = SECTION_HEADER_BYTES + 2 * len(excluded)
        header += summary_bytes(n_speakers, covered, table)
        if header > budget:
            return None
        room = budget - header
        bucket = self._shared.get(round_, basis)
        limit = self.config.mtu_bytes - FRAME_HEADER_BYTES - header
        records: list[Record] = []
        end = 0  # the records of ``want`` below UAV ``end`` are sent or queued as fragments
        for k in bits(want):
            record = bucket[k]
            size = record.size_bytes
            if size > limit:
                self._queue_fragments(round_, basis, record)
            elif size > room:
                break
            else:
                records.append(record)
                room -= size
            end = k + 1
        knowledge.sent |= want & ((1 << end) - 1)
        return Section(
            round=round_,
            basis=basis,
            parent=parent,
            excluded=excluded,
            speakers=n_speakers,
            covered=covered,
            table=table,
            records=tuple(records),
        )

    def _lineage_due(self, neighbour: _Neighbour, now_s: float) -> int | None:
        """The round whose lineage we, finished, should send ``neighbour`` now, if any.

        It is still deciding, behind us on another branch, and we saw where that branch
        left ours: at round r, from our state of round r - 1, which we closed without
        some speakers (a lineage that leaves nobody out moves no one). Only our lineage
        of round r can move it (``_try_adopt`` needs a parent it holds), however far it
        went on alone. Its frames prompt it: a straggler keeps pulling, so it keeps being told
        until it adopts, and a lost section no longer strands it. The gaps start at a
        retransmission timeout and double (up to ``patience_s``): a neighbour
        that is busy with other copies of its own branch, not stranded, must not have
        its channel filled with what it does not need yet.
        """
        fork = neighbour.fork
        if (
            not self._state.done
            or fork is None
            or not neighbour.foreign
            or neighbour.done
            or now_s - neighbour.lineage_s < neighbour.lineage_gap_s
        ):
            return None
        round_, parent = fork
        prev = self._chain.get(round_ - 1)
        if round_ not in self._chain or prev is None or prev.fingerprint != parent:
            return None
        if self._present.get(prev.round) == prev.speaker_mask:
            return None  # we left nobody out: the fork is not one a lineage can mend
        return round_

    def _lineage(self, round_: int) -> Section:
        """A section with no summary or records: only how our state of ``round_`` arose."""
        prev = self._chain.get(round_ - 1)
        present = self._present.get(round_ - 1)
        excluded = (
            () if prev is None or present is None else tuple(bits(prev.speaker_mask & ~present))
        )
        return Section(
            round=round_,
            basis=self._chain[round_].fingerprint,
            parent=None if prev is None else prev.fingerprint,
            excluded=excluded,
            speakers=None,
            covered=None,
            table=None,
            records=(),
        )

    def _queue_fragments(self, round_: int, basis: int, record: Record) -> None:
        budget = self.config.mtu_bytes - FRAME_HEADER_BYTES - DONE_BYTES
        count = fragment_count(record.size_bytes, budget)
        share = -(-record.size_bytes // count)
        self._fragments_out += [
            Fragment(round_, basis, record, i, count, min(share, record.size_bytes - i * share))
            for i in range(count)
        ]

    def _asking_to_rejoin(self) -> bool:
        s = self._state
        return (
            not s.done
            and self.uav in s.absent
            and self.uav not in s.pending_rejoin
            and s.rejoined.get(self.uav, 0) < s.rules.max_rejoins
        )

    # --- notes for people ----------------------------------------------------------------

    def _notes_for(self, record: Record) -> list[Note]:
        me = f"UAV {self._uav_ids[self.uav]}"
        t = self._target_ids
        if isinstance(record, Bid):
            if record.target is None:
                return [Note("bid", f"{me} has no available target worth striking")]
            return [Note("bid", f"{me} bids T{t[record.target]} C={record.score:.1f}")]
        if isinstance(record, Competitiveness):
            if not record.scores:
                return [Note("bid", f"{me} has no open target worth striking")]
            j, c = max(record.scores, key=lambda s: (s[1], -s[0]))
            n = len(record.scores)
            return [Note("bid", f"{me} bids T{t[j]} C={c:.1f} ({n} options)")]
        if isinstance(record, Invitation):
            names = ", ".join(f"UAV {self._uav_ids[k]}" for k in record.invitees)
            return [Note("invite", f"{me} (T{t[record.target]}) invites {names}")]
        if isinstance(record, Confirm):
            return [Note("confirm", f"{me} confirms T{t[record.target]}")]
        assert isinstance(record, Reply)
        notes = [Note("accept", f"{me} accepts T{t[record.accepted]}")]
        notes += [Note("decline", f"{me} declines T{t[j]}") for j in record.declined]
        return notes

    def _notes_after(self, before: PublicState) -> list[Note]:
        after = self._state
        me = f"UAV {self._uav_ids[self.uav]}"
        t = self._target_ids
        notes = []
        mine = [j for j, k in after.elected.items() if k == self.uav and before.spokes.get(j) != k]
        if mine and after.epoch == before.epoch:
            notes.append(Note("spokesperson", f"{me} is spokesperson of T{t[mine[0]]}"))
        if before.phase is Phase.CONFIRM:
            for j, team in before.confirming.items():
                if self.uav in team and j not in after.committed:
                    notes.append(Note("release", f"T{t[j]} released: a team member is absent"))
        target = after.target_of(self.uav)
        if target is not None and before.target_of(self.uav) is None:
            team = ", ".join(f"UAV {self._uav_ids[k]}" for k in sorted(after.committed[target]))
            notes.append(Note("commit", f"{me} commits to T{t[target]} with {team}"))
        if self.uav in before.absent and self.uav not in after.absent:
            notes.append(Note("rejoin", f"{me} is readmitted"))
        return notes
