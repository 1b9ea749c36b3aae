"""How DCSDM's round records cross a radio: frames, summaries, an MTU, adaptive timers.

The state machine (``protocol.dcsdm``) says *what* each round needs: one record from
every speaker. This module is the wire those records travel on, used by the agent
(``protocol.dcsdm_agent``), which decides *when* to send.

What a frame carries
--------------------
A :class:`Frame` is one broadcast to the sender's neighbours (one hop, no
relaying by the network: every UAV forwards what it learns itself). It holds a
header and *sections*, one per (round, state fingerprint):

* a **summary**: the bit mask, over the round's speakers, of those the sender has
  accounted for (``covered``), so a neighbour knows what the sender lacks;
* in a BID round, the **table** mask: whose bids the sender holds among those that
  can matter (:func:`protocol.dcsdm.bid_table`); a receiver that holds all of them
  may take over the sender's summary (the bids it lacks are beaten by K bids it
  has), which is what lets relays drop bids that cannot win or be invited;
* the **lineage**: the fingerprint of the round before and the speakers that its
  transition found absent, so that a UAV on another branch can tell how the two
  copies parted;
* the **records** the sender pushes: those it has never sent, or those a
  neighbour asked for;
* with backbone relaying only, now and then, the sender's **neighbour list**: whom it
  heard lately, from which its neighbours tell whether it needs them to relay.

A record larger than what fits in one frame travels as :class:`Fragment` pieces in
successive frames and counts as received when every piece has arrived. The
carrier enforces the MTU; this module only sizes frames (:attr:`Frame.size_bytes`).

Byte layout (little-endian, what the sizes count)
-------------------------------------------------
Frame header 12 bytes: sender u16, round u16, state fingerprint u32 (low 32 bits
of the 64-bit fingerprint), flags u8 (pull, done, neighbour list), join count u8,
section count u8, fragment count u8; then u32 decision fingerprint when done; u16
per join request; the neighbour list when present, a u16 count and a u16 per
neighbour. Section: round u16, fingerprint u32, parent fingerprint u32, flags u8
(which of summary and table are present, and each one's form), excluded count u8
and u16 each, the summary and the table (when present), record count u16, then the
records (``protocol.dcsdm`` gives their sizes). Fragment: round u16, fingerprint
u32, author u16, index u8, count u8, then its share of the record.

The summary is a set of the round's E speakers and the table a subset of the
summary (what a UAV holds it has accounted for), so the table is a set over the
summary's members. Each set goes in the shortest of three forms (:func:`set_bytes`):
a bitmap, or the positions of its members, or of its non-members; flag bits of the
section say which. A BID round's table holds up to K bids per target and its
summary fills up as the round goes on, so the table's bitmap over the summary and
the summary's list of the few speakers it still lacks are what usually go. On
``random:400x10:0`` (lossless) the sets take 1.38 MB where bitmaps took 2.09 MB, and
the decision 3.67 MB rather than 4.38 MB (``bench/bench_run.py``, section 3).

Shared storage
--------------
A record is identified by (round, fingerprint, author): its author computes it
once, from that state. :class:`SharedRounds` interns records by that key and
memoises the transition of a state for a set of present speakers, so a swarm of N
copies computes each transition once rather than N times. It is an optimisation
only: an agent reads a record only after a frame carrying it has reached it, and a
transition is a pure function of (state, present speakers), so a run with one
store per agent gives the same result (the tests check this).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

from protocol.dcsdm import PublicState, Record, advance, bits

FRAME_HEADER_BYTES = 12
DONE_BYTES = 4
JOIN_BYTES = 2
SECTION_HEADER_BYTES = 14  # round, fingerprint, parent, flags, excluded count, record count
FRAGMENT_HEADER_BYTES = 10
LIST_COUNT_BYTES = 2  # a set sent as a list of positions starts with its u16 length
WIRE_MASK = 0xFFFFFFFF  # fingerprints travel as their low 32 bits


def bitmap_bytes(n_bits: int) -> int:
    """Bytes of a bitmap over ``n_bits`` entries."""
    return (n_bits + 7) // 8


def set_bytes(members: int, universe: int) -> int:
    """Bytes of a set of ``members`` out of ``universe`` positions, in its shortest form.

    A bitmap over the universe, or a u16 count followed by the u16 positions of the
    members, or of the non-members (module docstring, "Byte layout").
    """
    return min(bitmap_bytes(universe), LIST_COUNT_BYTES + 2 * min(members, universe - members))


def list_bytes(neighbours: tuple[int, ...] | None) -> int:
    """Bytes of a frame's neighbour list (0 when it carries none)."""
    return 0 if neighbours is None else LIST_COUNT_BYTES + 2 * len(neighbours)


def summary_bytes(speakers: int, covered: int, table: int | None) -> int:
    """Bytes of a section's summary and table (module docstring, "Byte layout").

    Parameters
    ----------
    speakers : E, the round's speakers.
    covered : the summary mask.
    table : the table mask, or None outside BID rounds.

    Returns
    -------
    The summary as a set over the E speakers plus the table as a set over the
    summary's members (over the E speakers, should it hold a UAV the summary does not).
    """
    size = set_bytes(covered.bit_count(), speakers)
    if table is not None:
        universe = covered.bit_count() if table & ~covered == 0 else speakers
        size += set_bytes(table.bit_count(), universe)
    return size


@dataclass(frozen=True)
class Section:
    """What a frame says about one round (module docstring).

    Attributes
    ----------
    round, basis : the round and the fingerprint of its state.
    parent : fingerprint of the previous round's state (None: not known to the sender).
    excluded : UAVs the transition into this round found absent (with ``parent``).
    speakers : E, the number of speakers (None: the sender has not reached the round,
        so it sends records without a summary).
    covered : summary mask (bit k: UAV k), or None without a summary.
    table : BID rounds: mask of the bids the sender holds that can matter.
    records : the records pushed.
    """

    round: int
    basis: int
    parent: int | None
    excluded: tuple[int, ...]
    speakers: int | None
    covered: int | None
    table: int | None
    records: tuple[Record, ...]

    @cached_property
    def mask(self) -> int:
        """Authors of :attr:`records` as a bit mask."""
        mask = 0
        for record in self.records:
            mask |= 1 << record.uav
        return mask

    @cached_property
    def size_bytes(self) -> int:
        size = SECTION_HEADER_BYTES + 2 * len(self.excluded)
        if self.speakers is not None:
            size += summary_bytes(self.speakers, self.covered or 0, self.table)
        return size + sum(r.size_bytes for r in self.records)


@dataclass(frozen=True)
class Fragment:
    """Piece ``index`` of ``count`` of a record too large for one frame."""

    round: int
    basis: int
    record: Record
    index: int
    count: int
    payload_bytes: int

    @property
    def size_bytes(self) -> int:
        return FRAGMENT_HEADER_BYTES + self.payload_bytes


@dataclass(frozen=True)
class Frame:
    """One DCSDM broadcast (module docstring)."""

    sender: int
    round: int
    basis: int
    pull: bool
    done: bool
    decision: int | None
    joins: tuple[int, ...]
    sections: tuple[Section, ...]
    fragments: tuple[Fragment, ...] = ()
    neighbours: tuple[int, ...] | None = None

    @cached_property
    def size_bytes(self) -> int:
        return (
            FRAME_HEADER_BYTES
            + (DONE_BYTES if self.done else 0)
            + JOIN_BYTES * len(self.joins)
            + list_bytes(self.neighbours)
            + sum(s.size_bytes for s in self.sections)
            + sum(f.size_bytes for f in self.fragments)
        )


@dataclass
class RttEstimator:
    """A retransmission timeout from measured round trips (RFC 6298), with backoff.

    ``rto_s`` starts at ``initial_s``; each sample (clipped, see :meth:`sample`)
    updates SRTT and RTTVAR and sets RTO = SRTT + 4 RTTVAR, clipped to [``min_s``,
    ``max_s``]. :meth:`back_off`
    doubles the current timeout after an expiry that brought nothing, at most
    ``max_backoff`` times (TCP doubles without such a bound because its losses mean
    congestion; on a radio most losses are fading, and queueing already shows in the
    measured round trips); :meth:`reset` returns to the measured value after progress.
    """

    initial_s: float
    min_s: float
    max_s: float
    max_backoff: int = 2
    window: int = 8
    srtt_s: float | None = None
    rttvar_s: float = 0.0
    backoff: int = 0
    samples: int = 0
    recent: list[float] = field(default_factory=list)

    @property
    def base_s(self) -> float:
        """The timeout without backoff."""
        if self.srtt_s is None:
            return min(self.max_s, max(self.min_s, self.initial_s))
        return min(self.max_s, max(self.min_s, self.srtt_s + 4.0 * self.rttvar_s))

    @property
    def rto_s(self) -> float:
        """The current timeout, backoff included."""
        return min(self.max_s, self.base_s * 2.0**self.backoff)

    def sample(self, rtt_s: float) -> None:
        """Fold in one measured round trip (seconds, >= 0).

        A sample is clipped at twice the smallest of the last ``window`` samples: a
        round trip whose first frame was lost measures the recovery, not the path (the
        ambiguity Karn's rule avoids), and it can only be longer; sustained queueing
        raises the recent minimum and so still raises the timeout.
        """
        self.recent = [*self.recent[-(self.window - 1) :], rtt_s]
        rtt_s = min(rtt_s, 2.0 * min(self.recent))
        self.samples += 1
        if self.srtt_s is None:
            self.srtt_s, self.rttvar_s = rtt_s, rtt_s / 2.0
        else:
            self.rttvar_s = 0.75 * self.rttvar_s + 0.25 * abs(self.srtt_s - rtt_s)
            self.srtt_s = 0.875 * self.srtt_s + 0.125 * rtt_s

    def back_off(self) -> None:
        """Double the timeout (an expiry without progress), within ``max_backoff``."""
        if self.backoff < self.max_backoff and self.base_s * 2.0**self.backoff < self.max_s:
            self.backoff += 1

    def reset(self) -> None:
        """Drop the backoff (progress was made)."""
        self.backoff = 0


@dataclass
class SharedRounds:
    """Records interned by (round, fingerprint, author) and memoised transitions.

    One instance serves every agent of one run (module docstring, "Shared storage").
    ``transitions`` counts the transitions actually computed, ``reused`` those served
    from the memo.
    """

    records: dict[tuple[int, int], dict[int, Record]] = field(default_factory=dict)
    stored: dict[tuple[int, int], int] = field(default_factory=dict)
    states: dict[tuple[int, int], PublicState] = field(default_factory=dict)
    transitions: int = 0
    reused: int = 0

    def intern(self, round_: int, basis: int, record: Record) -> None:
        """Keep ``record`` (a no-op if one with its key is kept already)."""
        key = (round_, basis)
        bucket = self.records.get(key)
        if bucket is None:
            bucket = self.records[key] = {}
            self.stored[key] = 0
        if record.uav not in bucket:
            bucket[record.uav] = record
            self.stored[key] |= 1 << record.uav

    def intern_section(self, section: Section) -> None:
        """Keep every record of ``section`` not kept yet (cheap when all are)."""
        key = (section.round, section.basis)
        if section.mask & ~self.stored.get(key, 0):
            for record in section.records:
                self.intern(section.round, section.basis, record)

    def get(self, round_: int, basis: int) -> Mapping[int, Record]:
        """author -> record for one (round, fingerprint)."""
        return self.records.get((round_, basis), {})

    def advance(self, state: PublicState, present: int, known: int) -> PublicState:
        """``protocol.dcsdm.advance`` of ``state`` with the speakers in ``present``.

        ``known`` is the mask of the round's records the caller holds (a superset of
        the records that matter, see ``protocol.gossip``'s module docstring).
        """
        key = (state.fingerprint, present)
        cached = self.states.get(key)
        if cached is not None:
            self.reused += 1
            return cached
        bucket = self.get(state.round, state.fingerprint)
        records = {k: bucket[k] for k in bits(known & state.speaker_mask) if k in bucket}
        result = advance(state, records, present)
        self.states[key] = result
        self.transitions += 1
        return result


def fragment_count(record_bytes: int, budget_bytes: int) -> int:
    """How many fragments a record of ``record_bytes`` needs within ``budget_bytes``."""
    payload = budget_bytes - FRAGMENT_HEADER_BYTES
    if payload <= 0:
        raise ValueError(f"a fragment does not fit in {budget_bytes} bytes")
    return max(1, math.ceil(record_bytes / payload))
