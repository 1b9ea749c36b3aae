"""Time-consistent flight: fly a strike decision so that each target's strikers arrive together.

The decision (an assignment, and the instant each UAV committed to it) becomes flown
trajectories of the Eq. 8 point mass, integrated for every UAV at once with the guidance
of :mod:`netsim.flight.kinematics`. Nothing is drawn from the planned geometry: positions,
arrival times, impact speeds and misses are what the integrator produced.

The timeline of one UAV
-----------------------
1. **Before its commit** a UAV keeps its decision-time heading and speed, straight and
   level: a late decision is a strike that starts late, from further on. The autopilot
   runs at the integration rate, so the flight starts at the first step boundary at or
   after the commit time (at most ``dt_s`` later).
2. **Re-plan at the start.** The arc-tangent plan is recomputed from the state at that
   instant (same speed and heading, moved position), so ``t_min`` is that of the UAV's
   real starting point. A late decision can have carried the UAV into the zone where its
   target is not strikable (inside the turning circle, or too close to accelerate to
   ``b v0`` or to pitch over into the dive). The UAV then holds its heading until the first
   step at which the plan is feasible again. That always happens: once the horizontal
   distance reaches ``r + hypot(r, l)`` (``r`` the turning radius, ``l`` the required
   leg of :func:`netsim.flight.kinematics.required_leg_m`), every bearing is feasible, which
   bounds the search. The overflight is reported as the gap between ``commit_time_s`` and
   ``start_time_s``. (The engagement, computed at t = 0, only serves to refuse pairs that
   were never feasible.)
3. **Loiter** (only when the target time needs it, see below): ``n`` full level circles
   at constant speed and the constant turn rate ``2 pi n / L`` (at most ``omega_max``)
   in the plan's turn direction, which brings the UAV back to its starting state after
   exactly ``L`` seconds, so the plan and its feasibility still hold unchanged. ``n`` is
   the largest count whose rate stays within ``omega_max``, so the circles stay small
   (radius at most ``2 r``). A full circle takes at least ``2 pi / omega_max`` (5.7 s
   with Table 2's 1.1 rad/s): a loiter is either absent or at least that long.
4. **Arc** at constant speed and the maximum turn rate, exactly as in
   :func:`netsim.flight.guidance.fly` (the planned turning radius holds).
5. **Straight leg** with pursuit guidance and the *arrival-time controller* below, until
   ground contact or closest approach (the exact instant is found within the step).

A UAV with no target stays in phase 1 until the end of the flight window, the last
target time plus ``tail_s``. A killed UAV stops at its kill time (integrated to that
instant): its trajectory ends there and it never arrives.

When each UAV must arrive, and how its straight leg makes it on time, is
:mod:`netsim.flight.timing`.

Outputs
-------
Samples are taken every ``sample_dt_s`` on one grid ``t_s = 0, sample_dt_s, ...`` up to
the end of the window; a UAV's samples after its end (arrival, death) are NaN, and its
exact final state (off the grid) is kept separately (``final``) and appended as the last
row of :meth:`FlightResult.trajectory_rows`. The arrival spread of a target is over the
members that arrived (a killed member is missing from it, and from the impact and miss
figures); figures over no arrived member are NaN (``None`` in :meth:`~FlightResult.metrics`).

Cost: one vectorised Eq. 8 step for all UAVs per ``dt_s``, about 0.3 ms for 50 UAVs; 50
UAVs, all assigned, commits spread over 15 s and a 28 s window, fly in 0.9 s (0.5 s with
the optimum's 23 strikers). Flown arrivals land within 3 ms of ``T_j`` in every case we
measured (random 50 x 15 worlds, commits spread over up to 15 s, loiters and overflights).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from netsim.flight import kinematics as kin
from netsim.flight.engagement import Engagement
from netsim.flight.guidance import guidance_controls, step_arrivals
from netsim.flight.timing import TICK_EPS, arrival_control, plan_schedule
from protocol.problem import Assignment
from scenarios.model import Scenario

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "t_s",
    "uav",
    "x_m",
    "y_m",
    "z_m",
    "speed_mps",
    "yaw_rad",
    "pitch_rad",
)


# ------------------------------------------------------------------ the result


@dataclass(frozen=True)
class TargetFlight:
    """How the strike on one target was flown.

    Fields
    ------
    members : indices of the UAVs assigned to it, ascending.
    arrival_time_s : the planned common arrival time T_j (s).
    arrival_spread_s : latest minus earliest flown arrival among the members that arrived
        (s); NaN when none did.
    min_impact_speed_mps : lowest flown impact speed among those (m/s); NaN when none did.
    required_impact_speed_mps : Eq. 4's ``b v0``, the largest over the members (m/s).
    max_miss_m : largest distance from a flown end point to the target among the members
        that arrived (m); NaN when none did.
    """

    members: tuple[int, ...]
    arrival_time_s: float
    arrival_spread_s: float
    min_impact_speed_mps: float
    required_impact_speed_mps: float
    max_miss_m: float


@dataclass(frozen=True, eq=False)
class FlightResult:
    """Flown trajectories of every UAV for one decision, and what they achieved.

    Sampled trajectories (shape ``(n_uavs, len(t_s))``, NaN after a UAV's end)
    ---------------------------------------------------------------------------
    t_s : the common sample times (s), from 0 every ``sample_dt_s`` to the window's end.
    x_m, y_m, z_m, speed_mps, yaw_rad, pitch_rad : the Eq. 8 state at those times.

    Per UAV (index order, arrays of shape ``(n_uavs,)`` unless said otherwise)
    ---------------------------------------------------------------------------
    uav_ids, target_ids : the scenario's 1-based ids.
    assignment : target index or None per UAV, as flown.
    outcome : "arrived", "killed", "reserve" (no target, flew to the window's end) or
        "time limit" (assigned, neither arrived nor died within the window).
    commit_time_s : when the UAV committed (s); NaN for reserves.
    start_time_s : when it started its plan (s): the commit rounded up to a step, plus any
        overflight (module docstring); NaN for reserves.
    loiter_s : time spent loitering (s); 0 for reserves.
    planned_arrival_s : T_j of its target (s); NaN for reserves.
    end_time_s : time of its last state (arrival, death or window end), s.
    final : its state at ``end_time_s`` (a :class:`~netsim.flight.kinematics.PointMass`).
    arrival_time_s, impact_speed_mps : flown arrival (s) and impact speed (m/s); NaN
        unless it arrived.
    miss_m : distance from its last state to its target (m); NaN for reserves.
    path_m : length of the path it flew from t = 0 to ``end_time_s`` (m), summed over the
        integrator's steps (chords of 10 ms steps: exact to well below a millimetre).

    Per struck target
    -----------------
    targets : ``{target index: TargetFlight}``.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    z_m: np.ndarray
    speed_mps: np.ndarray
    yaw_rad: np.ndarray
    pitch_rad: np.ndarray
    uav_ids: tuple[int, ...]
    target_ids: tuple[int, ...]
    assignment: Assignment
    outcome: tuple[str, ...]
    commit_time_s: np.ndarray
    start_time_s: np.ndarray
    loiter_s: np.ndarray
    planned_arrival_s: np.ndarray
    end_time_s: np.ndarray
    final: kin.PointMass
    arrival_time_s: np.ndarray
    impact_speed_mps: np.ndarray
    miss_m: np.ndarray
    path_m: np.ndarray
    targets: Mapping[int, TargetFlight]

    def metrics(self) -> dict[str, dict[str, object]]:
        """Per struck target, keyed by its 1-based id as a string (for ``--json``).

        Keys: ``members`` (list of 1-based UAV ids), ``arrival_time_s``,
        ``arrival_spread_s``, ``min_impact_speed_mps``, ``required_impact_speed_mps``,
        ``max_miss_m``; plain floats, ``None`` where undefined (no member arrived).
        """

        def number(value: float) -> float | None:
            return float(value) if math.isfinite(value) else None

        return {
            str(self.target_ids[j]): {
                "members": [self.uav_ids[k] for k in flight.members],
                "arrival_time_s": number(flight.arrival_time_s),
                "arrival_spread_s": number(flight.arrival_spread_s),
                "min_impact_speed_mps": number(flight.min_impact_speed_mps),
                "required_impact_speed_mps": number(flight.required_impact_speed_mps),
                "max_miss_m": number(flight.max_miss_m),
            }
            for j, flight in sorted(self.targets.items())
        }

    def trajectory_rows(self) -> list[dict[str, float | int]]:
        """The trajectories as rows for ``trajectories.csv``, UAV-major, in time order.

        Columns :data:`TRAJECTORY_COLUMNS`: ``t_s``, ``uav`` (1-based id), ``x_m``, ``y_m``,
        ``z_m``, ``speed_mps``, ``yaw_rad``, ``pitch_rad``. Each UAV has its samples on the
        common grid up to its end, then its exact final state when that falls off the grid
        (an arrival or a death between samples). Values are plain Python scalars.
        """
        series = (self.x_m, self.y_m, self.z_m, self.speed_mps, self.yaw_rad, self.pitch_rad)
        final = self.final.columns()
        rows: list[dict[str, float | int]] = []
        for k, uav_id in enumerate(self.uav_ids):
            alive = np.flatnonzero(~np.isnan(self.x_m[k]))
            values = [(float(self.t_s[i]), *(float(c[k, i]) for c in series)) for i in alive]
            end = float(self.end_time_s[k])
            if not alive.size or end > values[-1][0] + TICK_EPS:
                values.append((end, *(float(c[k]) for c in final)))
            rows.extend(
                {"t_s": t, "uav": uav_id, **dict(zip(TRAJECTORY_COLUMNS[2:], state, strict=True))}
                for t, *state in values
            )
        return rows


# ------------------------------------------------------------------- the flight


def _check_inputs(
    scenario: Scenario,
    engagement: Engagement,
    assignment: Assignment,
    commit_time_s: Sequence[float | None],
    kill_time_s: Sequence[float | None] | None,
    dt_s: float,
    sample_dt_s: float,
    tail_s: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Validate; return commit and kill times as float arrays (NaN / inf when absent)."""
    n = scenario.n_uavs
    if engagement.feasible.shape != (n, scenario.n_targets):
        raise ValueError(
            f"engagement has shape {engagement.feasible.shape}, "
            f"scenario needs {(n, scenario.n_targets)}"
        )
    if not dt_s > 0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    every = round(sample_dt_s / dt_s)
    if not (sample_dt_s > 0 and every >= 1 and abs(every * dt_s - sample_dt_s) < 1e-9):
        raise ValueError(f"sample_dt_s must be a positive multiple of dt_s, got {sample_dt_s}")
    if not (tail_s >= 0 and math.isfinite(tail_s)):
        raise ValueError(f"tail_s must be a finite number >= 0, got {tail_s}")
    for name, values in (("assignment", assignment), ("commit_time_s", commit_time_s)):
        if len(values) != n:
            raise ValueError(f"{name} has {len(values)} entries, scenario has {n} UAVs")
    if kill_time_s is not None and len(kill_time_s) != n:
        raise ValueError(f"kill_time_s has {len(kill_time_s)} entries, scenario has {n} UAVs")
    commit = np.full(n, np.nan)
    for k, (j, uav) in enumerate(zip(assignment, scenario.uavs, strict=True)):
        if j is None:
            continue
        if not (isinstance(j, int | np.integer) and 0 <= j < scenario.n_targets):
            raise ValueError(f"assignment[{k}] (UAV {uav.id}) is not a target index: {j!r}")
        if not engagement.feasible[k, j]:
            raise ValueError(
                f"assignment[{k}]: UAV {uav.id} cannot strike target "
                f"{scenario.targets[j].id} ({engagement.reason(k, j)})"
            )
        when = commit_time_s[k]
        if when is None or not (math.isfinite(when) and when >= 0):
            raise ValueError(
                f"commit_time_s[{k}] (UAV {uav.id}) must be a finite time >= 0, got {when}"
            )
        commit[k] = when
    kill = np.full(n, np.inf)
    for k, when in enumerate(kill_time_s or ()):
        if when is None:
            continue
        if math.isnan(when) or when < 0:
            raise ValueError(f"kill_time_s[{k}] must be a time >= 0 or None, got {when}")
        kill[k] = when
    return commit, kill, every


def fly_decision(
    scenario: Scenario,
    engagement: Engagement,
    assignment: Assignment,
    commit_time_s: Sequence[float | None],
    kill_time_s: Sequence[float | None] | None = None,
    dt_s: float = 0.01,
    sample_dt_s: float = 0.05,
    tail_s: float = 2.0,
    horizon_s: float = math.inf,
) -> FlightResult:
    """Fly a decision through the Eq. 8 integrator with time-consistent arrivals (Eq. 6).

    Parameters
    ----------
    scenario : the world (UAVs at decision time t = 0, targets, limits, b).
    engagement : ``compute_engagement(scenario)``; every assigned pair must be feasible in it.
    assignment : target index or None per UAV (index order).
    commit_time_s : per UAV, the simulated time (s, >= 0) it committed its decision; it flies
        straight and level until then. Entries of unassigned UAVs are ignored (may be None).
    kill_time_s : per UAV, the time (s) it dies, or None (never); default: nobody dies.
    dt_s : integration step (s); also the autopilot's control period.
    sample_dt_s : sampling step of the output trajectories (s), a multiple of ``dt_s``.
    tail_s : how long the window runs past the last target time T_j (s).
    horizon_s : stop the window there (s) if it would end later: the first part of the
        same flight (``netsim.swarm.mobility`` needs a team's positions only while the swarm
        still talks); UAVs still flying then end as "time limit".

    Returns
    -------
    The :class:`FlightResult`.

    Raises
    ------
    ValueError
        naming the argument, for wrong lengths, bad times or steps, an assignment entry
        that is not a target index, or an assigned pair that is infeasible.
    """
    commit, kill, every = _check_inputs(
        scenario, engagement, assignment, commit_time_s, kill_time_s, dt_s, sample_dt_s, tail_s
    )
    limits = scenario.limits
    n = scenario.n_uavs
    plan = plan_schedule(scenario, assignment, commit, dt_s)
    window_s = max((t_j for _, t_j in plan.targets.values()), default=0.0) + tail_s
    window_s = min(window_s, horizon_s)
    n_samples = math.ceil(window_s / sample_dt_s - TICK_EPS) + 1
    n_steps = (n_samples - 1) * every

    samples = np.full((6, n, n_samples), np.nan)
    end_s = np.full(n, np.nan)
    final = np.full((n, 6), np.nan)
    outcome = ["reserve" if j is None else "time limit" for j in assignment]
    state = kin.PointMass.from_uavs(scenario.uavs)
    active = np.ones(n, dtype=bool)
    turning = plan.turning.copy()
    w_max = limits.max_turn_rate_radps

    path_m = np.zeros(n)

    def end(i: int, t_s: float, last: kin.PointMass, how: str) -> None:
        end_s[i], final[i], outcome[i] = t_s, last.as_array()[0], how
        path_m[i] += math.dist(final[i, :3], (state.x_m[i], state.y_m[i], state.z_m[i]))
        active[i] = False

    for k in range(n_steps):
        t_s = k * dt_s
        if k % every == 0:
            samples[:, active, k // every] = state.as_array()[active].T
        loitering = (k >= plan.start_tick) & (k < plan.guide_tick)
        guiding = active & (k >= plan.guide_tick)
        diving = guiding & ~turning
        accel = np.zeros(n)
        if diving.any():
            accel[diving] = arrival_control(
                state.take(diving),
                plan.target_m[diving],
                plan.arrival_s[diving],
                plan.aim_mps[diving],
                t_s + dt_s,
                limits,
                dt_s,
            )
        (mu, omega, a), to_turn = guidance_controls(
            state, plan.target_m, plan.direction, turning, accel, dt_s, limits
        )
        # Waiting and loitering UAVs fly level at constant speed (pitch is 0, speed in range,
        # loiter rate <= omega_max), so their controls need no clamping.
        controls = (
            np.where(guiding, mu, 0.0),
            np.where(guiding, omega, np.where(loitering, plan.loiter_radps, 0.0)),
            np.where(guiding, a, 0.0),
        )
        new = kin.advance(state, *controls, dt_s)
        strikes = step_arrivals(state, new, controls, plan.target_m, diving, dt_s)
        deaths = np.flatnonzero(active & (kill < t_s + dt_s))
        for i in sorted(set(strikes) | set(deaths.tolist())):
            kill_tau = max(kill[i] - t_s, 0.0)
            if i in strikes and strikes[i][0] <= kill_tau:
                tau, last, _ = strikes[i]
                end(i, t_s + tau, last, "arrived")
            else:
                own = tuple(c[[i]] for c in controls)
                end(i, t_s + kill_tau, kin.advance(state.take([i]), *own, kill_tau), "killed")
        turning &= ~guiding | (to_turn > w_max * dt_s)
        step_m = np.sqrt(
            (new.x_m - state.x_m) ** 2 + (new.y_m - state.y_m) ** 2 + (new.z_m - state.z_m) ** 2
        )
        path_m[active] += step_m[active]
        state = new

    t_end = n_steps * dt_s
    samples[:, active, -1] = state.as_array()[active].T
    final[active] = state.as_array()[active]
    end_s[active] = t_end

    target_of = np.array([-1 if j is None else j for j in assignment])
    assigned = target_of >= 0
    aim_m = plan.target_m
    miss = np.where(assigned, np.linalg.norm(final[:, :3] - aim_m, axis=1), np.nan)
    arrived = np.array([o == "arrived" for o in outcome])
    arrival = np.where(arrived, end_s, np.nan)
    impact = np.where(arrived, final[:, 3], np.nan)
    b = scenario.detonation_multiple
    targets = {}
    for j, (members, t_j) in plan.targets.items():
        idx = np.array(members)
        hit = idx[arrived[idx]]
        targets[j] = TargetFlight(
            members=members,
            arrival_time_s=t_j,
            arrival_spread_s=float(np.ptp(arrival[hit])) if hit.size else math.nan,
            min_impact_speed_mps=float(impact[hit].min()) if hit.size else math.nan,
            required_impact_speed_mps=b * max(scenario.uavs[k].speed_mps for k in members),
            max_miss_m=float(miss[hit].max()) if hit.size else math.nan,
        )
    reserve = ~assigned
    return FlightResult(
        t_s=np.arange(n_samples) * sample_dt_s,
        x_m=samples[0],
        y_m=samples[1],
        z_m=samples[2],
        speed_mps=samples[3],
        yaw_rad=samples[4],
        pitch_rad=samples[5],
        uav_ids=tuple(u.id for u in scenario.uavs),
        target_ids=tuple(t.id for t in scenario.targets),
        assignment=tuple(assignment),
        outcome=tuple(outcome),
        commit_time_s=commit,
        start_time_s=np.where(reserve, np.nan, plan.start_tick * dt_s),
        loiter_s=(plan.guide_tick - plan.start_tick) * dt_s,
        planned_arrival_s=plan.arrival_s,
        end_time_s=end_s,
        final=kin.PointMass(*final.T),
        arrival_time_s=arrival,
        impact_speed_mps=impact,
        miss_m=miss,
        path_m=path_m,
        targets=targets,
    )
