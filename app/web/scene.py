"""The 3D scene: the map as one batched mesh of columns, markers, path lines, the heatmap, the UAV.

Every map is drawn the same way (:class:`planner.maps.grid.Grid`: columns with building heights over
flight levels):

* ``/map/cells`` holds one box per column (index ``row * cols + col``): a flat tile for a free column,
  a box ``height x level_height`` tall for a building (coloured by its height, lighter low, darker
  high), and a box the whole ``levels x level_height`` high for a full column (a no-fly zone, rose).
  A one-level map has only free and full columns; its full columns are its obstacles, drawn as the
  dark blocks a little under a cell high (:data:`OBSTACLE_HEIGHT`) that 2-D maps have always had, so
  that it reads as a floor plan. One batched mesh, so a 64x64 city is one node; a click ray meets the
  boxes as drawn (:func:`ray_pick`).
* Paths go through the cell centres at their flight height (:func:`cell_points`: ``z = (level + 0.5)
  * level_height`` on a map of more levels; on one level the ground, its paths lying on the tiles),
  each kind of line a little above the next; the smoothed curve has its own z.
* The pheromone (``grid.shape``) is shown per column as its maximum over the column's free cells, on
  the ground, or on one chosen level, on that level's floor (:attr:`MapScene.heat_level`), where only
  that level's free voxels are coloured. A* shows the order in which it first closed a cell of each
  column.

Node names: ``/map/cells`` (one instance per column, index ``row * cols + col``),
``/map/start``, ``/map/goal``, ``/plan/iteration``, ``/plan/best``,
``/plan/optimal``, ``/plan/smoothed``, ``/compare/<algorithm>``, ``/uav``.

:class:`MapScene` only draws: :meth:`MapScene.set_map` when the map changes
(the only time the cell mesh's positions and scales are sent), and
:meth:`MapScene.draw_run` for every frame of a run, which sends tile colours
and line segments only. The caller wraps both in ``server.atomic()``.

The heatmap (pheromone, or the A* closing order) is an unlit image on a plane
just above the tiles (``/plan/heat``), not a recolouring of the lit tiles:
viser's renderer tone-maps lit materials, which caps their brightness near
87 % and shifts hues, so lit tiles cannot show viridis faithfully, while its
images are drawn with tone mapping off and show the colours exactly. Clicks
go through the image to the tiles below.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from app.session.controller import MapState, RunView
from app.web.colormap import Scale, cell_image, encode_png, normalize, pixels_per_cell, viridis
from app.web.framing import DEFAULT_VIEW, frame_pose
from app.web.models import goal_marker_mesh, quadrotor_mesh, start_marker_mesh, unit_box
from planner.algorithms.registry import algorithms
from planner.algorithms.stream import Snapshot
from planner.maps.grid import Grid

TILE_HEIGHT = 0.05
OBSTACLE_HEIGHT = 0.8
"""How high (in cells) a one-level map's obstacles are drawn."""
TILE_FILL = 0.94
"""Tiles cover this fraction of a cell, so thin gaps show the grid lines."""
UAV_REST_Z = 0.2
HEAT_Z = 0.06

FREE_RGB = np.array((214, 218, 224), dtype=np.uint8)
OBSTACLE_RGB = np.array((62, 66, 78), dtype=np.uint8)
"""A one-level map's obstacles, and the heat pixels of columns (or voxels of the level shown) with no free cell."""
LOW_RGB = np.array((170, 178, 194), dtype=np.float64)
HIGH_RGB = np.array((62, 70, 92), dtype=np.float64)
"""Buildings from one level high (LOW) to one level under the top (HIGH)."""
NOFLY_RGB = np.array((176, 72, 92), dtype=np.uint8)
"""No-fly columns of a map of more levels: rose, unlike any building grey and any line colour."""

# Line colours chosen to stand out on every viridis colour, on the plain tiles, and from each other
# (tests/app/web/test_scene.py checks their CIE76 distances): red, white, orange; the optimum is a dashed
# black line. On the plain tiles (heatmap off) this iteration's best is drawn dark instead of white.
ITERATION_RGB = (255, 255, 255)
ITERATION_PLAIN_RGB = (40, 40, 48)
BEST_RGB = (230, 30, 40)
OPTIMAL_RGB = (20, 20, 20)
SMOOTHED_RGB = (255, 140, 0)
COMPARE_RGB = {a.name: a.gui.color for a in algorithms() if a.gui.compare}
"""Compare draws on the plain tiles (no heatmap)."""
COMPARE_OFFSET = {
    "baca": (-0.14, 0.14),
    "iaca": (0.0, 0.0),
    "ga": (0.14, -0.14),
    "acs": (-0.14, -0.14),
    "mmas": (0.14, 0.14),
}
"""Compare paths are shifted a little (cells), so paths that share cells stay visible side by side."""
FLIGHT_RGB = (255, 200, 120)

CASING_RGB = (25, 25, 30)
CASING_EXTRA = 3.0
"""Pixels by which a line's casing is wider than the line."""
CASING_DROP = 0.03
"""How far (cells) a casing lies below its line."""
CASING_DROP_BY = {"smoothed": 0.06}
"""The smoothed path's casing lies under the best path's red line (0.22 - 0.06 = 0.16 < 0.18), so that on a
finished run the red shows beside the orange instead of vanishing under the orange line's dark casing."""
LINE_Z = {"iteration": 0.12, "optimal": 0.15, "best": 0.18, "smoothed": 0.22, "compare": 0.2}
LINE_WIDTH = {"iteration": 2.5, "optimal": 2.0, "best": 4.5, "smoothed": 3.5, "flight": 2.0, "compare": 3.5}
"""Line widths in screen pixels, so paths stay readable on a 128x128 map as on a 20x20 one."""


@dataclass(frozen=True)
class DrawOptions:
    """How a run is drawn (set in the Plan panel)."""

    heat_scale: Scale = "linear"
    show_heat: bool = True
    show_optimal: bool = False


def level_of(cell: tuple[int, ...]) -> int:
    """The level of a cell (0 on a one-level map, whose cells are ``(row, col)``)."""
    return int(cell[2]) if len(cell) > 2 else 0


def cell_points(grid: Grid, cells: NDArray[np.integer], lift: float) -> NDArray[np.float32]:
    """``(n, 3) float32`` world points of the centres of ``(n, grid.ndim)`` cells at their flight height, raised
    by ``lift``: ``z = (level + 0.5) * level_height`` on a map of more levels, the ground on one level."""
    c = np.asarray(cells).reshape(-1, grid.ndim)
    w = grid.world(c)
    if grid.ndim == 2:  # one level: no flight height to show, the paths lie on the tiles
        w = np.column_stack([w, np.zeros(len(w))])
    w[:, 2] += lift
    return w.astype(np.float32)


def path_segments(grid: Grid, path: NDArray[np.integer], z: float) -> NDArray[np.float32]:
    """``(n - 1, 2, 3) float32`` line segments joining the centres of a cell path (:func:`cell_points`, raised by ``z``)."""
    pts = cell_points(grid, path, z)
    return np.ascontiguousarray(np.stack([pts[:-1], pts[1:]], axis=1))


def dashed(segments: NDArray[np.float32], pieces: int = 3) -> NDArray[np.float32]:
    """Cut every segment into ``2 * pieces`` parts and keep every other one: a dashed line."""
    if len(segments) == 0:
        return segments
    t = np.linspace(0.0, 1.0, 2 * pieces + 1, dtype=np.float32)
    a, b = segments[:, 0][:, None], segments[:, 1][:, None]
    pts = a + (b - a) * t[None, :, None]
    out = np.stack([pts[:, 0:-1:2], pts[:, 1::2]], axis=2)
    return np.ascontiguousarray(out.reshape(-1, 2, 3))


def polyline_segments(xy: NDArray[np.floating], z: float) -> NDArray[np.float32]:
    """``(n - 1, 2, 3) float32`` segments of a polyline of ``(n, 2)`` world points at height ``z``
    (of ``(n, 3)`` points: at their own heights, raised by ``z``)."""
    a = np.asarray(xy, dtype=np.float32)
    if a.ndim == 2 and a.shape[1] == 3:
        pts3 = a + np.array([0.0, 0.0, z], dtype=np.float32)
        return np.ascontiguousarray(np.stack([pts3[:-1], pts3[1:]], axis=1))
    p = a.reshape(-1, 2)
    pts = np.concatenate([p, np.full((len(p), 1), z, dtype=np.float32)], axis=1)
    return np.ascontiguousarray(np.stack([pts[:-1], pts[1:]], axis=1))


def column_heights(grid: Grid) -> NDArray[np.int64]:
    """``(rows, cols) int64``: each column's height clipped to ``levels`` (``levels``: a full column)."""
    return np.minimum(grid.heights, grid.levels)


def column_tops(grid: Grid) -> NDArray[np.float64]:
    """``(rows * cols,) float64``: the world z of the top of each column's drawn box (the boxes stand on z = 0)."""
    r = grid.cell_size
    h = column_heights(grid).ravel()
    # A one-level map's full columns are its obstacles, drawn as blocks a little under a cell high.
    full = OBSTACLE_HEIGHT * r if grid.levels == 1 else grid.levels * grid.level_height
    return np.where(h >= grid.levels, full, np.where(h > 0, h * grid.level_height, TILE_HEIGHT * r))


def column_top(grid: Grid, cell: tuple[int, ...]) -> float:
    """World z of the top of a column's drawn box (what a click on it meets first from above)."""
    return float(column_tops(grid)[int(cell[0]) * grid.cols + int(cell[1])])


def base_colors(grid: Grid) -> NDArray[np.uint8]:
    """``(rows * cols, 3) uint8`` column colours without a run: free tiles light, buildings by height (lighter low,
    darker high), full columns rose (no-fly zones) or, on a one-level map, dark grey (its obstacles)."""
    h = column_heights(grid).ravel()
    t = (h / max(grid.levels - 1, 1))[:, None]
    ramp = np.round(LOW_RGB + (HIGH_RGB - LOW_RGB) * np.clip(t, 0.0, 1.0)).astype(np.uint8)
    out = np.where((h == 0)[:, None], FREE_RGB, ramp)
    full = NOFLY_RGB if grid.levels > 1 else OBSTACLE_RGB  # a no-fly zone differs from a building only beside buildings
    return np.where((h >= grid.levels)[:, None], full, out).astype(np.uint8)


def heat_values(
    grid: Grid, pheromone: NDArray[np.floating], level: int | None = None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The ``(rows, cols)`` values a heat image shows and the mask of those that count.

    Args:
        pheromone: ``grid.shape`` (or flat ``(n_cells,)``) values.
        level: None for each column's maximum over its free cells; else that level's values.
    """
    shape = (grid.rows, grid.cols, grid.levels)
    tau = np.asarray(pheromone, dtype=np.float64).reshape(shape)
    free = ~grid.occupancy.reshape(shape)
    if level is None:
        values = np.max(tau, axis=2, where=free, initial=-np.inf)
        counts: NDArray[np.bool_] = np.any(free, axis=2)
        return values, counts
    lev = min(max(int(level), 0), grid.levels - 1)
    return tau[:, :, lev], free[:, :, lev]


def heat_colors(
    grid: Grid, pheromone: NDArray[np.floating], scale: Scale, level: int | None = None
) -> NDArray[np.uint8]:
    """``(rows, cols, 3) uint8``: viridis of :func:`heat_values`, normalized over the cells that count."""
    values, mask = heat_values(grid, pheromone, level)
    colours = viridis(normalize(values, mask, scale))
    return np.where(mask[..., None], colours, OBSTACLE_RGB).astype(np.uint8)


def frontier_colors(grid: Grid, frontier: NDArray[np.integer], total: int) -> NDArray[np.uint8]:
    """``(rows, cols, 3) uint8``: each column by the order in which A* first closed one of its cells
    (viridis over the whole search)."""
    out = base_colors(grid)
    idx = np.asarray(frontier, dtype=np.int64)
    if len(idx):
        columns, first = np.unique(idx // grid.levels, return_index=True)
        out[columns] = viridis((first + 1) / max(total, 1))
    return out.reshape(grid.rows, grid.cols, 3)


def heat_z(grid: Grid, level: int | None) -> float:
    """Height of the heat image: just above the tiles, or on the floor of the level shown."""
    lev = 0 if level is None else min(max(int(level), 0), grid.levels - 1)
    return lev * grid.level_height + HEAT_Z * grid.cell_size


def marker_z(grid: Grid, cell: tuple[int, ...]) -> float:
    """Where the S or E marker stands: on the floor of its cell's level, as high over it as a tile is over the ground."""
    return level_of(cell) * grid.level_height + TILE_HEIGHT * grid.cell_size


def instance_transforms(grid: Grid) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """``(rows * cols, 3)`` positions and per-axis scales of the column boxes (they stand on z = 0)."""
    r = grid.cell_size
    n = grid.rows * grid.cols
    rc = np.stack(np.divmod(np.arange(n), grid.cols), axis=1)
    xy = grid.world(np.column_stack([rc, np.zeros((n, grid.ndim - 2), dtype=np.int64)]))[:, :2]
    positions = np.concatenate([xy, np.zeros((n, 1))], axis=1).astype(np.float32)
    scales = np.stack([np.full(n, TILE_FILL * r), np.full(n, TILE_FILL * r), column_tops(grid)], axis=1)
    return positions, scales.astype(np.float32)


def _expanded_count(snap: Snapshot) -> int:
    """How many cells A* closed (0 for the other planners)."""
    expanded = snap.expanded
    return 0 if expanded is None else len(np.asarray(expanded))


def set_png_image(handle: viser.ImageHandle, image: NDArray[np.uint8]) -> None:
    """Show ``image`` on an image node, encoded by :func:`app.web.colormap.encode_png` instead of viser's encoder.

    viser 1.1 keeps an image node's encoded bytes in its ``_data`` and ``_format``
    props (``ImageHandle.image``'s setter); ``tests/app/web/test_scene.py`` checks
    that this still holds. Should it not, viser's own encoder is used.
    """
    if not (hasattr(handle, "_data") and hasattr(handle, "_format")):
        handle.image = image
        return
    data = encode_png(image)
    handle._image = image  # noqa: SLF001 - see the docstring
    handle._format = "png"  # noqa: SLF001
    handle._data = data  # noqa: SLF001


def marker_scale(grid: Grid) -> float:
    """How many cells across the S and E markers and the UAV are: 1 up to 24 cells a side, then growing
    with the map, so that they stay readable on a projector on a 128x128 map (where they are 5 cells across)."""
    return max(1.0, max(grid.rows, grid.cols) / 24.0)


def ray_pick(grid: Grid, origin: NDArray[np.floating], direction: NDArray[np.floating]) -> tuple[int, int] | None:
    """The cell whose box a click ray hits first (box tops and sides, obstacle boxes or flat tiles), or None.

    Every cell is the axis-aligned box of its drawn tile or obstacle; the ray's
    first entry into any box (the slab method, vectorised over all cells) wins.
    """
    o = np.asarray(origin, dtype=np.float64).reshape(3)
    d = np.asarray(direction, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or not np.any(d):
        return None
    positions, scales = instance_transforms(grid)
    half = scales[:, :2].astype(np.float64) / 2
    lo = np.column_stack([positions[:, :2] - half, np.zeros(len(positions))])
    hi = np.column_stack([positions[:, :2] + half, scales[:, 2].astype(np.float64)])
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (lo - o) * inv, (hi - o) * inv
    t1 = np.where(np.isnan(t1), -np.inf, t1)
    t2 = np.where(np.isnan(t2), np.inf, t2)
    near = np.minimum(t1, t2).max(axis=1)
    far = np.maximum(t1, t2).min(axis=1)
    hit = (near <= far) & (far >= 0)
    if not hit.any():
        return None
    entry = np.where(hit, np.maximum(near, 0.0), np.inf)
    k = int(np.argmin(entry))
    return (k // grid.cols, k % grid.cols)


def world_to_cell(grid: Grid, x: float, y: float) -> tuple[int, int] | None:
    """The ``(row, col)`` under world point ``(x, y)``, or None off the map.

    The inverse of the cell centres of :mod:`planner.maps.grid` (eq. (1) as corrected there).
    """
    col = int(math.floor(x / grid.cell_size))
    row = int(math.floor(grid.rows - y / grid.cell_size))
    return (row, col) if grid.in_bounds((row, col)) else None


def camera_pose(
    grid: Grid, width: float = DEFAULT_VIEW[0], height: float = DEFAULT_VIEW[1], fov: float = DEFAULT_VIEW[2]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A camera position and look-at point that show the whole map, from the south 55 degrees up, left of the
    control panel on a ``width`` x ``height`` canvas (:mod:`app.web.framing`)."""
    r = grid.cell_size
    top = max(float(column_tops(grid).max()), 2.0 * r * marker_scale(grid))  # the buildings, the S and E markers
    return frame_pose(np.zeros(3), np.array([grid.cols * r, grid.rows * r, top]), width, height, fov)


class MapScene:
    """The scene nodes of the app and the last map they show.

    Args:
        scene: one browser's ``client.scene``.
        on_cell_click: called with ``(client, (row, col))`` when a tile is clicked.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        on_cell_click: Callable[[viser.ClientHandle | None, tuple[int, int]], None],
        label_scale: float = 1.6,
    ) -> None:
        self.scene = scene
        self._on_cell_click = on_cell_click
        self._box = unit_box()
        self._cells: viser.BatchedMeshHandle | None = None
        self._shape: tuple[int, int] | None = None
        self.grid: Grid | None = None
        self._map_version = 0
        self.heat_level: int | None = None
        """The level whose pheromone the heat image shows (None: each column's maximum; a one-level map has one)."""
        self.start = scene.add_mesh_trimesh("/map/start", start_marker_mesh())
        self.goal = scene.add_mesh_trimesh("/map/goal", goal_marker_mesh())
        for name, text in (("/map/start/label", "S"), ("/map/goal/label", "E")):
            scene.add_label(name, text, position=(0.0, 0.0, 1.5), anchor="bottom-center", font_screen_scale=label_scale)
        self.uav = scene.add_mesh_trimesh("/uav", quadrotor_mesh(span=1.0))
        self.heat = scene.add_image(
            "/plan/heat",
            np.zeros((1, 1, 3), np.uint8),
            1.0,
            1.0,
            format="png",
            wxyz=(0.0, 1.0, 0.0, 0.0),
            cast_shadow=False,
            receive_shadow=False,
            visible=False,
        )
        self._heat_key: object = None
        # A dark casing under the path lines (as maps draw roads), so they stand out on the brightest
        # heat colours too; the casing is a little wider and a little lower than its line, and added
        # first, so the renderer draws it first.
        self.casings = {
            name: self._line(f"/plan/{name}_casing", CASING_RGB, LINE_WIDTH[name] + CASING_EXTRA)
            for name in ("iteration", "best", "smoothed")
        }
        self.lines = {
            "iteration": self._line("/plan/iteration", ITERATION_RGB, LINE_WIDTH["iteration"]),
            "optimal": self._line("/plan/optimal", OPTIMAL_RGB, LINE_WIDTH["optimal"]),
            "best": self._line("/plan/best", BEST_RGB, LINE_WIDTH["best"]),
            "smoothed": self._line("/plan/smoothed", SMOOTHED_RGB, LINE_WIDTH["smoothed"]),
            "flight": self._line("/plan/flight", FLIGHT_RGB, LINE_WIDTH["flight"]),
        }
        self._iteration_on_heat = True
        self.compare_lines = {
            name: self._line(f"/compare/{name}", rgb, LINE_WIDTH["compare"]) for name, rgb in COMPARE_RGB.items()
        }
        scene.on_click()(self._click)

    def _click(self, event: Any) -> None:
        """A click anywhere in the scene: the cell whose box the ray meets first (markers and the UAV
        stand on their cell, so a click on them is a click on it)."""
        grid = self.grid
        if grid is None or event.ray_origin is None or event.ray_direction is None:
            return
        cell = ray_pick(grid, np.asarray(event.ray_origin), np.asarray(event.ray_direction))
        if cell is not None:
            self._on_cell_click(event.client, cell)

    def _line(self, name: str, rgb: tuple[int, int, int], width: float) -> viser.LineSegmentsHandle:
        dummy = np.zeros((1, 2, 3), dtype=np.float32)
        return self.scene.add_line_segments(
            name, dummy, colors=np.array(rgb, dtype=np.uint8), thickness=width, thickness_units="screen", visible=False
        )

    # ------------------------------------------------------------------ map
    def set_map(self, state: MapState) -> None:
        """Send the cell mesh (positions, scales, colours), markers and the resting UAV for a new map."""
        grid = state.grid
        positions, scales = instance_transforms(grid)
        colours = base_colors(grid)
        if self._cells is None or self._shape != (grid.rows, grid.cols):
            if self._cells is not None:
                self._cells.remove()
            self._cells = self._add_cells(grid, positions, scales, colours)
            self._shape = (grid.rows, grid.cols)
        else:
            self._cells.batched_positions = positions
            self._cells.batched_scales = scales
            self._cells.batched_colors = colours
        self.grid = grid
        self._map_version = state.version
        self.heat.render_width, self.heat.render_height = grid.cols * grid.cell_size, grid.rows * grid.cell_size
        self.heat.position = np.array(
            [grid.cols * grid.cell_size / 2, grid.rows * grid.cell_size / 2, heat_z(grid, None)]
        )
        r = grid.cell_size
        k = marker_scale(grid)
        for handle, cell in ((self.start, grid.start), (self.goal, grid.goal)):
            xy = grid.world(np.array([cell]))[0]
            handle.position = np.array([xy[0], xy[1], marker_z(grid, cell)])
            handle.scale = r * k
        self.uav.scale = r * k
        self.rest_uav()
        self.clear_run()

    def _add_cells(
        self, grid: Grid, positions: NDArray[np.float32], scales: NDArray[np.float32], colours: NDArray[np.uint8]
    ) -> viser.BatchedMeshHandle:
        vertices, faces = self._box
        wxyzs = np.tile(np.array([1.0, 0.0, 0.0, 0.0], dtype=np.float32), (len(positions), 1))
        handle = self.scene.add_batched_meshes_simple(
            "/map/cells",
            vertices,
            faces,
            batched_wxyzs=wxyzs,
            batched_positions=positions,
            batched_scales=scales,
            batched_colors=colours,
            lod="off",
            cast_shadow=False,
            receive_shadow=False,
        )
        return handle

    def rest_uav(self) -> None:
        """Put the UAV back on the start pad, facing +x."""
        if self.grid is None:
            return
        grid = self.grid
        xy = grid.world(np.array([grid.start]))[0]
        floor = level_of(grid.start) * grid.level_height
        self.uav.position = np.array([xy[0], xy[1], floor + UAV_REST_Z * grid.cell_size])
        self.uav.wxyz = np.array([1.0, 0.0, 0.0, 0.0])

    # ------------------------------------------------------------------ run
    def clear_run(self) -> None:
        """Hide every run overlay and show the plain tiles."""
        for handle in (*self.lines.values(), *self.compare_lines.values(), *self.casings.values()):
            handle.visible = False
        self._set_heat(None, lambda g: base_colors(g))

    def _set_heat(self, key: object, make: Callable[[Grid], NDArray[np.uint8]]) -> None:
        """Show the heat image made by ``make`` (None: hide it); re-encoded only when ``key`` changes."""
        if key is None or self.grid is None:
            self.heat.visible = False
            self._heat_key = None
            return
        if key != self._heat_key:
            grid = self.grid
            set_png_image(self.heat, cell_image(make(grid), pixels_per_cell(grid.rows, grid.cols)))
            self._heat_key = key
        self.heat.visible = True

    def _show_line(
        self, name: str, segments: NDArray[np.float32] | None, handle: viser.LineSegmentsHandle | None = None
    ) -> None:
        casing = self.casings.get(name) if handle is None else None
        handle = handle or self.lines[name]
        if casing is not None:
            if segments is None or len(segments) == 0:
                casing.visible = False
            else:
                depth = CASING_DROP_BY.get(name, CASING_DROP) * (self.grid.cell_size if self.grid is not None else 1.0)
                drop = np.array([0.0, 0.0, depth], np.float32)
                casing.points = segments - drop
                casing.visible = True
        if segments is None or len(segments) == 0:
            handle.visible = False
            return
        handle.points = segments
        handle.visible = True

    def draw_run(self, run: RunView, options: DrawOptions) -> None:
        """Draw one frame of the run: tile colours and lines (nothing else is sent)."""
        grid = self.grid
        if grid is None:
            return
        if run.mode is None:
            self.clear_run()
            return
        r = grid.cell_size
        self._draw_tiles(run, options)
        self._draw_optimal(run, options)
        on_heat = bool(self.heat.visible)
        if on_heat != self._iteration_on_heat:
            self.lines["iteration"].colors = np.array(ITERATION_RGB if on_heat else ITERATION_PLAIN_RGB, dtype=np.uint8)
            self._iteration_on_heat = on_heat
        self._draw_single(run, r) if run.mode == "single" else self._draw_compare(run, r)
        show_smooth = run.mode == "single" and len(run.smoothed) >= 2
        self._show_line("smoothed", polyline_segments(run.smoothed, LINE_Z["smoothed"] * r) if show_smooth else None)

    def _draw_tiles(self, run: RunView, options: DrawOptions) -> None:
        grid = self.grid
        assert grid is not None
        if run.frontier is not None:
            total = 0 if run.snapshot is None else _expanded_count(run.snapshot)
            total = max(total, len(run.frontier))
            frontier = run.frontier
            self._heat_at(heat_z(grid, None))
            self._set_heat(
                ("frontier", self._map_version, len(frontier)), lambda g: frontier_colors(g, frontier, total)
            )
        elif run.mode == "single" and run.snapshot is not None and options.show_heat:
            snap, scale, level = run.snapshot, options.heat_scale, self.heat_level
            self._heat_at(heat_z(grid, level))
            self._set_heat(
                ("heat", self._map_version, snap, scale, level), lambda g: heat_colors(g, snap.pheromone, scale, level)
            )
        else:
            self._set_heat(None, base_colors)

    def _heat_at(self, z: float) -> None:
        """Move the heat image to height ``z`` (sent only when it changes)."""
        grid = self.grid
        if grid is not None and not np.isclose(float(self.heat.position[2]), z):
            self.heat.position = np.array([grid.cols * grid.cell_size / 2, grid.rows * grid.cell_size / 2, z])

    def _draw_optimal(self, run: RunView, options: DrawOptions) -> None:
        assert self.grid is not None
        show = options.show_optimal and len(run.optimal_path) >= 2
        z = LINE_Z["optimal"] * self.grid.cell_size
        self._show_line("optimal", dashed(path_segments(self.grid, run.optimal_path, z)) if show else None)

    def _draw_single(self, run: RunView, r: float) -> None:
        assert self.grid is not None
        for handle in self.compare_lines.values():
            handle.visible = False
        snap = run.snapshot
        searching = run.frontier is not None and snap is not None and len(run.frontier) < _expanded_count(snap)
        if snap is None or searching:
            self._show_line("iteration", None)
            self._show_line("best", None)
            return
        it_path = snap.iteration_best_path if run.active and run.algorithm != "optimal" else None
        self._show_line(
            "iteration", None if it_path is None else path_segments(self.grid, it_path, LINE_Z["iteration"] * r)
        )
        self._show_line("best", path_segments(self.grid, snap.best_path, LINE_Z["best"] * r))

    def _draw_compare(self, run: RunView, r: float) -> None:
        assert self.grid is not None
        self._show_line("iteration", None)
        self._show_line("best", None)
        for k, entry in enumerate(run.compare):
            handle = self.compare_lines.get(entry.algorithm)
            if handle is None:
                continue
            z = (LINE_Z["compare"] + 0.03 * k) * r
            dx, dy = COMPARE_OFFSET.get(entry.algorithm, (0.0, 0.0))
            segments = path_segments(self.grid, entry.best_path, z)
            if len(segments):
                segments = segments + np.array([dx * r, dy * r, 0.0], dtype=np.float32)
            self._show_line(entry.algorithm, segments, handle)

    def show_flight_path(self, points: NDArray[np.float64] | None) -> None:
        """The 3D curve the UAV flies (``(k, 3)`` world points), or None to hide it."""
        if points is None or len(points) < 2 or self.grid is None:
            self.lines["flight"].visible = False
            return
        p = np.asarray(points, dtype=np.float32)
        self.lines["flight"].points = np.ascontiguousarray(np.stack([p[:-1], p[1:]], axis=1))
        self.lines["flight"].visible = True

    # --------------------------------------------------------------- camera
    def frame_camera(self, client: viser.ClientHandle) -> None:
        """Point ``client``'s camera at the whole map."""
        if self.grid is None:
            return
        cam = client.camera
        view = (cam.image_width, cam.image_height, cam.fov) if cam.image_width > 0 and cam.fov > 0 else DEFAULT_VIEW
        position, look_at = camera_pose(self.grid, *view)
        with client.atomic():
            client.camera.position = position
            client.camera.look_at = look_at
