"""Seeded map generators: mazes, rooms with doors, random obstacles (one level); cities and terrain (many levels).

Every generator takes a ``seed`` and draws from ``numpy.random.default_rng(seed)`` only
(``integers`` and ``random``), so the same arguments and seed give the same map on any
machine (within NumPy's stream-compatibility policy for the PCG64 generator). The 2D
generators use integer arithmetic after the draws; :func:`terrain` filters its noise in
floating point, so a different CPU could in principle round one height differently.

2D generators return a :class:`planner.maps.mapfile.MapFile` (version 1) whose start and goal
are the first free cells from the top-left and the bottom-right (unless given), whose name
and description name the generator, size and seed, and whose ``source`` is the
``uav-aco generate`` command that makes it again. E is always reachable from S under the
map's rule, or a ``ValueError`` says why not.

* :func:`maze`: the classic cell maze. Maze cells sit at even (row, col), walls and
  passages at the odd positions between them, and the map edge is the outer wall, so an
  odd side of ``2k + 1`` holds ``k + 1`` maze cells; on an even side the last row (or
  column) has no cells of its own and is all wall. Both methods, randomised depth-first
  search (``dfs``) and recursive division (``division``), make a perfect maze: its free
  cells form a tree under 4-moves. A diagonal move between two free cells of such a maze
  always goes around one maze cell that both touch, so no movement rule opens a shortcut
  through a wall.
* :func:`rooms`: recursive division that stops at rooms of ``min_room`` cells a side; walls
  are on odd rows and columns and each wall has one door, ``door`` cells wide, starting at
  an even position, where no later wall can ever block it: the rooms form a tree and every
  free cell is reachable.
* :func:`random_obstacles`: each cell is an obstacle with probability ``density``; if that
  cuts E off from S, the fewest obstacles that reopen a 4-connected corridor are cleared
  (a 0-1 breadth-first search, cost 1 per obstacle cell entered). A 4-move is legal under
  every rule, so this always terminates with E reachable, for any density in [0, 1].

:func:`city` and :func:`terrain` make maps of many levels (building heights, version-2 map
files): voxel ``(r, c, l)`` is blocked iff ``l < heights[r, c]``; a height of ``levels`` blocks
the whole column (a no-fly zone; generators store every such column as exactly ``levels``). S
and E are the lowest free voxels of the first free columns from the top-left and the
bottom-right, and E is reachable from S under the map's rule, or a ``ValueError`` says why not.
:func:`generate` makes any kind.
"""

from __future__ import annotations

import io
import numbers
import struct
from collections import deque
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.maps.grid import MAX_LEVELS, MAX_VOXELS, Grid, Rule
from planner.maps.mapfile import MAX_FILE_BYTES, MapError, MapFile, first_free_corners

GENERATORS_2D: tuple[str, ...] = ("maze", "rooms", "random")
"""The generator kinds that make maps of one level (the app's dropdown and ``uav-aco generate``)."""

GENERATORS_3D: tuple[str, ...] = ("city", "terrain")
"""The generator kinds that make maps of many levels (building heights)."""

GENERATORS: tuple[str, ...] = GENERATORS_2D + GENERATORS_3D
"""Every kind of :func:`generate`."""

MAZE_METHODS: tuple[str, ...] = ("dfs", "division")
"""``dfs``: randomised depth-first search; ``division``: recursive division."""

MIN_SIDE = 2
MAX_SIDE = 256
"""Rows and columns a generated map may have (the app's ``APP_MAX_SIDE``)."""

MAX_SEED = 2**53 - 1
"""Largest seed (what a browser holds exactly)."""

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# ------------------------------------------------------------- validation
def _int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer from {lo} to {hi}, got {value!r:.40}")
    if not lo <= int(value) <= hi:
        raise ValueError(f"{name} must be from {lo} to {hi}, got {int(value)}")
    return int(value)


def _size(rows: Any, cols: Any) -> tuple[int, int]:
    return _int("rows", rows, MIN_SIDE, MAX_SIDE), _int("cols", cols, MIN_SIDE, MAX_SIDE)


def _seed(seed: Any) -> int:
    return _int("seed", seed, 0, MAX_SEED)


def _cell(name: str, value: Any, rows: int, cols: int) -> tuple[int, int]:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"{name} must be a (row, col) pair, got {value!r:.40}")
    return _int(f"{name} row", value[0], 0, rows - 1), _int(f"{name} col", value[1], 0, cols - 1)


def _rule(rule: Any) -> Rule:
    return Rule.parse(rule)


def _finalise(
    occ: NDArray[np.bool_],
    rule: Rule,
    name: str,
    description: str,
    source: str,
    start: tuple[int, int] | None = None,
    goal: tuple[int, int] | None = None,
) -> MapFile:
    """The map file of ``occ``: default start/goal at free corners, E reachable from S, or ValueError."""
    if start is None or goal is None:
        try:
            corners = first_free_corners(occ)
        except MapError as exc:
            raise ValueError(f"{name}: {exc}") from None
        start, goal = start or corners[0], goal or corners[1]
    grid = Grid(occ, start, goal, rule)
    if not grid.reachable():
        raise ValueError(
            f"{name}: the goal {list(goal)} cannot be reached from the start {list(start)} "
            f"under movement rule {rule.value!r}"
        )
    return MapFile.from_grid(grid, name, description=description, source=source)


# ------------------------------------------------------------------- mazes
def _maze_dfs(nr: int, nc: int, rng: np.random.Generator, occ: NDArray[np.bool_]) -> None:
    """Carve a randomised depth-first spanning tree of the ``nr x nc`` maze cells into ``occ``."""
    visited = np.zeros((nr, nc), dtype=bool)
    i, j = int(rng.integers(nr)), int(rng.integers(nc))
    visited[i, j] = True
    occ[2 * i, 2 * j] = False
    stack = [(i, j)]
    while stack:
        i, j = stack[-1]
        options = [
            (i + di, j + dj)
            for di, dj in ((-1, 0), (0, -1), (0, 1), (1, 0))
            if 0 <= i + di < nr and 0 <= j + dj < nc and not visited[i + di, j + dj]
        ]
        if not options:
            stack.pop()
            continue
        a, b = options[int(rng.integers(len(options)))]
        visited[a, b] = True
        occ[2 * a, 2 * b] = False
        occ[i + a, j + b] = False  # the passage between (2i, 2j) and (2a, 2b)
        stack.append((a, b))


def _maze_division(nr: int, nc: int, rng: np.random.Generator, occ: NDArray[np.bool_]) -> None:
    """Recursive division of the ``nr x nc`` maze cells: each wall gets one gap, so the result is a tree."""
    occ[: 2 * nr - 1, : 2 * nc - 1] = False
    occ[1 : 2 * nr - 1 : 2, 1 : 2 * nc - 1 : 2] = True  # the pillars: every division line passes through them
    regions = [(0, 0, nr - 1, nc - 1)]  # maze-cell bounds, inclusive
    while regions:
        i0, j0, i1, j1 = regions.pop()
        h, w = i1 - i0 + 1, j1 - j0 + 1
        if h < 2 and w < 2:
            continue
        horizontal = w < 2 or (h >= 2 and (h > w or (h == w and rng.integers(2) == 0)))
        if horizontal:
            k = i0 + int(rng.integers(h - 1))  # the wall lies between cell rows k and k + 1
            gap = j0 + int(rng.integers(w))
            occ[2 * k + 1, 2 * j0 : 2 * j1 + 1] = True
            occ[2 * k + 1, 2 * gap] = False
            regions += [(i0, j0, k, j1), (k + 1, j0, i1, j1)]
        else:
            k = j0 + int(rng.integers(w - 1))
            gap = i0 + int(rng.integers(h))
            occ[2 * i0 : 2 * i1 + 1, 2 * k + 1] = True
            occ[2 * gap, 2 * k + 1] = False
            regions += [(i0, j0, i1, k), (i0, k + 1, i1, j1)]


def maze(rows: int, cols: int, seed: int, method: str = "dfs", rule: Rule | str = Rule.CORNER) -> MapFile:
    """A perfect maze of obstacle walls (see the module docstring for the layout and even sizes).

    Args:
        rows, cols: map size, 2..256; at least one side must be 3 or more (two maze cells).
        seed: non-negative integer.
        method: ``dfs`` (randomised depth-first search: long winding corridors) or ``division``
            (recursive division: long straight walls).
        rule: the map's movement rule.

    Returns:
        The map, start at (0, 0) and goal at the last maze cell.

    Raises:
        ValueError: on a bad argument.
    """
    rows, cols = _size(rows, cols)
    seed, rule = _seed(seed), _rule(rule)
    if method not in MAZE_METHODS:
        raise ValueError(f"unknown maze method {method!r:.40}; choose one of: {', '.join(MAZE_METHODS)}")
    nr, nc = (rows + 1) // 2, (cols + 1) // 2
    if nr * nc < 2:
        raise ValueError(f"a maze needs rows or cols of at least 3 (two maze cells), got {rows}x{cols}")
    occ = np.ones((rows, cols), dtype=bool)
    rng = np.random.default_rng(seed)
    (_maze_dfs if method == "dfs" else _maze_division)(nr, nc, rng, occ)
    label = "randomised depth-first" if method == "dfs" else "recursive-division"
    return _finalise(
        occ,
        rule,
        f"maze_{method}_{rows}x{cols}_seed{seed}",
        f"{label} maze, {rows}x{cols}, seed {seed} (uav-aco generate)",
        f"uav-aco generate maze --rows {rows} --cols {cols} --seed {seed} --method {method} --rule {rule.value}",
    )


# ------------------------------------------------------------------- rooms
def _odd_between(lo: int, hi: int) -> range:
    """The odd integers in [lo, hi]."""
    return range(lo + 1 - lo % 2, hi + 1, 2)


def rooms(rows: int, cols: int, seed: int, min_room: int = 4, door: int = 2, rule: Rule | str = Rule.CORNER) -> MapFile:
    """Rooms separated by one-cell walls, each wall with one door.

    Walls lie on odd rows and columns, at least ``min_room`` cells from the walls around
    them; a door is ``door`` cells wide (cut short at a room's edge) from an even position,
    and the cells on both sides of that first door cell are never walls.

    Args:
        rows, cols: map size, 2..256 (a map too small to split is one empty room).
        seed: non-negative integer.
        min_room: smallest room side, 1..256 cells.
        door: door width, 1..256 cells.
        rule: the map's movement rule.

    Raises:
        ValueError: on a bad argument.
    """
    rows, cols = _size(rows, cols)
    seed, rule = _seed(seed), _rule(rule)
    min_room, door = _int("min_room", min_room, 1, MAX_SIDE), _int("door", door, 1, MAX_SIDE)
    rng = np.random.default_rng(seed)
    occ = np.zeros((rows, cols), dtype=bool)
    regions = [(0, 0, rows - 1, cols - 1)]  # grid-cell bounds, inclusive; every r0, c0 is even
    while regions:
        r0, c0, r1, c1 = regions.pop()
        across = _odd_between(r0 + min_room, r1 - min_room)  # rows a horizontal wall may take
        down = _odd_between(c0 + min_room, c1 - min_room)
        if not across and not down:
            continue
        horizontal = not down or (bool(across) and (r1 - r0 > c1 - c0 or (r1 - r0 == c1 - c0 and rng.integers(2) == 0)))
        if horizontal:
            w = across[int(rng.integers(len(across)))]
            d = c0 + 2 * int(rng.integers((c1 - c0) // 2 + 1))
            occ[w, c0 : c1 + 1] = True
            occ[w, d : min(d + door, c1 + 1)] = False
            regions += [(r0, c0, w - 1, c1), (w + 1, c0, r1, c1)]
        else:
            w = down[int(rng.integers(len(down)))]
            d = r0 + 2 * int(rng.integers((r1 - r0) // 2 + 1))
            occ[r0 : r1 + 1, w] = True
            occ[d : min(d + door, r1 + 1), w] = False
            regions += [(r0, c0, r1, w - 1), (r0, w + 1, r1, c1)]
    return _finalise(
        occ,
        rule,
        f"rooms_{rows}x{cols}_seed{seed}",
        f"rooms with doors, {rows}x{cols}, seed {seed}, rooms of {min_room}+ cells, doors {door} wide"
        " (uav-aco generate)",
        f"uav-aco generate rooms --rows {rows} --cols {cols} --seed {seed} --min-room {min_room}"
        f" --door {door} --rule {rule.value}",
    )


# -------------------------------------------------------- random obstacles
def carve_corridor(occ: NDArray[np.bool_], start: tuple[int, int], goal: tuple[int, int]) -> int:
    """Clear the fewest obstacles that join ``start`` and ``goal`` by 4-moves, in place.

    A 0-1 breadth-first search (entering an obstacle costs 1, a free cell 0) with a fixed
    neighbour order, so the corridor is deterministic.

    Args:
        occ: ``(rows, cols) bool`` occupancy, changed in place.
        start, goal: (row, col) cells.

    Returns:
        How many obstacle cells were cleared.
    """
    rows, cols = occ.shape
    n = rows * cols
    flat = occ.ravel()
    cost = np.full(n, n + 1, dtype=np.int64)
    parent = np.full(n, -1, dtype=np.int64)
    s, g = start[0] * cols + start[1], goal[0] * cols + goal[1]
    cost[s] = 0
    queue = deque([s])
    while queue:
        a = queue.popleft()
        if a == g:
            break
        r, c = divmod(a, cols)
        for b, ok in ((a - cols, r > 0), (a - 1, c > 0), (a + 1, c < cols - 1), (a + cols, r < rows - 1)):
            if not ok:
                continue
            nb = cost[a] + int(flat[b])
            if nb < cost[b]:
                cost[b], parent[b] = nb, a
                if flat[b]:
                    queue.append(b)
                else:
                    queue.appendleft(b)
    cleared = 0
    b = g
    while b != -1:
        if flat[b]:
            flat[b] = False
            cleared += 1
        b = int(parent[b])
    return cleared


def random_obstacles(
    rows: int,
    cols: int,
    density: float,
    seed: int,
    start: tuple[int, int] | None = None,
    goal: tuple[int, int] | None = None,
    rule: Rule | str = Rule.CORNER,
) -> MapFile:
    """Random obstacles covering about ``density`` of the cells, always with a path from S to E.

    Each cell is an obstacle iff its ``rng.random()`` draw (row-major) is below ``density``;
    S and E are then freed and, if E is cut off under ``rule``, :func:`carve_corridor`
    clears the fewest obstacles that reopen a 4-connected corridor (the description says how
    many).

    Args:
        rows, cols: map size, 2..256.
        density: obstacle probability, a finite number in [0, 1].
        seed: non-negative integer.
        start, goal: (row, col) cells kept free (default: the top-left and bottom-right corners).
        rule: the map's movement rule.

    Raises:
        ValueError: on a bad argument (start equal to goal, a cell outside the map, ...).
    """
    rows, cols = _size(rows, cols)
    seed, rule = _seed(seed), _rule(rule)
    if isinstance(density, bool) or not isinstance(density, numbers.Real) or not (0.0 <= float(density) <= 1.0):
        raise ValueError(f"density must be a number from 0 to 1, got {density!r:.40}")
    density = float(density)
    s = _cell("start", start, rows, cols) if start is not None else (0, 0)
    g = _cell("goal", goal, rows, cols) if goal is not None else (rows - 1, cols - 1)
    if s == g:
        raise ValueError(f"start and goal are the same cell {list(s)}")
    occ = np.random.default_rng(seed).random((rows, cols)) < density
    occ[s] = occ[g] = False
    cleared = 0
    if not Grid(occ, s, g, rule).reachable():
        cleared = carve_corridor(occ, s, g)
    command = (
        f"uav-aco generate random --rows {rows} --cols {cols} --seed {seed} --density {density!r} --rule {rule.value}"
    )
    if start is not None or goal is not None:
        command += f" --start {s[0]},{s[1]} --goal {g[0]},{g[1]}"
    return _finalise(
        occ,
        rule,
        f"random_{density:.2f}_{rows}x{cols}_seed{seed}",
        f"random obstacles, density {density:g}, {rows}x{cols}, seed {seed}, "
        f"{cleared} cells cleared to keep a path from S to E (uav-aco generate)",
        command,
        s,
        g,
    )


def generate(
    kind: str, *, rows: int, cols: int, seed: int, method: str | None = None, levels: int | None = None, **options: Any
) -> MapFile:
    """One map from the generator ``kind`` of :data:`GENERATORS` (the same file ``uav-aco generate KIND`` writes).

    Args:
        kind: ``maze``, ``rooms`` or ``random`` (one level), ``city`` or ``terrain`` (``levels`` levels).
        rows, cols, seed: as for each generator.
        method: the maze's method (``dfs`` by default); None for the other kinds.
        levels: the flight levels of a city or terrain; None for the one-level kinds.
        **options: the generator's other keyword arguments (``rule``; ``density``, ``start``, ``goal`` for
            ``random``; ``min_room``, ``door`` for ``rooms``; ``block``, ``street``, ``density``,
            ``min_height``, ``max_height``, ``source`` for ``city``; ``smoothness``, ``max_height``, ``source``
            for ``terrain``).

    Raises:
        ValueError: on an unknown kind, an option for another kind, or a bad argument.
    """
    if kind not in GENERATORS:
        raise ValueError(f"unknown map generator {kind!r:.40}; choose one of: {', '.join(GENERATORS)}")
    if method is not None and kind != "maze":
        raise ValueError(f"method applies only to maze, not to {kind}")
    if (levels is None) != (kind in GENERATORS_2D):
        raise ValueError(
            f"levels applies to {' and '.join(GENERATORS_3D)} only" if levels is not None else f"{kind} needs levels"
        )
    if kind == "maze":
        return maze(rows, cols, seed, method or "dfs", **options)
    if kind == "rooms":
        return rooms(rows, cols, seed, **options)
    if kind == "random":
        return random_obstacles(rows, cols, options.pop("density", 0.25), seed, **options)
    assert levels is not None
    maker = city if kind == "city" else terrain
    return maker(rows, cols, levels, seed, **options)


# ------------------------------------------------------------- 3D heights
def _size_3d(rows: Any, cols: Any, levels: Any, seed: Any) -> tuple[int, int, int, int]:
    rows, cols = _size(rows, cols)
    levels = _int("levels", levels, 1, MAX_LEVELS)
    if rows * cols * levels > MAX_VOXELS:
        raise ValueError(f"{rows}x{cols}x{levels} is {rows * cols * levels} voxels, over the {MAX_VOXELS} limit")
    return rows, cols, levels, _seed(seed)


def _max_height(max_height: int | None, levels: int) -> int:
    """Tallest building: ``levels - 1`` by default, so the top level stays open; ``levels`` allows no-fly columns."""
    return levels - 1 if max_height is None else _int("max_height", max_height, 0, levels)


def height_map(
    heights: NDArray[np.integer],
    levels: int,
    name: str,
    description: str,
    rule: Rule | str = Rule.CORNER,
    source: str | None = None,
) -> MapFile:
    """The map file of a height field: S and E on the lowest free voxel of the first free columns from the
    top-left and the bottom-right, E reachable from S under ``rule``, or ValueError (one line, named)."""
    h = np.minimum(heights, levels).astype(np.int64)
    try:
        (sr, sc), (gr, gc) = first_free_corners(h >= levels)
        grid = Grid(h, (sr, sc, int(h[sr, sc])), (gr, gc, int(h[gr, gc])), _rule(rule), levels=levels)
        grid.require_reachable()
    except (MapError, ValueError) as exc:
        raise ValueError(f"{name}: {exc}") from None
    return MapFile.from_grid(grid, name, description=description, source=source)


def city(
    rows: int,
    cols: int,
    levels: int,
    seed: int,
    block: int = 6,
    street: int = 2,
    density: float = 0.85,
    min_height: int | None = None,
    max_height: int | None = None,
    rule: Rule | str = Rule.CORNER,
    source: str | None = None,
) -> MapFile:
    """Blocks of buildings with random heights, separated by streets (height 0).

    Streets ``street`` cells wide run along rows and columns every ``block + street`` cells
    from the top-left, and along the bottom and right edges, so the corners are streets and S
    and E are at level 0 there. Each block is split at random into one to four lots; a lot is
    a building with a height drawn from ``min_height..max_height`` with probability
    ``density``, else an open square.

    Args:
        rows, cols: 2..256; levels: 1..64, at most 2**18 voxels in all; seed: non-negative integer.
        block: block side, 1..256 cells; street: street width, 1..256 cells.
        density: share of lots that hold a building, in [0, 1].
        min_height, max_height: building heights (default ``1..levels - 1``, so the top level
            is open and S and E are always connected; a ``max_height`` of ``levels`` makes no-fly
            columns).

    Raises:
        ValueError: on a bad argument, or if no-fly columns cut E off from S.
    """
    rows, cols, levels, seed = _size_3d(rows, cols, levels, seed)
    block, street = _int("block", block, 1, MAX_SIDE), _int("street", street, 1, MAX_SIDE)
    top = _max_height(max_height, levels)
    low = min(1, top) if min_height is None else _int("min_height", min_height, 0, top)
    if isinstance(density, bool) or not isinstance(density, numbers.Real) or not 0.0 <= float(density) <= 1.0:
        raise ValueError(f"density must be a number from 0 to 1, got {density!r:.40}")
    rng = np.random.default_rng(seed)
    heights = np.zeros((rows, cols), dtype=np.int32)
    period = block + street
    for r0 in range(street, rows - street, period):
        for c0 in range(street, cols - street, period):
            r1, c1 = min(r0 + block, rows - street), min(c0 + block, cols - street)  # exclusive
            rs = [r0, r0 + 1 + int(rng.integers(r1 - r0 - 1)), r1] if r1 - r0 > 1 and rng.random() < 0.5 else [r0, r1]
            cs = [c0, c0 + 1 + int(rng.integers(c1 - c0 - 1)), c1] if c1 - c0 > 1 and rng.random() < 0.5 else [c0, c1]
            for a, b in zip(rs[:-1], rs[1:]):
                for c, d in zip(cs[:-1], cs[1:]):
                    h = int(rng.integers(low, top + 1))
                    heights[a:b, c:d] = h if rng.random() < density else 0
    return height_map(
        heights,
        levels,
        f"city_{rows}x{cols}x{levels}_seed{seed}",
        f"city blocks of {block} with streets of {street}, buildings {low}..{top} levels high, "
        f"{rows}x{cols}x{levels}, seed {seed} (uav-aco generate)",
        rule,
        source,
    )


def terrain(
    rows: int,
    cols: int,
    levels: int,
    seed: int,
    smoothness: float | None = None,
    max_height: int | None = None,
    rule: Rule | str = Rule.CORNER,
    source: str | None = None,
) -> MapFile:
    """A smooth random height field: white noise through a Gaussian filter, scaled to ``0..max_height``.

    Args:
        rows, cols: 2..256; levels: 1..64, at most 2**18 voxels in all; seed: non-negative integer.
        smoothness: the filter's sigma in cells, in [0.5, 64] (default a tenth of the longer side,
            at least 1): larger gives broader hills.
        max_height: the highest ground (default ``levels - 1``, so the top level is open;
            ``levels`` makes the peaks no-fly columns).

    Raises:
        ValueError: on a bad argument, or if no-fly peaks cut E off from S.
    """
    from scipy import ndimage

    rows, cols, levels, seed = _size_3d(rows, cols, levels, seed)
    top = _max_height(max_height, levels)
    sigma = max(1.0, max(rows, cols) / 10) if smoothness is None else smoothness
    if isinstance(sigma, bool) or not isinstance(sigma, numbers.Real) or not 0.5 <= float(sigma) <= 64.0:
        raise ValueError(f"smoothness must be a number from 0.5 to 64, got {smoothness!r:.40}")
    noise = ndimage.gaussian_filter(np.random.default_rng(seed).random((rows, cols)), float(sigma), mode="reflect")
    lo, hi = float(noise.min()), float(noise.max())
    unit = (noise - lo) / (hi - lo) if hi > lo else np.zeros_like(noise)
    heights = np.minimum(np.floor(unit * (top + 1)), top).astype(np.int32)
    return height_map(
        heights,
        levels,
        f"terrain_{rows}x{cols}x{levels}_seed{seed}",
        f"smooth random terrain (sigma {float(sigma):g} cells), ground 0..{top} levels, "
        f"{rows}x{cols}x{levels}, seed {seed} (uav-aco generate)",
        rule,
        source,
    )


# -------------------------------------------------------------- PNG import
def _png_size(data: bytes) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, read before anything is decompressed."""
    if len(data) < 24 or data[12:16] != b"IHDR":
        raise ValueError("corrupt PNG (no IHDR header chunk)")
    width, height = struct.unpack(">II", data[16:24])
    return int(width), int(height)


def heights_from_png(data: bytes, levels: int) -> NDArray[np.int32]:
    """Building heights from a grayscale PNG height map (untrusted input).

    Black is height 0 and white is ``levels`` (a no-fly column), linearly and rounded to the
    nearest level: ``h = (v * levels + full // 2) // full`` with ``full`` 255 (8-bit) or 65535
    (16-bit). Colour images are converted to their luma and alpha is ignored. Image row 0 is
    map row 0 (the top).

    Args:
        data: the file's bytes, at most 4 MiB; at most 256 pixels a side (checked in the
            header before any pixel is decompressed, so a decompression bomb is refused unread).
        levels: 1..64.

    Returns:
        ``(height, width) int32`` heights in ``0..levels``.

    Raises:
        ValueError: with one line saying what is wrong (not a PNG, corrupt, too large, ...).
    """
    levels = _int("levels", levels, 1, MAX_LEVELS)
    if not isinstance(data, (bytes, bytearray)):
        raise ValueError(f"a PNG height map must be bytes, got {type(data).__name__}")
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"PNG is {len(data)} bytes, over the {MAX_FILE_BYTES}-byte limit")
    if not bytes(data[:8]) == PNG_SIGNATURE:
        raise ValueError("not a PNG file (no PNG signature)")
    width, height = _png_size(bytes(data))
    if not (MIN_SIDE <= width <= MAX_SIDE and MIN_SIDE <= height <= MAX_SIDE):
        raise ValueError(f"PNG is {width}x{height} pixels; a height map must be {MIN_SIDE}..{MAX_SIDE} pixels a side")
    try:
        from PIL import Image
    except ImportError:  # Pillow comes with viser; a planner-only install may lack it
        raise ValueError("reading PNG height maps needs Pillow (pip install pillow)") from None
    import zlib

    try:
        with Image.open(io.BytesIO(bytes(data)), formats=["PNG"]) as img:
            img.load()
            size, mode = img.size, img.mode
            if mode.startswith("I"):  # 16-bit grayscale ("I;16", "I;16B") or 32-bit "I"
                values, full = np.asarray(img, dtype=np.int64), 65535
            else:
                rgba = img.convert("RGBA") if mode in ("P", "PA") else img
                values, full = np.asarray(rgba.convert("L"), dtype=np.int64), 255
    except (OSError, SyntaxError, EOFError, ValueError, struct.error, zlib.error, Image.DecompressionBombError) as exc:
        detail = str(exc).splitlines()[0][:80] if str(exc) else type(exc).__name__
        raise ValueError(f"corrupt PNG ({detail})") from None
    if size != (width, height) or values.shape != (height, width):
        raise ValueError(f"corrupt PNG (header says {width}x{height}, decoded {values.shape[1::-1]})")
    if values.min() < 0 or values.max() > full:
        raise ValueError(f"PNG values must be 0..{full}, got {int(values.min())}..{int(values.max())}")
    return ((values * levels + full // 2) // full).astype(np.int32)


def heights_to_png(heights: NDArray[np.integer], levels: int) -> bytes:
    """An 8-bit grayscale PNG of ``heights`` (``0..levels``) that :func:`heights_from_png` reads back exactly."""
    levels = _int("levels", levels, 1, MAX_LEVELS)
    h = np.asarray(heights, dtype=np.int64)
    if h.ndim != 2 or h.size == 0 or h.min() < 0 or h.max() > levels:
        raise ValueError(f"heights must be a 2D array of integers from 0 to {levels}")
    from PIL import Image

    values = ((h * 255 + levels // 2) // levels).astype(np.uint8)
    out = io.BytesIO()
    Image.fromarray(values, mode="L").save(out, format="PNG")
    return out.getvalue()


__all__ = [
    "GENERATORS",
    "GENERATORS_2D",
    "GENERATORS_3D",
    "MAZE_METHODS",
    "carve_corridor",
    "city",
    "generate",
    "heights_from_png",
    "heights_to_png",
    "maze",
    "random_obstacles",
    "rooms",
    "terrain",
]
