"""Colours and sizes: one colour per target, and what a UAV's state looks like.

A UAV's state is a code: a target index (>= 0) while it holds that target, or one of
:data:`UNDECIDED`, :data:`RESERVE`, :data:`DEAD`. Strikers wear their target's colour
(:func:`target_colors`), so that a team reads as one colour everywhere: in the 3-D view,
the plots and the graph.
"""

from __future__ import annotations

import colorsys
import math

import numpy as np

# State codes of a UAV besides a target index (>= 0).
UNDECIDED, RESERVE, DEAD = -1, -2, -3

UNDECIDED_COLOR = (200, 200, 200, 255)
# Translucent: 170 reserves must recede behind 30 strikers.
RESERVE_COLOR = (140, 145, 155, 90)
DEAD_COLOR = (165, 95, 215, 255)
# Size of a UAV in each state, as a share of a striker's.
UNDECIDED_SIZE, RESERVE_SIZE, DEAD_SIZE = 0.65, 0.45, 0.8
LABEL_TEXT_COLOR = (20, 20, 20, 255)
# What went wrong, on the map: dark red, readable on a label's light box.
WARN_TEXT_COLOR = (165, 0, 0, 255)
GROUND_COLOR = (44, 48, 56, 255)
BACKGROUND_COLOR = (24, 26, 30)
LINK_COLOR = (110, 160, 220, 110)
RECEIVED_COLOR = (40, 200, 235, 230)
LOST_COLOR = (255, 60, 60, 220)
COLLIDED_COLOR = (255, 170, 0, 230)  # a shared medium's collisions, apart from losses
SENDER_COLOR = (255, 255, 255, 255)
IMPACT_COLOR = (255, 250, 230, 255)

GRAPH_SHADE = 0.55
"""The graph view's node colours are the UAVs' state colours times this: it draws a
node's name in the node's colour on white, where the light grey of an undecided UAV and
a yellow target colour cannot be read (darkened, the undecided grey is 110 of 255)."""

_PALETTE = np.array(
    [
        (225, 45, 45),
        (0, 225, 0),
        (15, 90, 255),
        (15, 210, 195),
        (225, 195, 75),
        (255, 0, 195),
        (0, 165, 255),
        (255, 150, 195),
        (45, 135, 30),
        (195, 0, 255),
        (255, 135, 0),
        (120, 90, 180),
        (180, 105, 60),
        (210, 0, 105),
        (0, 225, 135),
        (165, 210, 0),
        (240, 135, 255),
        (120, 120, 30),
        (165, 210, 120),
        (180, 60, 150),
        (180, 75, 90),
        (0, 135, 90),
        (180, 30, 195),
        (0, 120, 240),
    ],
    dtype=np.uint8,
)
"""Target colours, best separated first. Picked greedily from the sRGB grid of step 15:
each the farthest (CIE76 distance in CIELAB) from all before it, among colours of
lightness 45-80 (readable on the dark ground and on a plot's white background) and
chroma >= 45 (never taken for the grey undecided and reserve UAVs), at least 18 from
the other state colours. Any two of the first 20 are at least 31 apart, of all 24 at
least 28 (2.3 is a just-noticeable difference)."""

_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


def target_colors(count: int) -> np.ndarray:
    """One colour per target, each far from the others and from the UAV state colours.

    Parameters
    ----------
    count : number of targets.

    Returns
    -------
    ``(count, 4)`` uint8 RGBA, opaque. The first 24 are :data:`_PALETTE` in order, so a
    target keeps its colour whatever the number of targets; beyond, a golden-ratio walk
    around the hue circle (each hue as far as possible from all before it), alternating
    in brightness. The type of a target is in its name, not its colour: types are few,
    and a family of hues per type cannot keep 20 targets apart.
    """
    colors = np.full((count, 4), 255, dtype=np.uint8)
    fixed = min(count, len(_PALETTE))
    colors[:fixed, :3] = _PALETTE[:fixed]
    for j in range(fixed, count):
        hue = ((j - fixed) * _GOLDEN) % 1.0
        rgb = colorsys.hsv_to_rgb(hue, 0.8, 0.95 if j % 2 else 0.7)
        colors[j, :3] = [round(255 * c) for c in rgb]
    return colors


def state_style(
    states: np.ndarray, palette: np.ndarray, size: float
) -> tuple[np.ndarray, np.ndarray]:
    """RGBA (uint8) and radius of each of an array of state codes, a striker's radius ``size``."""
    colors = np.empty((*states.shape, 4), dtype=np.uint8)
    radii = np.full(states.shape, size, dtype=np.float32)
    for code, color, share in (
        (UNDECIDED, UNDECIDED_COLOR, UNDECIDED_SIZE),
        (RESERVE, RESERVE_COLOR, RESERVE_SIZE),
        (DEAD, DEAD_COLOR, DEAD_SIZE),
    ):
        colors[states == code] = color
        radii[states == code] = share * size
    on_target = states >= 0
    colors[on_target] = palette[states[on_target]]
    return colors, radii
