"""Undo and redo of a session's map edits.

:class:`MapHistory` keeps the maps a session had before each edit (a
toggle, a painted box, a moved S or E, a new, random or generated map, a
cleared map, a rule change, an opened or uploaded file, a fork) on an undo
stack, and the maps undone on a redo stack; a new edit clears the redo
stack. At most ``limit`` steps are kept (the oldest go first).

Each step is stored compactly: the occupancy packed to one bit a cell
(8 KiB for a 256x256 map) with S, E, the rule and the cell size, the map's
name, whether it was edited, and the file it was opened from (shared, not
copied). A restored :class:`~planner.maps.grid.Grid` is rebuilt from them, so the
per-map move tables of old maps are not kept alive. A 3-D map keeps its
building heights instead (one byte a column) with its levels and level height.

The class is not thread-safe: the controller calls it under its own lock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid, Rule
from planner.maps.mapfile import MapFile
from planner.maps.grid import Grid, Rule

__all__ = ["HISTORY_LIMIT", "MapHistory", "MapStep"]

HISTORY_LIMIT = 100
"""Undo steps a session keeps (the issue asks for at least 50)."""


@dataclass(frozen=True, eq=False)
class MapStep:
    """One map as the history keeps it.

    Attributes:
        bits: the occupancy, ``np.packbits`` of the ``(rows, cols) bool`` array, row-major.
        shape: ``(rows, cols)``.
        start: ``(row, col)`` of S.
        goal: ``(row, col)`` of E.
        rule: the movement rule.
        cell_size: the cell size.
        name: the map's name (user text).
        mapfile: the file the map was opened from, or None.
        edited: whether it was edited since it was opened.
        heights: a 3-D map's ``(rows, cols) uint8`` column heights (clipped to ``levels``), else None
            (then ``bits`` is empty and ``start``, ``goal`` are ``(row, col, level)``).
        levels, level_height: a 3-D map's.
    """

    bits: NDArray[np.uint8]
    shape: tuple[int, int]
    start: tuple[int, ...]
    goal: tuple[int, ...]
    rule: Rule | Rule
    cell_size: float
    name: str
    mapfile: MapFile | None
    edited: bool
    heights: NDArray[np.uint8] | None = None
    levels: int = 0
    level_height: float = 1.0

    @classmethod
    def of(cls, grid: Grid, name: str, mapfile: MapFile | None, edited: bool) -> MapStep:
        if grid.ndim == 3:
            heights = np.minimum(grid.heights, grid.levels).astype(np.uint8)
            heights.flags.writeable = False
            return cls(np.zeros(0, np.uint8), (grid.rows, grid.cols), grid.start, grid.goal, grid.rule, grid.cell_size,
                       name, mapfile, edited, heights, grid.levels, grid.level_height)
        bits = np.packbits(grid.occupancy.ravel())
        bits.flags.writeable = False
        return cls(bits, (grid.rows, grid.cols), grid.start, grid.goal, grid.rule, grid.cell_size, name, mapfile, edited)

    def grid(self) -> Grid:
        """The map's grid, rebuilt."""
        if self.heights is not None:
            s, g = self.start, self.goal
            return Grid(self.heights.astype(np.int64), (s[0], s[1], s[2]), (g[0], g[1], g[2]), rule=Rule(self.rule.value), cell_size=self.cell_size, levels=self.levels, level_height=self.level_height)
        rows, cols = self.shape
        occ = np.unpackbits(self.bits, count=rows * cols).astype(bool).reshape(rows, cols)
        return Grid(occ, (self.start[0], self.start[1]), (self.goal[0], self.goal[1]), Rule(self.rule.value),
                    self.cell_size)


class MapHistory:
    """The undo and redo stacks of one session's map.

    Args:
        limit: the most undo steps kept (at least 1).
    """

    def __init__(self, limit: int = HISTORY_LIMIT) -> None:
        if limit < 1:
            raise ValueError(f"a history keeps at least one step, got limit={limit}")
        self.limit = limit
        self._undo: list[MapStep] = []
        self._redo: list[MapStep] = []

    @property
    def undo_steps(self) -> int:
        """How many edits can be undone."""
        return len(self._undo)

    @property
    def redo_steps(self) -> int:
        """How many undone edits can be redone."""
        return len(self._redo)

    def record(self, before: MapStep) -> None:
        """An edit replaced the map ``before``: it becomes undoable, and nothing can be redone any more."""
        self._push(self._undo, before)
        self._redo.clear()

    def undo(self, current: MapStep) -> MapStep | None:
        """The map before the last edit (``current`` goes onto the redo stack), or None with nothing to undo."""
        if not self._undo:
            return None
        self._push(self._redo, current)
        return self._undo.pop()

    def redo(self, current: MapStep) -> MapStep | None:
        """The map the last undo took away (``current`` goes back onto the undo stack), or None."""
        if not self._redo:
            return None
        self._push(self._undo, current)
        return self._redo.pop()

    def clear(self) -> None:
        self._undo.clear()
        self._redo.clear()

    def _push(self, stack: list[MapStep], step: MapStep) -> None:
        stack.append(step)
        if len(stack) > self.limit:
            del stack[: len(stack) - self.limit]
