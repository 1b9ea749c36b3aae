"""The contract between a protocol agent and whatever carries its messages.

An agent is a pure state machine: it is *called* with a message or a timer and
*returns* actions. It never sleeps, never reads a clock it was not given, never
touches SimPy, networkx or the kinematics. The same agent object therefore runs
inside the network simulator (``netsim.swarm.simulation``), the loopback driver
(``protocol.loopback``) and plain unit tests.

Actions
-------
:class:`Transmit`
    Put a message on the air. ``destination=None`` is a broadcast; ``hops`` bounds
    how far the network relays it (1 = the sender's neighbours only, ``None`` = the
    network's own flooding TTL). A unicast (``destination`` set) is carried by the
    network's routing (flooded with a destination, or along shortest paths).
:class:`SetTimer`
    Ask to be called back with ``on_timer(key)`` after ``delay_s`` simulated
    seconds. Setting a key that is already armed re-arms it (the old expiry is
    forgotten), so an agent never has to cancel a timer. Carriers make re-arming to
    a later time cheap (no dead expiry is left queued), so agents may re-arm freely.
:class:`Note`
    A protocol event worth showing a person (bid, spokesperson elected, invitation,
    accept, decline, commit ...). Carriers log notes; they never change behaviour.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable


@runtime_checkable
class Message(Protocol):
    """Anything an agent transmits: a frozen dataclass with a sender and a size."""

    @property
    def sender(self) -> int:
        """Index of the UAV that transmitted this message (not of a relay)."""
        ...

    @property
    def size_bytes(self) -> int:
        """Encoded size on the air, for bitrate queueing and byte counts."""
        ...


@dataclass(frozen=True)
class Transmit:
    """Send ``message``: broadcast (``destination=None``) or unicast to a UAV index."""

    message: Message
    destination: int | None = None
    hops: int | None = 1


@dataclass(frozen=True)
class SetTimer:
    """Call ``on_timer(key)`` after ``delay_s`` seconds (re-arms an armed key)."""

    key: str
    delay_s: float


@dataclass(frozen=True)
class Note:
    """A human-readable protocol event; ``kind`` is one short lowercase word."""

    kind: str
    text: str


Action = Transmit | SetTimer | Note

MIN_MTU_BYTES = 64
"""Smallest frame limit (MTU) a carrier may impose and every agent must work within."""


@runtime_checkable
class Agent(Protocol):
    """One UAV's decision process.

    ``decision`` is the target index the UAV has *committed* to, i.e. promised the
    swarm to strike (``None``: none, or not yet); a carrier measures decision and
    commit times from its changes. ``finished`` becomes True once the agent's
    decision is final and it will not change its mind. ``view`` is the agent's
    belief about the *whole* decision, as an assignment (one entry per UAV: its
    target index or ``None``); agents agree when their views are equal, and a
    consistent agent's own entry is its ``decision``.

    Optional members, which a carrier uses when present:

    ``on_transmitted(now_s)``
        Called when the radio has finished putting on the air the last frame this
        agent handed it (a transmit-done interrupt), so that an agent can build its
        next frame just in time instead of queueing frames behind a slow radio.
    ``knows_disagreement``
        True when the agent has evidence that some neighbour ended with a different
        view of the decision.
    ``on_messages(messages, now_s)``
        Take in several messages that arrived at the same instant, reacting once; must
        return what ``on_message`` for each in turn would (a carrier may batch
        simultaneous deliveries when an agent offers this).
    """

    uav: int

    @property
    def decision(self) -> int | None: ...

    @property
    def finished(self) -> bool: ...

    @property
    def view(self) -> tuple[int | None, ...]: ...

    def start(self, now_s: float) -> list[Action]:
        """Called once when the UAV begins deciding."""
        ...

    def on_message(self, message: Message, now_s: float) -> list[Action]:
        """Called for every message the UAV receives.

        A network may deliver the same content more than once (re-broadcasts, and any
        copies the loopback driver duplicates): handling must be idempotent.
        """
        ...

    def on_timer(self, key: str, now_s: float) -> list[Action]:
        """Called when a timer set with :class:`SetTimer` expires."""
        ...
