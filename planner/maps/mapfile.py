"""Map files: the project's JSON format, Moving AI ``.map`` files, bundled maps.

The JSON format of a 2-D map (``format`` ``uav-aco-map``, ``version`` 1)::

    {"format": "uav-aco-map", "version": 1, "name": "...", "rows": R, "cols": C,
     "cell_size": 1.0, "rule": "corner", "start": [row, col], "goal": [row, col],
     "grid": ["0010...", ...], "description": "...", "source": "..."}

``start`` and ``goal`` are 0-based ``[row, col]``; ``grid`` is a list of
``rows`` strings of ``cols`` characters ``0`` (free) or ``1`` (obstacle). A list
of lists of 0/1 integers is also accepted on input. Maps are limited to
:data:`MAX_SIDE` cells a side and files to :data:`MAX_FILE_BYTES`.

A map of more than one level is ``version`` 2 (the same :class:`MapFile`; :mod:`planner.maps.grid`)::

    {"format": "uav-aco-map", "version": 2, "name": "...", "rows": R, "cols": C, "levels": L,
     "cell_size": 1.0, "level_height": 1.0, "rule": "corner", "start": [row, col, level],
     "goal": [row, col, level], "heights": [[h, ...], ...], "description": "...", "source": "..."}

``heights[row][col]`` is the building height of a column in levels (a voxel is
blocked iff its level is below it); rules are ``corner``, ``no-corner-cut`` and
``6``. Version-1 files are read exactly as before.

Input is strict: booleans never pass as numbers (``rows``, ``cols``,
``start``, ``goal``, ``version``, ``cell_size``; grid cells are the integers
0/1 or the characters ``0``/``1``), ``cell_size`` is a finite number in
[:data:`MIN_CELL_SIZE`, :data:`MAX_CELL_SIZE`], and the JSON may not use
``NaN``/``Infinity`` (nor nest so deep that the parser would overflow).

Pydantic lives only here, at the file-format edge of the core.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    StrictInt,
    StrictStr,
    ValidationError,
    field_validator,
    model_validator,
)

from planner.maps.agents import MAX_AGENTS, Agent, SwarmError, check_agents
from planner.maps.changes import ChangeRefused, Event, parse_events
from planner.maps.geo import GeoError, Origin, origin_from_dict
from planner.maps.grid import MAX_LEVELS, MAX_VOXELS, Grid, Rule, rule_names

MAX_SIDE = 1024
"""Largest number of rows or columns a map may have."""

MAX_FILE_BYTES = 4 * 1024 * 1024
"""Largest map file (JSON or Moving AI) that is read."""

MIN_CELL_SIZE = 1e-6
MAX_CELL_SIZE = 1e6
"""Range of ``cell_size`` (world units per cell): finite, and far from under- or overflow in the lengths."""

PASSABLE_MOVINGAI = frozenset(".GS")
KNOWN_MOVINGAI = frozenset(".GS@OTW")


class MapError(ValueError):
    """A map file or map data is invalid; the message names the field and the problem."""


MAX_SIDE_3D = 256
"""Largest number of rows or columns a map of more than one level may have (and at most
:data:`planner.maps.grid.MAX_VOXELS` voxels)."""

MAX_HEIGHT = 10_000
"""Largest building height in a map file (any height of ``levels`` or more is a no-fly column)."""

RULE_VALUES = frozenset(r.value for r in Rule)

MAX_EVENT_ITERATION = 10_000
"""Latest iteration an event may name (the most iterations or generations a run may have)."""

Size = Annotated[float, Field(strict=True, ge=MIN_CELL_SIZE, le=MAX_CELL_SIZE, allow_inf_nan=False)]


class MapFile(BaseModel):
    """Validated contents of a uav-aco map file, version 1 (one level: ``grid``) or 2 (``levels``, ``heights``).

    Field order is the files' key order: a version-1 file is written back byte for byte as it was
    (the version-2 fields are absent there, and ``grid`` is absent from version 2).
    """

    model_config = ConfigDict(extra="forbid")

    format: Literal["uav-aco-map"] = "uav-aco-map"
    version: Literal[1, 2] = 1
    name: StrictStr = Field(min_length=1, max_length=200)
    rows: StrictInt = Field(ge=1, le=MAX_SIDE)
    cols: StrictInt = Field(ge=1, le=MAX_SIDE)
    levels: StrictInt | None = Field(default=None, ge=1, le=MAX_LEVELS)
    cell_size: Size = 1.0
    level_height: Size | None = None
    rule: StrictStr = Rule.CORNER.value
    start: tuple[StrictInt, ...] = Field(min_length=2, max_length=3)
    goal: tuple[StrictInt, ...] = Field(min_length=2, max_length=3)
    grid: list[StrictStr] | None = None
    heights: list[list[Annotated[int, Field(strict=True, ge=0, le=MAX_HEIGHT)]]] | None = None
    description: StrictStr | None = None
    source: StrictStr | None = None
    events: list[Any] | None = None
    agents: list[Any] | None = None
    origin: dict[str, Any] | None = None

    @field_validator("name")
    @classmethod
    def _name_printable(cls, value: str) -> str:
        if not value.isprintable():  # a newline or escape sequence would reach terminals, titles and file names
            raise ValueError("must not contain control characters (newlines, tabs, escapes)")
        return value

    @field_validator("version", mode="before")
    @classmethod
    def _version_not_bool(cls, value: Any) -> Any:
        if isinstance(value, bool) or not isinstance(value, int):  # Literal alone lets true and 1.0 through
            raise ValueError("must be the integer 1 or 2")
        return value

    @field_validator("grid", mode="before")
    @classmethod
    def _grid_to_strings(cls, value: Any) -> Any:
        if isinstance(value, list):
            out = []
            for i, row in enumerate(value):
                if isinstance(row, list):
                    if not all(isinstance(v, int) and not isinstance(v, bool) and v in (0, 1) for v in row):
                        raise ValueError(f"row {i} must hold only the integers 0 and 1")
                    out.append("".join(str(v) for v in row))
                else:
                    out.append(row)
            return out
        return value

    @model_validator(mode="after")
    def _consistent(self) -> MapFile:
        if self.version == 1:
            self._check_version_1()
        else:
            self._check_version_2()
        names = rule_names(self.n_levels)
        if self.rule not in RULE_VALUES:
            where = "" if self.version == 1 else " for a 3-D map"
            raise ValueError(
                f"rule: unknown movement rule {_shown(self.rule)}{where}; choose one of: {', '.join(names)}"
            )
        self.rule = Rule(self.rule).on(self.n_levels).value  # 4 and 6 name one rule: the map's name for it
        for label, cell in (("start", self.start), ("goal", self.goal)):
            self._check_endpoint(label, cell)
        if tuple(self.start) == tuple(self.goal):
            raise ValueError(f"start and goal are the same {'cell' if self.version == 1 else 'voxel'}")
        if self.events is not None:
            try:
                self._events = parse_events(self.events, self.to_grid(), MAX_EVENT_ITERATION)
            except ChangeRefused as exc:
                raise ValueError(str(exc)) from None
        if self.agents is not None:
            self._agents = parse_agents(self.agents, self.to_grid())
        if self.origin is not None:
            try:
                self._origin = origin_from_dict(self.origin)
            except GeoError as exc:
                raise ValueError(str(exc)) from None
        return self

    _origin: Origin | None = PrivateAttr(default=None)

    @property
    def geo_origin(self) -> Origin | None:
        """The map's ``"origin"`` (:mod:`planner.maps.geo`): the WGS84 position of world point (0, 0, 0), or None."""
        return self._origin

    def with_origin(self, origin: Origin | None) -> MapFile:
        """This map with ``origin`` as its ``"origin"`` (None: the key left out)."""
        data = self.model_dump(exclude_none=True)
        data.pop("origin", None)
        if origin is not None:
            data["origin"] = origin.as_dict()
        return MapFile.model_validate(data)

    _agents: tuple[Agent, ...] = PrivateAttr(default=())

    @property
    def swarm_agents(self) -> tuple[Agent, ...]:
        """The map's ``"agents"`` (a swarm's UAVs, :mod:`planner.swarm`), checked; empty when it has none."""
        return self._agents

    def with_agents(self, agents: Sequence[Agent]) -> MapFile:
        """This map with ``agents`` as its ``"agents"`` (none: the key left out)."""
        data = self.model_dump(exclude_none=True)
        data.pop("agents", None)
        if agents:
            data["agents"] = [a.as_dict() for a in agents]
        return MapFile.model_validate(data)

    _events: tuple[Event, ...] = PrivateAttr(default=())

    @property
    def scripted(self) -> tuple[Event, ...]:
        """The map's ``"events"``, checked (:func:`planner.maps.changes.parse_events`); empty when it has none."""
        return self._events

    def with_events(self, events: Sequence[Event]) -> MapFile:
        """This map with ``events`` as its ``"events"`` (none: the key left out)."""
        data = self.model_dump(exclude_none=True)
        data.pop("events", None)
        if events:
            data["events"] = [e.as_dict() for e in events]
        return MapFile.model_validate(data)

    def _check_version_1(self) -> None:
        for name in ("levels", "level_height", "heights"):
            if getattr(self, name) is not None:
                raise ValueError(f"{name}: a version-1 map has no {name} (version 2 has)")
        if self.grid is None:
            raise ValueError("grid: field required")
        if len(self.grid) != self.rows:
            raise ValueError(f"grid has {len(self.grid)} rows but rows is {self.rows}")
        for i, row in enumerate(self.grid):
            if len(row) != self.cols:
                raise ValueError(f"grid row {i} has {len(row)} cells but cols is {self.cols} (ragged rows)")
            bad = set(row) - {"0", "1"}
            if bad:
                raise ValueError(f"grid row {i} has characters {sorted(bad)}; only '0' and '1' are allowed")

    def _check_version_2(self) -> None:
        if self.grid is not None:
            raise ValueError("grid: a version-2 map has heights, not grid")
        for name in ("levels", "heights"):
            if getattr(self, name) is None:
                raise ValueError(f"{name}: field required")
        if self.level_height is None:
            object.__setattr__(self, "level_height", 1.0)
        assert self.levels is not None and self.heights is not None
        if self.rows > MAX_SIDE_3D or self.cols > MAX_SIDE_3D:
            raise ValueError(f"rows and cols of a version-2 map must be at most {MAX_SIDE_3D}")
        if self.rows * self.cols * self.levels > MAX_VOXELS:
            raise ValueError(f"{self.rows}x{self.cols}x{self.levels} is over the {MAX_VOXELS}-voxel limit")
        if len(self.heights) != self.rows:
            raise ValueError(f"heights has {len(self.heights)} rows but rows is {self.rows}")
        for i, row in enumerate(self.heights):
            if len(row) != self.cols:
                raise ValueError(f"heights row {i} has {len(row)} columns but cols is {self.cols} (ragged rows)")

    def _check_endpoint(self, label: str, cell: tuple[int, ...]) -> None:
        if self.version == 1:
            if len(cell) != 2:
                raise ValueError(f"{label}: must be [row, col] in a version-1 map")
            r, c = cell
            if not (0 <= r < self.rows and 0 <= c < self.cols):
                raise ValueError(f"{label} [{r}, {c}] is outside the {self.rows}x{self.cols} grid (0-based)")
            assert self.grid is not None
            if self.grid[r][c] == "1":
                raise ValueError(f"{label} [{r}, {c}] is on an obstacle")
            return
        if len(cell) != 3:
            raise ValueError(f"{label}: must be [row, col, level] in a version-2 map")
        r, c, lev = cell
        assert self.heights is not None
        if not (0 <= r < self.rows and 0 <= c < self.cols and 0 <= lev < self.n_levels):
            raise ValueError(
                f"{label} [{r}, {c}, {lev}] is outside the {self.rows}x{self.cols}x{self.n_levels} map (0-based)"
            )
        if lev < self.heights[r][c]:
            raise ValueError(f"{label} [{r}, {c}, {lev}] is inside a building (height {self.heights[r][c]})")

    @property
    def n_levels(self) -> int:
        """The map's flight levels (1 for a version-1 file)."""
        return 1 if self.levels is None else self.levels

    # ------------------------------------------------------------ conversion
    def column_heights(self) -> NDArray[np.int64]:
        """``(rows, cols) int64`` building heights (a version-1 grid's 0/1)."""
        if self.heights is not None:
            return np.array(self.heights, dtype=np.int64)
        assert self.grid is not None
        return np.array([[ch == "1" for ch in row] for row in self.grid], dtype=np.int64)

    def to_grid(self, rule: Rule | str | None = None) -> Grid:
        return Grid(
            self.column_heights(),
            self.start,
            self.goal,
            Rule.parse(rule or self.rule),
            self.cell_size,
            self.n_levels,
            1.0 if self.level_height is None else self.level_height,
        )

    @classmethod
    def from_grid(cls, grid: Grid, name: str, description: str | None = None, source: str | None = None) -> MapFile:
        """The map file of a grid: version 1 for a map of one level, version 2 otherwise."""
        common: dict[str, Any] = dict(
            name=name,
            rows=grid.rows,
            cols=grid.cols,
            cell_size=grid.cell_size,
            rule=grid.rule.value,
            start=grid.start,
            goal=grid.goal,
            description=description,
            source=source,
        )
        if grid.levels == 1:
            rows = ["".join("1" if v else "0" for v in row) for row in grid.occupancy]
            return cls(version=1, grid=rows, **common)
        return cls(
            version=2, levels=grid.levels, level_height=grid.level_height, heights=grid.heights.tolist(), **common
        )

    def to_json(self) -> str:
        """The file's text: version 1 as pydantic writes it; version 2 one line per field and per row of heights."""
        if self.version == 1:
            return self.model_dump_json(indent=1, exclude_none=True) + "\n"
        data = self.model_dump(exclude_none=True)
        heights = data.pop("heights")
        lines = [f" {json.dumps(k)}: {json.dumps(v)}" for k, v in data.items()]
        rows = ",\n  ".join(json.dumps(row, separators=(",", ":")) for row in heights)
        lines.append(f' "heights": [\n  {rows}\n ]')
        return "{\n" + ",\n".join(lines) + "\n}\n"


def parse_agents(raw: list[Any], grid: Grid) -> tuple[Agent, ...]:
    """The ``"agents"`` of a map file: ``[{"name", "start", "goal"}, ...]``, each checked on ``grid``
    (:func:`planner.swarm.problem.check_agents`); ValueError naming the agent and field otherwise."""
    if len(raw) > MAX_AGENTS:
        raise ValueError(f"agents: {len(raw)} agents, over the limit of {MAX_AGENTS}")
    want = "[row, col]" if grid.ndim == 2 else "[row, col, level]"
    out = []
    for i, item in enumerate(raw):
        if not isinstance(item, dict):
            raise ValueError(f"agents[{i}] must be an object with name, start and goal")
        extra = set(item) - {"name", "start", "goal"}
        if extra:
            raise ValueError(f"agents[{i}]: unknown field {sorted(extra)[0][:40]!r} (fields: name, start, goal)")
        name = item.get("name", f"uav{i + 1}")
        if not isinstance(name, str):
            raise ValueError(f"agents[{i}].name must be a string")
        cells = []
        for what in ("start", "goal"):
            v = item.get(what)
            if not (
                isinstance(v, list)
                and len(v) == grid.ndim
                and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
            ):
                raise ValueError(f"agents[{i}].{what} must be {want} (integers)")
            cells.append(tuple(v))
        out.append(Agent(name, cells[0], cells[1]))
    try:
        check_agents(grid, out)
    except SwarmError as exc:
        raise ValueError(str(exc)) from None
    return tuple(out)


def _shown(value: Any, limit: int = 40) -> str:
    """A user's value for a one-line message: strings quoted and cut short, anything else by its JSON type."""
    if isinstance(value, str):
        return repr(value[:limit]) + ("..." if len(value) > limit else "")
    names = {
        bool: "a boolean",
        int: "a number",
        float: "a number",
        list: "an array",
        dict: "an object",
        type(None): "null",
    }
    return names.get(type(value), type(value).__name__)


def _display(label: str) -> str:
    """A file name or label safe to put in a one-line message (control characters escaped)."""
    return label if label.isprintable() else repr(label)


class _NonFinite(ValueError):
    pass


def _refuse_constant(name: str) -> Any:
    raise _NonFinite(name)


def _format_validation_error(err: ValidationError) -> str:
    parts = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        msg = e["msg"].removeprefix("Value error, ")
        if e["type"].endswith("_type") and "input" in e:  # a wrong type: say which (true is not 1)
            msg += f", got {_shown(e['input'])}"
        parts.append(f"{loc}: {msg}" if loc else msg)
    return "; ".join(parts)


def read_json(data: bytes | str, label: str, max_bytes: int, error: type[Exception]) -> Any:
    """Strict JSON of an untrusted file: at most ``max_bytes``, UTF-8, no NaN/Infinity, not nested too deeply.

    Raises:
        ``error``: one line, ``label: what is wrong``.
    """
    if isinstance(data, bytes):
        if len(data) > max_bytes:
            raise error(f"{label}: file is {len(data)} bytes, over the {max_bytes}-byte limit")
        try:
            data = data.decode("utf-8")
        except UnicodeDecodeError:
            raise error(f"{label}: not a text file (not valid UTF-8)") from None
    try:
        return json.loads(data, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise error(f"{label}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except _NonFinite as exc:
        raise error(f"{label}: not valid JSON ({exc} is not a JSON number)") from None
    except RecursionError:
        raise error(f"{label}: not valid JSON (arrays or objects nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer literal over Python's 4300-digit limit
        raise error(f"{label}: not valid JSON ({str(exc).split(':')[0]})") from None


def parse_map_json(data: bytes | str, label: str = "map") -> MapFile:
    """Parse and validate map JSON.

    Raises:
        MapError: with one message naming the field and the problem.
    """
    label = _display(label)
    raw = read_json(data, label, MAX_FILE_BYTES, MapError)
    if not isinstance(raw, dict):
        raise MapError(f"{label}: expected a JSON object with the map's fields")
    if raw.get("format", "uav-aco-map") != "uav-aco-map":
        raise MapError(f"{label}: format: expected 'uav-aco-map', got {_shown(raw.get('format'))}")
    try:
        return MapFile.model_validate(raw)
    except ValidationError as exc:
        raise MapError(f"{label}: {_format_validation_error(exc)}") from None
    except RecursionError:  # not reached by anything json.loads returns, but never a traceback
        raise MapError(f"{label}: arrays or objects nested too deeply") from None


def parse_movingai(data: bytes | str, name: str = "movingai", max_side: int = MAX_SIDE) -> tuple[np.ndarray, str]:
    """Parse a Moving AI ``.map`` (CRLF or LF line ends).

    ``.``, ``G`` and ``S`` are passable; ``@``, ``O``, ``T`` and ``W`` blocked.
    Maps over ``max_side`` cells a side are refused (the app's limit by default;
    the benchmark tests read the 1491-wide orz900d with a larger one).

    Returns:
        ``(occupancy, name)``: ``(height, width) bool`` and the name.

    Raises:
        MapError: on a malformed header, wrong sizes or unknown characters.
    """
    if isinstance(data, bytes):
        if len(data) > MAX_FILE_BYTES:
            raise MapError(f"{name}: file is {len(data)} bytes, over the {MAX_FILE_BYTES}-byte limit")
        try:
            data = data.decode("ascii")
        except UnicodeDecodeError:
            raise MapError(f"{name}: not a Moving AI .map file (non-ASCII bytes)") from None
    lines = data.replace("\r\n", "\n").replace("\r", "\n").split("\n")
    header: dict[str, str] = {}
    i = 0
    while i < len(lines) and lines[i].strip() != "map":
        parts = lines[i].split()
        if len(parts) == 2:
            header[parts[0]] = parts[1]
        elif lines[i].strip():
            raise MapError(f"{name}: not a Moving AI .map file (bad header line {i + 1}: {lines[i][:40]!r})")
        i += 1
        if i > 10:
            break
    if i >= len(lines) or lines[i].strip() != "map":
        raise MapError(f"{name}: not a Moving AI .map file (no 'map' line after the header)")
    try:
        height, width = int(header["height"]), int(header["width"])
    except (KeyError, ValueError):
        raise MapError(f"{name}: header must give integer 'height' and 'width'") from None
    if not (1 <= height <= max_side and 1 <= width <= max_side):
        raise MapError(f"{name}: size {height}x{width} is outside 1..{max_side} a side")
    body = [ln for ln in lines[i + 1 :]]
    while body and body[-1] == "":
        body.pop()
    if len(body) != height:
        raise MapError(f"{name}: header says height {height} but there are {len(body)} rows")
    occ = np.zeros((height, width), dtype=bool)
    for r, row in enumerate(body):
        if len(row) != width:
            raise MapError(f"{name}: row {r} has {len(row)} cells but width is {width}")
        unknown = set(row) - KNOWN_MOVINGAI
        if unknown:
            raise MapError(f"{name}: row {r} has unknown characters {sorted(unknown)}")
        occ[r] = [ch not in PASSABLE_MOVINGAI for ch in row]
    return occ, name


SCENARIO_FIELDS = (
    "bucket",
    "map",
    "map width",
    "map height",
    "start x",
    "start y",
    "goal x",
    "goal y",
    "optimal length",
)
"""The fields of one problem line of a Moving AI ``.scen`` file, in order."""


def _scenario_problem(
    text: str, index: int, label: str
) -> tuple[tuple[int, int], tuple[int, int], float, tuple[int, int], int]:
    """Problem ``index`` of a .scen file: start, goal (row, col), optimal length, map (width, height), file line number."""
    label = _display(label)
    problems = [
        (n, ln)
        for n, ln in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), 1)
        if n > 1 and ln.strip()
    ]
    if not 0 <= index < len(problems):
        raise MapError(f"{label}: scenario index {index} is out of range (the file has {len(problems)} problems)")
    lineno, line = problems[index]
    f = line.split("\t") if "\t" in line else line.split()
    where = f"{label}: line {lineno}"
    if len(f) < len(SCENARIO_FIELDS):
        raise MapError(f"{where}: expected {len(SCENARIO_FIELDS)} fields ({', '.join(SCENARIO_FIELDS)}), got {len(f)}")
    ints = []
    for name, v in zip(SCENARIO_FIELDS[2:8], f[2:8]):
        v = v.strip()
        if not (v.isascii() and v.isdigit() and len(v) <= 9):
            raise MapError(f"{where}: {name} must be a non-negative integer, got {_shown(v, 20)}")
        ints.append(int(v))
    width, height, sx, sy, gx, gy = ints
    try:
        opt = float(f[8])
    except ValueError:
        opt = math.nan
    if not (math.isfinite(opt) and opt >= 0):
        raise MapError(f"{where}: optimal length must be a finite number >= 0, got {_shown(f[8].strip(), 20)}")
    return (sy, sx), (gy, gx), opt, (width, height), lineno


def parse_scenario_line(
    text: str, index: int, label: str = "scenario"
) -> tuple[tuple[int, int], tuple[int, int], float]:
    """Start, goal (as (row, col)) and optimal length of problem ``index`` (0-based) of a .scen file.

    Raises:
        MapError: naming ``label`` and the file's line number if the line is malformed.
    """
    start, goal, opt, _, _ = _scenario_problem(text, index, label)
    return start, goal, opt


def scenario_agents(text: str, k: int, grid: Grid, label: str = "scenario") -> tuple[Agent, ...]:
    """The first ``k`` problems of a Moving AI ``.scen`` as a swarm's agents (the MAPF benchmark's rule: the
    first K lines are K agents), checked against ``grid`` (its size, free cells, reachability).

    Raises:
        MapError: naming the file, its line and the field, or ``--agents`` when the file has fewer problems.
    """
    shown = _display(label)
    n = sum(
        1 for i, ln in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n")) if i > 0 and ln.strip()
    )
    if not 1 <= k <= n:
        raise MapError(f"--agents {k}: {shown} has {n} problems (agents), so K must be from 1 to {n}")
    agents = []
    for i in range(k):
        start, goal, _, size, lineno = _scenario_problem(text, i, label)
        if size != (grid.cols, grid.rows):
            raise MapError(
                f"{shown}: line {lineno}: the scenario is for a {size[0]}x{size[1]} map but the map is "
                f"{grid.cols}x{grid.rows} (width x height)"
            )
        if grid.ndim != 2:
            raise MapError(f"{shown}: a Moving AI scenario is for a map of one level")
        agents.append(Agent(f"a{i + 1}", start, goal))
    try:
        check_agents(grid, agents)
    except SwarmError as exc:
        raise MapError(f"{shown}: {exc}") from None
    return tuple(agents)


def first_free_corners(occ: np.ndarray) -> tuple[tuple[int, int], tuple[int, int]]:
    """A default start (first free cell from the top-left) and goal (from the bottom-right)."""
    free = np.flatnonzero(~occ.ravel())
    if len(free) < 2:
        raise MapError("the map needs at least two free cells")
    cols = occ.shape[1]
    return divmod(int(free[0]), cols), divmod(int(free[-1]), cols)


def movingai_to_mapfile(
    data: bytes | str,
    name: str,
    scenario: str | None = None,
    index: int = 0,
    source: str | None = None,
    scenario_label: str = "scenario",
) -> MapFile:
    """Convert a Moving AI map (and optionally one scenario line) to a :class:`MapFile`.

    Without a scenario the start is the first free cell from the top-left and
    the goal the last free cell; the rule is ``no-corner-cut`` (Moving AI's).
    ``scenario_label`` (the scenario file's name) prefixes errors in the scenario.
    """
    shown = _display(name)
    occ, _ = parse_movingai(data, shown)
    desc = None
    if scenario is not None:
        start, goal, opt, size, lineno = _scenario_problem(scenario, index, scenario_label)
        height, width = occ.shape
        if size != (width, height):
            raise MapError(
                f"{_display(scenario_label)}: line {lineno}: the scenario is for a {size[0]}x{size[1]} map "
                f"but {shown} is {width}x{height} (width x height)"
            )
        for what, (r, c) in (("start", start), ("goal", goal)):
            where = f"{_display(scenario_label)}: line {lineno}: {what} (x {c}, y {r})"
            if not (r < height and c < width):
                raise MapError(f"{where} is outside the {width}x{height} map {shown}")
            if occ[r, c]:
                raise MapError(f"{where} is on an obstacle of {shown}")
        desc = f"Moving AI scenario {index}: optimal length {opt} under no-corner-cut"
    else:
        start, goal = first_free_corners(occ)
    rows = ["".join("1" if v else "0" for v in row) for row in occ]
    raw = dict(
        name=name,
        rows=occ.shape[0],
        cols=occ.shape[1],
        rule=Rule.NO_CORNER_CUT.value,
        start=list(start),
        goal=list(goal),
        grid=rows,
        description=desc,
        source=source,
    )
    try:
        return MapFile.model_validate(raw)
    except ValidationError as exc:
        raise MapError(f"{shown}: {_format_validation_error(exc)}") from None


# ------------------------------------------------------------- bundled maps
def static_maps_dir() -> Path:
    """Folder of the bundled maps: inside the installed package, or the repo's ``static_maps/``."""
    package = Path(__file__).resolve().parents[1]
    for cand in (package / "static_maps", package.parent / "static_maps"):
        if cand.is_dir():
            return cand
    raise MapError("bundled maps folder not found (static_maps/)")


DEFAULT_MAP = "classic_matlab_aco_20x20_G"
"""Name of the bundled map the app and CLI open by default (the classic 20x20 map)."""


def bundled_map_names() -> list[str]:
    names = sorted(p.stem for p in static_maps_dir().glob("*.json"))
    if DEFAULT_MAP in names:
        names.remove(DEFAULT_MAP)
        names.insert(0, DEFAULT_MAP)
    return names


def load_map(ref: str | Path) -> MapFile:
    """Load a map by file path (JSON or Moving AI ``.map``) or by bundled name.

    Raises:
        MapError: if there is no such file or bundled map, or it is invalid.
    """
    path = Path(ref)
    if not path.is_file():
        bundled = static_maps_dir() / f"{ref}.json"
        if bundled.is_file():
            path = bundled
        else:
            names = ", ".join(bundled_map_names())
            raise MapError(f"{_display(str(ref))}: no such map file or bundled map (bundled: {names})")
    size = path.stat().st_size
    if size > MAX_FILE_BYTES:
        raise MapError(f"{_display(str(path))}: file is {size} bytes, over the {MAX_FILE_BYTES}-byte limit")
    data = path.read_bytes()
    if path.suffix.lower() == ".map":
        return movingai_to_mapfile(data, path.stem)
    return parse_map_json(data, str(path))
