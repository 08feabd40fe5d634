"""A world in motion (issue 16): changes of the map between iterations, in the planner core.

The optimum after every change is checked against an independent shortest-path computation written here from the
definitions of the movement rules (planner/maps/grid.py's docstring), never from the planner's move tables.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner.algorithms.registry import make_config, make_stream
from planner.maps.changes import Change, ChangeRefused, Event, apply_all, diff, moving_box, parse_events
from planner.maps.grid import Grid
from planner.maps.mapfile import MapError, MapFile, load_map, parse_map_json
from planner.pipeline import plan
from planner.runfile import make_run_file, parse_run_json, replay
from planner.world import World, neighbourhood


# ------------------------------------------------------------------ the oracle
def _free(heights: np.ndarray, levels: int, cell: tuple[int, ...]) -> bool:
    rows, cols = heights.shape
    r, c = cell[0], cell[1]
    lev = cell[2] if len(cell) == 3 else 0
    return 0 <= r < rows and 0 <= c < cols and 0 <= lev < levels and lev >= heights[r, c]


def oracle_length(grid: Grid) -> float:
    """Dijkstra over the moves of the rule's definition, with float lengths (no class counting)."""
    h, levels, rule = np.asarray(grid.heights), grid.levels, grid.rule.value
    ndim = grid.ndim
    ratio = grid.level_ratio

    def legal(a: tuple[int, ...], d: tuple[int, ...]) -> bool:
        b = tuple(x + y for x, y in zip(a, d))
        if not _free(h, levels, b):
            return False
        axes = [i for i, v in enumerate(d) if v]
        if rule in ("4", "6"):
            return len(axes) == 1
        if len(axes) == 1 or rule == "corner":
            return True
        if rule == "no-corner-cut":
            for e in itertools.product(*[(0, v) if v else (0,) for v in d]):
                if any(e) and e != d and not _free(h, levels, tuple(x + y for x, y in zip(a, e))):
                    return False
            return True
        for order in itertools.permutations(axes):  # no-squeeze: some order of unit steps stays free
            at, ok = list(a), True
            for axis in order[:-1]:
                at[axis] += d[axis]
                if not _free(h, levels, tuple(at)):
                    ok = False
                    break
            if ok:
                return True
        return False

    def cost(d: tuple[int, ...]) -> float:
        planar = d[0] ** 2 + d[1] ** 2
        vertical = (d[2] * ratio) ** 2 if ndim == 3 else 0.0
        return math.sqrt(planar + vertical)

    moves = [d for d in itertools.product((-1, 0, 1), repeat=ndim) if any(d)]
    start, goal = tuple(grid.start), tuple(grid.goal)
    best = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        g, a = heapq.heappop(heap)
        if a == goal:
            return g * grid.cell_size
        if g > best[a]:
            continue
        for d in moves:
            if legal(a, d):
                b = tuple(x + y for x, y in zip(a, d))
                nb = g + cost(d)
                if nb < best.get(b, math.inf) - 1e-12:
                    best[b] = nb
                    heapq.heappush(heap, (nb, b))
    return math.inf


# ---------------------------------------------------------------- strategies
@st.composite
def worlds(draw: st.DrawFn) -> tuple[Grid, list[Event]]:
    three = draw(st.booleans())
    rows = draw(st.integers(5, 9))
    cols = draw(st.integers(5, 9))
    levels = draw(st.integers(2, 3)) if three else 1
    rule = draw(st.sampled_from(["corner", "no-squeeze", "no-corner-cut", "6" if three else "4"]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    top = levels + 1 if three else 2
    heights = np.where(rng.random((rows, cols)) < 0.25, rng.integers(1, top, (rows, cols)), 0)
    start = (0, 0, 0) if three else (0, 0)
    goal = (rows - 1, cols - 1, levels - 1) if three else (rows - 1, cols - 1)
    heights[0, 0] = 0
    heights[rows - 1, cols - 1] = 0
    grid = Grid(heights, start, goal, rule, levels=levels)
    events: list[Event] = []
    g = grid
    for k in range(draw(st.integers(1, 5))):
        cells = [(int(rng.integers(rows)), int(rng.integers(cols))) for _ in range(draw(st.integers(1, 4)))]
        cells = [c for c in cells if c not in (g.start[:2], g.goal[:2])]
        kind = draw(st.sampled_from(["block", "free", "heights", "start"]))
        if kind == "block":
            change = Change(block=tuple(cells))
        elif kind == "free":
            change = Change(free=tuple(cells))
        elif kind == "heights":
            change = Change(heights=tuple((r, c, int(rng.integers(0, top))) for r, c in cells))
        else:
            free = np.argwhere(~g.occupancy)
            pick = tuple(int(v) for v in free[int(rng.integers(len(free)))])
            change = Change(start=pick) if pick != g.goal else Change()
        try:
            g = change.apply(g)
        except ChangeRefused:
            continue
        events.append(Event(2 + 2 * k, change))
    return grid, events


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds())
def test_after_every_change_the_optimum_is_an_independent_shortest_path(case: tuple[Grid, list[Event]]) -> None:
    grid, events = case
    world = World(grid, events, iterations=12)
    g = grid
    seen = {}
    for k in range(2, 13):
        world.before(k)
    for applied, event in zip(world.applied, events):
        g = event.change.apply(g)
        want = oracle_length(g)
        seen[applied.iteration] = want
        if math.isinf(want):
            assert math.isinf(applied.optimal_length)
        else:
            assert applied.optimal_length == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert len(world.applied) == len(events)
    assert world.grid.heights.tolist() == g.heights.tolist() and world.grid.start == g.start


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(worlds(), st.sampled_from(["baca", "iaca", "ga", "acs", "mmas", "acs_ls"]))
def test_a_run_on_a_changing_map_ends_with_a_legal_path_on_the_final_map(
    case: tuple[Grid, list[Event]], algorithm: str
) -> None:
    grid, events = case
    if not grid.reachable():
        return
    field = "generations" if algorithm == "ga" else "iterations"
    config = make_config(algorithm, **{field: 12, ("population" if algorithm == "ga" else "ants"): 8})
    world = World(grid, events, iterations=12)
    report = plan(grid, algorithm, config, 3, world=world)
    final = apply_all(grid, events)
    assert report.result.iterations == 12
    if len(report.best_path):
        assert final.check_path(report.best_path) is None
        assert report.best_length == final.path_length(report.best_path)
    h = report.result.history
    assert len(h["optimal"]) == 12
    for a in report.applied:  # each iteration's optimum is the one after the changes before it
        assert h["optimal"][a.iteration - 1] == a.optimal_length or math.isinf(a.optimal_length)
    # the optimum never exceeds the best found, iteration by iteration
    for best, opt in zip(h["best_so_far"], h["optimal"]):
        if math.isfinite(best):
            assert opt <= best + 1e-9


# ------------------------------------------------------------ the colonies
def _wall_world() -> tuple[Grid, Change]:
    grid = load_map("classic_matlab_aco_20x20_G").to_grid()
    from planner.algorithms.optimal import shortest_path

    path = shortest_path(grid).path
    r, c = (int(v) for v in path[len(path) // 2])
    return grid, Change(block=((r, c),))


@pytest.mark.parametrize("alg", ["baca", "iaca"])
def test_edits_during_a_parallel_run_give_the_run_of_one_thread(alg: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # A change of the map between two parallel iterations (ants in chunks, eq. 4 by cell ranges) repairs what the
    # one-thread run repairs: every snapshot, and every float of the pheromone, stays the one-thread run's.
    import planner.algorithms.colony as colony
    from planner.maps.changes import changed_cells
    from planner.world import MapChange

    monkeypatch.setattr(colony, "PARALLEL_MIN_S", 0.0)  # parallel from iteration 4 on, even on this small map
    grid, wall = _wall_world()
    walled = wall.apply(grid)
    config = make_config(alg, ants=16, iterations=12)

    def edit(old: Grid, new: Grid) -> MapChange:
        cells = changed_cells(old, new)
        rows = neighbourhood(new, cells)
        return MapChange(grid=new, changed=cells, rows=rows, before=old.tables.neighbors[rows])

    def snapshots(threads: int) -> list[tuple[object, ...]]:
        colony.set_default_threads(threads)
        try:
            stream = make_stream(alg, grid, config, np.random.default_rng(4))
            out, snap = [], next(stream)
            while True:
                out.append((snap.iteration_best_path.tobytes(), snap.iteration_best_length, snap.mean_length,
                            snap.pheromone.tobytes(), np.asarray(snap.tau).tobytes()))  # fmt: skip
                change = {5: edit(grid, walled), 8: edit(walled, grid)}.get(snap.iteration)
                try:
                    snap = stream.send(change)
                except StopIteration:
                    return out
        finally:
            colony.set_default_threads(None)

    one = snapshots(1)
    assert len(one) == 12
    for threads in (2, 3):
        assert snapshots(threads) == one, threads


def test_a_colony_keeps_its_pheromone_and_repairs_only_the_moves_that_changed() -> None:
    grid, change = _wall_world()
    config = make_config("iaca", ants=10, iterations=3)
    stream = make_stream("iaca", grid, config, np.random.default_rng(1))
    first = next(stream)
    assert first.tau is not None
    before = np.array(first.tau)
    new = change.apply(grid)
    from planner.maps.changes import changed_cells
    from planner.world import MapChange

    cells = changed_cells(grid, new)
    rows = neighbourhood(new, cells)
    sent = MapChange(grid=new, changed=cells, rows=rows, before=grid.tables.neighbors[rows])
    second = stream.send(sent)
    # What the second iteration walked on is what the change left: read it back from tau before the update
    # by undoing nothing: check the legal/illegal pattern instead, and that the untouched rows kept their values.
    after = np.array(second.tau)
    nbr_old, nbr_new = grid.tables.neighbors, new.tables.neighbors
    assert (after[nbr_new < 0] == 0).all(), "an illegal move keeps pheromone"
    lost = (nbr_old >= 0) & (nbr_new < 0)
    assert lost.any() and (before[lost] > 0).all()
    untouched = np.setdiff1d(np.arange(grid.n_cells), neighbourhood(new, cells))
    rho = first.rho
    # eq. 4 on an untouched move: (1 - rho) tau + deposits >= (1 - rho) tau, so the memory carried over
    assert (after[untouched] >= (1 - second.rho) * before[untouched] - 1e-15).all()
    assert math.isfinite(rho)


def test_a_move_a_change_makes_legal_starts_at_tau0() -> None:
    from planner.algorithms.colony import _repair_tau

    tau = np.array([[0.5, 0.0, 0.7], [0.0, 0.2, 0.0]])
    before = np.array([[1, -1, 1], [-1, 1, -1]], dtype=np.int32)
    after = np.array([[1, 1, -1], [-1, 1, 1]], dtype=np.int32)
    _repair_tau(tau, before, after, 0.1, np.array([0, 1], dtype=np.int32))
    assert tau.tolist() == [[0.5, 0.1, 0.0], [0.0, 0.2, 0.1]]
    untouched = np.array([[0.5, 0.0, 0.7]])
    _repair_tau(untouched, before[:0], after[:1], 0.1, np.zeros(0, dtype=np.int32))
    assert untouched.tolist() == [[0.5, 0.0, 0.7]]
    only = np.array([[0.5, 0.0, 0.7], [0.0, 0.2, 0.0]])  # row 1 alone, its old moves given as row 0 of before
    _repair_tau(only, before[1:], after, 0.1, np.array([1], dtype=np.int32))
    assert only.tolist() == [[0.5, 0.0, 0.7], [0.0, 0.2, 0.1]]


@pytest.mark.parametrize("algorithm", ["iaca", "ga", "mmas", "acs"])
def test_a_best_path_the_change_blocks_is_dropped_and_a_new_one_is_legal(algorithm: str) -> None:
    grid, change = _wall_world()
    field = "generations" if algorithm == "ga" else "iterations"
    config = make_config(algorithm, **{field: 40})
    world = World(grid, [Event(20, change)], iterations=40)
    seen = []
    report = plan(grid, algorithm, config, 2, world=world, on_snapshot=seen.append)
    new = change.apply(grid)
    for snap in seen[19:]:  # from the change on, every best-so-far path is legal on the new map
        if len(snap.best_path):
            assert new.check_path(snap.best_path) is None
    assert report.optimal_length == world.applied[0].optimal_length
    assert math.isfinite(report.best_length) and new.check_path(report.best_path) is None


def test_the_ga_repairs_every_individual_onto_the_new_map() -> None:
    from planner.algorithms.ga import GAConfig, initial_population, repair

    grid, change = _wall_world()
    new = change.apply(grid.replace(start=(grid.start[0], grid.start[1])))
    pop = initial_population(grid, GAConfig(population=20), np.random.default_rng(0))
    rng = np.random.default_rng(1)
    for path in pop:
        fixed = repair(new, path, rng)
        assert new.check_path(new.cells(fixed)) is None
    still = [p for p in pop if new.check_path(new.cells(p)) is None]
    for p in still:  # a path the change left legal comes back unchanged
        assert repair(new, p, rng).tolist() == p.tolist()
    moved = new.replace(start=(0, 1)) if not new.blocked_at((0, 1)) else new
    for path in pop[:5]:
        assert moved.check_path(moved.cells(repair(moved, path, rng))) is None


def test_a_change_that_cuts_the_goal_off_keeps_the_run_going_with_no_path_and_no_optimum() -> None:
    heights = np.zeros((6, 6), dtype=np.int64)
    heights[1:, 3] = 1  # a wall with its gap at the top
    grid = Grid(heights, (5, 0), (5, 5))
    wall = Change(block=((0, 3),))  # the gap closed: E cut off
    reopen = Change(free=((4, 3),))  # a cell that was blocked from the start opens: the only way now
    for algorithm in ("iaca", "ga", "acs"):
        field = "generations" if algorithm == "ga" else "iterations"
        config = make_config(algorithm, **{field: 12})
        world = World(grid, [Event(4, wall), Event(9, reopen)], iterations=12)
        seen = []
        report = plan(grid, algorithm, config, 0, world=world, on_snapshot=seen.append)
        assert [a.optimal_length for a in world.applied][0] == math.inf
        assert all(math.isinf(s.best_length) and s.successes == 0 for s in seen[3:8]), algorithm
        assert report.result.iterations == 12
        assert math.isfinite(report.best_length), f"{algorithm} found no path after the wall reopened"
        assert report.optimal_length == world.applied[1].optimal_length


def test_restart_on_change_starts_afresh_and_numbers_on() -> None:
    grid, change = _wall_world()
    config = make_config("iaca", iterations=30)
    world = World(grid, [Event(10, change)], iterations=30)
    seen = []
    plan(grid, "iaca", config, 5, world=world, restart=True, on_snapshot=seen.append)
    assert [s.iteration for s in seen] == list(range(1, 31))
    assert all(b.elapsed_s >= a.elapsed_s for a, b in zip(seen, seen[1:]))
    fresh = list(make_stream("iaca", change.apply(grid), make_config("iaca", iterations=21), _rng_after(grid, 5, 9)))
    assert [s.iteration_best_length for s in seen[9:]] == [s.iteration_best_length for s in fresh]


def _rng_after(grid: Grid, seed: int, iterations: int) -> np.random.Generator:
    """The generator of a run of ``seed`` after its first stream began (the colony draws its key once, at its first
    iteration)."""
    rng = np.random.default_rng(seed)
    next(make_stream("iaca", grid, make_config("iaca", iterations=iterations), rng))
    return rng


def test_the_same_world_gives_the_same_stream_and_a_typed_change_waits_for_the_next_iteration() -> None:
    grid, change = _wall_world()
    config = make_config("iaca", iterations=15)

    def go(typed: bool) -> list[float]:
        world = World(grid, [] if typed else [Event(6, change)], iterations=15)
        out = []

        def on(s: object) -> None:
            out.append(s.best_length)  # type: ignore[attr-defined]
            if typed and s.iteration == 5:  # type: ignore[attr-defined]
                world.submit(change)

        plan(grid, "iaca", config, 7, world=world, on_snapshot=on)
        assert world.applied[0].iteration == 6
        return out

    assert go(True) == go(False)


# ---------------------------------------------------------------- the files
def test_events_are_refused_at_load_with_one_line_naming_the_event_and_the_field() -> None:
    base = json.loads(load_map("classic_matlab_aco_20x20_G").to_json())
    start, goal = base["start"], base["goal"]
    cases = {
        "events[0].block[0]": [{"iteration": 3, "block": [[0, 99]]}],
        "events[1].iteration": [{"iteration": 5}, {"iteration": 3}],  # out of order
        "events[2].iteration": [{"iteration": 3}, {"iteration": 3}, {"iteration": 1}],
        "events[0].iteration": [{"iteration": 20000}],
        "events[0].block[1]": [{"iteration": 3, "block": [[5, 5], goal]}],
        "events[0].heights[0]": [{"iteration": 3, "heights": [[1, 1, 7]]}],
        "events[0].goal": [{"iteration": 3, "goal": [99, 0]}],
        "events[0]": [{"iteration": 3, "start": goal}],
        "events[0].colour": [{"iteration": 3, "colour": 1}],
    }
    for field, events in cases.items():
        with pytest.raises(MapError) as err:
            parse_map_json(json.dumps({**base, "events": events}))
        message = str(err.value)
        assert "\n" not in message and field.split(".")[0] in message, (field, message)
        if "." in field and "colour" not in field:
            assert field in message, (field, message)
    later = [{"iteration": 3, "start": [0, 1]}, {"iteration": 4, "block": [start]}]
    mf = parse_map_json(json.dumps({**base, "events": later}))  # S moved first, so its old cell may be blocked
    assert [e.iteration for e in mf.scripted] == [3, 4]


def test_events_round_trip_through_a_map_file_and_diff_gives_the_change_back() -> None:
    mf = load_map("city_32x32x8")
    grid = mf.to_grid()
    change = Change(block=((5, 5),), free=((0, 2),), heights=((7, 7, 3),), goal=(31, 30, 7))
    events = (Event(4, change), Event(9, Change(start=(1, 0, 2))))
    back = parse_map_json(mf.with_events(events).to_json())
    assert back.scripted == events
    new = change.apply(grid)
    d = diff(grid, new)
    assert d is not None and d.apply(grid).heights.tolist() == new.heights.tolist() and d.goal == new.goal
    assert diff(grid, grid.replace(rule="6")) is None
    assert isinstance(MapFile.model_validate(json.loads(back.to_json())), MapFile)


def test_a_moving_box_blocks_only_free_columns_never_s_or_e_and_frees_what_it_leaves() -> None:
    grid = load_map("project_30x30_blocks").to_grid()
    events = moving_box(grid, (grid.start[0] - 1, -3, 3, 3), (0.0, 1.0), first=2, every=1, last=200)
    assert len(events) > 20
    parse_events([e.as_dict() for e in events], grid, 200)  # every event applies in turn
    g = grid
    blocked_by_box: set[tuple[int, int]] = set()
    for e in events:
        assert not set(e.change.block) & {grid.start[:2], grid.goal[:2]}
        assert all(grid.heights[r, c] == 0 for r, c in e.change.block)
        assert set(e.change.free) <= blocked_by_box
        blocked_by_box = (blocked_by_box - set(e.change.free)) | set(e.change.block)
        assert len(blocked_by_box) <= 9
        g = e.change.apply(g)
    assert not blocked_by_box and g.heights.tolist() == grid.heights.tolist()  # it left the map


def test_a_run_file_with_events_replays_bit_for_bit() -> None:
    mf = load_map("city_32x32x8")
    grid = mf.to_grid()
    events = moving_box(grid, (10, 0, 4, 4), (0.0, 0.5), first=3, every=2, last=30)
    mf = mf.with_events(events)
    config = make_config("iaca", iterations=30, ants=20)
    world = World(grid, mf.scripted, iterations=30)
    report = plan(grid, "iaca", config, 11, map_name=mf.name, world=world)
    text = make_run_file(mf, "iaca", config.as_dict(), 11, report).to_json()
    runfile = parse_run_json(text)
    assert runfile.result.events and runfile.result.history.optimal is not None
    again, differences = replay(runfile)
    assert differences == []
    assert again.best_path.tolist() == report.best_path.tolist()
    changed = runfile.model_copy(update={"result": runfile.result.model_copy(update={"events": []})})
    assert any("changes of the map" in d for d in replay(changed)[1])


def test_a_change_names_its_field_when_refused() -> None:
    grid = Grid(np.zeros((4, 4), dtype=np.int64), (0, 0), (3, 3))
    with pytest.raises(ChangeRefused, match=r"x\.block\[0\].*obstacle on the start"):
        Change(block=((0, 0),)).apply(grid, "x")
    with pytest.raises(ChangeRefused, match=r"x\.goal"):
        Change(goal=(0, 0)).apply(grid, "x")
    with pytest.raises(ChangeRefused, match=r"x\.heights\[0\]: height 2"):
        Change(heights=((1, 1, 2),)).apply(grid, "x")


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**16), st.booleans(), st.sampled_from(["corner", "no-squeeze", "no-corner-cut", "face"]))
def test_a_patched_move_table_equals_one_built_from_scratch(seed: int, three: bool, rule: str) -> None:
    """The world patches the move table in place on the rows a change touches; the result is the full build's."""
    from planner.maps.grid import Rule, TablePatcher, build_move_tables

    rng = np.random.default_rng(seed)
    shape = (int(rng.integers(3, 9)), int(rng.integers(3, 9))) + ((int(rng.integers(2, 4)),) if three else ())
    face = "6" if three else "4"
    r = Rule(face if rule == "face" else rule)
    occ = rng.random(shape) < 0.3
    patcher = TablePatcher(build_move_tables(occ, r), shape, r)
    for _ in range(4):  # changes one after another, each patched in place on the last
        flips = rng.integers(0, occ.size, int(rng.integers(1, 4)))
        occ = occ.copy()
        occ.ravel()[flips] ^= True
        g = Grid(np.zeros(shape[:2], dtype=np.int64), (0, 0, 0)[: len(shape)], tuple(s - 1 for s in shape), r,
                 levels=shape[2] if three else 1)  # fmt: skip
        before_all = patcher.neighbors.copy()
        rows = neighbourhood(g, flips)
        tables, before = patcher.patch(occ, rows)
        want = build_move_tables(occ, r)
        assert (tables.neighbors == want.neighbors).all()
        assert (tables.step == want.step).all()
        assert (before == before_all[rows]).all()


def test_the_ga_repairs_only_the_individuals_a_change_touches_with_the_same_result_as_repairing_all() -> None:
    """Skipping the individuals that visit no cell the change touched gives the population and the random stream that
    repairing every one gives (a still legal individual comes back unchanged and draws nothing)."""
    from planner.algorithms.ga import GAConfig, _repaired, _State
    from planner.maps.changes import changed_cells

    grid, change = _wall_world()
    new = change.apply(grid)
    rows = neighbourhood(new, changed_cells(grid, new, change))
    config = GAConfig(population=30)

    def population(with_rows: bool) -> tuple[list[list[int]], float]:
        state = _State(grid, config)
        state.seed(np.random.default_rng(4))
        rng = np.random.default_rng(9)
        out = _repaired(state, new, config, rng, True, rows if with_rows else None)
        assert out is not None
        return [out.pop[p, : out.lens[p]].tolist() for p in range(config.population)], float(rng.random())

    skipped, full = population(True), population(False)
    assert skipped == full
    seeded = _State(grid, config)
    seeded.seed(np.random.default_rng(4))
    near = set(rows.tolist())
    touched = sum(1 for p in range(config.population) if set(seeded.pop[p, : seeded.lens[p]].tolist()) & near)
    assert 0 < touched < config.population  # the test means something: some are skipped, some repaired
