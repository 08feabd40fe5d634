"""Occupancy grid, movement rules and per-map move tables (paper section 2).

Coordinate convention, used everywhere in the project:

* A cell is ``(row, col)``; row 0 is the top row, col 0 the left column.
* Its index is ``row * cols + col`` (the paper numbers cells from 1, left to
  right, top to bottom; we count from 0).
* World coordinates of a cell centre correct eq. (1) of the paper. As
  printed, ``x_i = r mod(i, R) - 0.5`` and ``y_i = r (R + 0.5 - ceil(i/R)) - 0.5``
  (cell number ``i`` from 1) are not the centre: with ``r = 1`` every y is
  half a cell low and the last column, where ``mod(i, R) = 0``, gets
  ``x = -0.5``; for other ``r`` its 0.5 is not scaled by ``r`` either. The
  code uses the centre, ``x = (col + 0.5) * r`` and ``y = (rows - row - 0.5) * r``
  with ``r`` the cell size (0-based row and col), so x grows with col and y
  grows upward.

Moves go to the 8 neighbours with length 1 or sqrt(2) (times ``r``). Which
moves are legal depends on the movement rule:

* ``corner`` (default, the paper's): a move needs only its target free, so a
  diagonal may pass the touching corners of obstacles, even between two
  obstacles that touch diagonally (as the classic MATLAB codes do);
* ``no-squeeze``: like ``corner``, but a diagonal between two obstacles that
  touch at that corner is forbidden;
* ``no-corner-cut``: a diagonal needs both side cells free (Moving AI rule);
* ``4``: orthogonal moves only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from functools import cached_property
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

SQRT2 = math.sqrt(2.0)

# The 8 move directions as (d_row, d_col). Ordered so that the opposite of
# direction k is 7 - k, which lets pheromone be deposited both ways cheaply.
DIRECTIONS: NDArray[np.int64] = np.array(
    [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)],
    dtype=np.int64,
)
DIAGONAL: NDArray[np.bool_] = (DIRECTIONS[:, 0] != 0) & (DIRECTIONS[:, 1] != 0)
STEP_UNIT: NDArray[np.float64] = np.where(DIAGONAL, SQRT2, 1.0)
DIR_CLASS: NDArray[np.int64] = DIAGONAL.astype(np.int64)
CLASS_LEN: NDArray[np.float64] = np.array([1.0, SQRT2])
DIR_CLASS.flags.writeable = False
CLASS_LEN.flags.writeable = False


class UnreachableGoal(ValueError):
    """No path joins start and goal under the grid's movement rule."""


class Rule(str, Enum):
    """Movement rule: which of the 8 neighbour moves are legal."""

    CORNER = "corner"
    NO_SQUEEZE = "no-squeeze"
    NO_CORNER_CUT = "no-corner-cut"
    FOUR = "4"

    @classmethod
    def parse(cls, value: "Rule | str") -> "Rule":
        """Return the rule named by ``value``, with a clear error otherwise."""
        return parse_rule(cls, value)


_RuleT = TypeVar("_RuleT", bound=Enum)


def parse_rule(cls: type[_RuleT], value: object, where: str = "") -> _RuleT:
    """The member of the rule enum ``cls`` named by ``value``, or ValueError listing the names (``where``: e.g.
    " for a 3-D map")."""
    if isinstance(value, cls):
        return value
    try:
        return cls(str(value))
    except ValueError:
        names = ", ".join(str(r.value) for r in cls)
        raise ValueError(f"unknown movement rule {str(value)[:40]!r}{where}; choose one of: {names}") from None


RULE_NAMES: tuple[str, ...] = tuple(r.value for r in Rule)


@dataclass(frozen=True, eq=False)
class MoveTables:
    """Per-map move tables, built once per (grid, rule).

    Attributes:
        neighbors: ``(n_cells, 8) int32``; index of the neighbour reached by
            direction k, or -1 where the move is illegal (off the grid, into an
            obstacle, from an obstacle, or forbidden by the rule).
        step: ``(n_cells, 8) float64``; length of that move in cell units
            (1 or sqrt(2)); 0 where the move is illegal.
        dir_class: ``(8,) int64``; the length class of each direction (0 straight, 1 diagonal).
        class_len: ``(2,) float64``; the length of each class in cell units (1, sqrt(2)). A path's
            length is counted as its number of moves of each class times the class's length, summed
            in class order, so that equal paths have equal floats (see :func:`path_cost`).
    """

    neighbors: NDArray[np.int32]
    step: NDArray[np.float64]
    dir_class: NDArray[np.int64]
    class_len: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class Grid:
    """A 0/1 occupancy grid with start, goal, movement rule and cell size.

    Attributes:
        occupancy: ``(rows, cols) bool``; True where a cell is an obstacle.
        start: ``(row, col)`` of S.
        goal: ``(row, col)`` of E.
        rule: the movement rule.
        cell_size: edge length r of a cell in world units.
    """

    occupancy: NDArray[np.bool_]
    start: tuple[int, int]
    goal: tuple[int, int]
    rule: Rule = Rule.CORNER
    cell_size: float = 1.0

    def __post_init__(self) -> None:
        occ = np.array(self.occupancy, dtype=bool, copy=True)
        if occ.ndim != 2 or occ.shape[0] < 1 or occ.shape[1] < 1:
            raise ValueError(f"occupancy must be a non-empty 2-D array, got shape {occ.shape}")
        occ.flags.writeable = False
        object.__setattr__(self, "occupancy", occ)
        object.__setattr__(self, "rule", Rule.parse(self.rule))
        object.__setattr__(self, "start", (int(self.start[0]), int(self.start[1])))
        object.__setattr__(self, "goal", (int(self.goal[0]), int(self.goal[1])))
        if not (self.cell_size > 0 and math.isfinite(self.cell_size)):
            raise ValueError(f"cell_size must be a positive number, got {self.cell_size}")
        for name, cell in (("start", self.start), ("goal", self.goal)):
            if not self.in_bounds(cell):
                raise ValueError(f"{name} {list(cell)} is outside the {self.rows}x{self.cols} grid")
            if occ[cell]:
                raise ValueError(f"{name} {list(cell)} is on an obstacle")
        if self.start == self.goal:
            raise ValueError("start and goal are the same cell")

    # ----------------------------------------------------------------- shape
    @property
    def rows(self) -> int:
        return int(self.occupancy.shape[0])

    @property
    def cols(self) -> int:
        return int(self.occupancy.shape[1])

    @property
    def n_cells(self) -> int:
        return self.rows * self.cols

    is_3d = False
    """A 2-D map (see :class:`planner.maps.voxel.VoxelGrid` for the 3-D one)."""

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``: the shape of per-cell arrays such as the pheromone map."""
        return (self.rows, self.cols)

    @cached_property
    def coords(self) -> NDArray[np.float64]:
        """``(n_cells, 2) float64`` cell centres in cell units (row, col)."""
        r, c = np.divmod(np.arange(self.n_cells), self.cols)
        return np.stack([r, c], axis=-1).astype(np.float64)

    @cached_property
    def n_free(self) -> int:
        """Number of free cells (the longest possible path)."""
        return int((~self.occupancy).sum())

    @property
    def start_index(self) -> int:
        return self.index(self.start)

    @property
    def goal_index(self) -> int:
        return self.index(self.goal)

    def in_bounds(self, cell: tuple[int, int]) -> bool:
        return 0 <= cell[0] < self.rows and 0 <= cell[1] < self.cols

    def index(self, cell: tuple[int, int]) -> int:
        """Cell index ``row * cols + col``."""
        return int(cell[0]) * self.cols + int(cell[1])

    def cell(self, index: int) -> tuple[int, int]:
        """``(row, col)`` of a cell index."""
        return divmod(int(index), self.cols)

    def cells(self, indices: NDArray[np.integer]) -> NDArray[np.int32]:
        """``(n, 2) int32`` (row, col) pairs of an array of cell indices."""
        idx = np.asarray(indices, dtype=np.int64)
        return np.stack([idx // self.cols, idx % self.cols], axis=-1).astype(np.int32)

    def world(self, cells: NDArray[np.integer]) -> NDArray[np.float64]:
        """World (x, y) of cell centres: eq. (1) corrected (as printed it is half a cell off; see the module docstring).

        Args:
            cells: ``(n, 2)`` (row, col) pairs.

        Returns:
            ``(n, 2) float64`` (x, y) with x = (col + 0.5) r, y = (rows - row - 0.5) r.
        """
        rc = np.asarray(cells, dtype=np.float64).reshape(-1, 2)
        x = (rc[:, 1] + 0.5) * self.cell_size
        y = (self.rows - rc[:, 0] - 0.5) * self.cell_size
        return np.stack([x, y], axis=-1)

    # ----------------------------------------------------------- variations
    def with_rule(self, rule: Rule | str) -> "Grid":
        return Grid(self.occupancy, self.start, self.goal, Rule.parse(rule), self.cell_size)

    # ---------------------------------------------------------------- tables
    @cached_property
    def tables(self) -> MoveTables:
        """Move tables for this grid and rule (built on first use, then cached)."""
        return build_move_tables(self.occupancy, self.rule)

    @cached_property
    def goal_distance(self) -> NDArray[np.float64]:
        """``(n_cells,) float64`` Euclidean distance of every cell centre to E, in cells."""
        r, c = np.divmod(np.arange(self.n_cells), self.cols)
        return np.hypot(r - self.goal[0], c - self.goal[1])

    def reachable(self) -> bool:
        """True if E can be reached from S under the movement rule."""
        return bool(self.component_of_start[self.goal_index])

    def require_reachable(self) -> None:
        """Raise :class:`UnreachableGoal` if E cannot be reached from S."""
        require_reachable(self)

    @cached_property
    def component_of_start(self) -> NDArray[np.bool_]:
        """``(n_cells,) bool``: cells reachable from S (moves are symmetric under every rule)."""
        return reachable_from(self.tables.neighbors, self.start_index)

    # ------------------------------------------------------------ path tools
    def path_length(self, path: NDArray[np.integer]) -> float:
        """Length of a path of (row, col) cells in world units (sum of its steps, see :func:`path_cost`)."""
        rc = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        if len(rc) < 2:
            return 0.0
        d = np.abs(np.diff(rc, axis=0))
        n_diag = int(((d[:, 0] == 1) & (d[:, 1] == 1)).sum())
        return path_cost(len(d) - n_diag, n_diag) * self.cell_size

    def check_path(self, path: NDArray[np.integer]) -> str | None:
        """Why ``path`` is not a legal S->E path under this grid's rule, or None if it is."""
        rc = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        if len(rc) == 0:
            return "path is empty"
        if tuple(rc[0]) != self.start:
            return f"path starts at {rc[0].tolist()}, not at the start {list(self.start)}"
        if tuple(rc[-1]) != self.goal:
            return f"path ends at {rc[-1].tolist()}, not at the goal {list(self.goal)}"
        idx = rc[:, 0] * self.cols + rc[:, 1]
        if len(np.unique(idx)) != len(idx):
            return "path visits a cell twice"
        nbr = self.tables.neighbors
        for a, b in zip(idx[:-1], idx[1:]):
            if b not in nbr[a]:
                return f"illegal move {list(self.cell(a))} -> {list(self.cell(b))} under rule {self.rule.value}"
        return None


def require_reachable(grid: "Grid | Any") -> None:
    """Raise :class:`UnreachableGoal` if ``grid``'s E cannot be reached from its S (2-D or 3-D)."""
    if not grid.reachable():
        raise UnreachableGoal(
            f"the goal {list(grid.goal)} cannot be reached from the start {list(grid.start)} "
            f"under movement rule {grid.rule.value!r}"
        )


def reachable_from(neighbors: NDArray[np.int32], source: int) -> NDArray[np.bool_]:
    """``(n_cells,) bool``: the cells a breadth-first search over a move table reaches from ``source``."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import breadth_first_order

    n, k = neighbors.shape
    flat = neighbors.ravel()
    src = np.repeat(np.arange(n), k)[flat >= 0]
    dst = flat[flat >= 0]
    graph = csr_matrix((np.ones(len(src), dtype=np.int8), (src, dst)), shape=(n, n))
    order = breadth_first_order(graph, source, directed=True, return_predecessors=False)
    out = np.zeros(n, dtype=bool)
    out[order] = True
    return out


def path_cost(n_straight: int, n_diagonal: int) -> float:
    """Length in cells of a path of ``n_straight`` unit and ``n_diagonal`` sqrt(2) steps.

    Every planner counts lengths this way, so paths of equal length have equal
    floats whatever the order of their steps (a running sum would not).
    """
    return float(n_straight) + float(n_diagonal) * SQRT2


def build_move_tables(occupancy: NDArray[np.bool_], rule: Rule | str) -> MoveTables:
    """Build the neighbour and step tables of a grid under a movement rule.

    Args:
        occupancy: ``(rows, cols) bool``, True for obstacles.
        rule: movement rule.

    Returns:
        The :class:`MoveTables`; every move from or into an obstacle is -1.
    """
    rule = Rule.parse(rule)
    occ = np.asarray(occupancy, dtype=bool)
    rows, cols = occ.shape
    # Pad with obstacles so that off-grid neighbours look blocked.
    pad = np.ones((rows + 2, cols + 2), dtype=bool)
    pad[1:-1, 1:-1] = occ
    rr, cc = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    free_here = ~occ
    neighbors = np.full((rows * cols, 8), -1, dtype=np.int32)
    step = np.zeros((rows * cols, 8), dtype=np.float64)
    for k, (dr, dc) in enumerate(DIRECTIONS):
        target_free = ~pad[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
        ok = free_here & target_free
        if DIAGONAL[k]:
            side_a_free = ~pad[1 + dr : 1 + dr + rows, 1 : 1 + cols]  # (r+dr, c)
            side_b_free = ~pad[1 : 1 + rows, 1 + dc : 1 + dc + cols]  # (r, c+dc)
            if rule is Rule.FOUR:
                ok[:] = False
            elif rule is Rule.NO_CORNER_CUT:
                ok &= side_a_free & side_b_free
            elif rule is Rule.NO_SQUEEZE:
                ok &= side_a_free | side_b_free
        target = ((rr + dr) * cols + (cc + dc)).astype(np.int32)
        flat_ok = ok.ravel()
        neighbors[flat_ok, k] = target.ravel()[flat_ok]
        step[flat_ok, k] = STEP_UNIT[k]
    neighbors.flags.writeable = False
    step.flags.writeable = False
    return MoveTables(neighbors=neighbors, step=step, dir_class=DIR_CLASS, class_len=CLASS_LEN)
