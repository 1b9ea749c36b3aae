"""What one DCSDM agent remembers between frames: of each round it holds records of, of
the bids of a BID round that can matter, and of each neighbour. Plain records, private to
``protocol.dcsdm_agent``."""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping

from protocol.dcsdm import bits
from protocol.dcsdm_records import Bid, Record


class _Knowledge:
    """What the agent has of one (round, fingerprint): masks over UAV indices."""

    __slots__ = ("covered", "known", "sent")

    def __init__(self) -> None:
        self.known = 0  # authors whose record it holds
        self.covered = 0  # speakers accounted for (held, or beaten by K held bids)
        self.sent = 0  # records it has transmitted


class _BidTable:
    """The bids of one BID round that can matter (``protocol.dcsdm.bid_table``), built
    one record at a time.

    ``offers`` maps each available target to its best K bids held (K = ``depth``) as
    ``(-score, UAV)``, best first; ``mask`` holds their authors and those whose record is
    no bid (every copy needs those); ``folded`` the authors taken in so far.
    """

    __slots__ = ("available", "depth", "folded", "mask", "offers")

    def __init__(self, available: frozenset[int], depth: int) -> None:
        self.available = available
        self.depth = depth
        self.folded = 0
        self.mask = 0
        self.offers: dict[int, list[tuple[float, int]]] = {}

    def fold(self, authors: int, bucket: Mapping[int, Record]) -> None:
        """Take in the records of ``authors`` from ``bucket`` (skipping those taken in)."""
        new = authors & ~self.folded
        if not new:
            return
        self.folded |= new
        available, depth, table, mask = self.available, self.depth, self.offers, self.mask
        for k in bits(new):
            record = bucket.get(k)
            if not isinstance(record, Bid):
                continue
            if record.target not in available or record.offers:
                # "no bid", or a bid that ranks its author on other targets too
                # (``invite-eligible``): always kept
                mask |= 1 << k
                continue
            offers = table.get(record.target)
            if offers is None:
                offers = table[record.target] = []
            entry = (-record.score, k)
            if len(offers) == depth:
                if entry > offers[-1]:
                    continue  # beaten by K held bids: accounted for, not kept
                mask &= ~(1 << offers.pop()[1])
            bisect.insort(offers, entry)
            mask |= 1 << k
        self.mask = mask


class _Neighbour:
    """The latest a neighbour said about itself."""

    __slots__ = (
        "basis",
        "covered",
        "decision",
        "done",
        "foreign",
        "fork",
        "heard_s",
        "lineage_gap_s",
        "lineage_s",
        "listed",
        "pulled",
        "round",
        "table",
    )

    def __init__(self) -> None:
        self.heard_s = -math.inf  # when its last frame arrived
        self.listed: int | None = None  # the neighbours its last list named
        self.pulled: tuple[int, int, int] | None = None  # (round, basis, summary) of its last pull
        self.round = -1
        self.basis = 0
        self.covered = 0
        self.table: int | None = None
        self.done = False
        self.decision: int | None = None
        self.foreign = False
        # Where its branch left ours, as (round r, fingerprint of our state of round
        # r - 1): our lineage of round r is the one it can use (``_lineage_due``).
        self.fork: tuple[int, int] | None = None
        self.lineage_s = -math.inf  # when we, finished, last sent it that lineage
        self.lineage_gap_s = 0.0  # and how long until we may again
