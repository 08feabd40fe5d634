"""The camera frames the map left of the control panel at projector and laptop sizes (app/web/framing.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.web.framing import PANEL_PX, frame_pose


def project(
    position: np.ndarray, look_at: np.ndarray, points: np.ndarray, width: int, height: int, fov: float
) -> np.ndarray:
    """Pixels of ``points`` for a z-up pinhole camera at ``position`` looking at ``look_at`` (as viser's client)."""
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(forward, right)
    rel = points - position
    f = height / 2 / math.tan(fov / 2)
    depth = rel @ forward
    return np.stack([width / 2 + f * (rel @ right) / depth, height / 2 + f * (rel @ down) / depth], axis=1)


@pytest.mark.parametrize("size", [(1024, 768), (1280, 800), (1920, 1080)])
@pytest.mark.parametrize("box", [(20.0, 20.0, 1.6), (32.0, 32.0, 8.0), (64.0, 16.0, 2.0)])
def test_the_box_fills_the_free_part_of_the_canvas(size: tuple[int, int], box: tuple[float, float, float]) -> None:
    width, height = size
    fov = math.radians(75)
    hi = np.array(box)
    position, look_at = frame_pose(np.zeros(3), hi, width, height, fov)
    corners = np.array([[x, y, z] for x in (0, hi[0]) for y in (0, hi[1]) for z in (0, hi[2])])
    uv = project(position, look_at, corners, width, height, fov)
    free = width - PANEL_PX
    assert uv[:, 0].min() >= 0 and uv[:, 0].max() <= free  # nothing under the panel
    assert uv[:, 1].min() >= 0 and uv[:, 1].max() <= height
    # and it is not a speck: the box fills the free width or the height, less the margins
    assert max((uv[:, 0].max() - uv[:, 0].min()) / free, (uv[:, 1].max() - uv[:, 1].min()) / height) > 0.85
    assert position[1] < look_at[1] and position[2] > look_at[2]  # from the south, above
