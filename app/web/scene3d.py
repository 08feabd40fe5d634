"""Drawing a 3-D map (:class:`planner.maps.grid.Grid`): buildings with their heights, 3-D paths, the pheromone.

:mod:`app.web.scene` calls these where a map is 3-D, so that a 3-D map goes
through the same scene nodes as a 2-D one:

* ``/map/cells`` keeps one instance per column (index ``row * cols + col``):
  a flat tile for a free column, a box ``height x level_height`` tall for a
  building (coloured by its height, lighter low, darker high), and a tall
  rose box the whole ``levels x level_height`` high for a no-fly column. One
  batched mesh, so a 64x64 city is one node; a click ray meets the boxes as drawn.
* Paths go through voxel centres, at ``z = (level + 0.5) * level_height``
  (the smoothed curve has its own z), each kind a little above the next.
* The pheromone (``(rows, cols, levels)``) is shown per column as its maximum
  over the free levels, on the ground between the buildings, or on one
  chosen level, on that level's floor, where only that level's free voxels
  are coloured. A* shows the order in which it first closed a voxel of each column.

Pure numpy: no viser here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.web.colormap import Scale, normalize, viridis
from planner.maps.grid import Grid

TILE_HEIGHT = 0.05
TILE_FILL = 0.94
HEAT_Z = 0.06
FREE_RGB = np.array((214, 218, 224), dtype=np.uint8)
LOW_RGB = np.array((170, 178, 194), dtype=np.float64)
HIGH_RGB = np.array((62, 70, 92), dtype=np.float64)
NOFLY_RGB = np.array((176, 72, 92), dtype=np.uint8)
"""No-fly columns: rose, unlike any building grey and any line colour of :mod:`app.web.scene`."""
BLOCKED_RGB = np.array((62, 66, 78), dtype=np.uint8)
"""Heat pixels of columns (or, on one level, voxels) with no free voxel to colour."""


def column_heights(grid: Grid) -> NDArray[np.int64]:
    """``(rows, cols) int64``: each column's height clipped to ``levels`` (``levels``: a no-fly column)."""
    return np.minimum(grid.heights, grid.levels)


def column_transforms(grid: Grid) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(rows * cols, 3)`` positions and per-axis scales of the column boxes (they stand on z = 0)."""
    r = grid.cell_size
    n = grid.rows * grid.cols
    rc = np.stack(np.divmod(np.arange(n), grid.cols), axis=1)
    x = (rc[:, 1] + 0.5) * r
    y = (grid.rows - rc[:, 0] - 0.5) * r
    positions = np.stack([x, y, np.zeros(n)], axis=1).astype(np.float32)
    h = column_heights(grid).ravel()
    tall = np.where(h > 0, h * grid.level_height, TILE_HEIGHT * r)
    scales = np.stack([np.full(n, TILE_FILL * r), np.full(n, TILE_FILL * r), tall], axis=1)
    return positions, scales.astype(np.float32)


def column_colors(grid: Grid) -> NDArray[np.uint8]:
    """``(rows * cols, 3) uint8``: free tiles light, buildings by height, no-fly columns rose."""
    h = column_heights(grid).ravel()
    t = (h / max(grid.levels - 1, 1))[:, None]
    ramp = np.round(LOW_RGB + (HIGH_RGB - LOW_RGB) * np.clip(t, 0.0, 1.0)).astype(np.uint8)
    out = np.where((h == 0)[:, None], FREE_RGB, ramp)
    return np.where((h >= grid.levels)[:, None], NOFLY_RGB, out).astype(np.uint8)


def column_top(grid: Grid, cell: tuple[int, int]) -> float:
    """World z of the top of a column's drawn box (what a click on it meets first from above)."""
    h = int(column_heights(grid)[cell[0], cell[1]])
    return h * grid.level_height if h > 0 else TILE_HEIGHT * grid.cell_size


def marker_z(grid: Grid, voxel: tuple[int, ...]) -> float:
    """Where the S or E marker stands: on the floor of its voxel, as high over it as a tile is over the ground."""
    return int(voxel[2]) * grid.level_height + TILE_HEIGHT * grid.cell_size


def path_points(grid: Grid, path: NDArray[np.integer], lift: float) -> NDArray[np.float32]:
    """``(n, 3) float32`` world voxel centres of an ``(n, 3)`` [row, col, level] path, raised by ``lift``."""
    p = np.asarray(path).reshape(-1, 3)
    pts = grid.world(p)
    pts[:, 2] += lift
    return pts.astype(np.float32)


def heat_values(grid: Grid, pheromone: NDArray[np.floating], level: int | None) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The ``(rows, cols)`` values a 3-D heat image shows and the mask of those that count.

    Args:
        pheromone: ``(rows, cols, levels)`` (or flat ``(rows * cols * levels,)``) values.
        level: None for each column's maximum over its free levels; else that level's values.
    """
    tau = np.asarray(pheromone, dtype=np.float64).reshape(grid.shape)
    free = ~grid.occupancy
    if level is None:
        values = np.max(tau, axis=2, where=free, initial=-np.inf)
        counts: NDArray[np.bool_] = np.any(free, axis=2)
        return values, counts
    lev = min(max(int(level), 0), grid.levels - 1)
    return tau[:, :, lev], free[:, :, lev]


def heat_colors(grid: Grid, pheromone: NDArray[np.floating], scale: Scale, level: int | None) -> NDArray[np.uint8]:
    """``(rows, cols, 3) uint8``: viridis of :func:`heat_values`, normalized over the cells that count."""
    values, mask = heat_values(grid, pheromone, level)
    colours = viridis(normalize(values, mask, scale))
    return np.where(mask[..., None], colours, BLOCKED_RGB).astype(np.uint8)


def base_image(grid: Grid) -> NDArray[np.uint8]:
    """``(rows, cols, 3) uint8`` column colours, as an image."""
    return column_colors(grid).reshape(grid.rows, grid.cols, 3)


def frontier_colors(grid: Grid, frontier: NDArray[np.integer], total: int) -> NDArray[np.uint8]:
    """``(rows, cols, 3) uint8``: each column by the order in which A* first closed one of its voxels."""
    out = column_colors(grid)
    idx = np.asarray(frontier, dtype=np.int64)
    if len(idx):
        columns, first = np.unique(idx // grid.levels, return_index=True)
        out[columns] = viridis((first + 1) / max(total, 1))
    return out.reshape(grid.rows, grid.cols, 3)


def heat_z(grid: Grid, level: int | None) -> float:
    """Height of the heat image: just above the tiles, or on the floor of the level shown."""
    lev = 0 if level is None else min(max(int(level), 0), grid.levels - 1)
    return lev * grid.level_height + HEAT_Z * grid.cell_size
