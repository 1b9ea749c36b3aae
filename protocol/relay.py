"""Who relays: the coverage condition by which a DCSDM agent leaves the forwarding of
others' records to its neighbours (``protocol.dcsdm_agent``'s docstring, "Who relays")."""

from __future__ import annotations

from collections.abc import Mapping
from enum import StrEnum

from protocol.dcsdm import bits


class Relay(StrEnum):
    """Which agents forward others' records (``protocol.dcsdm_agent``'s docstring, "Who relays")."""

    ALL = "all"
    BACKBONE = "backbone"


def covered_by_higher(uav: int, mine: int, lists: Mapping[int, int | None]) -> bool:
    """May ``uav`` leave the forwarding of others' records to its neighbours?

    True when a connected set of its neighbours of higher priority (more neighbours,
    then the higher index) reaches all its other neighbours: a record any of them
    forwards then reaches every neighbour of ``uav`` through the others. On a graph
    the lists describe truly, the UAVs for which it is False form a connected
    dominating set (Wu and Dai's coverage condition), so records forwarded by those
    alone reach every UAV. Two neighbours count as linked only when each one's list
    names the other.

    Parameters
    ----------
    uav : this UAV's index.
    mine : mask of the neighbours it hears.
    lists : for each neighbour in ``mine``, the mask of the neighbours its last list
        named, or None if it sent none yet (then ``uav`` cannot rely on it: False).

    Returns
    -------
    True if ``uav`` need not forward others' records.
    """
    rank = (mine.bit_count(), uav)
    higher = 0
    for k in bits(mine):
        listed = lists[k]
        if listed is None:
            return False
        if (listed.bit_count(), k) > rank:
            higher |= 1 << k
    while higher:
        seed = higher & -higher
        component = frontier = seed
        reach = 0
        while frontier:
            k = frontier.bit_length() - 1
            frontier &= ~(1 << k)
            listed = lists[k]
            assert listed is not None
            reach |= listed
            for j in bits(listed & higher & ~component):
                if lists[j] >> k & 1:
                    component |= 1 << j
                    frontier |= 1 << j
        if mine & ~(reach | component) == 0:
            return True
        higher &= ~component
    return False
