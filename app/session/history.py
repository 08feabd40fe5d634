"""Undo and redo of a session's map edits.

:class:`MapHistory` keeps the maps a session had before each edit (a
toggle, a painted box, a moved S or E, a new, random or generated map, a
cleared map, a rule change, an opened or uploaded file, a fork) on an undo
stack, and the maps undone on a redo stack; a new edit clears the redo
stack. At most ``limit`` steps are kept (the oldest go first).

Each step is stored compactly: the column heights (clipped to ``levels``) as
bit planes, as many as a height up to ``levels`` needs (one bit a column on a
one-level map: 8 KiB for 256x256; four on a map of 8 levels), with S, E, the
rule, the sizes and levels, the map's name, whether it was edited, and the file
it was opened from (shared, not copied). A restored :class:`~planner.maps.grid.Grid`
is rebuilt from them, so the per-map move tables of old maps are not kept alive.

The class is not thread-safe: the controller calls it under its own lock.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid, Rule
from planner.maps.mapfile import MapFile

__all__ = ["HISTORY_LIMIT", "MapHistory", "MapStep"]

HISTORY_LIMIT = 100
"""Undo steps a session keeps (the issue asks for at least 50)."""


@dataclass(frozen=True, eq=False)
class MapStep:
    """One map as the history keeps it.

    Attributes:
        bits: the column heights, ``np.packbits`` of the ``(rows, cols, planes) bool`` bit planes (least
            significant first), row-major.
        shape: ``(rows, cols)``.
        start, goal: S and E (``(row, col)`` or ``(row, col, level)``).
        rule: the movement rule.
        cell_size: the cell size.
        name: the map's name (user text).
        mapfile: the file the map was opened from, or None.
        edited: whether it was edited since it was opened.
        levels, level_height: the map's.
    """

    bits: NDArray[np.uint8]
    shape: tuple[int, int]
    start: tuple[int, ...]
    goal: tuple[int, ...]
    rule: Rule
    cell_size: float
    name: str
    mapfile: MapFile | None
    edited: bool
    levels: int = 1
    level_height: float = 1.0

    @staticmethod
    def planes(levels: int) -> int:
        """Bits a column height from 0 to ``levels`` needs."""
        return max(1, int(levels).bit_length())

    @classmethod
    def of(cls, grid: Grid, name: str, mapfile: MapFile | None, edited: bool) -> MapStep:
        heights = np.minimum(grid.heights, grid.levels)
        planes = (heights[..., None] >> np.arange(cls.planes(grid.levels))) & 1
        bits = np.packbits(planes.astype(bool).ravel())
        bits.flags.writeable = False
        return cls(
            bits,
            (grid.rows, grid.cols),
            grid.start,
            grid.goal,
            grid.rule,
            grid.cell_size,
            name,
            mapfile,
            edited,
            grid.levels,
            grid.level_height,
        )

    def grid(self) -> Grid:
        """The map's grid, rebuilt."""
        rows, cols = self.shape
        n = self.planes(self.levels)
        planes = np.unpackbits(self.bits, count=rows * cols * n).reshape(rows, cols, n).astype(np.int64)
        heights = (planes << np.arange(n)).sum(axis=2)
        return Grid(heights, self.start, self.goal, self.rule, self.cell_size, self.levels, self.level_height)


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
