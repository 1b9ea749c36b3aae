"""What happened in a run, in the form the writers draw it from.

:class:`Tracks` holds the flown positions of every UAV (and any instant between samples,
by interpolation), :class:`States` what every UAV was at every instant (undecided,
holding a target, reserve, dead), :func:`frame_batches` the frames put on the air,
grouped by instant.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from netsim.flight.flying import FlightResult
from netsim.radio.traffic import TransmissionRecord
from netsim.recording.palette import DEAD, RESERVE, UNDECIDED
from netsim.runner import RunResult
from netsim.swarm.simulation import LogEntry


class Tracks:
    """Flown positions per UAV, and positions at any instant by interpolation."""

    def __init__(self, result: RunResult, flight: FlightResult | None) -> None:
        start = np.array([u.position_m for u in result.scenario.uavs], dtype=float)
        self.times: list[np.ndarray] = []
        self.points: list[np.ndarray] = []
        self.arrived = [False] * len(start)
        if flight is None:
            for k in range(len(start)):
                self.times.append(np.zeros(1))
                self.points.append(start[k : k + 1])
            self.end_s = 0.0
            return
        final = np.column_stack(flight.final.columns()[:3])
        self.arrived = [outcome == "arrived" for outcome in flight.outcome]
        for k in range(len(start)):
            keep = ~np.isnan(flight.x_m[k])
            t = flight.t_s[keep]
            p = np.column_stack((flight.x_m[k, keep], flight.y_m[k, keep], flight.z_m[k, keep]))
            end = float(flight.end_time_s[k])
            # The exact end (an arrival or death between samples) is off the grid.
            if not t.size or end > t[-1] + 1e-9:
                t = np.append(t, end)
                p = np.vstack((p, final[k]))
            self.times.append(t)
            self.points.append(p)
        self.end_s = float(max(t[-1] for t in self.times))

    def at(self, times_s: np.ndarray) -> np.ndarray:
        """Positions (m) of every UAV at ``times_s``: shape ``(len(times_s), n, 3)``."""
        out = np.empty((len(times_s), len(self.times), 3))
        for k, (t, p) in enumerate(zip(self.times, self.points, strict=True)):
            for axis in range(3):
                out[:, k, axis] = np.interp(times_s, t, p[:, axis])
        return out

    def ends_s(self) -> np.ndarray:
        """Time (s) of every UAV's last position."""
        return np.array([t[-1] for t in self.times])

    def hit(self, times_s: np.ndarray) -> np.ndarray:
        """Whether each UAV has hit its target by each of ``times_s``: ``(len(times_s), n)``."""
        return np.array(self.arrived)[None, :] & (times_s[:, None] >= self.ends_s()[None, :])

    def sample_times(self) -> np.ndarray:
        """Every instant at which some UAV has a flown position, sorted."""
        return np.unique(np.concatenate(self.times))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lowest and highest flown coordinate (m) over every UAV and sample."""
        allp = np.vstack(self.points)
        return allp.min(axis=0), allp.max(axis=0)


class States:
    """Piecewise-constant state of every UAV: undecided, a target, reserve, dead.

    Built from the decision changes, the agents' finish times (a UAV finished without a
    target is a reserve from then on), the kills of the decision phase and the deaths
    in flight. ``changes[k]`` is the time-ordered list of ``(t_s, state)``, starting
    with ``(0, undecided)``.
    """

    _DECISION, _FINISH, _KILL = 0, 1, 2  # same-instant events apply in this order

    def __init__(self, result: RunResult, flight: FlightResult | None) -> None:
        sim = result.sim
        n = len(sim.alive)
        events: list[list[tuple[float, int, int | None]]] = [[] for _ in range(n)]
        for change in sim.decision_changes:
            events[change.uav].append((change.t_s, self._DECISION, change.decision))
        for k, t_s in enumerate(sim.finish_times_s):
            if t_s is not None:
                events[k].append((t_s, self._FINISH, None))
        kill_s = kill_times(sim.log, n)
        if flight is not None:
            for k, outcome in enumerate(flight.outcome):
                if outcome == "killed" and kill_s[k] is None:
                    kill_s[k] = float(flight.end_time_s[k])
        for k, t_s in enumerate(kill_s):
            if t_s is not None:
                events[k].append((t_s, self._KILL, None))
        self.changes: list[list[tuple[float, int]]] = []
        for k in range(n):
            decision: int | None = None
            finished = dead = False
            states = [(0.0, UNDECIDED)]
            for t_s, what, value in sorted(events[k], key=lambda e: (e[0], e[1])):
                if what == self._DECISION:
                    decision = value
                elif what == self._FINISH:
                    finished = True
                else:
                    dead = True
                if dead:
                    state = DEAD
                elif decision is not None:
                    state = decision
                else:
                    state = RESERVE if finished else UNDECIDED
                if state != states[-1][1]:
                    if states[-1][0] == t_s:
                        states[-1] = (t_s, state)
                    else:
                        states.append((t_s, state))
            self.changes.append(states)

    def at(self, k: int, times_s: np.ndarray) -> np.ndarray:
        """State codes of UAV ``k`` at ``times_s`` (int array, same shape)."""
        t = np.array([c[0] for c in self.changes[k]])
        s = np.array([c[1] for c in self.changes[k]], dtype=np.int64)
        return s[np.searchsorted(t, times_s, side="right") - 1]

    def all_at(self, times_s: np.ndarray) -> np.ndarray:
        """State codes of every UAV at ``times_s``: shape ``(len(times_s), n)``."""
        return np.column_stack([self.at(k, times_s) for k in range(len(self.changes))])

    def change_times(self) -> np.ndarray:
        """Every instant at which some UAV changes state, sorted, with 0."""
        return np.unique([t for states in self.changes for t, _ in states])


def kill_times(log: Sequence[LogEntry], n: int) -> list[float | None]:
    """Kill time (s) of every UAV in the decision phase, None if it was not killed."""
    out: list[float | None] = [None] * n
    for entry in log:
        if entry.kind == "kill":
            out[entry.uav] = entry.t_s
    return out


Batches = tuple[np.ndarray, list[list[TransmissionRecord]]]


def frame_batches(records: Sequence[TransmissionRecord]) -> Batches:
    """Frames grouped by the instant they went on the air (times ascending).

    Instants are compared at the timeline's resolution, 1 ns: sums of latencies that
    differ in the last bit (0.064 and 0.06399999999999999) are one instant.
    """
    groups: dict[int, list[TransmissionRecord]] = {}
    for record in records:
        groups.setdefault(round(record.t_s * 1e9), []).append(record)
    keys = sorted(groups)
    return np.array(keys, dtype=float) * 1e-9, [groups[key] for key in keys]
