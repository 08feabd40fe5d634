"""The map edits of a session, on every map: toggling, heights, S and E, painting a dragged box, generators, rules.

A map (:class:`planner.maps.grid.Grid`) is a grid of columns with a building height each, in
levels; a height of ``levels`` or more blocks the whole column (a no-fly zone, or on a one-level map,
where the only heights are 0 and 1, an obstacle). The app's tools act on the column a click ray hits
first (:func:`app.web.scene.ray_pick`), the same way on every map:

* **Toggle obstacle**: a free column becomes full (a no-fly zone; an obstacle on one level), any
  other column free (:func:`toggle_column`);
* **Height**, by the *Height click* setting: ``raise`` adds one level to the column's building,
  ``lower`` takes one away, ``paint`` sets it to the *Paint height* (0 to ``levels``; ``levels``
  makes a full column) (:func:`edit_height`); on a one-level map raise and lower add and remove an
  obstacle;
* **Paint / Erase (drag a box)**: every column in the box gets the *Paint height* (at least 1) or 0
  (:func:`paint_columns`);
* **Set start / Set goal**: the cell at the *Start/goal level* of the clicked column
  (:func:`move_endpoint`; a level above the map's top acts as its top, as the panel shows it);
* **Inspect** reads the cell a click lands on (:func:`landing_cell`) and changes nothing.

Every edit is refused (:class:`~app.session.runs.Refused`, the map unchanged) if it would put S or E
inside an obstacle, or move them onto one another; a box paint skips the columns of S and E that it
would bury, and says so. Pure functions of immutable grids: the controller applies them under its
lock and keeps their undo history (:mod:`app.session.history`).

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
from planner.algorithms.params import Spec
from planner.maps.generate import generate
from planner.maps.grid import MAX_LEVELS, Cell, Grid, Rule, rule_names
from planner.maps.mapfile import MapFile

__all__ = [
    "GENERATOR",
    "GENERATOR_KINDS",
    "GENERATOR_SEED",
    "HEIGHT_MODE",
    "HEIGHT_MODES",
    "HEIGHT_MAP_KINDS",
    "HEIGHT_MAP_KIND",
    "HEIGHT_MAP_SEED",
    "LEVEL",
    "LEVELS",
    "MAZE_METHOD",
    "PAINT_HEIGHT",
    "CameraView",
    "RectPainter",
    "ToolSettings",
    "cells_in_rect",
    "cleared",
    "edit_height",
    "generated_height_map",
    "generated_map",
    "landing_cell",
    "move_endpoint",
    "paint_columns",
    "project",
    "random_map",
    "screen_rect",
    "summary",
    "toggle_column",
    "with_rule",
]

GENERATOR_KINDS = ("maze", "rooms", "random")
"""The 2D generators of :mod:`planner.maps.generate` (its ``GENERATORS_2D``) the Map tab offers."""
MAZE_METHODS = ("dfs", "division")
"""Randomised depth-first search, recursive division."""
GENERATOR = Spec("generator", "Generator", "choice", GENERATOR_KINDS[0], choices=GENERATOR_KINDS)
GENERATOR_SEED = Spec("generator_seed", "Generator seed", "int", 1, 0, 2**31 - 1)
MAZE_METHOD = Spec("method", "Maze method", "choice", MAZE_METHODS[0], choices=MAZE_METHODS)

HEIGHT_MODES = ("raise", "lower", "paint")
"""What a click with the Height tool does to a column: one level up, one level down, or the Paint height."""
HEIGHT_MAP_KINDS = ("city", "terrain")
"""The height-map generators the app offers (:func:`planner.maps.generate.generate`)."""
HEIGHT_MODE = Spec("height_mode", "Height click", "choice", "raise", choices=HEIGHT_MODES)
PAINT_HEIGHT = Spec("paint_height", "Paint height", "int", 2, 0, MAX_LEVELS)
LEVEL = Spec("level", "Start/goal level", "int", 0, 0, MAX_LEVELS - 1)
LEVELS = Spec("levels", "Levels", "int", 8, 2, 32)
HEIGHT_MAP_SEED = Spec("seed_3d", "3D seed", "int", 1, 0, 2**31 - 1)
HEIGHT_MAP_KIND = Spec("kind_3d", "3D map", "choice", HEIGHT_MAP_KINDS[0], choices=HEIGHT_MAP_KINDS)


@dataclass(frozen=True)
class ToolSettings:
    """A session's settings for the Height tool, box painting and Set start / Set goal.

    Attributes:
        height_mode: one of :data:`HEIGHT_MODES`.
        paint_height: the height a ``paint`` click or a painted box gives a column (clipped to the map's levels;
            a painted box gives at least 1).
        level: the level at which Set start and Set goal put S and E (a level above the map's top acts as its top).
    """

    height_mode: str = HEIGHT_MODE.default
    paint_height: int = PAINT_HEIGHT.default
    level: int = LEVEL.default


def column_height(grid: Grid, rc: tuple[int, int]) -> int:
    """The column's height, clipped to ``levels`` (every height from ``levels`` up blocks the whole column)."""
    return min(int(grid.heights[rc]), grid.levels)


def _heights(grid: Grid) -> NDArray[np.int64]:
    """A writable copy of the column heights, clipped to ``levels``."""
    return np.minimum(grid.heights, grid.levels)


def _height_text(grid: Grid, height: int) -> str:
    if height < grid.levels:
        return f"a building {height} levels high"
    return "a no-fly zone" if grid.levels > 1 else "an obstacle"  # a full column beside buildings, or on one level


def cell_text(cell: Cell) -> str:
    """``"[6, 2]"`` or ``"[6, 2, 1]"``."""
    return "[" + ", ".join(str(int(v)) for v in cell) + "]"


def _at_level(grid: Grid, rc: tuple[int, int], level: int) -> Cell:
    """The cell of column ``rc`` at ``level`` (``(row, col)`` on a one-level map)."""
    return (rc[0], rc[1], int(level))[: grid.ndim]


def landing_cell(grid: Grid, rc: tuple[int, int]) -> Cell:
    """The cell a click on column ``rc`` lands on: the one resting on its top (the column's lowest free cell; its
    top cell if it is full). On a one-level map, the column's one cell."""
    return _at_level(grid, rc, min(column_height(grid, rc), grid.levels - 1))


def _check_endpoints(grid: Grid, rc: tuple[int, int], height: int) -> None:
    """Refuse a column height that would put S or E inside the column's building."""
    for name, v in (("start", grid.start), ("goal", grid.goal)):
        if v[:2] == rc and (v[2] if len(v) > 2 else 0) < height:
            raise Refused(
                f"the {name} cell cannot be an obstacle: {name} {cell_text(v)} would be inside "
                f"{_height_text(grid, height)}; move the {name} first"
            )


def edit_height(grid: Grid, rc: tuple[int, int], mode: str, paint_height: int) -> Grid | None:
    """The map after a Height click on column ``rc``; None if nothing changes (a paint to the height it has).

    Raises:
        Refused: raising a full column, lowering an empty one, or burying S or E.
    """
    now = column_height(grid, rc)
    if mode == "raise":
        if now >= grid.levels:
            raise Refused(
                f"column {list(rc)} is already {_height_text(grid, now)} (height {grid.levels} of {grid.levels} levels)"
            )
        new = now + 1
    elif mode == "lower":
        if now == 0:
            raise Refused(f"column {list(rc)} has no building to lower")
        new = now - 1
    elif mode == "paint":
        new = min(int(paint_height), grid.levels)
        if new == now:
            return None
    else:
        raise Refused(f"unknown height click {mode!r}; choose one of {', '.join(HEIGHT_MODES)}")
    _check_endpoints(grid, rc, new)
    heights = _heights(grid)
    heights[rc] = new
    return grid.replace(heights=heights)


def toggle_column(grid: Grid, rc: tuple[int, int]) -> Grid:
    """Toggle obstacle: a free column becomes full (a no-fly zone; on one level an obstacle), any other column free.

    Raises:
        Refused: if S or E is in the column (a full column would bury it).
    """
    new = grid.levels if column_height(grid, rc) == 0 else 0
    _check_endpoints(grid, rc, new)
    heights = _heights(grid)
    heights[rc] = new
    return grid.replace(heights=heights)


def move_endpoint(grid: Grid, rc: tuple[int, int], level: int, which: str) -> Grid | None:
    """Move S (``which="start"``) or E to the cell of column ``rc`` at ``level`` (a level above the map's top
    acts as its top); None if it is there already.

    Raises:
        Refused: a cell inside a building, or S on E.
    """
    v = _at_level(grid, rc, min(max(int(level), 0), grid.levels - 1))
    height = column_height(grid, rc)
    if grid.blocked_at(v):
        where = _height_text(grid, height)
        if height < grid.levels:
            where += f": choose a level of {height} or more"
        raise Refused(f"the {which} cannot be on an obstacle: column {list(rc)} is {where}")
    current, other = (grid.start, grid.goal) if which == "start" else (grid.goal, grid.start)
    if v == current:
        return None
    if v == other:
        raise Refused(f"the start and the goal must be different {grid.cell_word}s")
    return grid.replace(start=v) if which == "start" else grid.replace(goal=v)


def paint_columns(
    grid: Grid, cells: Any, fill: bool, paint_height: int, shape: tuple[int, int] | None = None
) -> tuple[Grid, str | None]:
    """Give every column of the ``(rows, cols) bool`` mask ``cells`` the Paint height (``fill``: at least 1, so that
    a painted box is an obstacle on one level) or 0, as one edit.

    The columns of S and E are skipped where the new height would bury them; the note says so.

    Returns:
        ``(new map, note)``: the note (S or E skipped) is for the user, or None.

    Raises:
        Refused: if nothing would change (saying why), for a mask that is not a bool array of the map's
            size, or a map whose size changed since the mask was made (``shape``).
    """
    if shape is not None and tuple(shape) != (grid.rows, grid.cols):
        raise Refused("the map changed while you painted: paint again")
    if not isinstance(cells, np.ndarray) or cells.dtype != np.bool_ or cells.shape != (grid.rows, grid.cols):
        got = getattr(cells, "shape", type(cells).__name__)
        raise Refused(f"a painted box is a {grid.rows}x{grid.cols} bool mask, got {str(got)[:40]}")
    if not cells.any():
        raise Refused("the box holds no cell's centre: drag across the tiles")
    new = min(max(int(paint_height), 1), grid.levels) if fill else 0
    heights = _heights(grid)
    mask = cells.copy()
    skipped = []
    for name, v in (("S", grid.start), ("E", grid.goal)):
        if mask[v[:2]] and (v[2] if len(v) > 2 else 0) < new:
            mask[v[:2]] = False
            skipped.append(f"{name} {cell_text(v)}")
    heights[mask] = new
    notes = []
    if skipped:
        verb = "stay" if len(skipped) > 1 else "stays"
        notes.append(
            f"{' and '.join(skipped)} {verb} free (move {'them' if len(skipped) > 1 else 'it'} first to paint there)"
        )
    if np.array_equal(heights, _heights(grid)):
        if mask.any():
            notes.append(
                "nothing to change: "
                + (
                    f"every column in the box is already {_height_text(grid, new)}"
                    if fill
                    else "no obstacle in the box"
                )
            )
        raise Refused("; ".join(notes))
    return grid.replace(heights=heights), ("; ".join(notes) or None)


def cleared(grid: Grid) -> Grid | None:
    """Every obstacle removed (None if there is none)."""
    if not grid.heights.any():
        return None
    return grid.replace(heights=np.zeros(grid.heights.shape, dtype=np.int64))


def with_rule(grid: Grid, rule: object) -> Grid | None:
    """The map under another movement rule (None if it has that rule).

    Raises:
        Refused: for a rule this map does not offer (the face rule is named ``4`` on one level, ``6`` on more).
    """
    names = rule_names(grid.levels)
    if not isinstance(rule, str) or rule not in names:
        raise Refused(f"unknown movement rule {str(rule)[:40]!r}; choose one of {', '.join(names)}")
    return None if grid.rule is Rule(rule) else grid.replace(rule=Rule(rule))


def generated_height_map(kind: str, rows: int, cols: int, levels: int, seed: int) -> MapFile:
    """A seeded city or terrain (``uav-aco generate KIND --rows --cols --levels --seed`` writes the same map).

    Raises:
        Refused: for a kind or size the generator refuses.
    """
    if kind not in HEIGHT_MAP_KINDS:
        raise Refused(f"unknown height map kind {str(kind)[:40]!r}; choose one of {', '.join(HEIGHT_MAP_KINDS)}")
    try:
        return generate(
            kind,
            rows=rows,
            cols=cols,
            levels=levels,
            seed=seed,
            rule=Rule.CORNER,
            source=f"uav-aco generate {kind} --rows {rows} --cols {cols} --levels {levels} --seed {seed} --rule corner",
        )
    except ValueError as exc:
        raise Refused(str(exc)) from None


def summary(grid: Grid) -> str:
    """``"12 buildings up to 5 levels, 3 no-fly columns"`` (``"17 obstacles"`` on one level): a map's columns."""
    h = _heights(grid)
    full = int((h >= grid.levels).sum())
    if grid.levels == 1:  # no buildings on one level: its full columns are its obstacles
        return f"{full} obstacles"
    buildings = int(((h > 0) & (h < grid.levels)).sum())
    top = int(h[h < grid.levels].max(initial=0))
    return f"{buildings} buildings up to {top} levels, {full} no-fly columns"


def generated_map(kind: str, rows: int, cols: int, seed: int, method: str, density: float, rule: str) -> MapFile:
    """``planner.maps.generate.generate(kind, rows=, cols=, seed=, rule=, ...)``: ``method`` goes to the maze,
    ``density`` to random obstacles (the values checked by the caller).

    Raises:
        Refused: with the generator's one-line reason if it cannot make that map.
    """
    from planner.maps.generate import generate

    options: dict[str, Any] = {"density": density} if kind == "random" else {}
    try:
        return generate(
            kind, rows=rows, cols=cols, seed=seed, method=method if kind == "maze" else None, rule=rule, **options
        )
    except ValueError as exc:
        raise Refused(str(exc)) from None


def random_map(grid: Grid, density: float, seed: int) -> Grid:
    """``grid``'s size, levels, S, E and rule with random full columns (obstacles; no-fly zones on more levels)
    over ``density`` of the columns that keep a path from S to E: the one-level map that
    :func:`planner.maps.generate.random_obstacles` makes (as ``uav-aco generate random --start --goal`` does),
    its obstacles raised to full columns. Every level of a column free on that map is free, so the planar
    path it keeps is a path at any level, with free columns to climb in at S and E."""
    from planner.maps.generate import random_obstacles

    try:
        mf = random_obstacles(
            grid.rows,
            grid.cols,
            density,
            seed,
            start=(grid.start[0], grid.start[1]),
            goal=(grid.goal[0], grid.goal[1]),
            rule=grid.rule.on(1),
        )
    except ValueError as exc:
        raise Refused(str(exc)) from None
    return grid.replace(heights=mf.to_grid().heights * grid.levels)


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
        ok = (
            np.all(np.isfinite(position))
            and math.isfinite(norm)
            and norm > 0
            and math.isfinite(fov)
            and 0 < fov < math.pi
            and width > 0
            and height > 0
            and math.isfinite(width / height)
        )
        if not ok:
            raise Refused("this browser's camera is not known yet: try again")
        return cls(position, quaternion_matrix(wxyz / norm), fov, width / height)


def quaternion_matrix(wxyz: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ``(3, 3)`` rotation of a unit quaternion ``(w, x, y, z)``."""
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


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
        ok = (
            isinstance(corner, (tuple, list))
            and len(corner) == 2
            and all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(float(v)) for v in corner)
        )
        if not ok:
            raise Refused(f"a box corner is two finite numbers, got {str(corner)[:40]}")
        corners.append((float(corner[0]), float(corner[1])))
    (u0, v0), (u1, v1) = corners
    return (min(u0, u1), min(v0, v1)), (max(u0, u1), max(v0, v1))


def cells_in_rect(
    tops: NDArray[np.floating], camera: CameraView, lo: tuple[float, float], hi: tuple[float, float]
) -> NDArray[np.bool_]:
    """``(n,) bool``: which of the ``(n, 3)`` points ``tops`` (the cells' top centres) project into the box ``[lo, hi]``."""
    uv = project(camera, tops)
    with np.errstate(invalid="ignore"):
        inside = (uv[:, 0] >= lo[0]) & (uv[:, 0] <= hi[0]) & (uv[:, 1] >= lo[1]) & (uv[:, 1] <= hi[1])
    return np.asarray(inside, dtype=bool)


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
        self._on_rect(
            getattr(event, "client", None), getattr(event, "screen_min", None), getattr(event, "screen_max", None)
        )

    def enable(self, on: bool) -> None:
        """Register (or remove) the rect-select callback; does nothing if already so."""
        if on == self.enabled:
            return
        if on:
            self._scene.on_rect_select()(self._callback)
        else:
            self._scene.remove_rect_select_callback(self._callback)
        self.enabled = on
