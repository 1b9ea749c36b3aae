"""What every writer of a recording reads: the run, its flight, and what was derived once.

:func:`make_context` builds it; each entity family's writer (``log_*`` in the other
modules) takes the :class:`Context` and the :class:`~netsim.recording.stream.Recorder`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netsim.flight.flying import FlightResult
from netsim.recording.history import Batches, States, Tracks, frame_batches
from netsim.recording.scene import Scene, build_scene
from netsim.runner import RunResult


@dataclass(frozen=True)
class Context:
    """A run to record, and what the writers share.

    Attributes
    ----------
    result : the run.
    flight : its flight, or None to record the decision phase alone.
    tracks : flown positions (:class:`Tracks`).
    states : every UAV's state over time (:class:`States`).
    scene : sizes, camera and layout (:class:`Scene`).
    frames : the frames on the air, by instant (:func:`frame_batches`).
    end_s : the run's last instant: the decision's end or the flight's.
    """

    result: RunResult
    flight: FlightResult | None
    tracks: Tracks
    states: States
    scene: Scene
    frames: Batches
    end_s: float

    @property
    def targets_m(self) -> np.ndarray:
        """Target positions (m), shape ``(targets, 3)``."""
        return np.array([t.position_m for t in self.result.scenario.targets], dtype=float)


def make_context(result: RunResult, flight: FlightResult | None) -> Context:
    """Derive what the writers share from ``result`` and its ``flight`` (or None).

    Parameters
    ----------
    result : the run, with its transmission log.
    flight : the flown decision, or None.

    Returns
    -------
    The :class:`Context` of the recording.
    """
    tracks = Tracks(result, flight)
    return Context(
        result=result,
        flight=flight,
        tracks=tracks,
        states=States(result, flight),
        scene=build_scene(result, tracks),
        frames=frame_batches(result.sim.transmissions),
        end_s=max(tracks.end_s, result.sim.end_s),
    )
