"""What the strike achieved: the decision as flown, scored on what happened.

The benefit G (Eq. 18, ``analysis.objective``) scores a decision on the t = 0 plans: it
does not see that the swarm flew on while it talked. The outcome scores the flight
(:class:`netsim.flight.flying.FlightResult`) instead.

A target is **struck** when at least N_j of its strikers arrived, each with an impact
speed of at least Eq. 4's ``b v0`` and within :attr:`StrikeRules.miss_m` of the target,
and all of those within :attr:`StrikeRules.arrival_window_s` of one another (Eq. 6:
they detonate together). Its strike time is the last of those arrivals; the
**mission time** is the last strike time.

**Realised G** = sum of V_j over the struck targets - c x (the path every striker flew
from t = 0 to the end of its last strike: the straight flight while the swarm decided, any
overflight, loiter or aborted strike, the arc and the dive), whether its strike succeeded
or not; a striker a restrike wave released to reserve pays no further. Reserves cost
nothing, as in G (:func:`analysis.objective.realised_benefit` does the arithmetic, beside
G's).

Why a target was not struck (:attr:`TargetOutcome.reason`), first match wins:

- ``not chosen``: no UAV took it, nor would the method with perfect information at
  t = 0 (its reference decision): a choice of the method, not a loss;
- ``out of reach``: no UAV took it, and by the end of the decision fewer than N_j live
  UAVs could strike it from where they were (flying straight on), although N_j could at
  t = 0: it slipped inside turning circles or too close to dive while the swarm talked;
- ``dropped``: no UAV took it although the reference decision does: the talk lost it
  (a disagreement, a timeout, a partition);
- ``under-filled``: fewer than N_j UAVs took it;
- ``striker killed``: a striker died before it arrived;
- ``time limit``: a striker had not arrived when the flight window closed;
- ``missed``, ``too slow``: an arrival off the target, or below ``b v0``;
- ``arrivals apart``: the arrivals spread over more than the window.

Every reason but ``not chosen`` makes the target *lost*.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from analysis.objective import realised_benefit
from netsim.flight.engagement import Engagement
from netsim.flight.flying import FlightResult

NOT_CHOSEN = "not chosen"
OUT_OF_REACH = "out of reach"
DROPPED = "dropped"
UNDER_FILLED = "under-filled"
STRIKER_KILLED = "striker killed"
TIME_LIMIT = "time limit"
TOO_SLOW = "too slow"
MISSED = "missed"
APART = "arrivals apart"
REASONS = (
    NOT_CHOSEN,
    OUT_OF_REACH,
    DROPPED,
    UNDER_FILLED,
    STRIKER_KILLED,
    TIME_LIMIT,
    MISSED,
    TOO_SLOW,
    APART,
)
"""Why a target was not struck, in the order they are tested."""


@dataclass(frozen=True)
class StrikeRules:
    """When a flown strike counts (module docstring).

    Parameters
    ----------
    arrival_window_s : the strikers' arrivals must lie within this many seconds of one
        another (default 0.1 s; the flight lands them within 3 ms of T_j).
    miss_m : largest distance of an arrival from the target, metres (default 1 m).
    """

    arrival_window_s: float = 0.1
    miss_m: float = 1.0


@dataclass(frozen=True)
class TargetOutcome:
    """How one target fared (indices are the scenario's, from 0).

    strikers : UAVs that took it; arrived : those that arrived (any speed, any miss).
    struck : the strike counts; reason : why not ("" when struck, else one of
    :data:`REASONS`); strike_time_s : the last counted arrival (NaN unless struck).
    """

    target: int
    strikers: tuple[int, ...]
    arrived: tuple[int, ...]
    struck: bool
    reason: str
    strike_time_s: float

    @property
    def lost(self) -> bool:
        """Not struck, for a reason other than not having been chosen."""
        return not self.struck and self.reason != NOT_CHOSEN


@dataclass(frozen=True)
class Outcome:
    """The strike as flown (module docstring).

    targets : one :class:`TargetOutcome` per target, by index.
    mission_time_s : the last strike time (NaN if nothing was struck).
    realised_G : value struck minus the cost of the strikers' flown paths.
    path_deciding_m, path_loitering_m, path_striking_m : the strikers' flown path,
        split into the straight flight until each one's plan started (its decision time
        and any overflight), its loiter, and the rest (arc and dive), metres.
    """

    targets: tuple[TargetOutcome, ...]
    mission_time_s: float
    realised_G: float
    path_deciding_m: float
    path_loitering_m: float
    path_striking_m: float

    @property
    def struck(self) -> tuple[int, ...]:
        return tuple(t.target for t in self.targets if t.struck)

    @property
    def lost(self) -> tuple[int, ...]:
        return tuple(t.target for t in self.targets if t.lost)

    def as_dict(self, uav_ids: tuple[int, ...], target_ids: tuple[int, ...]) -> dict:
        """The ``outcome`` block of ``netsim run --json`` (scenario ids, None for NaN)."""

        def number(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        return {
            "mission_time_s": number(self.mission_time_s),
            "realised_G": float(self.realised_G),
            "targets_struck": len(self.struck),
            "targets_lost": len(self.lost),
            "path_m": {
                "deciding": float(self.path_deciding_m),
                "loitering": float(self.path_loitering_m),
                "striking": float(self.path_striking_m),
            },
            "targets": {
                str(target_ids[t.target]): {
                    "struck": t.struck,
                    "reason": t.reason,
                    "strike_time_s": number(t.strike_time_s),
                    "strikers": [uav_ids[k] for k in t.strikers],
                    "arrived": [uav_ids[k] for k in t.arrived],
                }
                for t in self.targets
            },
        }


StrikerPaths = tuple[np.ndarray, np.ndarray, np.ndarray]
"""(charged, deciding, loitering) path of every UAV as a striker, metres
(``netsim.swarm.mission``)."""

Attack = tuple[int, tuple[int, ...], tuple[int, ...]]
"""(target, members, flown): a team sent at a target, and those of its members that flew
their part to its end (the others left it for a restrike wave, ``netsim.swarm.mission``)."""


def attack_counts(
    flight: FlightResult,
    rows: Sequence[int],
    required: int,
    speeds_mps: np.ndarray,
    detonation_multiple: float,
    rules: StrikeRules,
) -> tuple[bool, float]:
    """Whether the members ``rows`` of ``flight`` struck their target (module docstring),
    and when (the last counted arrival; NaN when not struck).

    ``speeds_mps`` holds every row's v0 (Eq. 4 asks for ``b v0`` at impact).
    """
    good = [
        k
        for k in rows
        if flight.outcome[k] == "arrived"
        and flight.impact_speed_mps[k] >= detonation_multiple * speeds_mps[k]
        and flight.miss_m[k] <= rules.miss_m
    ]
    if len(good) < required:
        return False, math.nan
    times = flight.arrival_time_s[good]
    if np.ptp(times) > rules.arrival_window_s:
        return False, math.nan
    return True, float(times.max())


def strike_outcome(
    engagement: Engagement,
    flight: FlightResult,
    attacks: Sequence[Attack],
    reachable_at_end: np.ndarray,
    planned: frozenset[int],
    paths: StrikerPaths,
    speeds_mps: np.ndarray,
    detonation_multiple: float,
    rules: StrikeRules | None = None,
) -> Outcome:
    """Score a flown mission (module docstring).

    Parameters
    ----------
    engagement : the t = 0 engagement (values V_j, required N_j, cost c, feasibility).
    flight : the mission as flown, rows by UAV index.
    attacks : every team sent at a target (:data:`Attack`), in the order they were sent.
    reachable_at_end : (N_t,) int, live UAVs able to strike each target from where they
        were when the first decision ended (``out of reach``).
    planned : the targets of the method's reference decision (``dropped`` against
        ``not chosen``).
    paths : what each UAV flew as a striker (``netsim.swarm.mission.Paths``): its charged path
        and the deciding and loitering parts of it, metres by UAV index.
    speeds_mps : (N_u,) each UAV's speed v0 (Eq. 4's ``b v0``).
    detonation_multiple : b of Eq. 4.
    rules : when a strike counts (default :class:`StrikeRules`).

    Returns
    -------
    The :class:`Outcome`.
    """
    rules = rules or StrikeRules()
    required = engagement.required
    reach_t0 = engagement.feasible & (np.nan_to_num(engagement.gain, nan=0.0) > 0.0)
    by_target: dict[int, list[Attack]] = {}
    for attack in attacks:
        by_target.setdefault(attack[0], []).append(attack)
    targets = []
    for j in range(len(required)):
        sent = by_target.get(j, [])
        strikers = tuple(sorted({k for _, members, _ in sent for k in members}))
        arrived = tuple(
            sorted({k for _, _, flown in sent for k in flown if flight.outcome[k] == "arrived"})
        )
        struck, when, reason = False, math.nan, NOT_CHOSEN
        for _, members, flown in sent:
            ok, at = attack_counts(
                flight, flown, int(required[j]), speeds_mps, detonation_multiple, rules
            )
            if ok:
                struck, when, reason = True, at, ""
                break
            reason = _reason(
                members, flown, flight, int(required[j]), rules, speeds_mps, detonation_multiple
            )
        if reason == NOT_CHOSEN:
            if reachable_at_end[j] < required[j] <= int(reach_t0[:, j].sum()):
                reason = OUT_OF_REACH
            elif j in planned:
                reason = DROPPED
        targets.append(TargetOutcome(j, strikers, arrived, struck, reason, when))
    charged, deciding, loitering = (np.asarray(a, dtype=float) for a in paths)
    total = float(charged.sum())
    struck = [t.target for t in targets if t.struck]
    strike_times = [t.strike_time_s for t in targets if t.struck]
    return Outcome(
        targets=tuple(targets),
        mission_time_s=max(strike_times) if strike_times else math.nan,
        realised_G=realised_benefit(engagement.value, struck, engagement.cost_per_m, total),
        path_deciding_m=float(deciding.sum()),
        path_loitering_m=float(loitering.sum()),
        path_striking_m=total - float(deciding.sum() + loitering.sum()),
    )


def _reason(
    members: tuple[int, ...],
    flown: tuple[int, ...],
    flight: FlightResult,
    required: int,
    rules: StrikeRules,
    speeds_mps: np.ndarray,
    detonation_multiple: float,
) -> str:
    """Why one attack did not count (the first of :data:`REASONS` that applies)."""
    if len(members) < required:
        return UNDER_FILLED
    if len(flown) < len(members) or any(flight.outcome[k] == "killed" for k in flown):
        return STRIKER_KILLED  # a member died, or left for the restrike its death called
    arrived = [k for k in flown if flight.outcome[k] == "arrived"]
    if len(arrived) < len(flown):
        return TIME_LIMIT
    if any(flight.miss_m[k] > rules.miss_m for k in arrived):
        return MISSED
    if any(flight.impact_speed_mps[k] < detonation_multiple * speeds_mps[k] for k in arrived):
        return TOO_SLOW
    return APART
