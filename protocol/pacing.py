"""When a frame may go on a shared radio: jitter and pacing (RFC 5148).

On a radio that UAVs share, frames that neighbours send at the same instant collide.
A protocol whose frames are triggered by events its neighbours see at the same instant
-- the start, a frame they all received, a timer they all armed then -- sends in
lockstep: under ALOHA every frame collides and every UAV then decides alone. RFC 5148
("Jitter Considerations in Mobile Ad Hoc Networks") prescribes the cure: every
event-triggered or forwarded transmission waits a random *jitter* drawn uniformly from
``[0, MAXJITTER]``. On a shared radio the protocols here also keep their share of the
medium: MAXJITTER grows with what the agent measures of the medium, so a busy one is
sent to less often (the sending rate follows how busy the medium is).

The rule (:class:`Pacer`)
-------------------------
An agent measures how long each of its own frames takes from the moment it hands the
frame to its radio to the moment the radio reports it sent (``on_transmitted``): the
airtime plus the medium access delay (CSMA's deferral and backoff), so it grows with
contention. ``airtime_s`` is the smoothed value (gain 1/4, as TCP's SRTT), and

    MAXJITTER = clip((k + 1) * airtime_s / medium_share, min_jitter_s, max_jitter_s)

for an agent that hears k neighbours (before its first frame is sent, the airtime of a
frame of the MTU, ``initial_airtime_s``). If each of the k + 1 UAVs of a neighbourhood
sends at most one frame per MAXJITTER / 2 on average, together they hold the medium
about ``2 * medium_share`` of the time; at the default 0.1 that is about 20 %, below
pure ALOHA's peak (18 % of throughput at 50 % offered load) where a frame's chance to
meet no other is ``exp(-2G)`` ~ 0.67, and well inside what CSMA carries. The jitter is
also added to the transmission that follows a busy radio, so a backlog does not leave
in a burst the moment the radio frees.

On a radio of its own (``shared_medium=False``: the simulator's ``mac="none"``, where
frames never collide) there is nothing to share and nothing to desynchronise: the
pacer draws nothing and delays nothing, so the agents behave exactly as without it.

Randomness: each agent's pacer draws from its own ``numpy.random.Generator``, spawned
by the simulator from the run's one seeded generator, so a seed fixes every jitter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PacingConfig:
    """Knobs of :class:`Pacer` (times in seconds of simulated time).

    shared_medium : the agent's radio shares one channel with its neighbours (a MAC
        other than ``none``). False (default): no jitter, no pacing.
    medium_share : the share of the medium the agents of one neighbourhood aim to
        hold between them, halved (module docstring). Default 0.1; in (0, 1].
    min_jitter_s : the smallest MAXJITTER. Default 0.002, a few short frames at
        1 Mbit/s.
    initial_airtime_s : the airtime assumed before any is measured, seconds: what
        spreads the first frames, which all UAVs send at once. The simulator gives the
        airtime of a frame of the MTU at the radio's bitrate (a radio knows its own rate;
        under slotted ALOHA it is the slot, and a jitter shorter than a slot would put
        every first frame in the same slot). Default 0.
    max_jitter_s : the largest MAXJITTER. Default 1.0: a jitter must stay below the
        protocols' round and settle timeouts (RFC 5148, section 5: MAXJITTER below
        the message interval).
    """

    shared_medium: bool = False
    medium_share: float = 0.1
    min_jitter_s: float = 0.002
    max_jitter_s: float = 1.0
    initial_airtime_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.initial_airtime_s < math.inf:
            raise ValueError(f"initial_airtime_s must be >= 0, got {self.initial_airtime_s}")
        if not 0.0 < self.medium_share <= 1.0:
            raise ValueError(f"medium_share must be in (0, 1], got {self.medium_share}")
        if not 0.0 <= self.min_jitter_s <= self.max_jitter_s < math.inf:
            raise ValueError(
                "need 0 <= min_jitter_s <= max_jitter_s < inf, got "
                f"{self.min_jitter_s} and {self.max_jitter_s}"
            )


class Pacer:
    """One agent's jitter draws and airtime measurement (module docstring).

    Parameters
    ----------
    config : the knobs.
    rng : the agent's generator; needed only when ``config.shared_medium`` is true.

    Raises
    ------
    ValueError if the medium is shared and no generator is given.
    """

    __slots__ = ("_handed_s", "_rng", "_sampled", "airtime_s", "config")

    def __init__(self, config: PacingConfig, rng: np.random.Generator | None = None) -> None:
        if config.shared_medium and rng is None:
            raise ValueError("a pacer on a shared medium needs a random generator")
        self.config = config
        self._rng = rng
        self._handed_s: float | None = None
        self._sampled = False
        self.airtime_s = config.initial_airtime_s
        """Smoothed time from handing a frame to the radio to its being sent, seconds (the
        configured initial value until the first sample)."""

    @property
    def active(self) -> bool:
        """Does this pacer delay anything (a shared medium)?"""
        return self.config.shared_medium

    def max_jitter_s(self, neighbours: int) -> float:
        """MAXJITTER for an agent hearing ``neighbours`` others (0 on a radio of its own)."""
        if not self.active:
            return 0.0
        c = self.config
        wanted = (neighbours + 1) * self.airtime_s / c.medium_share
        return min(max(wanted, c.min_jitter_s), c.max_jitter_s)

    def answer_floor_s(self, neighbours: int) -> float:
        """The longest a neighbour's answer to a frame of ours can take on a shared
        radio, seconds: our jitter and then its own, ``2 * MAXJITTER`` (0 if inactive).
        A timer that waits for an answer and fires sooner only adds traffic, or on a
        protocol that counts unanswered frames, takes a live neighbour for gone."""
        return 2.0 * self.max_jitter_s(neighbours)

    def jitter_s(self, neighbours: int) -> float:
        """A jitter drawn from ``U[0, MAXJITTER]``, seconds (0, drawing nothing, if inactive)."""
        if not self.active:
            return 0.0
        assert self._rng is not None
        return float(self._rng.uniform(0.0, self.max_jitter_s(neighbours)))

    def handed(self, now_s: float) -> None:
        """The agent handed a frame (or a burst of them) to its radio at ``now_s``."""
        if self._handed_s is None:
            self._handed_s = now_s

    def sent(self, now_s: float) -> None:
        """The radio reported the frames handed over sent at ``now_s``: a sample."""
        if self._handed_s is None:
            return
        sample = now_s - self._handed_s
        self._handed_s = None
        self.airtime_s = 0.75 * self.airtime_s + 0.25 * sample if self._sampled else sample
        self._sampled = True
