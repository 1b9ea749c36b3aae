"""Carrying agents' messages across the graph: wireless broadcast, flooding, routing.

The model
---------
- **Broadcast medium.** A transmission reaches every live neighbour of the sender in
  the graph; each reception is lost or delayed on its own (``netsim.radio.channel``).
- **Flooding.** Every message an agent originates gets a key (origin, sequence
  number). A node handles a key once: the first copy is delivered to its agent
  and re-broadcast if its hop count is below the limit; later copies are counted as
  duplicates and dropped (the origin starts out having seen its own message). A
  message travels at most ``limit`` hops: the Transmit's ``hops``, or the channel's
  ``ttl`` when ``hops`` is None. So a flood with a large limit over a connected graph
  of n nodes costs exactly n transmissions.
- **Unicast.** With ``routing="flood"`` a message with a destination is flooded the
  same way, but only the destination hands it to its agent, and the destination does
  not relay it further. With ``routing="shortest"`` it is sent hop by hop along a
  shortest path of the *static* graph, each hop a link-layer unicast heard only by the
  next hop (lowest-index next hop among equal paths). Routes are not repaired when a
  node dies: a route through a dead node loses the message, as it would without a
  routing protocol. A message with no path, or whose hop limit runs out, is counted
  as ``unroutable``.
- **Dead nodes** (``kill``) neither receive, deliver, relay nor transmit; frames they
  had queued but not yet put on the air are discarded, and receptions still on their
  way to them are ignored (counted nowhere).
- **Links that change** (``set_links``, from ``netsim.swarm.mobility``): a frame goes to the
  sender's neighbours at the instant it goes on the air; receptions already on their way
  when a link breaks still arrive. Shortest-path routes are recomputed on the new graph.
- **A shared medium** (``channel.mac`` other than ``"none"``, :mod:`netsim.radio.mac`): a
  node's frames wait in one queue and the MAC puts the head on the air; receptions that
  overlap at a receiver collide (with the disk model's capture, only those that began
  after the one it locked on), and a transmitting node hears nothing.
- **Jamming** (the ``jammed`` filter): after the channel has decided its losses, the
  receptions the filter names are lost too, counted as ``jammed`` (so a jammer leaves
  the channel's own draws, and hence every other reception, as they were).

Cost per message
----------------
No SimPy process per message or per node: receptions are ``simpy.Timeout`` events
with a callback. All receptions of one frame complete at the same instant (the
channel's default, latency drawn per frame), so one event carries them all, in
index order; with ``latency_per_link`` each reception is its own event. A frame
that cannot go on the air at once (processing delay, busy transmitter) costs one
more event. ``in_flight`` counts these pending events, which
is how the simulation knows that nothing is still travelling.

Memory: a node remembers the key of every *relayed* message it has handled (a
message with a hop limit above 1), so a flooding run holds O(messages x nodes)
keys (one small int each); no such key is ever forgotten, because with random
latencies no age bound on a copy in flight exists. A one-hop message cannot reach a
node twice, so it leaves no key behind.

Frames and the transmitter. A frame larger than the channel's ``mtu_bytes`` is
refused (ValueError: the protocol must split what it sends). When a frame a node
*originated* has left its transmitter (after processing, queueing and airtime), the
network calls ``transmitted(node)`` if it was given one: the transmit-done signal
with which an agent paces itself to the radio instead of queueing behind it.

The counters and the transmission log are :mod:`netsim.radio.traffic`.

One idea that reads best whole: :class:`Network` is some 700 lines because its methods are
the steps of one frame's path (queue, on the air, arrive, land, relay, acknowledge), all on
one set of per-node queues, routes and tallies; split across modules, that path would have
to be read in several files at once.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable, Sequence
from typing import NamedTuple

import networkx as nx
import numpy as np
import simpy

from netsim.radio.channel import ChannelConfig, ConstantLatency, DrawBuffer
from netsim.radio.mac import Mac, Medium, make_mac
from netsim.radio.reception import ReceptionModel
from netsim.radio.traffic import Tally, TrafficCounters, TransmissionRecord
from protocol.base import Message, Transmit

Deliver = Callable[[int, Message], None]
Transmitted = Callable[[int], None]
Jammed = Callable[[float, tuple[int, ...]], tuple[int, ...]]
"""``jammed(t_s, receivers)``: the receivers (a subset, in order) whose reception is jammed."""
Positions = Callable[[float, Sequence[int]], np.ndarray]
"""``positions(t_s, nodes)``: where ``nodes`` are at ``t_s``, shape (len(nodes), 3), metres."""


class _Packet(NamedTuple):
    """A message in transit. A NamedTuple, not a dataclass: built once per
    origination on the hot path, and tuples are the cheapest immutable value."""

    origin: int
    seq: int
    key: int
    message: Message
    destination: int | None
    limit: int
    routed: bool


class _Unicast(NamedTuple):
    """A CSMA unicast on the air or waiting for its ACK (``netsim.radio.mac``)."""

    packet: _Packet
    hop: int
    link_to: int
    attempt: int  # retransmissions before this one
    frame: int  # the medium's number of this transmission
    latency_s: float


class Network:
    """The message carrier of one simulation run.

    Parameters
    ----------
    env : the SimPy environment whose clock is simulated seconds.
    graph : undirected graph with nodes ``0 .. n-1``.
    channel : latency, loss, bitrate, TTL and routing.
    rng : source of every random draw of the channel.
    deliver : ``deliver(node, message)`` hands a message to the node's agent.
    log_transmissions : keep a :class:`TransmissionRecord` per frame (off by
        default: the log costs memory and time on the hot path).
    transmitted : ``transmitted(node)`` is called when a frame ``node`` originated
        has left its transmitter (None: no such signal, and no event for it).
    jammed : reception filter of jammers (module docstring); None: no jammer.
    positions : ``positions(t_s, nodes)``, (len(nodes), 3) positions in metres; needed by
        the log-distance reception model (``netsim.radio.reception``).
    """

    def __init__(
        self,
        env: simpy.Environment,
        graph: nx.Graph,
        channel: ChannelConfig,
        rng: np.random.Generator,
        deliver: Deliver,
        *,
        log_transmissions: bool = False,
        transmitted: Transmitted | None = None,
        jammed: Jammed | None = None,
        positions: Positions | None = None,
    ) -> None:
        n = graph.number_of_nodes()
        if set(graph.nodes) != set(range(n)):
            raise ValueError("graph nodes must be the UAV indices 0 .. n-1")
        self._env = env
        self._graph = graph
        self._channel = channel
        self._deliver = deliver
        self._n = n
        # Sorted adjacency makes every result independent of graph insertion order.
        # Tuples: a frame's receivers may be the list itself, and a kill rebuilds them.
        self._neighbours = [tuple(sorted(graph.adj[v])) for v in range(n)]
        self._links = [set(graph.adj[v]) for v in range(n)]  # every link, dead ends too
        self._edges = frozenset((min(a, b), max(a, b)) for a, b in graph.edges)
        self._graph_is_ours = False
        self._jammed = jammed
        self._alive = [True] * n
        self._reception: ReceptionModel | None = None
        self._positions = positions
        if channel.reception != "disk":
            if positions is None:
                raise ValueError("the log-distance reception model needs the UAVs' positions")
            self._reception = ReceptionModel(channel, rng)
        self._sensing_m = channel.sensing_range_m
        self._mac: Mac | None = None
        if channel.mac != "none":
            # The medium reads the live neighbour lists, which links and kills update.
            self._medium = Medium(
                self._neighbours,
                powers=self._reception is not None,
                capture=self._reception is None and channel.capture == "first",
            )
            self._mac = make_mac(env, self._medium, self._transmit_head, channel, rng)
            # Per node, frames waiting: (packet, hop, link_to, retransmissions so far).
            self._queues: list[deque] = [deque() for _ in range(n)]
            self._sending = [False] * n
            self._frames = 0
            # CSMA acknowledges link-layer unicasts (netsim.radio.mac): per node, the unicast
            # on the air or waiting for its ACK, and per receiver the last unicast it
            # decoded from each sender (to drop a retransmission's copy).
            self._acknowledged = channel.mac == "csma"
            self._awaiting: list[_Unicast | None] = [None] * n
            self._last_from: list[dict[int, tuple[int, int]]] = [{} for _ in range(n)]
        self._seen: list[set[int]] = [set() for _ in range(n)]
        self._next_seq = [0] * n
        self._busy_until_s = [0.0] * n
        self._tally = [Tally() for _ in range(n)]
        # The lossless default takes no draws: no call at all on the hot path.
        lossless = channel.loss == 0.0 and channel.burst is None
        self._split = None if lossless else channel.loss_process(n, rng).split
        latency = channel.latency
        if isinstance(latency, ConstantLatency):
            self._latency_s: Callable[[], float] = lambda: latency.latency_s
        else:
            self._latency_s = DrawBuffer(lambda size: latency.sample_s(rng, size))
        # A constant latency is the same whether drawn per link or per frame.
        self._latency_per_link = channel.latency_per_link and not isinstance(
            latency, ConstantLatency
        )
        self._airtime_s_per_byte = 0.0 if channel.bitrate_bps is None else 8.0 / channel.bitrate_bps
        self._next_hop: dict[int, dict[int, int]] = {}
        self._log: list[TransmissionRecord] | None = [] if log_transmissions else None
        self._transmitted = transmitted
        self._processing_s = channel.processing_s
        # Nothing between a relay's decision and its frame's receptions but the latency:
        # no MAC, airtime, processing, loss, reception model, jammer or log.
        self._plain = (
            self._mac is None
            and self._airtime_s_per_byte == 0.0
            and self._processing_s == 0.0
            and self._split is None
            and self._reception is None
            and jammed is None
            and self._log is None
            and not self._latency_per_link
        )
        self.in_flight = 0
        """Pending network events: receptions on their way and frames waiting to go on air."""

    # ------------------------------------------------------------------ public API

    def send(self, node: int, transmit: Transmit) -> None:
        """Originate ``transmit`` at ``node`` now (a no-op if ``node`` is dead).

        Raises ValueError for ``hops < 1``, a destination that is not another node, or
        a frame larger than the channel's MTU.
        """
        if not self._alive[node]:
            return
        size = transmit.message.size_bytes
        if size > self._channel.mtu_bytes:
            raise ValueError(
                f"node {node}: a {size}-byte {type(transmit.message).__name__} exceeds the "
                f"{self._channel.mtu_bytes}-byte MTU"
            )
        hops = self._channel.ttl if transmit.hops is None else transmit.hops
        if isinstance(hops, bool) or not isinstance(hops, int) or hops < 1:
            raise ValueError(f"Transmit.hops must be an integer >= 1 or None, got {hops!r}")
        destination = transmit.destination
        if destination is not None and not (0 <= destination < self._n and destination != node):
            raise ValueError(
                f"Transmit.destination must be another node in 0..{self._n - 1}, "
                f"got {destination!r} from node {node}"
            )
        seq = self._next_seq[node]
        self._next_seq[node] = seq + 1
        key = seq * self._n + node
        if hops > 1:
            self._seen[node].add(key)
        self._tally[node].originated += 1
        routed = destination is not None and self._channel.routing == "shortest"
        packet = _Packet(node, seq, key, transmit.message, destination, hops, routed)
        if routed:
            self._route(node, packet, 1)
        else:
            self._enqueue(node, packet, 1, None)

    def kill(self, node: int) -> None:
        """Silence ``node`` from now on: it neither receives, relays nor transmits."""
        if not self._alive[node]:
            return
        self._alive[node] = False
        for neighbour in self._neighbours[node]:
            self._neighbours[neighbour] = tuple(k for k in self._neighbours[neighbour] if k != node)
        self._neighbours[node] = ()
        if self._mac is not None:
            self.in_flight -= len(self._queues[node])
            self._queues[node].clear()
            self._awaiting[node] = None
            self._mac.kill(node)

    def set_links(self, edges: frozenset[tuple[int, int]]) -> tuple[list, list]:
        """Make ``edges`` (pairs ``(a, b)``, ``a < b``) the links from now on.

        Returns the ``(added, removed)`` links, each sorted. Dead nodes stay silent
        whatever their links.
        """
        if edges == self._edges:
            return [], []
        added = sorted(edges - self._edges)
        removed = sorted(self._edges - edges)
        self._edges = edges
        if not self._graph_is_ours:
            # The caller's graph describes t = 0; routes follow a copy of our own.
            self._graph, self._graph_is_ours = self._graph.copy(), True
        touched = set()
        for a, b in removed:
            self._links[a].discard(b)
            self._links[b].discard(a)
            self._graph.remove_edge(a, b)
            touched.update((a, b))
        for a, b in added:
            self._links[a].add(b)
            self._links[b].add(a)
            self._graph.add_edge(a, b)
            touched.update((a, b))
        alive = self._alive
        for v in touched:
            if alive[v]:
                self._neighbours[v] = tuple(sorted(u for u in self._links[v] if alive[u]))
        self._next_hop.clear()
        return added, removed

    def is_alive(self, node: int) -> bool:
        """Return False once ``node`` has been killed."""
        return self._alive[node]

    def counters(self) -> TrafficCounters:
        """Return the network-wide totals."""
        total = TrafficCounters()
        for snapshot in self.node_counters():
            total = total + snapshot
        return total

    def node_counters(self) -> tuple[TrafficCounters, ...]:
        """Return the counters of every node, by index."""
        if self._mac is not None:
            backoff_s = self._mac.backoff_totals_s()
            for k, tally in enumerate(self._tally):
                tally.deferrals = self._mac.deferrals[k]
                tally.backoff_s = backoff_s[k]
        return tuple(tally.snapshot() for tally in self._tally)

    def busy_share(self) -> float | None:
        """Mean share of the time so far the medium was busy at a node (None: no MAC)."""
        return None if self._mac is None else self._medium.busy_share(self._env.now)

    def transmission_log(self) -> tuple[TransmissionRecord, ...]:
        """Return every frame put on the air so far (empty unless logging is on)."""
        return tuple(self._log) if self._log is not None else ()

    # ------------------------------------------------------------------ hot path

    def _route(self, node: int, packet: _Packet, hop: int) -> None:
        """Forward a routed unicast one hop towards its destination, if it can go."""
        next_hop = self._routes_to(packet.destination).get(node)
        if next_hop is None or hop > packet.limit:
            self._tally[node].unroutable += 1
            return
        self._enqueue(node, packet, hop, next_hop)

    def _routes_to(self, destination: int) -> dict[int, int]:
        table = self._next_hop.get(destination)
        if table is None:
            # BFS from the destination: a node's predecessors are its neighbours one
            # hop closer to it, i.e. its candidate next hops.
            predecessors = nx.predecessor(self._graph, destination)
            table = {u: min(p) for u, p in predecessors.items() if p}
            self._next_hop[destination] = table
        return table

    def _enqueue(self, node: int, packet: _Packet, hop: int, link_to: int | None) -> None:
        """Hand a frame to ``node``'s transmitter: after processing, when it is free."""
        if self._mac is not None:
            self.in_flight += 1  # until it goes on the air
            if self._processing_s > 0:
                event = simpy.Timeout(self._env, self._processing_s, (node, packet, hop, link_to))
                event.callbacks.append(lambda e: self._queue(*e.value))
            else:
                self._queue(node, packet, hop, link_to)
            return
        now = self._env.now
        start_s = now + self._processing_s
        busy = self._busy_until_s[node]
        if busy > start_s:
            start_s = busy
        airtime_s = packet.message.size_bytes * self._airtime_s_per_byte
        self._busy_until_s[node] = start_s + airtime_s
        if start_s > now:
            self.in_flight += 1
            event = simpy.Timeout(self._env, start_s - now, (node, packet, hop, link_to, airtime_s))
            event.callbacks.append(self._on_air_event)
        else:
            self._on_air(node, packet, hop, link_to, airtime_s)

    def _relay_plain(self, node: int, packet: _Packet, hop: int, _link_to: None) -> None:
        """:meth:`_enqueue` and :meth:`_on_air` of a flood's relay on a plain channel
        (``_plain``): the frame goes on the air at once and all its receptions complete
        after one latency. The hot path of flooding, hence spelled out."""
        tally = self._tally[node]
        tally.transmissions += 1
        tally.relays += 1
        size = packet.message.size_bytes
        tally.bytes_sent += size
        if size > tally.max_frame_bytes:
            tally.max_frame_bytes = size
        received = self._neighbours[node]
        if received:
            self.in_flight += 1
            event = simpy.Timeout(self._env, self._latency_s(), (packet, hop, received))
            event.callbacks.append(self._arrive)

    def _queue(self, node: int, packet: _Packet, hop: int, link_to: int | None) -> None:
        """A shared medium: the frame joins ``node``'s queue; the MAC sends the head."""
        if not self._alive[node]:
            self.in_flight -= 1
            return
        self._queues[node].append((packet, hop, link_to, 0))
        if not self._sending[node]:
            self._sending[node] = True
            self._mac.ready(node)

    def _transmit_head(self, node: int) -> float:
        """The MAC's call: ``node``'s head frame goes on the air now; returns its airtime."""
        if not self._alive[node] or not self._queues[node]:
            self._sending[node] = False
            return 0.0
        packet, hop, link_to, attempt = self._queues[node].popleft()
        self.in_flight -= 1
        airtime_s = packet.message.size_bytes * self._airtime_s_per_byte
        latency_s = self._latency_s()
        self._frames += 1
        frame = self._frames
        reach = self._neighbours[node] if self._sensing_m is None else self._sensed(node)
        powers = None if self._reception is None else self._powers(node, reach)
        reached, busy, receptions = self._medium.start(
            node, self._env.now, airtime_s, latency_s, frame, powers, reach
        )
        self._mac.busy(busy)
        if attempt:
            self._tally[node].retries += 1
        unicast = None
        if link_to is not None and self._acknowledged:
            unicast = _Unicast(packet, hop, link_to, attempt, frame, latency_s)
            self._awaiting[node] = unicast
            # Its end starts the ACK timeout, and a retry may follow: the run goes on.
            self.in_flight += 1
        self._on_air(
            node,
            packet,
            hop,
            link_to,
            airtime_s,
            (frame, latency_s, reached, receptions),
            first=attempt == 0,
        )
        done = simpy.Timeout(self._env, airtime_s, (node, reached, receptions, powers, unicast))
        done.callbacks.append(self._sent)
        return airtime_s

    def _sensed(self, node: int) -> tuple[int, ...]:
        """With a sensing range, where a transmission of ``node`` occupies the medium and
        interferes: its neighbours and every live UAV within the range, now."""
        alive = [k for k in range(self._n) if self._alive[k] and k != node]
        if not alive:
            return ()
        where = self._positions(self._env.now, [node, *alive])
        near = np.linalg.norm(where[1:] - where[0], axis=1) <= self._sensing_m
        sensed = {k for k, inside in zip(alive, near.tolist(), strict=True) if inside}
        return tuple(sorted(sensed.union(self._neighbours[node])))

    def _powers(self, node: int, receivers: Sequence[int]) -> list[float] | None:
        """Received powers (mW) of a transmission of ``node`` at ``receivers``, now (None
        without a reception model)."""
        if self._reception is None or not receivers:
            return None
        where = self._positions(self._env.now, [node, *receivers])
        return self._reception.powers_mw(where[0], where[1:])

    def _sent(self, event: simpy.Event) -> None:
        """A shared medium: ``node``'s frame has left; the medium frees, the next goes
        (a unicast's sender waits for its ACK first)."""
        node, reached, receptions, powers, unicast = event.value
        now = self._env.now
        if unicast is not None:
            self.in_flight -= 1
        if unicast is None or not self._alive[node]:
            self._mac.idle(self._medium.end(reached, now))
            if self._alive[node]:
                self._next(node)
            return
        # NAV: who could decode the frame (nothing overlapped it, and strong enough)
        # keeps off the medium until the ACK is due. Held before the frame's end frees
        # them, so their medium never falls idle in between.
        wait_s = 2 * unicast.latency_s + self._channel.sifs_s + self._ack_airtime_s
        decodes = None if self._reception is None else self._reception.decodes
        held = [
            r
            for i, (r, clean) in enumerate(zip(reached, receptions, strict=True))
            if clean[0] and r != unicast.link_to and (decodes is None or decodes(powers[i]))
        ]
        self._mac.busy(self._medium.occupy(held, now))
        self._mac.idle(self._medium.end(reached, now))
        self.in_flight += 2
        release = simpy.Timeout(self._env, wait_s, held)
        release.callbacks.append(self._release)
        timeout = simpy.Timeout(self._env, wait_s + self._mac.slot_s, (node, unicast))
        timeout.callbacks.append(self._ack_timeout)

    def _next(self, node: int) -> None:
        """``node`` is done with its head frame: post-backoff, then the next frame."""
        self._mac.sent(node)
        if self._queues[node]:
            self._mac.ready(node)
        else:
            self._sending[node] = False

    def _release(self, event: simpy.Event) -> None:
        """A virtual occupation (NAV, own ACK) ends."""
        self.in_flight -= 1
        self._mac.idle(self._medium.end(event.value, self._env.now))

    @property
    def _ack_airtime_s(self) -> float:
        return self._channel.ack_bytes * self._airtime_s_per_byte

    def _send_ack(self, event: simpy.Event) -> None:
        """SIFS after decoding a unicast, its receiver sends the ACK (no carrier sense)."""
        self.in_flight -= 1
        receiver, sender, data_frame = event.value
        now = self._env.now
        airtime_s = self._ack_airtime_s
        if not self._alive[receiver] or self._medium.transmitting(receiver, now):
            # Dead, or already sending (an ACK for an earlier frame shorter than SIFS):
            # no ACK, the sender will retry.
            self._mac.idle(self._medium.end((receiver,), now))
            return
        unicast = self._awaiting[sender]
        # The ACK crosses the hop the frame crossed, with its latency (the timeout's).
        latency_s = (
            unicast.latency_s
            if unicast is not None and unicast.frame == data_frame
            else self._latency_s()
        )
        self._frames += 1
        reach = self._neighbours[receiver] if self._sensing_m is None else self._sensed(receiver)
        powers = None if self._reception is None else self._powers(receiver, reach)
        reached, busy, receptions = self._medium.start(
            receiver, now, airtime_s, latency_s, self._frames, powers, reach
        )
        self._mac.busy(busy)
        self._tally[receiver].acks += 1
        self._tally[receiver].bytes_sent += self._channel.ack_bytes
        self.in_flight += 2
        # The ACK's end frees its neighbours and the receiver's own hold (from decoding).
        done = simpy.Timeout(self._env, airtime_s, (*reached, receiver))
        done.callbacks.append(self._release)
        arrive = simpy.Timeout(
            self._env,
            airtime_s + latency_s,
            (sender, data_frame, self._frames, dict(zip(reached, receptions, strict=True))),
        )
        arrive.callbacks.append(self._ack_arrive)

    def _ack_arrive(self, event: simpy.Event) -> None:
        """An ACK ends at its addressee: if it decodes it, its frame is done. The ACK is a
        reception like any other: the channel's loss, a jammer and the medium judge it."""
        self.in_flight -= 1
        sender, data_frame, ack_frame, receptions = event.value
        unicast = self._awaiting[sender]
        if unicast is None or unicast.frame != data_frame or sender not in receptions:
            return  # dead, moved out of range, or the ACK came after its timeout
        if self._split is not None and self._split(unicast.link_to, (sender,))[1]:
            self._tally[sender].dropped += 1
            return
        if self._jammed is not None and self._jammed(self._env.now, (sender,)):
            self._tally[sender].jammed += 1
            return
        verdict = self._medium.verdict(sender, ack_frame, receptions[sender], self._reception)
        if verdict != "ok":
            self._tally[sender].collisions += verdict == "collided"
            self._tally[sender].faded += verdict == "faded"
            return
        self._awaiting[sender] = None
        self._next(sender)

    def _ack_timeout(self, event: simpy.Event) -> None:
        """No ACK in time: retransmit after a longer backoff, or give the frame up."""
        self.in_flight -= 1
        node, unicast = event.value
        if self._awaiting[node] is not unicast or not self._alive[node]:
            return  # acknowledged, or dead
        self._awaiting[node] = None
        attempt = unicast.attempt + 1
        if attempt > self._channel.retry_limit:
            self._tally[node].unacked += 1
            self._next(node)
            return
        self._queues[node].appendleft((unicast.packet, unicast.hop, unicast.link_to, attempt))
        self.in_flight += 1
        self._mac.retry(node, attempt)

    def _on_air_event(self, event: simpy.Event) -> None:
        self.in_flight -= 1
        self._on_air(*event.value)

    def _on_air(
        self,
        node: int,
        packet: _Packet,
        hop: int,
        link_to: int | None,
        airtime_s: float,
        shared: tuple[int, float, tuple[int, ...], list[list[bool]]] | None = None,
        first: bool = True,
    ) -> None:
        """Put a frame on the air: count it, decide losses, schedule its receptions.

        ``shared`` = (frame number, latency, the neighbours reached, the medium's
        reception of each) on a shared medium: the receptions are then judged when they
        complete. ``first`` is False for a unicast's retransmission, which tells no agent
        its frame has left (the first attempt did).
        """
        if not self._alive[node]:
            return
        tally = self._tally[node]
        tally.transmissions += 1
        size = packet.message.size_bytes
        tally.bytes_sent += size
        if size > tally.max_frame_bytes:
            tally.max_frame_bytes = size
        if node != packet.origin:
            tally.relays += 1
        elif self._transmitted is not None and first:
            self.in_flight += 1
            done = simpy.Timeout(self._env, airtime_s, node)
            done.callbacks.append(self._on_transmitted)
        if link_to is None:
            candidates = self._neighbours[node]
        elif link_to in self._neighbours[node]:
            candidates = (link_to,)
        else:
            # Dead or out of reach since the route was chosen; with ACKs the sender
            # retries and gives up, without them the message is unroutable.
            candidates = ()
            if self._alive[link_to] and not (shared is not None and self._acknowledged):
                tally.unroutable += 1
        if self._split is None:
            received, lost = candidates, ()
        else:
            received, lost = self._split(node, candidates)
            for receiver in lost:
                self._tally[receiver].dropped += 1
        if shared is None and self._reception is not None and received:
            # No shared medium, so no interference: an SNR test per reception.
            decodes = self._reception.decodes
            powers = self._powers(node, received)
            faded = [r for r, p in zip(received, powers, strict=True) if not decodes(p)]
            received, lost = self._drop(received, lost, faded, "faded")
        if self._jammed is not None and received:
            jammed = self._jammed(self._env.now, tuple(received))
            received, lost = self._drop(received, lost, jammed, "jammed")
        if self._log is not None:
            self._log.append(
                TransmissionRecord(
                    self._env.now,
                    node,
                    packet.origin,
                    packet.seq,
                    type(packet.message).__name__,
                    size,
                    packet.destination,
                    tuple(received),
                    tuple(lost),
                )
            )
        if not received:
            return
        env = self._env
        if shared is not None:
            frame, latency_s, reached, receptions = shared
            # Receptions in the order of ``received``: all reached, unless some were lost.
            if received is not reached:
                clean = dict(zip(reached, receptions, strict=True))
                receptions = [clean[r] for r in received]
            self.in_flight += 1
            logged = -1 if self._log is None else len(self._log) - 1
            value = (packet, hop, received, frame, receptions, logged, node, link_to)
            event = simpy.Timeout(env, airtime_s + latency_s, value)
            event.callbacks.append(self._arrive_shared)
            return
        if self._latency_per_link:
            # One event per reception, inlined: the simulator's hottest loop.
            self.in_flight += len(received)
            latency_s, arrive = self._latency_s, self._arrive
            for receiver in received:
                event = simpy.Timeout(env, airtime_s + latency_s(), (packet, hop, (receiver,)))
                event.callbacks.append(arrive)
        else:
            # Every reception of the frame completes at once: one event carries them all.
            self.in_flight += 1
            event = simpy.Timeout(env, airtime_s + self._latency_s(), (packet, hop, received))
            event.callbacks.append(self._arrive)

    def _drop(
        self, received: Sequence[int], lost: Sequence[int], gone: Sequence[int], counter: str
    ) -> tuple[Sequence[int], Sequence[int]]:
        """Move the receptions ``gone`` from received to lost, counting them as ``counter``."""
        if not gone:
            return received, lost
        for receiver in gone:
            tally = self._tally[receiver]
            setattr(tally, counter, getattr(tally, counter) + 1)
        out = set(gone)
        return tuple(r for r in received if r not in out), (*lost, *gone)

    def _on_transmitted(self, event: simpy.Event) -> None:
        self.in_flight -= 1
        if self._alive[event.value]:
            self._transmitted(event.value)

    def _arrive_shared(self, event: simpy.Event) -> None:
        """Receptions on a shared medium complete: those that collided are lost."""
        self.in_flight -= 1
        packet, hop, receivers, frame, receptions, logged, sender, link_to = event.value
        alive = self._alive
        if self._reception is None and logged < 0:
            # The disk model without a log, the common case: the medium marked each overlap.
            survivors = []
            for receiver, clean in zip(receivers, receptions, strict=True):
                if alive[receiver]:
                    if clean[0]:
                        survivors.append(receiver)
                    else:
                        self._tally[receiver].collisions += 1
            if link_to is None:
                self._land(packet, hop, survivors)
            else:
                self._land_shared(sender, link_to, frame, packet, hop, survivors)
            return
        survivors, collided, faded = [], [], []
        for receiver, clean in zip(receivers, receptions, strict=True):
            if not alive[receiver]:
                continue
            verdict = self._medium.verdict(receiver, frame, clean, self._reception)
            if verdict == "ok":
                survivors.append(receiver)
            elif verdict == "collided":
                self._tally[receiver].collisions += 1
                collided.append(receiver)
            else:
                self._tally[receiver].faded += 1
                faded.append(receiver)
        if (collided or faded) and logged >= 0:
            record = self._log[logged]
            self._log[logged] = dataclasses.replace(
                record,
                receivers=tuple(r for r in record.receivers if r not in collided + faded),
                lost=(*record.lost, *faded),
                collided=tuple(collided),
            )
        self._land_shared(sender, link_to, frame, packet, hop, survivors)

    def _land_shared(
        self,
        sender: int,
        link_to: int | None,
        frame: int,
        packet: _Packet,
        hop: int,
        survivors: list[int],
    ) -> None:
        """Hand over what a shared medium let through; a CSMA unicast's receiver that
        decoded it ACKs it, and drops it if it is a copy it already has."""
        if link_to is None or not self._acknowledged:
            self._land(packet, hop, survivors)
            return
        if not survivors:
            return  # not decoded: no ACK, the sender will retry
        # The receiver's own MAC holds off from now until its ACK is done: a frame it
        # would relay waits for the ACK, as the SIFS gives the ACK the medium first.
        now = self._env.now
        self._mac.busy(self._medium.occupy((link_to,), now))
        self.in_flight += 1
        ack = simpy.Timeout(self._env, self._channel.sifs_s, (link_to, sender, frame))
        ack.callbacks.append(self._send_ack)
        copy = (packet.key, hop)
        if self._last_from[link_to].get(sender) == copy:
            # A retransmission after a lost ACK: 802.11's duplicate detection.
            tally = self._tally[link_to]
            tally.receptions += 1
            tally.duplicates += 1
            return
        self._last_from[link_to][sender] = copy
        self._land(packet, hop, survivors)

    def _arrive(self, event: simpy.Event) -> None:
        """Receptions complete (in index order): suppress duplicates, relay, deliver."""
        self.in_flight -= 1
        self._land(*event.value)

    def _land(self, packet: _Packet, hop: int, receivers: tuple[int, ...] | list[int]) -> None:
        """Hand completed receptions over: suppress duplicates, relay, deliver."""
        # Locals: this loop runs once per reception, the simulator's hottest path.
        alive, tallies, seen_by = self._alive, self._tally, self._seen
        key, limit, destination, routed = (
            packet.key,
            packet.limit,
            packet.destination,
            packet.routed,
        )
        relay = hop < limit and not routed
        if destination is None and relay:
            # A flood being relayed, the common case: the general loop below, minus
            # the branches that cannot apply.
            message, enqueue, deliver, next_hop = (
                packet.message,
                self._relay_plain if self._plain else self._enqueue,
                self._deliver,
                hop + 1,
            )
            for receiver in receivers:
                if not alive[receiver]:
                    continue
                tally = tallies[receiver]
                tally.receptions += 1
                seen = seen_by[receiver]
                if key in seen:
                    tally.duplicates += 1
                    continue
                seen.add(key)
                enqueue(receiver, packet, next_hop, None)
                tally.delivered += 1
                deliver(receiver, message)
            return
        for receiver in receivers:
            if not alive[receiver]:
                continue
            tally = tallies[receiver]
            tally.receptions += 1
            if limit > 1:
                seen = seen_by[receiver]
                if key in seen:
                    tally.duplicates += 1
                    continue
                seen.add(key)
            # Relay before delivering: forwarding is the radio's job and must not
            # wait on (or be reordered by) what the agent sends in reply.
            at_destination = receiver == destination
            if routed:
                if not at_destination:
                    self._route(receiver, packet, hop + 1)
            elif relay and not at_destination:
                self._enqueue(receiver, packet, hop + 1, None)
            if destination is None or at_destination:
                tally.delivered += 1
                self._deliver(receiver, packet.message)
