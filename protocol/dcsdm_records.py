"""The records a DCSDM speaker publishes, one kind per round's phase, and their size on the
wire.

Record sizes (bytes, what :attr:`size_bytes` counts): every record starts with
the author (u16) and a kind byte whose top bit says a ``rejoin`` list follows
(u8 count, u16 each); then Bid: target u16 (0xFFFF = none), C f32, and under reading
``invite-eligible`` a count u8 and (target u16, C f32) per offer; Competitiveness:
count u8/u16 and (target u16, C f32) each; Invitation: target u16, count u16, u16
per invitee; Reply: accepted u16, count u16, u16 per decline; Confirm: target u16;
JoinRequest: nothing. The round and the state fingerprint travel once per frame
section (``protocol.gossip``), not per record.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

RECORD_HEADER_BYTES = 3  # author u16, kind u8 (top bit: a rejoin list follows)


def _rejoin_bytes(rejoin: tuple[int, ...]) -> int:
    return 1 + 2 * len(rejoin) if rejoin else 0


@dataclass(frozen=True)
class Bid:
    """BID record: UAV ``uav``'s Eq. 20 bid ``score`` on ``target`` (None: no bid).

    ``offers`` (reading ``invite-eligible`` only): (target, C) for each other eligible
    available target, C its Eq. 20 competitiveness for it
    (:func:`protocol.dcsdm.competitiveness`).
    """

    uav: int
    round: int
    target: int | None
    score: float
    rejoin: tuple[int, ...] = ()
    offers: tuple[tuple[int, float], ...] = ()

    @cached_property
    def size_bytes(self) -> int:
        offers = 1 + 6 * len(self.offers) if self.offers else 0
        return RECORD_HEADER_BYTES + 6 + offers + _rejoin_bytes(self.rejoin)


@dataclass(frozen=True)
class Competitiveness:
    """INFO record (``vector``): UAV ``uav``'s C_kj for each eligible open target j."""

    uav: int
    round: int
    scores: tuple[tuple[int, float], ...]
    rejoin: tuple[int, ...] = ()

    @cached_property
    def size_bytes(self) -> int:
        return RECORD_HEADER_BYTES + 2 + 6 * len(self.scores) + _rejoin_bytes(self.rejoin)

    # A record is shared by every UAV that receives it, so what they all derive from it
    # is derived once. Treat both as read-only.
    @cached_property
    def table(self) -> dict[int, float]:
        """target -> C_kj."""
        return dict(self.scores)

    @cached_property
    def preference(self) -> tuple[int, ...]:
        """The UAV's targets by preference: C descending, then lower index."""
        return tuple(j for j, _ in sorted(self.scores, key=lambda s: (-s[1], s[0])))


@dataclass(frozen=True)
class Invitation:
    """INVITE record: spokesperson ``uav`` of ``target`` invites ``invitees``."""

    uav: int
    round: int
    target: int
    invitees: tuple[int, ...]
    rejoin: tuple[int, ...] = ()

    @cached_property
    def size_bytes(self) -> int:
        return RECORD_HEADER_BYTES + 4 + 2 * len(self.invitees) + _rejoin_bytes(self.rejoin)


@dataclass(frozen=True)
class Reply:
    """REPLY record: UAV ``uav`` accepts ``accepted`` and declines ``declined``."""

    uav: int
    round: int
    accepted: int
    declined: tuple[int, ...]
    rejoin: tuple[int, ...] = ()

    @cached_property
    def size_bytes(self) -> int:
        return RECORD_HEADER_BYTES + 4 + 2 * len(self.declined) + _rejoin_bytes(self.rejoin)


@dataclass(frozen=True)
class Confirm:
    """CONFIRM record: UAV ``uav`` promises to strike ``target`` with its team."""

    uav: int
    round: int
    target: int
    rejoin: tuple[int, ...] = ()

    @cached_property
    def size_bytes(self) -> int:
        return RECORD_HEADER_BYTES + 2 + _rejoin_bytes(self.rejoin)


@dataclass(frozen=True)
class JoinRequest:
    """An absent UAV asks to be readmitted (not a speaker's record: never waited for)."""

    uav: int
    round: int

    @property
    def size_bytes(self) -> int:
        return RECORD_HEADER_BYTES


Record = Bid | Competitiveness | Invitation | Reply | Confirm | JoinRequest
