"""Save run, Open run and the convergence downloads of a Controller, without a browser."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterator

import numpy as np
import pytest

from app.session.controller import Controller, Refused, Status
from planner.algorithms.params import SAFE_INT
from planner.maps.grid import Grid
from planner.maps.mapfile import MapFile, load_map
from planner.runfile import parse_run_json


def small_map() -> MapFile:
    occ = np.zeros((7, 9), dtype=bool)
    occ[1:5, 4] = True
    return MapFile.from_grid(Grid(occ, (6, 0), (0, 8)), name="small")


@pytest.fixture
def ctrl() -> Iterator[Controller]:
    c = Controller(small_map())
    c.set_speed(math.inf)
    yield c
    c.close()


def finish(c: Controller) -> None:
    assert c.wait_idle(60)
    assert c.view().run.status in (Status.DONE, Status.STOPPED)


def quick(c: Controller, algorithm: str = "iaca", seed: int = 5) -> None:
    c.set_algorithm(algorithm)
    if algorithm in ("baca", "iaca"):
        c.set_param(algorithm, "ants", 8)
        c.set_param(algorithm, "iterations", 12)
    elif algorithm == "ga":
        c.set_param("ga", "population", 10)
        c.set_param("ga", "generations", 6)
    c.set_seed(seed)


def test_save_run_without_a_finished_run_is_refused(ctrl: Controller) -> None:
    with pytest.raises(Refused, match="no finished run"):
        ctrl.save_run()
    with pytest.raises(Refused, match="no finished run"):
        ctrl.convergence_file("csv")


def test_save_run_holds_the_map_parameters_seed_and_result(ctrl: Controller) -> None:
    quick(ctrl, "iaca", seed=7)
    ctrl.set_rule("no-corner-cut")
    ctrl.start()
    finish(ctrl)
    ctrl.set_seed(99)  # changed after the run: the file keeps the run's own seed
    name, data = ctrl.save_run()
    rf = parse_run_json(data)
    run = ctrl.view().run
    assert name.endswith(".run.json") and "iaca" in name
    assert rf.algorithm == "iaca" and rf.seed == 7 and rf.params == ctrl.params("iaca")
    assert rf.mapfile.to_grid().rule.value == "no-corner-cut"
    assert np.array_equal(rf.mapfile.to_grid().occupancy, ctrl.grid.occupancy)
    assert rf.result.history.best_so_far == [v if math.isfinite(v) else None for v in run.best_so_far.tolist()]
    assert rf.result.best_path == run.snapshot.best_path.tolist()  # type: ignore[union-attr]


def test_open_run_restores_everything_and_run_gives_the_identical_stream(ctrl: Controller) -> None:
    quick(ctrl, "baca", seed=3)
    ctrl.set_param("baca", "beta", 4.5)
    ctrl.toggle_obstacle((3, 2))
    ctrl.start()
    finish(ctrl)
    _, data = ctrl.save_run()
    saved = parse_run_json(data)
    other = Controller(load_map("classic_matlab_aco_20x20_G"))  # a fresh session elsewhere
    other.set_speed(math.inf)
    try:
        message = other.open_run("mine.run.json", data)
        assert "Press Run" in message
        v = other.view()
        assert v.algorithm == "baca" and v.seed == 3 and other.params("baca") == ctrl.params("baca")
        assert np.array_equal(other.grid.occupancy, ctrl.grid.occupancy) and other.grid.start == ctrl.grid.start
        assert v.run.mode is None  # the result is not restored: Run replays it
        other.start()
        finish(other)
        run = other.view().run
        assert run.best_so_far.tolist() == ctrl.view().run.best_so_far.tolist()
        assert run.iteration_best.tolist() == ctrl.view().run.iteration_best.tolist()
        assert run.snapshot.best_path.tolist() == saved.result.best_path  # type: ignore[union-attr]
        assert parse_run_json(other.save_run()[1]).result == saved.result
    finally:
        other.close()


def _state(c: Controller) -> tuple[object, ...]:
    v = c.view()
    return v.map, v.algorithm, v.seed, json.dumps({a: c.params(a) for a in ("baca", "iaca", "ga")})


def _good_file(c: Controller) -> dict[str, object]:
    quick(c, "iaca")
    c.start()
    finish(c)
    return json.loads(c.save_run()[1])


@pytest.mark.parametrize(
    "edit, expected",
    [
        (lambda d: d.update(seed=SAFE_INT + 1), "seed must be"),
        (lambda d: d["params"].update(alpha=-1), "params: alpha"),
        (lambda d: d.update(format="uav-aco-map"), "this is a map file"),
        (lambda d: d["map"].update(rows=300, grid=["0" * d["map"]["cols"]] * 300), "larger than the app's limit"),
    ],
)
def test_a_bad_run_file_is_refused_and_changes_nothing(ctrl: Controller, edit, expected: str) -> None:
    d = _good_file(ctrl)
    ctrl.set_algorithm("ga")
    before = _state(ctrl)
    run_before = ctrl.view().run
    edit(d)
    with pytest.raises(Refused, match=expected) as info:
        ctrl.open_run("bad.json", json.dumps(d).encode())
    assert "\n" not in str(info.value)
    assert _state(ctrl) == before and ctrl.view().run is not None and ctrl.view().run.version == run_before.version


@pytest.mark.parametrize("content, expected", [(b"", "the file is empty"), (b"{", "not valid JSON")])
def test_an_empty_or_broken_upload_is_refused(ctrl: Controller, content: bytes, expected: str) -> None:
    before = _state(ctrl)
    with pytest.raises(Refused, match=expected):
        ctrl.open_run("../../etc/x.json", content)
    assert _state(ctrl) == before


def test_a_compare_is_not_saved_as_a_run_but_its_csv_has_every_algorithm(ctrl: Controller) -> None:
    for algo in ("baca", "iaca", "ga"):
        quick(ctrl, algo, seed=2)
    ctrl.compare()
    finish(ctrl)
    with pytest.raises(Refused, match="a Compare is three"):
        ctrl.save_run()
    name, data = ctrl.convergence_file("csv")
    assert name.endswith(".csv") and "compare" in name
    rows = list(csv.DictReader(io.StringIO(data.decode())))
    for entry in ctrl.view().run.compare:
        mine = [r for r in rows if r["algorithm"] == entry.algorithm]
        got = [float(r["best_so_far"]) if r["best_so_far"] else math.inf for r in mine]
        assert got == entry.best_so_far.tolist() and [int(r["iteration"]) for r in mine] == list(range(1, len(got) + 1))


def test_the_csv_of_a_run_is_its_history(ctrl: Controller) -> None:
    quick(ctrl, "iaca")
    ctrl.start()
    finish(ctrl)
    (report,) = ctrl.view().run.reports
    rows = list(csv.DictReader(io.StringIO(ctrl.convergence_file("csv")[1].decode())))
    h = report.result.history
    assert len(rows) == len(h["best_so_far"])

    def col(name: str) -> list[float]:
        return [float(r[name]) if r[name] else math.nan for r in rows]

    np.testing.assert_array_equal(col("best_so_far"), np.where(np.isinf(h["best_so_far"]), np.nan, h["best_so_far"]))
    np.testing.assert_array_equal(
        col("iteration_best"), np.where(np.isinf(h["iteration_best"]), np.nan, h["iteration_best"])
    )
    np.testing.assert_array_equal(col("mean"), h["mean"])
    assert [int(r["successes"]) for r in rows] == h["successes"]


def test_the_png_chart_is_drawn_like_the_bench_figures(ctrl: Controller) -> None:
    pytest.importorskip("matplotlib")
    import imageio.v3 as iio

    quick(ctrl, "iaca")
    ctrl.start()
    finish(ctrl)
    name, data = ctrl.convergence_file("png")
    assert name.endswith(".png") and data[:8] == b"\x89PNG\r\n\x1a\n"
    img = iio.imread(io.BytesIO(data))
    assert img.shape[:2] == (462, 660)  # bench's 6 x 4.2 inch panel at 110 dpi
    red = (img[..., 0] > 180) & (img[..., 1] < 80) & (img[..., 2] < 80)  # IACA's tab:red curve
    assert red.sum() > 100


def test_a_map_name_with_dollars_does_not_break_the_chart(ctrl: Controller) -> None:
    pytest.importorskip("matplotlib")
    mf = small_map().model_copy(update={"name": "a $\\frac{ $ map"})
    ctrl.load_mapfile(mf)
    quick(ctrl, "iaca")
    ctrl.start()
    finish(ctrl)
    assert ctrl.convergence_file("png")[1][:4] == b"\x89PNG"


def test_an_edit_during_a_run_goes_into_it_and_the_run_file_replays_it() -> None:
    """Issue 16: an obstacle toggled on the optimal path during a run leaves the run running; the optimum follows the
    change (an independent A* on the edited map), the chart marks it, and Save run keeps the edit as an event."""
    from planner.algorithms.optimal import shortest_path
    from planner.runfile import replay

    c = Controller(load_map("classic_matlab_aco_20x20_G"))
    try:
        c.set_speed(200)
        c.set_param("iaca", "iterations", 40)
        c.start()
        deadline = 60.0
        import time

        t0 = time.monotonic()
        while (
            c.view().run.snapshot is None or c.view().run.snapshot.iteration < 5
        ) and time.monotonic() - t0 < deadline:  # type: ignore[union-attr]
            time.sleep(0.01)
        path = shortest_path(c.grid).path
        cell = tuple(int(v) for v in path[len(path) // 2])
        c.toggle_obstacle(cell)  # type: ignore[arg-type]
        run = c.view().run
        assert run.mode == "single" and run.active, "the edit stopped the run"
        assert c.wait_idle(60)
        run = c.view().run
        assert run.status is Status.DONE and len(run.best_so_far) == 40
        assert len(run.changes) == 1 and 6 <= run.changes[0] <= 40
        k = run.changes[0]
        edited = c.grid
        assert edited.blocked_at(cell)  # type: ignore[arg-type]
        assert run.optimal_series[k - 1] == shortest_path(edited).length
        assert run.optimal_series[k - 2] == shortest_path(load_map("classic_matlab_aco_20x20_G").to_grid()).length
        assert run.optimum == shortest_path(edited).length
        assert edited.check_path(run.snapshot.best_path) is None  # type: ignore[union-attr]
        from app.web.panels import chart_data

        x, best, it_best, opt, marks = chart_data(run)
        from app.web.panels import MARK_DOTS

        assert len(x) == 40 + MARK_DOTS and (x[k - 1 : k - 1 + MARK_DOTS] == k - 0.5).all()
        assert np.isfinite(marks).sum() == MARK_DOTS
        _, data = c.save_run()
        saved = parse_run_json(data)
        assert [e.iteration for e in saved.mapfile.scripted] == [k]
        assert saved.mapfile.scripted[0].change.block == (cell[:2],)
        from app.web.replay import replay_input_from_session

        inp = replay_input_from_session(c)  # Record replay: the start map, with the edit before iteration k
        assert [e.iteration for e in inp.events] == [k] and not inp.grid.blocked_at(cell)  # type: ignore[arg-type]
        assert np.array_equal(inp.final_grid.occupancy, edited.occupancy)
        assert not saved.mapfile.to_grid().blocked_at(cell)  # type: ignore[arg-type]  # the map as the run began
        assert replay(saved)[1] == []
    finally:
        c.close()


@pytest.mark.parametrize("name", ["classic_matlab_aco_20x20_G", "city_32x32x8"])
def test_a_wall_dropped_ahead_of_the_flying_uav_makes_it_replan_and_the_flown_curve_never_enters_it(name: str) -> None:
    """Issue 16, item 3: the flight replans from where the UAV is, joins its flown curve (same position and
    heading) and flies on; sampled while it flies, the UAV is never inside a blocked cell of the map of that moment."""
    import time

    from planner.maps.changes import Change
    from planner.smoothing.spline import cell_of, curve_collides

    c = Controller(load_map(name))
    try:
        c.set_speed(math.inf)
        c.start()
        finish(c)
        run = c.view().run
        grid = c.grid
        c.flight.set_path(run.smoothed, grid.cell_size, run.algorithm, level_height=grid.level_height)
        c.flight.set_options(speed=6.0, timed=False)
        c.flight.play()
        while c.flight.view().distance < 0.25 * c.flight.view().path.length:  # type: ignore[union-attr]
            time.sleep(0.01)
        before = c.flight.view()
        path = before.path
        assert path is not None
        pts = path.points if path.heights is None else np.column_stack([path.points, path.heights])
        ahead = pts[np.searchsorted(path.cumulative, before.distance + 2.5 * grid.cell_size) :]
        here_cell = cell_of(grid, pts[np.searchsorted(path.cumulative, before.distance)])
        cells = [cell_of(grid, p) for p in ahead[:40]]
        wall = next(
            cell
            for cell in cells
            if cell and cell[:2] not in (grid.start[:2], grid.goal[:2], here_cell[:2])  # type: ignore[index]
        )
        r, col = wall[:2]
        block = [(r + dr, col + dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
        block = [b for b in block if 0 <= b[0] < grid.rows and 0 <= b[1] < grid.cols]
        samples: list[tuple[float, object]] = []
        for b in block:  # a 3x3 wall, one click at a time, as a teacher would drop it
            if b in (grid.start[:2], grid.goal[:2]) or c.grid.heights[b] != 0:
                continue
            v = c.flight.view()
            pos_cell = cell_of(
                c.grid,
                np.append(v.path.xy_at(v.distance), [])
                if v.path.heights is None
                else np.append(v.path.xy_at(v.distance), np.interp(v.distance, v.path.cumulative, v.path.heights)),
            )  # type: ignore[union-attr]
            if pos_cell is not None and pos_cell[:2] == b:
                continue  # never on the UAV itself
            if not Change(block=(b,)).apply(c.grid).reachable():
                continue  # a wall with a way round it
            try:
                c.toggle_obstacle(b)
            except Refused as exc:  # the UAV flew into b since it was looked at (a loaded machine): refused, rightly
                assert "flying over" in str(exc), exc
        edited = c.grid
        assert c.flight.replans >= 1, "the flight did not replan"
        after = c.flight.view()
        assert edited.reachable(), "the test's wall cut E off"
        assert after.playing and after.path is not None, (c.flight.replans, block)
        new = after.path
        new_pts = new.points if new.heights is None else np.column_stack([new.points, new.heights])
        at = int(np.searchsorted(new.cumulative, after.distance, side="right"))
        assert not curve_collides(edited, new_pts[at:]), "the new way ahead enters an obstacle"
        # the flown part is unchanged: the new path begins with the old one's points up to where the UAV was
        k = int(np.searchsorted(path.cumulative, before.distance, side="right"))
        assert np.allclose(new_pts[:k], pts[:k])
        t0 = time.monotonic()
        while c.flight.view().playing and time.monotonic() - t0 < 60:
            v = c.flight.view()
            p = v.path
            xyz = (
                p.xy_at(v.distance)
                if p.heights is None
                else np.append(p.xy_at(v.distance), np.interp(v.distance, p.cumulative, p.heights))
            )  # type: ignore[union-attr]
            samples.append((v.distance, cell_of(edited, xyz)))
            time.sleep(0.02)
        assert c.flight.view().distance == pytest.approx(c.flight.view().path.length)  # type: ignore[union-attr]  # it arrived
        end = c.flight.view().path
        assert end is not None and np.allclose(end.xy_at(end.length), edited.world(np.array([edited.goal]))[0][:2])
        blocked_hits = [
            (d, cell) for d, cell in samples if d > after.distance and cell is not None and edited.blocked_at(cell)
        ]  # type: ignore[arg-type]
        assert not blocked_hits, blocked_hits[:3]
    finally:
        c.close()


def test_a_maps_scripted_events_apply_in_the_apps_run_and_are_drawn_ahead_on_the_chart() -> None:
    """A map file's "events" apply in the app's runs too (before their iterations), are drawn on the convergence
    chart before they come (the map's timeline), go with the map's download while it is unedited, and Save run keeps
    them, so the run replays."""
    from app.web.panels import chart_data
    from planner.algorithms.registry import make_config
    from planner.maps.changes import moving_box
    from planner.pipeline import plan
    from planner.runfile import replay
    from planner.world import World

    mf = load_map("project_30x30_blocks")
    grid = mf.to_grid()
    events = moving_box(grid, (10, 0, 3, 3), (0.0, 0.5), first=4, every=3, last=40)
    assert len(events) >= 5
    mf = mf.with_events(events)
    c = Controller(mf)
    try:
        c.set_param("iaca", "iterations", 40)
        c.set_speed(100)
        c.pause()
        c.start(paused=True)
        c.step()
        import time

        t0 = time.monotonic()
        while c.view().run.snapshot is None and time.monotonic() - t0 < 30:
            time.sleep(0.01)
        run = c.view().run
        x, *_, marks = chart_data(run)
        from app.web.panels import MARK_DOTS

        assert np.isfinite(marks).sum() == MARK_DOTS * len(run.scheduled) and min(run.scheduled) > 1  # drawn ahead
        c.set_speed(math.inf)
        c.resume()
        assert c.wait_idle(60)
        run = c.view().run
        assert run.changes == tuple(e.iteration for e in events)
        want = plan(grid, "iaca", make_config("iaca", iterations=40), 0, world=World(grid, events, iterations=40))
        assert run.best_so_far.tolist() == want.result.history["best_so_far"]
        assert parse_map_json_events(c.download()[1]) == events
        saved = parse_run_json(c.save_run()[1])
        assert saved.mapfile.scripted == events and replay(saved)[1] == []
    finally:
        c.close()


def parse_map_json_events(data: bytes) -> tuple:
    from planner.maps.mapfile import parse_map_json

    return parse_map_json(data).scripted


def test_an_obstacle_under_the_flying_uav_is_refused() -> None:
    """It could not get out without passing through it: the edit is refused, with a message, and nothing changes."""
    import time

    from planner.smoothing.spline import cell_of

    c = Controller(load_map("classic_matlab_aco_20x20_G"))
    try:
        c.set_speed(math.inf)
        c.start()
        finish(c)
        run = c.view().run
        c.flight.set_path(run.smoothed, c.grid.cell_size, run.algorithm)
        c.flight.set_options(speed=2.0, timed=False)
        c.flight.play()
        while c.flight.view().distance < 3.0:
            time.sleep(0.01)
        c.flight.pause()
        v = c.flight.view()
        under = cell_of(c.grid, v.path.xy_at(v.distance))  # type: ignore[union-attr]
        before = c.grid
        with pytest.raises(Refused, match="the UAV is flying over"):
            c.toggle_obstacle(under)  # type: ignore[arg-type]
        assert c.grid is before and c.flight.view().path is v.path
    finally:
        c.close()
