"""Medium access on a shared radio channel: ALOHA, slotted ALOHA, CSMA (802.11 DCF style).

With ``ChannelConfig.mac = "none"`` every UAV owns a collision-free transmitter and this
module is not used. Otherwise the swarm shares one channel, and two things change.

Collisions (:class:`Medium`)
----------------------------
A transmission occupies the channel at every graph neighbour of its sender for its
airtime (shifted by the frame's latency, the propagation and processing part of a hop).
A reception fails -- a *collision*, counted apart from the channel's losses -- when

- another transmission reaches the same receiver during any part of it (the receiver's
  graph neighbours are its interference range, so two senders that cannot hear each
  other still collide at a node between them: the hidden terminal), or
- the receiver itself transmits during it (a radio is half duplex).

A reception the channel loses (``loss``) still occupies the receiver and can make others
collide: the energy arrives whether or not the frame can be decoded. With the disk model
(``reception = "disk"``) there is no capture: overlapping receptions are all lost; with
the log-distance model (:mod:`netsim.reception`) a frame is decoded when its SINR over the
overlapping ones clears the threshold, so a near sender can capture the receiver.

When a frame goes on the air (:class:`Mac` subclasses)
------------------------------------------------------
A UAV's frames wait in one queue, first in first out; the MAC says when the head of the
queue goes on the air, and the next one waits until it has left.

- ``aloha`` (pure): at once.
- ``slotted-aloha``: at the next slot boundary (slots of ``slot_s`` from t = 0).
- ``csma``: 802.11 DCF for broadcast frames. Carrier sense covers the same neighbours
  as interference and is instantaneous (propagation over a swarm's kilometres is
  microseconds), but takes one slot to see a transmission: UAVs whose count downs end in
  the same slot all transmit, and collide. A frame that finds the medium idle, and idle for
  at least DIFS, goes at once; any other draws a backoff of ``U{0 .. cw_slots - 1}`` slots,
  which counts down only while the medium has been idle for DIFS and freezes while it is
  busy; the slot that ends the DIFS after a busy stretch counts down one (the standard's
  rule, and the step of Bianchi's model, against which it is validated). After its own
  transmission a UAV draws a fresh backoff for its next frame (post-backoff). Broadcasts
  are not acknowledged, so the window never grows and nothing is retried.

Every draw (the backoffs) comes from the run's generator, in event order.

Counters (per node, summed in :class:`~netsim.network.TrafficCounters`): ``collisions``
(receptions lost to overlap), ``deferrals`` (times CSMA found the medium busy or froze its
backoff), ``backoff_s`` (time spent counting down), and the time the medium was busy at
each node (:meth:`Medium.busy_share`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence

import numpy as np
import simpy

from netsim.channel import ChannelConfig
from netsim.reception import ReceptionModel

TOUCH_S = 1e-12
"""Times this close are one instant (round-off of slot boundaries and airtimes)."""

PutOnAir = Callable[[int], float]
"""``transmit(node)``: put ``node``'s head frame on the air now; returns its airtime (s)."""


class Medium:
    """Who transmits when, seen from every receiver: collisions and carrier sense.

    Parameters
    ----------
    neighbours : per node, the live nodes within its interference (and sensing) range:
        the network's list, which it keeps current as links change and UAVs die.
    """

    def __init__(self, neighbours: list[tuple[int, ...]]) -> None:
        n = len(neighbours)
        # The network's own list, not a copy: kills and moving links update it in place.
        self.neighbours = neighbours
        # Per receiver, what reached it (begin, end, frame) and what it sent (begin, end), in
        # the order they began; entries that ended long enough ago are dropped from the front.
        self._heard: list[deque[tuple[float, float, int, float]]] = [deque() for _ in range(n)]
        self._own: list[deque[tuple[float, float]]] = [deque() for _ in range(n)]
        self.on_air_near = [0] * n  # neighbours transmitting now (carrier sense)
        self._busy_from = [0.0] * n
        self.busy_s = [0.0] * n
        self._longest_s = 0.0  # the longest airtime so far

    def start(
        self,
        node: int,
        now: float,
        airtime_s: float,
        delay_s: float,
        frame: int,
        powers_mw: Sequence[float] | None = None,
    ) -> tuple[tuple[int, ...], list[int]]:
        """``node`` starts transmitting ``frame`` at ``now`` for ``airtime_s``; it reaches
        its neighbours ``delay_s`` later, with ``powers_mw`` (in neighbour order; None: the
        disk model, where power does not matter). Returns the neighbours it reaches (give
        them back to :meth:`end`: links can change meanwhile) and those whose medium turned
        busy."""
        # A reception still to be judged ends after now, so it began after now - the
        # longest airtime: what ended before that can never overlap one again.
        self._longest_s = max(self._longest_s, airtime_s)
        begin, end = now + delay_s, now + delay_s + airtime_s
        own = self._own[node]
        while own and own[0][1] < now - self._longest_s:
            own.popleft()
        own.append((now, now + airtime_s))
        reached = self.neighbours[node]
        busy = []
        horizon = now - self._longest_s
        for i, r in enumerate(reached):
            heard = self._heard[r]
            while heard and heard[0][1] < horizon:
                heard.popleft()
            heard.append((begin, end, frame, 1.0 if powers_mw is None else powers_mw[i]))
            if self.on_air_near[r] == 0:
                self._busy_from[r] = now
                busy.append(r)
            self.on_air_near[r] += 1
        return reached, busy

    def end(self, reached: Sequence[int], now: float) -> list[int]:
        """A transmission that reached ``reached`` ended; returns whose medium fell idle."""
        idle = []
        for r in reached:
            self.on_air_near[r] -= 1
            if self.on_air_near[r] == 0:
                self.busy_s[r] += now - self._busy_from[r]
                idle.append(r)
        return idle

    def verdict(
        self,
        receiver: int,
        begin: float,
        end: float,
        frame: int,
        reception: ReceptionModel | None,
    ) -> str:
        """How ``receiver``'s reception of ``frame`` over [begin, end] ended: "ok",
        "collided" (another transmission reached it meanwhile, or it transmitted) or, with
        a reception model, "faded" (too weak over noise alone).

        With the disk model any overlap collides; with a reception model the frame is
        decoded if its SINR over the overlapping ones clears the threshold (capture).
        Intervals that only touch (back to back in slots) do not overlap: times closer than
        :data:`TOUCH_S` count as equal."""
        lo, hi = begin + TOUCH_S, end - TOUCH_S
        if any(b < hi and e > lo for b, e in self._own[receiver]):
            return "collided"
        signal, interference, overlapped = 0.0, 0.0, False
        for b, e, other, power in self._heard[receiver]:
            if other == frame:
                signal = power
            elif b < hi and e > lo:
                overlapped = True
                interference += power
        if reception is None:
            return "collided" if overlapped else "ok"
        if reception.decodes(signal, interference):
            return "ok"
        return "collided" if overlapped and reception.decodes(signal) else "faded"

    def busy_share(self, now: float) -> float:
        """Mean over nodes of the share of [0, now] their medium was busy."""
        n = len(self.busy_s)
        if n == 0 or now <= 0:
            return 0.0
        total = sum(self.busy_s) + sum(
            now - self._busy_from[r] for r in range(n) if self.on_air_near[r] > 0
        )
        return total / (n * now)


class Mac:
    """When a UAV's head frame goes on the air (module docstring); the base is pure ALOHA.

    Parameters
    ----------
    env : the run's environment; medium : the shared medium; transmit : puts a node's
        head frame on the air (the network's); channel : the MAC's knobs; rng : the run's
        generator (CSMA's backoffs).
    """

    def __init__(
        self,
        env: simpy.Environment,
        medium: Medium,
        transmit: PutOnAir,
        channel: ChannelConfig,
        rng: np.random.Generator,
    ) -> None:
        self.env, self.medium, self._transmit = env, medium, transmit
        self.slot_s = channel.slot_length_s
        n = len(medium.neighbours)
        self.deferrals = [0] * n
        self.backoff_s = [0.0] * n
        self._rng = rng

    def ready(self, node: int) -> None:
        """``node`` has a frame at the head of its queue and its transmitter is free."""
        self._transmit(node)

    def idle(self, node: int) -> None:
        """The medium at ``node`` fell idle (CSMA resumes its count down)."""

    def busy(self, node: int) -> None:
        """The medium at ``node`` turned busy (CSMA freezes its count down)."""

    def sent(self, node: int) -> None:
        """``node``'s transmission ended (CSMA draws its post-backoff)."""

    def kill(self, node: int) -> None:
        """``node`` is dead: forget whatever it was waiting for."""


class SlottedAloha(Mac):
    """A frame goes on the air at the next slot boundary (slots from t = 0)."""

    def ready(self, node: int) -> None:
        now = self.env.now
        boundary = math.ceil(now / self.slot_s - 1e-9) * self.slot_s
        if boundary <= now:
            self._transmit(node)
            return
        event = simpy.Timeout(self.env, boundary - now, node)
        event.callbacks.append(lambda e: self._transmit(e.value))


class Csma(Mac):
    """802.11 DCF for broadcasts (module docstring).

    Per node: ``left`` backoff slots pending (None: none), counted down from
    ``count_from`` (None: frozen, or in no count down), and whether a frame waits. A
    backoff runs whether a frame waits or not (the post-backoff after a transmission), so
    a frame that arrives after it has run out goes at once on a medium idle for DIFS.
    """

    def __init__(
        self,
        env: simpy.Environment,
        medium: Medium,
        transmit: PutOnAir,
        channel: ChannelConfig,
        rng: np.random.Generator,
    ) -> None:
        super().__init__(env, medium, transmit, channel, rng)
        n = len(medium.neighbours)
        self.difs_s, self.cw = channel.difs_s, channel.cw_slots
        self._waiting = [False] * n
        self._left: list[int | None] = [None] * n
        self._count_from: list[float | None] = [None] * n
        self._idle_since = [0.0] * n
        self._generation = [0] * n
        self._frozen = [False] * n  # its count down was frozen by a busy medium

    def ready(self, node: int) -> None:
        self._waiting[node] = True
        idle = self.medium.on_air_near[node] == 0
        if not idle:
            self.deferrals[node] += 1
        if self._left[node] is not None:
            return  # a count down is running or frozen: the frame goes when it ends
        if idle and self.env.now - self._idle_since[node] >= self.difs_s:
            self._go(node)
            return
        self._left[node] = int(self._rng.integers(0, self.cw))
        if idle:
            self._resume(node)

    def _resume(self, node: int) -> None:
        """Count the pending backoff down, from DIFS after the medium fell idle."""
        start = max(self._idle_since[node] + self.difs_s, self.env.now)
        self._count_from[node] = start
        self._generation[node] += 1
        due = start + (self._left[node] or 0) * self.slot_s - self.env.now
        event = simpy.Timeout(self.env, due, (node, self._generation[node]))
        event.callbacks.append(self._expire)

    def _expire(self, event: simpy.Event) -> None:
        node, generation = event.value
        if generation != self._generation[node]:
            return
        self.backoff_s[node] += self.env.now - (self._count_from[node] or self.env.now)
        self._left[node] = self._count_from[node] = None
        if self._waiting[node]:
            self._go(node)

    def _go(self, node: int) -> None:
        self._waiting[node] = False
        self._left[node] = self._count_from[node] = None
        self._generation[node] += 1
        self._transmit(node)

    def busy(self, node: int) -> None:
        start = self._count_from[node]
        if start is None:
            return
        if start + (self._left[node] or 0) * self.slot_s - self.env.now <= TOUCH_S:
            # Its count ends in this very slot: carrier sense takes a slot to see the other
            # transmission, so both go (the collisions of 802.11's slotted contention).
            return
        # Freeze: the slots that went by whole, after DIFS, are counted down.
        elapsed = self.env.now - start
        if elapsed > 0:
            done = math.floor(elapsed / self.slot_s + 1e-9)
            self._left[node] = max((self._left[node] or 0) - done, 0)
            self.backoff_s[node] += elapsed
        self._count_from[node] = None
        self._generation[node] += 1
        self._frozen[node] = True
        if self._waiting[node]:
            self.deferrals[node] += 1

    def idle(self, node: int) -> None:
        self._idle_since[node] = self.env.now
        if self._left[node] is not None:
            if self._frozen[node]:
                # The busy stretch counts as one step of the count down: the slot that ends
                # the DIFS after it decrements (the standard's rule, as in Bianchi's model).
                self._left[node] = max((self._left[node] or 0) - 1, 0)
                self._frozen[node] = False
            self._resume(node)

    def sent(self, node: int) -> None:
        # Its own frame kept its medium busy for it: DIFS, then a fresh backoff.
        self._idle_since[node] = self.env.now
        self._left[node] = int(self._rng.integers(0, self.cw))
        self._frozen[node] = False
        if self.medium.on_air_near[node] == 0:
            self._resume(node)

    def kill(self, node: int) -> None:
        self._waiting[node] = False
        self._left[node] = self._count_from[node] = None
        self._generation[node] += 1
        self._frozen[node] = False


def make_mac(
    env: simpy.Environment,
    medium: Medium,
    transmit: PutOnAir,
    channel: ChannelConfig,
    rng: np.random.Generator,
) -> Mac:
    """The MAC ``channel.mac`` names (not ``"none"``)."""
    kinds = {"aloha": Mac, "slotted-aloha": SlottedAloha, "csma": Csma}
    return kinds[channel.mac](env, medium, transmit, channel, rng)
