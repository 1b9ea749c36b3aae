"""The window a recording is laid out for, and what the viewer draws in it (in pixels).

The camera fit, the legends and the placement of names all need to know how large the
3-D view and a drawn name are on the screen; those sizes were measured on screenshots of
the web viewer in a :data:`WINDOW_PX` window.
"""

from __future__ import annotations

WINDOW_PX = (1600.0, 1000.0)
"""The window the layout is fitted for (the camera fit and the legends depend on it)."""

COLUMN_SHARES = (0.44, 0.28, 0.28)
"""Widths of the world view, the decision column and the flight column."""

VIEW_FOV_Y_DEG = 55.0
"""Vertical field of view (degrees) of the viewer's 3-D camera: Rerun's default, which
the camera fit must match (checked on a screenshot: a known box lands where a 55 degree
pinhole puts it)."""

# A 3-D label in the viewer: width per character and padding, height (px), measured on
# the screenshots.
LABEL_CHAR_PX, LABEL_PAD_PX, LABEL_HEIGHT_PX = 8.0, 10.0, 22.0
# The viewer's top bar, time panel and a view's title bar take this much height.
CHROME_PX = 90.0
# One legend entry, and a plot's time axis and padding, in a 1600 x 1000 window.
LEGEND_ROW_PX, PLOT_FRAME_PX = 23.0, 64.0


def world_view_aspect() -> float:
    """Width / height of the 3-D view in a :data:`WINDOW_PX` window."""
    return COLUMN_SHARES[0] * WINDOW_PX[0] / (WINDOW_PX[1] - CHROME_PX)
