"""The map tools: painting a dragged box of cells, and the generators of the Map tab.

Painting. viser's ``rect-select`` gesture (``scene.on_rect_select``) reports
only the dragged rectangle's two corners, in the browser's normalized OpenCV
image coordinates (``(0, 0)`` the top-left corner of the canvas, ``(1, 1)``
the bottom-right); it carries no rays. A cell is inside the box iff the
centre of its drawn top face (the tile's top, or the obstacle box's top: what
the user sees, the point :func:`app.cli.screenshots.cell_xy` aims at too)
projects into the rectangle through the camera that browser last reported
(position, orientation, vertical field of view, aspect; OpenCV convention:
x right, y down, z forward). The projection is the exact inverse of how the
browser turns a pixel into a ray, so the test is exact (to the half-pixel
the browser adds to a pointer position), and unlike casting rays at the
corners onto the ground plane it needs no corner to hit the ground: a box
that reaches above the horizon works too. The camera cannot move during the
gesture (viser locks it while a box is dragged).

Everything here is pure (no viser): :class:`CameraView` is built from the
camera state a client reports, and :class:`RectPainter` takes the browser's
scene API as a parameter.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.session.runs import Refused
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile
from planner.algorithms.params import Spec

__all__ = ["GENERATOR", "GENERATOR_KINDS", "GENERATOR_SEED", "MAZE_METHOD", "CameraView", "RectPainter",
           "cells_in_rect", "generated_map", "paint_grid", "project", "random_map", "screen_rect"]

GENERATOR_KINDS = ("maze", "rooms", "random")
"""The 2D generators of :mod:`planner.maps.generate` (its ``GENERATORS_2D``) the Map tab offers."""
MAZE_METHODS = ("dfs", "division")
"""Randomised depth-first search, recursive division."""
GENERATOR = Spec("generator", "Generator", "choice", GENERATOR_KINDS[0], choices=GENERATOR_KINDS)
GENERATOR_SEED = Spec("generator_seed", "Generator seed", "int", 1, 0, 2**31 - 1)
MAZE_METHOD = Spec("method", "Maze method", "choice", MAZE_METHODS[0], choices=MAZE_METHODS)


def generated_map(kind: str, rows: int, cols: int, seed: int, method: str, density: float, rule: str) -> MapFile:
    """``planner.maps.generate.generate(kind, rows=, cols=, seed=, rule=, ...)``: ``method`` goes to the maze,
    ``density`` to random obstacles (the values checked by the caller).

    Raises:
        Refused: with the generator's one-line reason if it cannot make that map.
    """
    from planner.maps.generate import generate

    options: dict[str, Any] = {"density": density} if kind == "random" else {}
    try:
        return generate(kind, rows=rows, cols=cols, seed=seed, method=method if kind == "maze" else None,
                        rule=rule, **options)
    except ValueError as exc:
        raise Refused(str(exc)) from None


def random_map(grid: Grid, density: float, seed: int) -> Grid:
    """``grid``'s size, S, E and rule with random obstacles of ``density`` that keep a path from S to E
    (:func:`planner.maps.generate.random_obstacles`, as ``uav-aco generate random --start --goal`` makes it)."""
    from planner.maps.generate import random_obstacles

    try:
        mf = random_obstacles(grid.rows, grid.cols, density, seed, start=(grid.start[0], grid.start[1]),
                             goal=(grid.goal[0], grid.goal[1]), rule=grid.rule)
    except ValueError as exc:
        raise Refused(str(exc)) from None
    return Grid(mf.to_grid().occupancy, grid.start, grid.goal, grid.rule, grid.cell_size)


@dataclass(frozen=True)
class CameraView:
    """A browser's camera, as it reports it.

    Attributes:
        position: ``(3,) float64`` world position.
        rotation: ``(3, 3) float64`` camera-to-world rotation (columns: the camera's x right, y down, z forward).
        fov: vertical field of view, radians.
        aspect: image width / height.
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    fov: float
    aspect: float

    @classmethod
    def of(cls, camera: Any) -> CameraView:
        """From viser's ``client.camera`` (``position``, ``wxyz``, ``fov``, ``image_width``, ``image_height``).

        Raises:
            Refused: if the browser has not reported a usable camera yet.
        """
        try:
            position = np.asarray(camera.position, dtype=np.float64).reshape(3)
            wxyz = np.asarray(camera.wxyz, dtype=np.float64).reshape(4)
            fov, width, height = float(camera.fov), float(camera.image_width), float(camera.image_height)
        except (TypeError, ValueError, AttributeError):
            raise Refused("this browser's camera is not known yet: try again") from None
        norm = float(np.linalg.norm(wxyz))
        ok = (np.all(np.isfinite(position)) and math.isfinite(norm) and norm > 0 and math.isfinite(fov)
              and 0 < fov < math.pi and width > 0 and height > 0 and math.isfinite(width / height))
        if not ok:
            raise Refused("this browser's camera is not known yet: try again")
        return cls(position, quaternion_matrix(wxyz / norm), fov, width / height)


def quaternion_matrix(wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ``(3, 3)`` rotation of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def project(camera: CameraView, points: NDArray[np.floating]) -> NDArray[np.float64]:
    """``(n, 2) float64`` normalized image coordinates (OpenCV: 0..1, y down) of ``(n, 3)`` world points.

    Points at or behind the camera's plane get ``nan``.
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    cam = (p - camera.position) @ camera.rotation  # rotation.T @ (p - position), row-wise
    t = math.tan(camera.fov / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 + cam[:, 0] / cam[:, 2] / (2 * t * camera.aspect)
        v = 0.5 + cam[:, 1] / cam[:, 2] / (2 * t)
    behind = ~(cam[:, 2] > 1e-9)
    out = np.stack([u, v], axis=1)
    out[behind] = np.nan
    return out


def screen_rect(a: Any, b: Any) -> tuple[tuple[float, float], tuple[float, float]]:
    """Two corners a browser sent, checked (two finite numbers each) and ordered: ``(min corner, max corner)``.

    Raises:
        Refused: for anything else.
    """
    corners = []
    for corner in (a, b):
        ok = (isinstance(corner, (tuple, list)) and len(corner) == 2 and all(
            isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v)) for v in corner))
        if not ok:
            raise Refused(f"a box corner is two finite numbers, got {str(corner)[:40]}")
        corners.append((float(corner[0]), float(corner[1])))
    (u0, v0), (u1, v1) = corners
    return (min(u0, u1), min(v0, v1)), (max(u0, u1), max(v0, v1))


def cells_in_rect(tops: NDArray[np.floating], camera: CameraView, lo: tuple[float, float],
                  hi: tuple[float, float]) -> NDArray[np.bool_]:
    """``(n,) bool``: which of the ``(n, 3)`` points ``tops`` (the cells' top centres) project into the box ``[lo, hi]``."""
    uv = project(camera, tops)
    with np.errstate(invalid="ignore"):
        inside = (uv[:, 0] >= lo[0]) & (uv[:, 0] <= hi[0]) & (uv[:, 1] >= lo[1]) & (uv[:, 1] <= hi[1])
    return np.asarray(inside, dtype=bool)


def paint_grid(grid: Grid, cells: Any, fill: bool, shape: tuple[int, int] | None = None) -> tuple[Grid, str | None]:
    """``grid`` with every cell of the ``(rows, cols) bool`` mask ``cells`` an obstacle (``fill``) or free.

    S and E are never painted (they stay free); the note says so.

    Args:
        grid: the map.
        cells: the cells to paint.
        fill: obstacles (True) or free cells (False).
        shape: the size of the map the mask was drawn on, if known.

    Returns:
        ``(new grid, note)``: the note (S or E skipped) is for the user, or None.

    Raises:
        Refused: if nothing would change (saying why), for a mask that is not a bool array of the
            map's size, or a map that changed size.
    """
    if shape is not None and tuple(shape) != (grid.rows, grid.cols):
        raise Refused("the map changed while you painted: paint again")
    if not isinstance(cells, np.ndarray) or cells.dtype != np.bool_ or cells.shape != grid.occupancy.shape:
        got = getattr(cells, "shape", type(cells).__name__)
        raise Refused(f"a painted box is a {grid.rows}x{grid.cols} bool mask, got {str(got)[:40]}")
    if not cells.any():
        raise Refused("the box holds no cell's centre: drag across the tiles")
    mask = cells.copy()
    skipped = [f"{name} {list(cell)}" for name, cell in (("S", grid.start), ("E", grid.goal)) if mask[cell]]
    mask[grid.start] = mask[grid.goal] = False
    occ = (grid.occupancy | mask) if fill else (grid.occupancy & ~mask)
    notes = []
    if skipped:
        verb = "stay" if len(skipped) > 1 else "stays"
        notes.append(f"{' and '.join(skipped)} {verb} free (move {'them' if len(skipped) > 1 else 'it'} first "
                     "to paint there)")
    if np.array_equal(occ, grid.occupancy):
        if mask.any():
            notes.append("nothing to change: " + ("every cell in the box is already an obstacle" if fill
                                                  else "no obstacle in the box"))
        raise Refused("; ".join(notes))
    return Grid(occ, grid.start, grid.goal, grid.rule, grid.cell_size), ("; ".join(notes) or None)


class RectPainter:
    """Routes one browser's dragged boxes to ``on_rect(screen_min, screen_max)`` while a paint tool is chosen.

    While enabled, a left-drag on the canvas draws a box instead of orbiting the
    camera (right-drag still pans, the wheel still zooms); a plain click stays a
    click. viser sends the gesture only while a callback is registered, so the
    callback is registered only while the paint tools are chosen.

    Args:
        scene: the browser's ``client.scene``.
        on_rect: called with the two corners (as sent, unchecked) and the event's client.
    """

    def __init__(self, scene: Any, on_rect: Callable[[Any, Any, Any], None]) -> None:
        self._scene = scene
        self._on_rect = on_rect
        self.enabled = False

    def _callback(self, event: Any) -> None:
        self._on_rect(getattr(event, "client", None), getattr(event, "screen_min", None),
                      getattr(event, "screen_max", None))

    def enable(self, on: bool) -> None:
        """Register (or remove) the rect-select callback; does nothing if already so."""
        if on == self.enabled:
            return
        if on:
            self._scene.on_rect_select()(self._callback)
        else:
            self._scene.remove_rect_select_callback(self._callback)
        self.enabled = on
