"""One browser's camera: framing the map, keeping its own view while it follows the presenter, chasing the UAV.

The map is framed once a browser shows it (and again when its size changes, when the browser first
reports its canvas size, or on Reset view: :meth:`app.web.scene.MapScene.frame_camera`). A browser
that starts following the presenter keeps its own camera, and gets it back, exactly, when it stops;
while the flight camera is on, the camera rides behind the UAV. The camera is this browser's alone
(``client.camera``); the drawer calls :meth:`ViewCamera.after_frame` at the end of every full frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from app.web.scene import MapScene, marker_scale
from planner.maps.grid import Grid

__all__ = ["ViewCamera"]

Pose = tuple[Any, Any, Any]
"""A camera's ``(position, look_at, up_direction)``."""


class ViewCamera:
    """The camera of one browser.

    Args:
        client: the browser.
        scene: its scene (which frames the map it shows).
        wake: asks the drawer for a frame.
        chasing: whether the flight camera is on (then a newly reported canvas size does not reframe the map).
    """

    def __init__(
        self, client: viser.ClientHandle, scene: MapScene, wake: Callable[[], None], chasing: Callable[[], bool]
    ) -> None:
        self.client = client
        self.scene = scene
        self._wake = wake
        self._chasing = chasing
        self._framed = False
        self._own: Pose | None = None
        self._restore: Pose | None = None
        self._sized = False
        """Whether this browser has reported its canvas size (its first frame assumed one)."""
        self._reframe = False
        """Frame the map again on the next frame (for the canvas size the browser reported)."""
        client.camera.on_update(self._on_update)

    def _on_update(self, camera: Any) -> None:
        """Frame the map again once, when the browser first reports its canvas size (the first frame assumed one)."""
        if self._sized or self.client.camera.image_width <= 0:
            return
        self._sized = True
        if not self._chasing():
            self._reframe = True
            self._wake()

    def frame(self) -> None:
        """Frame the whole map now (Reset view; the flight camera turned off)."""
        self.scene.frame_camera(self.client)

    def keep_own(self) -> None:
        """This browser starts following: keep its own camera to give it back, and frame the presenter's map."""
        cam = self.client.camera
        self._own = (np.array(cam.position), np.array(cam.look_at), np.array(cam.up_direction))
        self._framed = False

    def give_back(self) -> None:
        """This browser stops following: its own camera comes back with the next frame."""
        if self._own is not None:
            self._restore, self._own = self._own, None
            self._framed = True

    def after_frame(self, resized: bool) -> None:
        """At the end of a full frame: the camera given back, or the map framed if it is new to this browser,
        changed size, or the canvas size just arrived."""
        if self._restore is not None:
            position, look_at, up = self._restore
            self._restore = None
            with self.client.atomic():
                self.client.camera.up_direction = up
                self.client.camera.position = position
                self.client.camera.look_at = look_at
        elif resized or not self._framed or self._reframe:
            self._reframe = False
            self.frame()
            self._framed = True

    def chase(self, grid: Grid, position: NDArray[np.float64], yaw: float) -> None:
        """Ride behind and above the UAV at ``position``, heading ``yaw``."""
        r, k = grid.cell_size, marker_scale(grid)
        back = np.array([-math.cos(yaw), -math.sin(yaw), 0.0]) * 4.0 * r * k + np.array([0.0, 0.0, 4.5 * r * k])
        self.client.camera.position = position + back
        self.client.camera.look_at = position
