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
collide: the energy arrives whether or not the frame can be decoded. A receiver decodes
one frame at a time (preamble capture):

- the disk model (``reception = "disk"``), ``capture = "first"`` (the default): the
  receiver locks on the first frame that reaches it while it hears nothing else and keeps
  it to the end; a frame that begins while another is on the air there is lost, and
  frames that begin at the same instant are all lost. 802.11 receivers synchronise on the
  first preamble they detect and, at equal powers, go on decoding it: the hidden terminal
  A - B - C then delivers 1 - g of A's frames, g the share of time C is on the air, as an
  ns-3 802.11b reference does (``bench/bench_mac.py`` quotes it). ``capture = "none"``:
  overlapping receptions are all lost (the textbook ALOHA and hidden-terminal models, and
  this module's rule before).
- the log-distance model (:mod:`netsim.radio.reception`): a frame is decoded when its SINR over
  every reception that overlaps it clears the threshold, so a locked frame survives a
  later one as long as it stays that far above it, and a near sender can capture the
  receiver from a far one. A later frame that clears the threshold over the locked one
  and the others takes the receiver over, and the locked one is lost; with a threshold
  of 0 dB or more that is the SINR rule itself (two overlapping frames cannot both clear
  it), below 0 dB it decides which of two frames that both clear it is decoded (the later,
  or of two that begin together the stronger; equal ones are both lost). With equal
  powers every frame sees 0 dB, so "first frame wins" is not this model's to express.

When a frame goes on the air (:class:`Mac` subclasses)
------------------------------------------------------
A UAV's frames wait in one queue, first in first out; the MAC says when the head of the
queue goes on the air, and the next one waits until it has left.

- ``aloha`` (pure): at once.
- ``slotted-aloha``: at the next slot boundary (slots of ``slot_s`` from t = 0).
- ``csma``: 802.11 DCF for broadcast frames. Carrier sense covers the same UAVs as
  interference (the graph neighbours, or those within ``sensing_range_m``) and is
  instantaneous (propagation over a swarm's kilometres is microseconds), but takes one
  slot to see a transmission: UAVs whose count downs end in the same slot all transmit,
  and collide. A frame that finds the medium busy, or idle for less than DIFS, draws a
  backoff of ``U{0 .. cw_slots - 1}`` slots, which counts down only after the medium has
  been idle for DIFS and freezes while it is busy. After its own transmission a UAV draws
  a fresh backoff for its next frame (post-backoff). At t = 0 every medium counts as
  having just fallen idle, so UAVs that all send their first frame at t = 0 draw backoffs
  rather than all colliding in the first slot (as the start-up jitter of real radios
  would have them). Broadcasts are not acknowledged, so their window never grows and
  nothing is retried. ``cw_counting`` chooses between two rules of the standards:

  * ``"dcf"`` (the default), plain DCF (802.11-2016, 10.3.4.3; ns-3's
    ``ChannelAccessManager::UpdateBackoff``: "For DCA we only decrement at the end of
    each clear slot after DIFS"): a count down frozen with c slots left goes c idle slots
    after the DIFS that follows the busy stretch. A frame that finds the medium idle
    (for at least DIFS) and no backoff pending goes DIFS after it arrived, if the medium
    stays idle so long (10.3.4.2); if it turns busy meanwhile, the frame draws a backoff,
    as the standard says (ns-3 keeps a backoff of none). Frames queued at
    the same instant to an idle medium therefore all go DIFS later and collide: agents
    whose timers fire together need a send jitter of their own (as MANET protocols
    jitter their broadcasts, RFC 5148). Validated against its own renewal model
    (``bench/bench_mac.py``, ``dcf_broadcast``) and an ns-3 reference.
  * ``"bianchi"``: the busy stretch counts as one slot: the slot that ends the DIFS
    after it decrements the count (the step of Bianchi's model, and EDCA's rule for QoS
    stations), and a frame that finds the medium idle for DIFS goes at once. This was
    the only rule before; validated against Bianchi's model. Frames queued at one
    instant go one at a time there only because carrier sense sees, in event order, a
    frame that began at the same instant.

  A link-layer unicast (a hop of ``routing="shortest"``) is acknowledged, as in DCF. Its
  receiver, once it has decoded the frame, sends an ACK of ``ack_bytes`` after SIFS,
  without carrier sense (SIFS < DIFS: nobody else can have started); its own MAC holds
  its count down meanwhile. The sender's other neighbours that heard the frame clean
  keep their medium busy until the ACK is due (the NAV of the frame's duration field),
  so they do not step on it. The sender waits for the ACK for SIFS + its airtime + a
  slot + twice the frame's latency; without it, it sends the frame again after a backoff
  from a window doubled per attempt (``cw_slots`` x 2^k, at most ``cw_max_slots``), and
  gives the frame up (counted ``unacked``) after ``retry_limit`` retransmissions. A
  receiver that decodes a retransmission of a frame it already has ACKs it again and
  drops the copy (802.11's duplicate detection). A success or a give-up resets the
  window (post-backoff from ``cw_slots``). There is no EIFS: a UAV that heard a
  collision waits DIFS like after any frame, so after a unicast collision the others
  start counting while the colliders still wait for their ACK timeout. Against
  Bianchi's model, which has all stations count again together (``bench/bench_mac.py``),
  that head start gives 0.9-2.7 % more throughput for 5-50 saturated senders (the
  colliders sit out part of the next contention) and a share of frames given up
  within 20 % of the model's (with ``cw_counting = "bianchi"``, the model's rule).

Every draw (the backoffs) comes from the run's generator, in event order: uniform
draws taken a block at a time (``netsim.radio.channel.DrawBuffer``), a backoff from a window
of W slots being ``floor(u * W)``, which is below W for every u < 1.

Counters (per node, summed in :class:`~netsim.radio.traffic.TrafficCounters`): ``collisions``
(receptions lost to overlap), ``deferrals`` (times CSMA found the medium busy or froze its
backoff), ``backoff_s`` (time spent counting down), ``acks``, ``retries`` and ``unacked``
(CSMA's unicasts), and the time the medium was busy at each node
(:meth:`Medium.busy_share`).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from itertools import repeat

import numpy as np
import simpy

from netsim.radio.channel import ChannelConfig, DrawBuffer
from netsim.radio.reception import ReceptionModel

TOUCH_S = 1e-12
"""Times this close are one instant (round-off of slot boundaries and airtimes)."""

PutOnAir = Callable[[int], float]
"""``transmit(node)``: put ``node``'s head frame on the air now; returns its airtime (s)."""


class Medium:
    """Who transmits when, seen from every receiver: collisions and carrier sense.

    Parameters
    ----------
    neighbours : per node, its live graph neighbours: the network's list, which it keeps
        current as links change and UAVs die. A transmission reaches them, or the
        ``reach`` :meth:`start` is given (with a sensing range, every UAV within it).
    powers : whether receptions are judged on their powers (a reception model's SINR),
        which needs every reception that overlapped one until it ends; without, the marks
        made when a transmission begins are all the judging there is.
    capture : the disk model's first-frame capture (``ChannelConfig.capture``): a
        reception survives the ones that begin after it; without, overlaps lose both.
    """

    def __init__(
        self, neighbours: list[tuple[int, ...]], powers: bool = False, capture: bool = False
    ) -> None:
        n = len(neighbours)
        self._powers = powers
        self._capture = capture
        # The network's own list, not a copy: kills and moving links update it in place.
        self.neighbours = neighbours
        # Per receiver, what reached it (begin, end, frame, power, reception) and what it
        # sent (begin, end), in the order they began; entries that ended long enough ago
        # are dropped from the front. A reception is a one-item list: whether it is still
        # clean (nothing overlapped it yet), so that the disk model's verdict is a lookup.
        self._heard: list[deque[tuple[float, float, int, float, list[bool]]]] = [
            deque() for _ in range(n)
        ]
        self._own: list[deque[tuple[float, float]]] = [deque() for _ in range(n)]  # on powers
        # When each node's latest transmission ends: a node sends one frame at a time, so
        # only its latest can still be on the air when a reception of it begins.
        self._sending_until = [-math.inf] * n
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
        reach: Sequence[int] | None = None,
    ) -> tuple[Sequence[int], list[int], list[list[bool]]]:
        """``node`` starts transmitting ``frame`` at ``now`` for ``airtime_s``; it reaches
        ``reach`` (None: its neighbours) ``delay_s`` later, with ``powers_mw`` (in that
        order; None: the disk model, where power does not matter).

        Returns the neighbours it reaches (give them back to :meth:`end`: links can change
        meanwhile), those whose medium turned busy, and a reception per neighbour reached,
        in order, to hand to :meth:`verdict` when it completes. Every overlap is marked
        when the later of the two begins, so a reception is judged once it has ended."""
        # What ended before now cannot overlap a reception that begins now or later; on
        # powers, a reception still to be judged ends after now, so it began after now -
        # the longest airtime, and what ended before that can never count again.
        begin, end = now + delay_s, now + delay_s + airtime_s
        if self._powers:
            self._longest_s = max(self._longest_s, airtime_s)
            horizon = now - self._longest_s
            # Only the SINR verdict reads a node's past transmissions; the disk model's
            # marks need just the latest (``_sending_until``).
            own = self._own[node]
            while own and own[0][1] < horizon:
                own.popleft()
            own.append((now, now + airtime_s))
        else:
            horizon = now
        self._sending_until[node] = now + airtime_s
        # Half duplex: what the sender is receiving meanwhile is lost.
        lo, hi = now + TOUCH_S, now + airtime_s - TOUCH_S
        for b, e, _, _, clean in self._heard[node]:
            if b < hi and e > lo:
                clean[0] = False
        lo, hi = begin + TOUCH_S, end - TOUCH_S
        reached = self.neighbours[node] if reach is None else reach
        busy = []
        receptions = []
        on_air_near, all_heard, sending_until = self.on_air_near, self._heard, self._sending_until
        busy_from, capture = self._busy_from, self._capture
        powers = repeat(1.0) if powers_mw is None else powers_mw
        for r, power in zip(reached, powers, strict=False):
            heard = all_heard[r]
            while heard and heard[0][1] < horizon:
                heard.popleft()
            # The receiver's own transmissions began by now, before this reception: only
            # its latest can overlap it (later ones mark it when they begin, above).
            ok = sending_until[r] <= lo
            for b, e, _, _, other in heard:
                if b < hi and e > lo:
                    # With capture the receiver keeps the frame whose preamble it locked on
                    # first: only the one that began later is lost (both, if together).
                    if not capture or b > begin - TOUCH_S:
                        other[0] = False
                    if not capture or b < begin + TOUCH_S:
                        ok = False
            clean = [ok]
            heard.append((begin, end, frame, power, clean))
            receptions.append(clean)
            if on_air_near[r] == 0:
                busy_from[r] = now
                busy.append(r)
            on_air_near[r] += 1
        return reached, busy, receptions

    def transmitting(self, node: int, now: float) -> bool:
        """Whether ``node`` has a transmission of its own on the air at ``now``."""
        return self._sending_until[node] > now + TOUCH_S

    def occupy(self, nodes: Sequence[int], now: float) -> list[int]:
        """Virtual carrier sense: ``nodes`` count their medium busy from ``now`` as if one
        more transmission were near (802.11's NAV, and a node's own ACK, during which its
        MAC must not send); :meth:`end` frees them. Returns whose medium turned busy."""
        busy = []
        for r in nodes:
            if self.on_air_near[r] == 0:
                self._busy_from[r] = now
                busy.append(r)
            self.on_air_near[r] += 1
        return busy

    def end(self, reached: Sequence[int], now: float) -> list[int]:
        """A transmission that reached ``reached`` (or an occupation of them) ended;
        returns whose medium fell idle."""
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
        frame: int,
        clean: list[bool],
        reception: ReceptionModel | None,
    ) -> str:
        """How ``receiver``'s reception ``clean`` of ``frame`` (from :meth:`start`) ended,
        once it has: "ok", "collided" (another transmission reached it meanwhile, or it
        transmitted) or, with a reception model, "faded" (too weak over noise alone).

        With the disk model the marks of :meth:`start` decide (any overlap, or with
        capture one that began first or together); with a reception model the frame is
        decoded if its SINR over the overlapping ones clears the threshold (capture),
        unless a frame that began later clears it too and takes the receiver over (only
        possible below 0 dB); a transmission of the receiver's own always collides.
        Intervals that only touch (back to back in slots) do not overlap: times closer
        than :data:`TOUCH_S` count as equal."""
        if reception is None:
            return "ok" if clean[0] else "collided"
        heard = self._heard[receiver]
        mine = next(entry for entry in heard if entry[2] == frame)
        lo, hi = mine[0] + TOUCH_S, mine[1] - TOUCH_S
        if any(b < hi and e > lo for b, e in self._own[receiver]):
            return "collided"
        signal = mine[3]
        rivals = self._overlapping(heard, mine[0], mine[1], frame)
        if not reception.decodes(signal, sum(entry[3] for entry in rivals)):
            return "collided" if rivals and reception.decodes(signal) else "faded"
        if reception.threshold < 1.0:
            # Below 0 dB two overlapping frames can both clear the threshold, but a
            # receiver decodes one: a frame that begins later (or together, and no weaker)
            # and clears it too captures the receiver from this one.
            for b, e, other, power, _ in rivals:
                later = b > mine[0] + TOUCH_S or (b >= mine[0] - TOUCH_S and power >= signal)
                if later:
                    theirs = self._overlapping(heard, b, e, other)
                    if reception.decodes(power, sum(entry[3] for entry in theirs)):
                        return "collided"
        return "ok"

    @staticmethod
    def _overlapping(
        heard: deque[tuple[float, float, int, float, list[bool]]],
        begin: float,
        end: float,
        frame: int,
    ) -> list[tuple[float, float, int, float, list[bool]]]:
        """The receptions in ``heard`` other than ``frame`` that overlap [begin, end]."""
        lo, hi = begin + TOUCH_S, end - TOUCH_S
        return [entry for entry in heard if entry[2] != frame and entry[0] < hi and entry[1] > lo]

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

    def idle(self, nodes: Sequence[int]) -> None:
        """The medium at ``nodes`` fell idle (CSMA resumes their count downs)."""

    def busy(self, nodes: Sequence[int]) -> None:
        """The medium at ``nodes`` turned busy (CSMA freezes their count downs)."""

    def sent(self, node: int) -> None:
        """``node``'s transmission ended (CSMA draws its post-backoff)."""

    def kill(self, node: int) -> None:
        """``node`` is dead: forget whatever it was waiting for."""

    def backoff_totals_s(self) -> list[float]:
        """Per node, the time spent counting backoffs down so far."""
        return list(self.backoff_s)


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
    a frame that arrives after it has run out goes on a medium idle for DIFS: DIFS later
    (plain DCF, a backoff of no slots counted from then), or at once (Bianchi's counting).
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
        self.difs_s, self.cw, self.cw_max = channel.difs_s, channel.cw_slots, channel.cw_max_slots
        self._bianchi = channel.cw_counting == "bianchi"
        self._waiting = [False] * n
        self._left: list[int | None] = [None] * n
        self._count_from: list[float | None] = [None] * n
        self._idle_since = [0.0] * n
        self._generation = [0] * n
        # When the node's live timer fires (None: none pending). A freeze leaves the timer
        # in place and a resume that ends later re-arms it when it fires, so a count down
        # frozen k times costs one event per firing, not one per freeze.
        self._timer_due: list[float | None] = [None] * n
        self._frozen = [False] * n  # its count down was frozen by a busy medium
        # Its frame arrived to an idle medium and waits out DIFS with no backoff (DCF).
        self._on_arrival = [False] * n
        # Backoffs are floor(u * window) of uniform draws taken a block at a time: one
        # numpy call per backoff would cost more than the rest of a frame's MAC work.
        self._uniform = DrawBuffer(self._rng.random)

    def _backoff_slots(self, window: int) -> int:
        """A backoff of U{0 .. window - 1} slots, from the run's generator."""
        return int(self._uniform() * window)

    def ready(self, node: int) -> None:
        now = self.env.now
        self._waiting[node] = True
        self._settle(node, now)
        idle = self.medium.on_air_near[node] == 0
        if not idle:
            self.deferrals[node] += 1
        if self._left[node] is not None:
            # A count down is running or frozen: the frame goes when it ends.
            start = self._count_from[node]
            if start is not None and self._timer_due[node] is None:
                self._arm(node, start + (self._left[node] or 0) * self.slot_s, now)
            return
        if idle and now - self._idle_since[node] >= self.difs_s:
            if self._bianchi:
                self._go(node)
                return
            # Plain DCF: the frame goes if the medium stays idle for DIFS from now on, as a
            # backoff of no slots counted from then.
            self._left[node] = 0
            self._on_arrival[node] = True
            self._count_from[node] = now + self.difs_s
            self._arm(node, now + self.difs_s, now)
            return
        self._left[node] = self._backoff_slots(self.cw)
        if idle:
            self._resume(node, now)

    def _resume(self, node: int, now: float) -> None:
        """Count the pending backoff down, from DIFS after the medium fell idle."""
        start = max(self._idle_since[node] + self.difs_s, now)
        self._count_from[node] = start
        if not self._waiting[node]:
            return  # a post-backoff alone needs no timer (see _settle)
        pending = self._timer_due[node]
        due = start + (self._left[node] or 0) * self.slot_s
        if pending is None or pending > due + TOUCH_S:
            self._arm(node, due, now)

    def _settle(self, node: int, now: float) -> None:
        """End a count down that ran out while no frame waited.

        Such a count down (a post-backoff) has no timer: nothing happens when it ends, so
        the node learns it has ended only when it next looks, here."""
        start = self._count_from[node]
        if start is None or self._timer_due[node] is not None:
            return
        due = start + (self._left[node] or 0) * self.slot_s
        if due - now <= TOUCH_S:
            self.backoff_s[node] += due - start
            self._left[node] = self._count_from[node] = None

    def _arm(self, node: int, due: float, now: float) -> None:
        self._generation[node] += 1
        self._timer_due[node] = due
        event = simpy.Timeout(self.env, max(due - now, 0.0), (node, self._generation[node]))
        event.callbacks.append(self._expire)

    def _expire(self, event: simpy.Event) -> None:
        node, generation = event.value
        if generation != self._generation[node]:
            return
        now = self.env.now
        self._timer_due[node] = None
        start = self._count_from[node]
        if start is None:
            return  # frozen: the resume arms a timer
        due = start + (self._left[node] or 0) * self.slot_s
        if due - now > TOUCH_S:
            self._arm(node, due, now)  # frozen and resumed since it was armed
            return
        self.backoff_s[node] += now - start
        self._left[node] = self._count_from[node] = None
        if self._waiting[node]:
            self._go(node)

    def _go(self, node: int) -> None:
        self._waiting[node] = self._on_arrival[node] = False
        self._left[node] = self._count_from[node] = self._timer_due[node] = None
        self._generation[node] += 1
        self._transmit(node)

    def busy(self, nodes: Sequence[int]) -> None:
        now, left = self.env.now, self._left
        for node in nodes:
            if left[node] is not None:  # else no count down to freeze
                self._freeze(node, now)

    def _freeze(self, node: int, now: float) -> None:
        self._settle(node, now)
        start = self._count_from[node]
        if start is None:
            return
        if start + (self._left[node] or 0) * self.slot_s - now <= TOUCH_S:
            # Its count ends in this very slot: carrier sense takes a slot to see the other
            # transmission, so both go (the collisions of 802.11's slotted contention).
            return
        # Freeze: the slots that went by whole, after DIFS, are counted down.
        elapsed = now - start
        if elapsed > 0:
            done = math.floor(elapsed / self.slot_s + 1e-9)
            self._left[node] = max((self._left[node] or 0) - done, 0)
            self.backoff_s[node] += elapsed
        self._count_from[node] = None
        self._frozen[node] = True
        if self._waiting[node]:
            self.deferrals[node] += 1
        if self._on_arrival[node]:
            # The medium turned busy within the DIFS after the frame arrived: the random
            # backoff procedure follows (802.11-2016, 10.3.4.2).
            self._on_arrival[node] = False
            self._left[node] = self._backoff_slots(self.cw)

    def idle(self, nodes: Sequence[int]) -> None:
        now, left, frozen = self.env.now, self._left, self._frozen
        for node in nodes:
            self._idle_since[node] = now
            if left[node] is not None:
                if frozen[node]:
                    frozen[node] = False
                    if self._bianchi:
                        # The busy stretch counts as one step of the count down, at the
                        # end of the DIFS after it (Bianchi's model, EDCA's rule). Plain
                        # DCF counts only the idle slots after DIFS.
                        left[node] = max((left[node] or 0) - 1, 0)
                self._resume(node, now)

    def sent(self, node: int) -> None:
        # Its own frame kept its medium busy for it: DIFS, then a fresh backoff.
        now = self.env.now
        self._idle_since[node] = now
        self._left[node] = self._backoff_slots(self.cw)
        self._frozen[node] = self._on_arrival[node] = False
        if self.medium.on_air_near[node] == 0:
            self._resume(node, now)

    def backoff_totals_s(self) -> list[float]:
        # Counts still running, or run out unobserved (a post-backoff is settled only
        # when its node next looks), count up to now or to their end.
        totals = list(self.backoff_s)
        now = self.env.now
        for node, start in enumerate(self._count_from):
            if start is not None:
                due = start + (self._left[node] or 0) * self.slot_s
                totals[node] += max(min(now, due) - start, 0.0)
        return totals

    def retry(self, node: int, attempt: int) -> None:
        """``node``'s head frame, a unicast, was not acknowledged: its ``attempt``-th
        retransmission waits a backoff from a window doubled ``attempt`` times (at most
        ``cw_max_slots``), counted down like any other."""
        window = min(self.cw << attempt, self.cw_max)
        self._waiting[node] = True
        self._left[node] = self._backoff_slots(window)
        self._frozen[node] = self._on_arrival[node] = False
        self._count_from[node] = None
        if self.medium.on_air_near[node] == 0:
            self._resume(node, self.env.now)

    def kill(self, node: int) -> None:
        self._waiting[node] = False
        self._left[node] = self._count_from[node] = self._timer_due[node] = None
        self._generation[node] += 1
        self._frozen[node] = self._on_arrival[node] = False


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
