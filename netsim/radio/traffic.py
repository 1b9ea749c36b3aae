"""What the network counts and logs: its traffic counters, and one record per frame on the air.

The counters are kept per node while a run goes (:class:`Tally`, mutable, cheap on the hot
path) and handed out as frozen :class:`TrafficCounters` snapshots; :class:`TransmissionRecord`
is one frame of the transmission log (kept when a run records). The network that fills them
is :mod:`netsim.radio.network`.

Counters
--------
``originated`` (messages agents sent), ``transmissions`` (frames put on the air,
relays included), ``relays`` (transmissions by a node other than the origin),
``receptions`` (frames that arrived at a live node, duplicates included),
``delivered`` (handed to an agent), ``duplicates`` (suppressed copies), ``dropped``
(receptions lost by the channel), ``jammed`` (receptions lost to a jammer),
``collisions`` (receptions lost to overlapping transmissions, with a MAC), ``faded``
(receptions too weak to decode, with a reception model), ``deferrals``
and ``backoff_s`` (CSMA's, :mod:`netsim.radio.mac`), ``acks`` (ACK frames sent), ``retries``
(retransmissions of unacknowledged unicasts, counted in ``transmissions`` too) and
``unacked`` (unicasts given up after the retry limit) (CSMA's unicasts), ``unroutable``,
``bytes_sent`` and
``max_frame_bytes`` (the largest frame put on the air). Per node, a transmission is
charged to its sender and a reception (or loss) to its receiver. An ACK is a control
frame: it counts in ``acks`` and in its sender's ``bytes_sent``, not in
``transmissions``, and is not in the transmission log; an ACK its addressee loses
counts in that node's ``dropped``, ``jammed``, ``collisions`` or ``faded`` (so with
unicasts the log's ``collided`` lists hold fewer receptions than ``collisions``).
"""

from __future__ import annotations

from dataclasses import dataclass, fields


@dataclass(frozen=True)
class TrafficCounters:
    """A snapshot of the network's counters (see the module docstring for each)."""

    originated: int = 0
    transmissions: int = 0
    relays: int = 0
    receptions: int = 0
    delivered: int = 0
    duplicates: int = 0
    dropped: int = 0
    unroutable: int = 0
    bytes_sent: int = 0
    max_frame_bytes: int = 0
    jammed: int = 0
    collisions: int = 0
    faded: int = 0
    deferrals: int = 0
    backoff_s: float = 0.0
    acks: int = 0
    retries: int = 0
    unacked: int = 0

    def __add__(self, other: TrafficCounters) -> TrafficCounters:
        summed = {
            f.name: getattr(self, f.name) + getattr(other, f.name)
            for f in fields(self)
            if f.name != "max_frame_bytes"
        }
        return TrafficCounters(
            **summed, max_frame_bytes=max(self.max_frame_bytes, other.max_frame_bytes)
        )


@dataclass(frozen=True)
class TransmissionRecord:
    """One frame on the air (kept only when the network logs transmissions).

    Attributes
    ----------
    t_s : simulated time the frame went on the air, seconds.
    sender : node that transmitted it (the origin or a relay).
    origin, seq : the message's flooding key.
    kind : class name of the message.
    size_bytes : frame size.
    destination : unicast destination, None for a broadcast.
    receivers : nodes that received it (not lost), in index order.
    lost : live nodes that should have heard it but lost it (channel or jammer).
    collided : on a shared medium, live nodes whose reception of it collided.
    """

    t_s: float
    sender: int
    origin: int
    seq: int
    kind: str
    size_bytes: int
    destination: int | None
    receivers: tuple[int, ...]
    lost: tuple[int, ...]
    collided: tuple[int, ...] = ()


class Tally:
    """Mutable per-node counters; snapshotted into :class:`TrafficCounters`."""

    __slots__ = tuple(f.name for f in fields(TrafficCounters))

    def __init__(self) -> None:
        for name in self.__slots__:
            setattr(self, name, 0)

    def snapshot(self) -> TrafficCounters:
        """The counters as they are now, frozen."""
        return TrafficCounters(*(getattr(self, name) for name in self.__slots__))
