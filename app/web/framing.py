"""The camera that shows the whole map in the part of the page the control panel leaves free.

viser's control panel floats over the right of the canvas (320 px wide and
its margin at ``control_width="medium"``: the panel starts 335 px from the
right edge of a 1024-pixel page). A camera aimed at the map's centre puts the
map's right part, and often E, under it. :func:`frame_pose` looks at the map
from the south, 55 degrees up, and chooses the distance and the point looked
at so that the projection of the map's box (its tiles, its buildings and the
S and E markers) fills the free part of a canvas of the given size, with a
margin, centred in it: the look-at point is moved sideways and up in the
camera's own plane, so the view direction stays the same at any page size.

Each browser reports its canvas size and field of view with its camera
(``client.camera.image_width``, ``image_height``, ``fov``); before it has
reported, a 1024x768 projector is assumed. The projection is the one viser's
client uses (a pinhole with the vertical field of view, square pixels).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

PANEL_PX = 340.0
"""Width the floating control panel (320 px) and its margin take on the right of the canvas."""
MARGIN = 0.05
"""Share of the free width and of the height left empty on each side."""
ELEVATION = math.radians(55)
DEFAULT_VIEW = (1024, 768, math.radians(75))
"""Canvas width, height (px) and vertical field of view assumed before a browser has reported its own."""


def frame_pose(
    box_lo: NDArray[np.float64],
    box_hi: NDArray[np.float64],
    width: float,
    height: float,
    fov: float,
    panel_px: float = PANEL_PX,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A camera position and look-at point that show the box ``box_lo..box_hi`` (``(3,)`` world) in the free part.

    Args:
        box_lo, box_hi: corners of what must be seen.
        width, height: the canvas in pixels.
        fov: vertical field of view, radians.
        panel_px: pixels the panel takes on the right (none if the canvas is too narrow to leave room).

    Returns:
        ``(position, look_at)``, ``(3,) float64`` each.
    """
    width, height = float(width), float(height)
    if width - panel_px < 0.4 * width:  # a narrow page: viser docks the panel below the canvas instead
        panel_px = 0.0
    free = width - panel_px
    corners = np.array(
        [[x, y, z] for x in (box_lo[0], box_hi[0]) for y in (box_lo[1], box_hi[1]) for z in (box_lo[2], box_hi[2])],
        dtype=np.float64,
    )
    back = np.array([0.0, -math.cos(ELEVATION), math.sin(ELEVATION)])  # from the look-at point to the camera
    forward = -back
    right = np.array([1.0, 0.0, 0.0])
    up = np.cross(right, forward)
    focal = height / 2 / math.tan(fov / 2)
    centre = corners.mean(axis=0)

    def place(distance: float) -> tuple[NDArray[np.float64], float, float]:
        """The look-at point that centres the box in the free part at ``distance``; the box's size in pixels."""
        target = centre.copy()
        for _ in range(12):
            rel = corners - (target + back * distance)
            depth = rel @ forward
            u = width / 2 + focal * (rel @ right) / depth
            v = height / 2 - focal * (rel @ up) / depth
            du, dv = (u.min() + u.max()) / 2 - free / 2, (v.min() + v.max()) / 2 - height / 2
            target = target + right * du * depth.mean() / focal - up * dv * depth.mean() / focal
            if abs(du) < 0.05 and abs(dv) < 0.05:
                break
        return target, float(u.max() - u.min()), float(v.max() - v.min())

    size = float(np.linalg.norm(box_hi - box_lo))
    lo, hi = 0.1 * size, 50.0 * size + 1.0
    for _ in range(40):  # the smallest distance at which the box fits
        mid = (lo + hi) / 2
        _, w_px, h_px = place(mid)
        if w_px <= free * (1 - 2 * MARGIN) and h_px <= height * (1 - 2 * MARGIN):
            hi = mid
        else:
            lo = mid
    target, _, _ = place(hi)
    return target + back * hi, target
