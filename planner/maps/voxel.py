"""3-D maps: buildings with heights on a grid of columns, flown through as voxels (beyond the paper).

A 3-D map is a 2-D grid of ``rows x cols`` columns, each with a building
height in levels, and ``levels`` flight levels stacked above the ground:

* voxel ``(row, col, level)`` is blocked iff ``level < heights[row, col]``; a
  height ``>= levels`` blocks the whole column (a no-fly zone). Level 0 is the
  lowest flight level; above the top level and outside the map is blocked;
* its index is ``(row * cols + col) * levels + level``, so a per-voxel array
  reshapes to ``(rows, cols, levels)``;
* its centre is at world ``x = (col + 0.5) r``, ``y = (rows - row - 0.5) r``
  (as in 2-D, :mod:`planner.maps.grid`) and ``z = (level + 0.5) h`` with ``r`` the
  cell size and ``h`` the level height.

Moves go to the 26 neighbours ``d = (dr, dc, dl)`` in ``{-1, 0, 1}^3 \\ {0}``,
ordered lexicographically, so that the opposite of direction ``k`` is
``25 - k`` (the colony deposits pheromone both ways with it). A move's length
is ``sqrt((dr r)^2 + (dc r)^2 + (dl h)^2)``; lengths are kept in cell units
(divided by ``r``), like the 2-D grid. Rules:

* ``corner``: only the target voxel must be free;
* ``no-corner-cut``: every voxel of the box the move spans must be free, i.e.
  ``a + e`` for each ``e`` with ``e_i`` in ``{0, d_i}``;
* ``6``: face neighbours only (one coordinate changes by one).

A :class:`VoxelGrid` offers what the planners use of a :class:`~planner.maps.grid.Grid`
(move tables, distances to E, cell/index conversion, path checks), so BACA,
IACA, GA and the optimum run on it unchanged.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from enum import Enum
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import Grid, MoveTables, parse_rule, reachable_from, require_reachable

DIRECTIONS_3D: NDArray[np.int64] = np.array(
    [d for d in itertools.product((-1, 0, 1), repeat=3) if d != (0, 0, 0)], dtype=np.int64
)
"""The 26 move directions ``(d_row, d_col, d_level)``; the opposite of direction ``k`` is ``25 - k``."""
DIRECTIONS_3D.flags.writeable = False

MAX_LEVELS = 64
"""Most flight levels a 3-D map may have."""

MAX_VOXELS = 2**18
"""Most voxels (rows x cols x levels) a 3-D map may have: its move tables take about 300 bytes a voxel."""

# Length class of a move: (|dr| + |dc|, |dl|) -> class; lengths in cell units, h = level_height / cell_size.
_CLASSES = ((1, 0), (2, 0), (0, 1), (1, 1), (2, 1))


class Rule3D(str, Enum):
    """Movement rule of a 3-D map."""

    CORNER = "corner"
    NO_CORNER_CUT = "no-corner-cut"
    SIX = "6"

    @classmethod
    def parse(cls, value: "Rule3D | str") -> "Rule3D":
        """Return the rule named by ``value``, with a clear error otherwise (2-D-only rules included)."""
        return parse_rule(cls, value, " for a 3-D map")


RULE_NAMES_3D: tuple[str, ...] = tuple(r.value for r in Rule3D)


def direction_classes(level_ratio: float) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """``(dir_class (26,), class_len (5,))``: each direction's length class and each class's length in cells."""
    planar = np.abs(DIRECTIONS_3D[:, 0]) + np.abs(DIRECTIONS_3D[:, 1])
    vertical = np.abs(DIRECTIONS_3D[:, 2])
    dir_class = np.array([_CLASSES.index((int(p), int(v))) for p, v in zip(planar, vertical)], dtype=np.int64)
    class_len = np.array([math.sqrt(p + (v * level_ratio) ** 2) for p, v in _CLASSES])
    dir_class.flags.writeable = False
    class_len.flags.writeable = False
    return dir_class, class_len


def blocked_voxels(heights: NDArray[np.integer], levels: int) -> NDArray[np.bool_]:
    """``(rows, cols, levels) bool``: True where ``level < heights[row, col]``."""
    h = np.asarray(heights, dtype=np.int64)
    return np.arange(levels)[None, None, :] < h[:, :, None]


def build_move_tables_3d(blocked: NDArray[np.bool_], rule: Rule3D | str, level_ratio: float) -> MoveTables:
    """Neighbour and step tables of a voxel map under a 3-D movement rule (every move from or into a blocked voxel is -1)."""
    rule = Rule3D.parse(rule)
    occ = np.asarray(blocked, dtype=bool)
    rows, cols, levels = occ.shape
    pad = np.ones((rows + 2, cols + 2, levels + 2), dtype=bool)
    pad[1:-1, 1:-1, 1:-1] = occ
    n = rows * cols * levels

    def free(offset: tuple[int, int, int]) -> NDArray[np.bool_]:
        a, b, c = offset
        return ~pad[1 + a : 1 + a + rows, 1 + b : 1 + b + cols, 1 + c : 1 + c + levels]

    dir_class, class_len = direction_classes(level_ratio)
    rr, cc, ll = np.meshgrid(np.arange(rows), np.arange(cols), np.arange(levels), indexing="ij")
    here = ~occ
    neighbors = np.full((n, 26), -1, dtype=np.int32)
    step = np.zeros((n, 26), dtype=np.float64)
    for k, d in enumerate(DIRECTIONS_3D.tolist()):
        if rule is Rule3D.SIX and sum(map(abs, d)) != 1:
            continue
        ok = here & free((d[0], d[1], d[2]))
        if rule is Rule3D.NO_CORNER_CUT:
            for e in itertools.product(*[(0, di) if di else (0,) for di in d]):
                if e != (0, 0, 0) and tuple(e) != tuple(d):
                    ok &= free((e[0], e[1], e[2]))
        target = (((rr + d[0]) * cols + (cc + d[1])) * levels + (ll + d[2])).astype(np.int32)
        flat = ok.ravel()
        neighbors[flat, k] = target.ravel()[flat]
        step[flat, k] = class_len[dir_class[k]]
    neighbors.flags.writeable = False
    step.flags.writeable = False
    return MoveTables(neighbors=neighbors, step=step, dir_class=dir_class, class_len=class_len)


@dataclass(frozen=True, eq=False)
class VoxelGrid:  # noqa: PLR0904 - the planners' grid interface
    """A 3-D map: building heights per column, flight levels, start, goal, rule and sizes.

    Attributes:
        heights: ``(rows, cols) int64`` building height of each column, in levels (>= 0).
        levels: number of flight levels.
        start, goal: ``(row, col, level)`` voxels of S and E (free).
        rule: the 3-D movement rule.
        cell_size: edge ``r`` of a column in world units.
        level_height: height ``h`` of one level in world units.
    """

    heights: NDArray[np.int64]
    levels: int
    start: tuple[int, int, int]
    goal: tuple[int, int, int]
    rule: Rule3D = Rule3D.CORNER
    cell_size: float = 1.0
    level_height: float = 1.0

    is_3d = True

    def __post_init__(self) -> None:
        h = np.array(self.heights, dtype=np.int64, copy=True)
        if h.ndim != 2 or h.shape[0] < 1 or h.shape[1] < 1:
            raise ValueError(f"heights must be a non-empty 2-D array, got shape {h.shape}")
        if (h < 0).any():
            raise ValueError("heights must be 0 or more")
        levels = int(self.levels)
        if not 1 <= levels <= MAX_LEVELS:
            raise ValueError(f"levels must be from 1 to {MAX_LEVELS}, got {levels}")
        if h.size * levels > MAX_VOXELS:
            raise ValueError(f"{h.shape[0]}x{h.shape[1]}x{levels} is {h.size * levels} voxels, over the {MAX_VOXELS} limit")
        h.flags.writeable = False
        object.__setattr__(self, "heights", h)
        object.__setattr__(self, "levels", levels)
        object.__setattr__(self, "rule", Rule3D.parse(self.rule))
        for name in ("cell_size", "level_height"):
            size = float(getattr(self, name))
            if not (size > 0 and math.isfinite(size)):
                raise ValueError(f"{name} must be a positive number, got {size}")
            object.__setattr__(self, name, size)
        for name in ("start", "goal"):
            cell = getattr(self, name)
            if len(cell) != 3:
                raise ValueError(f"{name} must be [row, col, level], got {list(cell)}")
            v = (int(cell[0]), int(cell[1]), int(cell[2]))
            object.__setattr__(self, name, v)
            if not self.in_bounds(v):
                raise ValueError(f"{name} {list(v)} is outside the {self.rows}x{self.cols}x{self.levels} map")
            if v[2] < h[v[0], v[1]]:
                raise ValueError(f"{name} {list(v)} is inside a building (height {int(h[v[0], v[1]])})")
        if self.start == self.goal:
            raise ValueError("start and goal are the same voxel")

    # ----------------------------------------------------------------- shape
    @property
    def rows(self) -> int:
        return int(self.heights.shape[0])

    @property
    def cols(self) -> int:
        return int(self.heights.shape[1])

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(rows, cols, levels)``: the shape of per-voxel arrays such as the pheromone map."""
        return (self.rows, self.cols, self.levels)

    @property
    def n_cells(self) -> int:
        """Number of voxels (the planners' "cells")."""
        return self.rows * self.cols * self.levels

    @property
    def level_ratio(self) -> float:
        """``level_height / cell_size``: the length of a vertical move in cell units."""
        return self.level_height / self.cell_size

    @cached_property
    def occupancy(self) -> NDArray[np.bool_]:
        """``(rows, cols, levels) bool``: True for blocked voxels."""
        occ = blocked_voxels(self.heights, self.levels)
        occ.flags.writeable = False
        return occ

    @cached_property
    def n_free(self) -> int:
        return int((~self.occupancy).sum())

    @property
    def start_index(self) -> int:
        return self.index(self.start)

    @property
    def goal_index(self) -> int:
        return self.index(self.goal)

    def in_bounds(self, cell: tuple[int, ...]) -> bool:
        return 0 <= cell[0] < self.rows and 0 <= cell[1] < self.cols and 0 <= cell[2] < self.levels

    def index(self, cell: tuple[int, ...]) -> int:
        """Voxel index ``(row * cols + col) * levels + level``."""
        return (int(cell[0]) * self.cols + int(cell[1])) * self.levels + int(cell[2])

    def cell(self, index: int) -> tuple[int, int, int]:
        """``(row, col, level)`` of a voxel index."""
        rc, lev = divmod(int(index), self.levels)
        r, c = divmod(rc, self.cols)
        return (r, c, lev)

    def cells(self, indices: NDArray[np.integer]) -> NDArray[np.int32]:
        """``(n, 3) int32`` (row, col, level) triples of an array of voxel indices."""
        idx = np.asarray(indices, dtype=np.int64)
        rc, lev = np.divmod(idx, self.levels)
        r, c = np.divmod(rc, self.cols)
        return np.stack([r, c, lev], axis=-1).astype(np.int32)

    def world(self, cells: NDArray[np.integer]) -> NDArray[np.float64]:
        """World ``(x, y, z)`` of voxel centres, ``(n, 3) float64`` (see the module docstring)."""
        rcl = np.asarray(cells, dtype=np.float64).reshape(-1, 3)
        x = (rcl[:, 1] + 0.5) * self.cell_size
        y = (self.rows - rcl[:, 0] - 0.5) * self.cell_size
        z = (rcl[:, 2] + 0.5) * self.level_height
        return np.stack([x, y, z], axis=-1)

    def with_rule(self, rule: Rule3D | str) -> "VoxelGrid":
        return VoxelGrid(self.heights, self.levels, self.start, self.goal, Rule3D.parse(rule), self.cell_size,
                         self.level_height)

    def at_level(self, level: int) -> "VoxelGrid":
        """The same map flown at one level only (a 1-level map whose columns are blocked where level ``level`` is)."""
        heights = np.where(self.heights > level, 1, 0)
        return VoxelGrid(heights, 1, (*self.start[:2], 0), (*self.goal[:2], 0), self.rule, self.cell_size,
                         self.level_height)

    # ---------------------------------------------------------------- tables
    @cached_property
    def tables(self) -> MoveTables:
        return build_move_tables_3d(self.occupancy, self.rule, self.level_ratio)

    @cached_property
    def coords(self) -> NDArray[np.float64]:
        """``(n_cells, 3) float64`` voxel centres in cell units (row, col, level * level_ratio)."""
        rcl = self.cells(np.arange(self.n_cells)).astype(np.float64)
        rcl[:, 2] *= self.level_ratio
        return rcl

    @cached_property
    def goal_distance(self) -> NDArray[np.float64]:
        """``(n_cells,) float64`` Euclidean distance of every voxel centre to E, in cells."""
        g = self.coords[self.goal_index]
        return np.sqrt(((self.coords - g) ** 2).sum(axis=1))

    @cached_property
    def component_of_start(self) -> NDArray[np.bool_]:
        return reachable_from(self.tables.neighbors, self.start_index)

    def reachable(self) -> bool:
        return bool(self.component_of_start[self.goal_index])

    def require_reachable(self) -> None:
        """Raise :class:`~planner.maps.grid.UnreachableGoal` if E cannot be reached from S."""
        require_reachable(self)

    # ------------------------------------------------------------ path tools
    def path_length(self, path: NDArray[np.integer]) -> float:
        """Length of a path of (row, col, level) voxels in world units, counted by length class like the colony."""
        rcl = np.asarray(path, dtype=np.int64).reshape(-1, 3)
        if len(rcl) < 2:
            return 0.0
        d = np.abs(np.diff(rcl, axis=0))
        planar, vertical = d[:, 0] + d[:, 1], d[:, 2]
        _, class_len = direction_classes(self.level_ratio)
        total = 0.0
        for c, (p, v) in enumerate(_CLASSES):
            total += int(((planar == p) & (vertical == v)).sum()) * float(class_len[c])
        return total * self.cell_size

    def check_path(self, path: NDArray[np.integer]) -> str | None:
        """Why ``path`` is not a legal S->E path under this map's rule, or None if it is."""
        rcl = np.asarray(path, dtype=np.int64).reshape(-1, 3)
        if len(rcl) == 0:
            return "path is empty"
        if tuple(rcl[0]) != self.start:
            return f"path starts at {rcl[0].tolist()}, not at the start {list(self.start)}"
        if tuple(rcl[-1]) != self.goal:
            return f"path ends at {rcl[-1].tolist()}, not at the goal {list(self.goal)}"
        if not all(self.in_bounds(tuple(v)) for v in rcl.tolist()):
            return "path leaves the map"
        idx = (rcl[:, 0] * self.cols + rcl[:, 1]) * self.levels + rcl[:, 2]
        if len(np.unique(idx)) != len(idx):
            return "path visits a voxel twice"
        nbr = self.tables.neighbors
        for a, b in zip(idx[:-1], idx[1:]):
            if b not in nbr[a]:
                return f"illegal move {list(self.cell(a))} -> {list(self.cell(b))} under rule {self.rule.value}"
        return None


AnyGrid = Grid | VoxelGrid
"""A 2-D grid or a 3-D voxel map: every planner takes either."""
