"""A loopback driver: agents talk to each other directly, in a seeded random order.

This is the test bench for protocol agents without the network simulator. Its
clock is virtual and its network is *infinitely fast*: every message that is in
flight is delivered before any timer fires, and the clock only jumps forward to
the next timer when nothing is in flight. Among the messages in flight, the next
one to deliver is drawn uniformly at random from one seeded generator, so any
delivery order can occur and every order is reproducible.

Faults can be injected per delivery: ``drop_p`` loses it, ``duplicate_p`` delivers
it and keeps a copy in flight (to be delivered again later, in random order), and
``drop_if(receiver, message)`` loses exactly the deliveries a test singles out.

A broadcast (``Transmit(destination=None)``) reaches every other agent, or only
``neighbours[sender]`` when a neighbour map is given; the ``hops`` field is
ignored (there is no relaying here). A unicast reaches its destination. The radio
is free again at once: an agent with ``on_transmitted`` is told right after each of
its transmissions.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from protocol.base import Agent, Message, Note, SetTimer, Transmit


@dataclass(frozen=True)
class LoopbackRun:
    """What a loopback run did.

    ``decisions[k]``/``finished[k]`` are agent k's final state; ``decision_changes``
    lists (time_s, uav, decision) for every change; ``notes`` lists
    (time_s, uav, kind, text); ``quiescent`` is False when ``until_s`` or
    ``max_deliveries`` stopped the run while work remained.
    """

    decisions: tuple[int | None, ...]
    finished: tuple[bool, ...]
    time_s: float
    deliveries: int
    transmissions: int
    dropped: int
    quiescent: bool
    decision_changes: tuple[tuple[float, int, int | None], ...]
    notes: tuple[tuple[float, int, str, str], ...]


def run_loopback(
    agents: Sequence[Agent],
    rng: np.random.Generator,
    *,
    neighbours: Mapping[int, Collection[int]] | None = None,
    drop_p: float = 0.0,
    duplicate_p: float = 0.0,
    drop_if: Callable[[int, Message], bool] | None = None,
    until_s: float = 3600.0,
    max_deliveries: int = 10_000_000,
) -> LoopbackRun:
    """Run ``agents`` against each other until nothing is left to do.

    Parameters
    ----------
    agents : agent k must have ``agent.uav == k``.
    rng : the only source of randomness (delivery order, drops, duplicates).
    neighbours : optional map uav -> uavs that hear its broadcasts (default: all).
    drop_p, duplicate_p : per-delivery probabilities of loss and of duplication.
    drop_if : ``drop_if(receiver, message)`` True loses that delivery (counted as dropped).
    until_s : virtual-time bound; timers due later are never fired.
    max_deliveries : bound on deliveries (guards against a protocol that never
        stops talking).

    Returns
    -------
    LoopbackRun
    """
    if any(agent.uav != k for k, agent in enumerate(agents)):
        raise ValueError("agents must be ordered by uav index (agent k has uav == k)")
    n = len(agents)
    in_flight: list[tuple[int, Message]] = []
    timers: list[tuple[float, int, int, str]] = []  # (due_s, seq, uav, key)
    armed: dict[tuple[int, str], int] = {}  # latest seq per (uav, key); older entries are stale
    seq = 0
    transmissions = deliveries = dropped = 0
    now = 0.0
    notes: list[tuple[float, int, str, str]] = []
    changes: list[tuple[float, int, int | None]] = []
    last_decision: list[int | None] = [None] * n

    def carry_out(uav: int, actions: list) -> None:
        nonlocal seq, transmissions
        pending = list(actions)
        while pending:
            action = pending.pop(0)
            if isinstance(action, Transmit):
                transmissions += 1
                if action.destination is not None:
                    receivers: Collection[int] = (action.destination,)
                elif neighbours is not None:
                    receivers = neighbours[uav]
                else:
                    receivers = range(n)
                in_flight.extend((r, action.message) for r in receivers if r != uav)
                transmitted = getattr(agents[uav], "on_transmitted", None)
                if transmitted is not None:
                    pending.extend(transmitted(now))
            elif isinstance(action, SetTimer):
                seq += 1
                armed[(uav, action.key)] = seq
                heapq.heappush(timers, (now + action.delay_s, seq, uav, action.key))
            elif isinstance(action, Note):
                notes.append((now, uav, action.kind, action.text))
            else:
                raise TypeError(f"agent {uav} returned an unknown action {action!r}")
        decision = agents[uav].decision
        if decision != last_decision[uav]:
            last_decision[uav] = decision
            changes.append((now, uav, decision))

    for k in rng.permutation(n):
        carry_out(int(k), agents[int(k)].start(now))

    quiescent = True
    while True:
        if in_flight:
            if deliveries >= max_deliveries:
                quiescent = False
                break
            pick = int(rng.integers(len(in_flight)))
            in_flight[pick], in_flight[-1] = in_flight[-1], in_flight[pick]
            receiver, message = in_flight[-1]
            if duplicate_p > 0.0 and rng.random() < duplicate_p:
                pass  # keep the copy in flight: it will be delivered again later
            else:
                in_flight.pop()
            if (drop_p > 0.0 and rng.random() < drop_p) or (
                drop_if is not None and drop_if(receiver, message)
            ):
                dropped += 1
                continue
            deliveries += 1
            carry_out(receiver, agents[receiver].on_message(message, now))
            continue
        while timers and armed.get((timers[0][2], timers[0][3])) != timers[0][1]:
            heapq.heappop(timers)
        if not timers:
            break
        if timers[0][0] > until_s:
            quiescent = False
            break
        due, _, uav, key = heapq.heappop(timers)
        del armed[(uav, key)]
        now = due
        carry_out(uav, agents[uav].on_timer(key, now))

    return LoopbackRun(
        decisions=tuple(a.decision for a in agents),
        finished=tuple(a.finished for a in agents),
        time_s=now,
        deliveries=deliveries,
        transmissions=transmissions,
        dropped=dropped,
        quiescent=quiescent,
        decision_changes=tuple(changes),
        notes=tuple(notes),
    )
