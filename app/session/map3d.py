"""Editing a 3-D map in the app: building heights, start and goal at a level, rules, files (beyond the paper).

A 3-D map (:class:`planner.maps.grid.Grid`) is a grid of columns with a
building height each, in levels; a height of ``levels`` or more blocks the
whole column (a no-fly zone). The app's tools act on a column (the box a
click ray hits first, :func:`app.web.scene.ray_pick`):

* **Height** (the click tool of 3-D maps), by the *Height click* setting:
  ``raise`` adds one level to the column's building, ``lower`` takes one
  away, ``paint`` sets it to the *Paint height* (0 to ``levels``; ``levels``
  makes a no-fly zone);
* **Toggle obstacle**: a free column becomes a no-fly zone, any other column free;
* **Paint / Erase (drag a box)**: every column in the box gets the *Paint
  height* (paint) or 0 (erase);
* **Set start / Set goal**: the voxel at the *Start/goal level* of the clicked column.

Every edit is refused (:class:`~app.session.runs.Refused`, the map unchanged) if it
would put S or E inside a building, or move them onto one another; a box
paint skips the columns of S and E that it would bury, and says so.

Pure functions of immutable grids: the controller applies them under its lock.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from app.session.runs import Refused
from planner.maps.generate import generate_3d
from planner.maps.mapfile import MapFile
from planner.algorithms.params import Spec
from planner.maps.grid import Grid, MAX_LEVELS, RULE_NAMES_3D, Rule

__all__ = ["HEIGHT_MODES", "HEIGHT_MODE", "KINDS_3D", "KIND_3D_SPEC", "LEVEL", "LEVELS", "PAINT_HEIGHT", "SEED_3D", "Settings3D",
           "cleared", "edit_height", "generated", "is_3d", "move_endpoint", "paint_columns", "toggle_column",
           "with_rule"]

HEIGHT_MODES = ("raise", "lower", "paint")
"""What a click with the Height tool does to a column: one level up, one level down, or the Paint height."""
KINDS_3D = ("city", "terrain")
"""The 3-D generators the app offers (:func:`planner.maps.generate.generate_3d`)."""

HEIGHT_MODE = Spec("height_mode", "Height click", "choice", "raise", choices=HEIGHT_MODES)
PAINT_HEIGHT = Spec("paint_height", "Paint height", "int", 2, 0, MAX_LEVELS)
LEVEL = Spec("level", "Start/goal level", "int", 0, 0, MAX_LEVELS - 1)
LEVELS = Spec("levels", "Levels", "int", 8, 2, 32)
SEED_3D = Spec("seed_3d", "3D seed", "int", 1, 0, 2**31 - 1)
KIND_3D_SPEC = Spec("kind_3d", "3D map", "choice", KINDS_3D[0], choices=KINDS_3D)


@dataclass(frozen=True)
class Settings3D:
    """A session's settings for the tools of 3-D maps.

    Attributes:
        height_mode: one of :data:`HEIGHT_MODES`.
        paint_height: the height a ``paint`` click or a painted box gives a column (clipped to the map's levels).
        level: the level at which Set start and Set goal put S and E.
    """

    height_mode: str = HEIGHT_MODE.default
    paint_height: int = PAINT_HEIGHT.default
    level: int = LEVEL.default


def is_3d(grid: Any) -> TypeGuard[Grid]:
    """Whether ``grid`` is a 3-D map."""
    return isinstance(grid, Grid) and grid.ndim == 3


def _with(grid: Grid, heights: NDArray[np.int64] | None = None, start: tuple[int, int, int] | None = None,
          goal: tuple[int, int, int] | None = None, rule: Rule | None = None) -> Grid:
    return Grid(grid.heights if heights is None else heights, start or grid.start, goal or grid.goal, rule=rule or grid.rule, cell_size=grid.cell_size, levels=grid.levels, level_height=grid.level_height)


def _check_endpoints(grid: Grid, rc: tuple[int, int], height: int) -> None:
    """Refuse a column height that would put S or E inside the building."""
    for name, v in (("start", grid.start), ("goal", grid.goal)):
        if v[:2] == rc and v[2] < height:
            raise Refused(f"the {name} {list(v)} would be inside the building ({_height_text(grid, height)}): "
                          f"move the {name} first, or set it at a higher level")


def _height_text(grid: Grid, height: int) -> str:
    return "a no-fly zone" if height >= grid.levels else f"height {height}"


def column_height(grid: Grid, rc: tuple[int, int]) -> int:
    """The column's height, clipped to ``levels`` (every height from ``levels`` up is a no-fly zone)."""
    return min(int(grid.heights[rc]), grid.levels)


def edit_height(grid: Grid, rc: tuple[int, int], mode: str, paint_height: int) -> Grid | None:
    """The map after a Height click on column ``rc``; None if nothing changes (a paint to the height it has).

    Raises:
        Refused: raising a no-fly zone, lowering an empty column, or burying S or E.
    """
    now = column_height(grid, rc)
    if mode == "raise":
        if now >= grid.levels:
            raise Refused(f"column {list(rc)} is already a no-fly zone (height {grid.levels} of {grid.levels} levels)")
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
    heights = np.minimum(grid.heights, grid.levels)
    heights[rc] = new
    return _with(grid, heights=heights)


def toggle_column(grid: Grid, rc: tuple[int, int]) -> Grid:
    """Toggle obstacle on a 3-D map: a free column becomes a no-fly zone, any other column free.

    Raises:
        Refused: if S or E is in the column (a no-fly zone would bury it).
    """
    new = grid.levels if column_height(grid, rc) == 0 else 0
    _check_endpoints(grid, rc, new)
    heights = np.minimum(grid.heights, grid.levels)
    heights[rc] = new
    return _with(grid, heights=heights)


def move_endpoint(grid: Grid, rc: tuple[int, int], level: int, which: str) -> Grid | None:
    """Move S (``which="start"``) or E to the voxel ``(row, col, level)``; None if it is there already.

    Raises:
        Refused: a level off the map, a voxel inside a building, or S on E.
    """
    if not 0 <= int(level) < grid.levels:
        raise Refused(f"level {int(level)} is not on this map: its levels are 0 to {grid.levels - 1}")
    v = (rc[0], rc[1], int(level))
    height = column_height(grid, rc)
    if v[2] < height:
        where = "a no-fly zone" if height >= grid.levels else f"a building {height} levels high: choose a level of {height} or more"
        raise Refused(f"the {which} cannot be inside a building: column {list(rc)} is {where}")
    current, other = (grid.start, grid.goal) if which == "start" else (grid.goal, grid.start)
    if v == current:
        return None
    if v == other:
        raise Refused("the start and the goal must be different voxels")
    return _with(grid, start=v) if which == "start" else _with(grid, goal=v)


def paint_columns(grid: Grid, cells: Any, fill: bool, paint_height: int,
                  shape: tuple[int, int] | None = None) -> tuple[Grid, str | None]:
    """Give every column of the ``(rows, cols) bool`` mask ``cells`` the Paint height (``fill``) or 0, as one edit.

    The columns of S and E are skipped where the new height would bury them.

    Returns:
        The new map and a note for the user (columns skipped), or None.

    Raises:
        Refused: for a mask that is not a bool array of the map's size, a map whose size changed since the
            mask was made (``shape``), or a box that changes nothing.
    """
    if shape is not None and tuple(shape) != (grid.rows, grid.cols):
        raise Refused(f"the map is now {grid.rows}x{grid.cols}, not {shape[0]}x{shape[1]}: paint the box again")
    if not isinstance(cells, np.ndarray) or cells.dtype != np.bool_ or cells.shape != (grid.rows, grid.cols):
        got = getattr(cells, "shape", type(cells).__name__)
        raise Refused(f"a painted box is a {grid.rows}x{grid.cols} bool mask, got {str(got)[:40]}")
    new = min(int(paint_height), grid.levels) if fill else 0
    heights = np.minimum(grid.heights, grid.levels)
    mask = cells.copy()
    skipped = []
    for name, v in (("S", grid.start), ("E", grid.goal)):
        if mask[v[:2]] and v[2] < new:
            mask[v[:2]] = False
            skipped.append(f"{name} {list(v)}")
    heights[mask] = new
    if np.array_equal(heights, np.minimum(grid.heights, grid.levels)):
        raise Refused("the box changes nothing: " + ("every column in it has that height already" if mask.any()
                                                     else "no column in it can be painted"))
    note = f"skipped the column of {' and '.join(skipped)} (the building would bury it)" if skipped else None
    return _with(grid, heights=heights), note


def cleared(grid: Grid) -> Grid | None:
    """Every building removed (None if there is none)."""
    if not grid.heights.any():
        return None
    return _with(grid, heights=np.zeros(grid.heights.shape, dtype=np.int64))


def with_rule(grid: Grid, rule: str) -> Grid | None:
    """The map under another 3-D rule (None if it has that rule).

    Raises:
        Refused: for a rule that is not one of the 3-D rules.
    """
    if rule not in RULE_NAMES_3D:
        raise Refused(f"movement rule {str(rule)[:40]!r} is for 2-D maps; on a 3-D map choose one of {', '.join(RULE_NAMES_3D)}")
    return None if grid.rule is Rule(rule) else _with(grid, rule=Rule(rule))


def generated(kind: str, rows: int, cols: int, levels: int, seed: int) -> MapFile:
    """A seeded city or terrain (``uav-aco generate KIND --rows --cols --levels --seed`` writes the same map).

    Raises:
        Refused: for a kind or size the generator refuses.
    """
    if kind not in KINDS_3D:
        raise Refused(f"unknown 3-D map kind {str(kind)[:40]!r}; choose one of {', '.join(KINDS_3D)}")
    try:
        hf = generate_3d(kind, rows=rows, cols=cols, levels=levels, seed=seed)
        return hf.to_mapfile(Rule.CORNER, source=f"uav-aco generate {kind} --rows {rows} --cols {cols} "
                                                   f"--levels {levels} --seed {seed} --rule corner")
    except ValueError as exc:
        raise Refused(str(exc)) from None


def summary(grid: Grid) -> str:
    """``"12 buildings up to 5 levels, 3 no-fly columns"``: a short count of a 3-D map's columns."""
    h = np.minimum(grid.heights, grid.levels)
    buildings = int(((h > 0) & (h < grid.levels)).sum())
    nofly = int((h >= grid.levels).sum())
    top = int(h[h < grid.levels].max(initial=0))
    return f"{buildings} buildings up to {top} levels, {nofly} no-fly columns"
