"""The recording stream: every temporal row goes out in batches, on both timelines.

:class:`Recorder` wraps a strict :class:`rerun.RecordingStream`: a writer hands it a
whole time series of an entity at once (one ``send_columns`` call, never one ``log`` per
row), and it puts each row on ``sim_time`` and, up to the end of the decision phase, on
``decision_time`` too. It counts what it writes, for :class:`RecordingStats`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

import numpy as np
import pyarrow as pa
import rerun as rr

from netsim.recording.paths import DECISION_TIMELINE, TIMELINE


class _Rows:
    """Some rows of a component column, in the two methods ``send_columns`` reads."""

    def __init__(self, column: rr.ComponentColumn, keep: np.ndarray) -> None:
        self._descriptor = column.component_descriptor()
        array = column.as_arrow_array()
        rows = np.flatnonzero(keep)
        if rows[-1] - rows[0] + 1 == rows.size:
            # One run of rows, as time-ordered data splits at the decision's end: a slice,
            # which spares importing pyarrow's compute kernels (30 ms) for the filter.
            self._array = array.slice(int(rows[0]), int(rows.size))
        else:
            self._array = array.filter(pa.array(keep))

    def component_descriptor(self) -> rr.ComponentDescriptor:
        return self._descriptor

    def as_arrow_array(self) -> pa.Array:
        return self._array


class Recorder:
    """A strict recording stream that counts what it writes and puts every row on its
    timelines: ``sim_time`` always, ``decision_time`` too up to ``decision_end_s``."""

    def __init__(self, stream: rr.RecordingStream, decision_end_s: float) -> None:
        self.stream = stream
        # The timeline keeps whole nanoseconds: an instant equal to the end may round up.
        self.decision_end_s = decision_end_s + 0.5e-9
        self.rows: Counter[str] = Counter()
        self.static: set[str] = set()

    def temporal(
        self, path: str, times_s: np.ndarray, columns: Iterable[rr.ComponentColumn]
    ) -> None:
        """Send one batch of rows, one per entry of ``times_s`` (seconds)."""
        times_s = np.asarray(times_s, dtype=float)
        if not times_s.size:
            return
        columns = list(columns)
        in_decision = times_s <= self.decision_end_s
        for keep, timelines in (
            (in_decision, (TIMELINE, DECISION_TIMELINE)),
            (~in_decision, (TIMELINE,)),
        ):
            if not keep.any():
                continue
            rows = columns if keep.all() else [_Rows(c, keep) for c in columns]
            self.stream.send_columns(
                path,
                indexes=[rr.TimeColumn(name, duration=times_s[keep]) for name in timelines],
                columns=rows,  # type: ignore[arg-type]
                strict=True,
            )
        self.rows[path] += int(times_s.size)

    def static_log(self, path: str, *archetypes: rr.AsComponents) -> None:
        """Log static data (it holds at every time)."""
        self.stream.log(path, *archetypes, static=True, strict=True)
        self.static.add(path)
