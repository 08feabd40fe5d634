"""Take the README's screenshots from the real app in headless Chromium.

``python -m app.cli.screenshots OUTDIR`` starts the app on a free local port,
drives it with Debian's Chromium (``/usr/bin/chromium``) through the
``playwright`` package (a test dependency; no browser is downloaded) and
writes ``map_editing.png``, ``run_heatmap.png``, ``compare.png``,
``optimal_search.png``, ``flight.png``, ``explain.png`` (explain mode),
``city3d.png`` (a 3D city) and ``classroom.png`` (a student's browser
following the presenter) into OUTDIR; ``--only city3d ...`` takes only those.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

CHROMIUM = "/usr/bin/chromium"
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 1280, "height": 800}


def screen_xy(camera: Any, point: Any, viewport: dict[str, int]) -> tuple[float, float]:
    """Page pixel of a world point, by the camera state a viser client reports (OpenCV convention).

    Args:
        camera: ``client.camera`` (position, wxyz, fov, image size).
        point: ``(3,)`` world point.
        viewport: the page's ``{"width", "height"}`` in CSS pixels.
    """
    import numpy as np

    w, qx, qy, qz = camera.wxyz
    rot = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * w), 2 * (qx * qz + qy * w)],
            [2 * (qx * qy + qz * w), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * w)],
            [2 * (qx * qz - qy * w), 2 * (qy * qz + qx * w), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    pc = rot.T @ (np.asarray(point, dtype=float) - camera.position)
    f = camera.image_height / 2 / math.tan(camera.fov / 2)
    u = camera.image_width / 2 + f * pc[0] / pc[2]
    v = camera.image_height / 2 + f * pc[1] / pc[2]
    return u * viewport["width"] / camera.image_width, v * viewport["height"] / camera.image_height


def cell_xy(grid: Any, client: Any, cell: tuple[int, int], viewport: dict[str, int]) -> tuple[float, float]:
    """Page pixel of the top centre of a cell's tile or obstacle box (``grid``: the map that browser shows)."""
    import numpy as np

    from app.web.scene import column_top

    x, y = grid.world(np.array([(*cell[:2], 0)[: grid.ndim]]))[0][:2]
    return screen_xy(client.camera, (x, y, column_top(grid, cell)), viewport)


def _wait(predicate: Callable[[], bool], timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError("the app did not reach the expected state")
        time.sleep(0.02)


def _settle(page: Any, frames: int = 8) -> None:
    """Let the renderer draw a few frames so that the latest scene is on screen."""
    start = page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame")
    page.wait_for_function(
        f"() => window.__viserTestpoints.rendererInfo.render.frame >= {start + frames}", timeout=60_000
    )


def _iteration(app: Any) -> int:
    snap = app.ctrl.view().run.snapshot
    return 0 if snap is None else int(snap.iteration)


def _open(browser: Any, url: str) -> Any:
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(url)
    page.wait_for_function(
        "() => window.__viserMutable?.nodeRefFromName?.['/map/cells'] !== undefined"
        " && window.__viserTestpoints?.rendererInfo?.render?.frame > 2",
        timeout=60_000,
    )
    notice = page.locator("#webgl-software-rendering button")
    if notice.count():
        notice.first.click()
    return page


def _wait_framed(app: Any, client: Any) -> None:
    """Wait until the browser's camera frames the map for the canvas size it reported (app/web/framing.py)."""
    import numpy as np

    from app.web.scene import camera_pose

    def framed() -> bool:
        cam = client.camera
        return bool(
            cam.image_width > 0
            and np.allclose(
                cam.position, camera_pose(app.ctrl.grid, cam.image_width, cam.image_height, cam.fov)[0], atol=1e-3
            )
        )

    _wait(framed)


def _click(page: Any, xy: tuple[float, float]) -> None:
    """Hover first and let a few frames pass: viser picks what is under the pointer as it renders."""
    page.mouse.move(*xy)
    _settle(page, frames=2)
    page.mouse.click(*xy)


def map_editing(app: Any, page: Any, out: Path) -> None:
    """The Map tab after a few clicks that added obstacles, and a click on S that was refused."""
    client = next(iter(app.server.get_clients().values()))
    _wait_framed(app, client)
    page.get_by_role("tab", name="Map").click()
    cells = ((11, 2), (11, 3), (11, 4), (4, 14), (5, 14), (6, 14))
    target = int(app.ctrl.grid.occupancy.sum()) + len(cells)
    for cell in cells:  # one at a time: quick clicks in a row would make a double click
        _click(page, cell_xy(app.ctrl.grid, client, cell, VIEWPORT))
        _wait(lambda: bool(app.ctrl.grid.occupancy[cell]))
    page.get_by_text(f"{target} obstacles").wait_for(timeout=30_000)
    page.get_by_label("Click tool").click()
    page.get_by_role("option", name="Set start", exact=True).click()
    _wait(lambda: app.ctrl.view().tool == "start")
    _click(page, cell_xy(app.ctrl.grid, client, (8, 3), VIEWPORT))  # an obstacle: refused
    page.get_by_text("Edit refused").wait_for(timeout=30_000)
    _settle(page)
    page.screenshot(path=str(out / "map_editing.png"))
    try:  # the notification may close itself first
        page.locator(".mantine-Notification-root button").first.click(timeout=3_000)
    except Exception:  # noqa: BLE001
        pass
    page.get_by_label("Click tool").click()
    page.get_by_role("option", name="Toggle obstacle", exact=True).click()


def painted_maze(app: Any, page: Any, out: Path) -> None:
    """A 21x21 maze made by the Map tab's generator (seed 3), a plaza erased in it by dragging a box, and the
    next box being dragged (the selection rectangle shows)."""
    ctrl = app.ctrl
    client = next(iter(app.server.get_clients().values()))
    page.get_by_role("tab", name="Map").click()
    for label in ("Rows", "Columns"):
        field = page.get_by_label(label, exact=True)
        field.fill("21")
        field.press("Enter")
    page.get_by_label("Map generator").click()
    page.get_by_role("option", name="Maze (depth-first)", exact=True).click()
    seed = page.get_by_label("Generator seed", exact=True)
    seed.fill("3")
    seed.press("Enter")
    _settle(page, frames=4)
    page.get_by_role("button", name="Generate", exact=True).click()
    _wait(lambda: ctrl.grid.rows == 21 and "maze" in ctrl.view().map.name)
    _settle(page)
    page.get_by_label("Click tool").click()
    page.get_by_role("option", name="Erase obstacles (drag a box)", exact=True).click()
    _wait(lambda: ctrl.view().tool == "clear")

    def drag(first: tuple[int, int], last: tuple[int, int], release: bool = True) -> None:
        a, b = cell_xy(ctrl.grid, client, first, VIEWPORT), cell_xy(ctrl.grid, client, last, VIEWPORT)
        page.mouse.move(a[0] - 12, a[1] - 8)
        _settle(page, frames=2)
        page.mouse.down()
        page.mouse.move(b[0] + 12, b[1] + 8, steps=8)
        if release:
            page.mouse.up()

    before = int(ctrl.grid.occupancy.sum())
    drag((8, 8), (12, 12))  # a plaza in the middle
    _wait(lambda: int(ctrl.grid.occupancy.sum()) < before)
    _settle(page)
    drag((2, 13), (5, 18), release=False)  # the next box, mid-drag
    _settle(page)
    page.screenshot(path=str(out / "painted_maze.png"))
    page.mouse.up()
    _settle(page)
    page.get_by_label("Click tool").click()
    page.get_by_role("option", name="Toggle obstacle", exact=True).click()


def run_heatmap(app: Any, page: Any, out: Path) -> None:
    """IACA paused part-way, with the log-scaled pheromone heatmap and the convergence chart."""
    app.ctrl.load_bundled("classic_matlab_aco_20x20_G")
    app.ctrl.set_algorithm("iaca")
    app.ctrl.set_speed(20.0)
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Run", exact=True).click()
    _wait(lambda: _iteration(app) >= 24)
    app.ctrl.pause()  # at once (a click on a busy machine may land after the run's end)
    page.get_by_role("button", name="Resume", exact=True).wait_for(timeout=30_000)
    _settle(page)
    page.screenshot(path=str(out / "run_heatmap.png"))
    app.ctrl.stop()
    app.ctrl.wait_idle(30)


def compare(app: Any, page: Any, out: Path) -> None:
    """BACA, IACA and GA on the same map and seed: three paths, one chart, the Table 4 columns."""
    page.get_by_role("tab", name="Compare").click()
    page.get_by_role("button", name="Compare BACA / IACA / GA / ACS / MMAS").click()
    _wait(lambda: app.ctrl.view().run.status.value == "done")
    page.get_by_text("Optimum (A*):", exact=False).wait_for(timeout=30_000)
    _settle(page)
    page.screenshot(path=str(out / "compare.png"))


def optimal_search(app: Any, page: Any, out: Path) -> None:
    """Optimal (A*): the closed set part-way through its growth, before the path appears."""
    app.ctrl.set_algorithm("optimal")
    page.get_by_role("tab", name="Plan").click()
    page.get_by_role("button", name="Step", exact=True).click()  # a paused run: each Step shows one more frame
    _wait(lambda: app.ctrl.view().run.frontier is not None)
    for _ in range(14):
        page.get_by_role("button", name="Step", exact=True).click()
    from app.session.runs import FRONTIER_FRAMES
    from planner.algorithms.optimal import shortest_path

    closed = len(shortest_path(app.ctrl.grid).expanded)
    _wait(lambda: len(app.ctrl.view().run.frontier) == closed * 15 // FRONTIER_FRAMES)
    _settle(page)
    page.screenshot(path=str(out / "optimal_search.png"))
    app.ctrl.stop()
    app.ctrl.wait_idle(30)


def flight(app: Any, page: Any, out: Path) -> None:
    """The UAV flying the smoothed IACA path, seen by the follow camera."""
    ctrl = app.ctrl
    ctrl.set_algorithm("iaca")
    ctrl.set_speed(math.inf)
    ctrl.start()
    ctrl.wait_idle(60)
    page.get_by_role("tab", name="Fly").click()
    page.get_by_text("Flies the smoothed path of", exact=False).wait_for(timeout=30_000)
    page.get_by_text("Follow camera").click()
    ctrl.flight.set_options(speed=5.0, altitude=2.0)
    page.get_by_role("button", name="Fly", exact=True).click()
    _wait(lambda: ctrl.flight.view().path is not None and ctrl.flight.view().playing)
    length = ctrl.flight.view().path.length
    _wait(lambda: ctrl.flight.view().distance >= 0.42 * length)
    page.get_by_role("button", name="Pause", exact=True).click()
    _settle(page)
    page.screenshot(path=str(out / "flight.png"))
    page.get_by_text("Follow camera").click()


def explain(app: Any, page: Any, out: Path) -> None:
    """Explain mode: IACA paused after 5 iterations, the next iteration's best ant a few decisions into its walk."""
    ctrl = app.ctrl
    ctrl.load_bundled("classic_matlab_aco_20x20_G")
    ctrl.set_algorithm("iaca")
    page.get_by_role("tab", name="Plan").click()

    def paused_before(iteration: int) -> bool:
        state = ctrl.runner.between_iterations()
        return state is not None and state.next_iteration == iteration

    for it in range(2, 7):
        ctrl.step()
        _wait(lambda: paused_before(it))  # noqa: B023 - waited on at once
    page.get_by_text("Explain the next iteration", exact=True).first.click()  # open the folder
    page.get_by_role("button", name="Explain the next iteration").click()
    view = next(iter(app.views.values()))
    _wait(lambda: view.explain.explanation is not None)
    for i in range(6):
        page.get_by_role("button", name="Next step").click()
        _wait(lambda: view.explain.cursor == i + 1)  # noqa: B023 - waited on at once
    page.get_by_text("Step 7 of", exact=False).first.wait_for(timeout=30_000)
    page.locator("table").filter(has_text="p (eq. 2)").scroll_into_view_if_needed()
    import numpy as np  # a close view of the ant's cell, so its labels read (right of it: the panel)

    grid, cell = ctrl.grid, view.explain.explanation.walk.step(view.explain.cursor).cell
    x, y = grid.world(np.array([cell]))[0]
    r = grid.cell_size
    look_at = np.array([x + 2.2 * r, y - 0.5 * r, 0.0])
    with view.client.atomic():
        view.client.camera.look_at = look_at
        view.client.camera.position = look_at + np.array([0.0, -4.0 * r, 6.5 * r])
    page.mouse.move(5, 5)  # no tooltip left over from the last click
    _settle(page)
    page.screenshot(path=str(out / "explain.png"))
    view.explain.close()
    ctrl.stop()
    ctrl.wait_idle(30)


def city3d(app: Any, page: Any, out: Path) -> None:
    """A 3D city (bundled ``city_32x32x8``) with E moved onto a tall roof: IACA's smoothed path climbing to it,
    the UAV half-way along, the pheromone per column on the ground."""
    import numpy as np

    ctrl = app.ctrl
    ctrl.load_bundled("city_32x32x8")
    grid = ctrl.grid
    h = np.where(grid.heights < grid.levels, grid.heights, -1)
    h[: grid.rows * 2 // 3, :] = -1  # a roof in the far (bottom-right) third, so the path climbs on its way there
    h[:, : grid.cols * 2 // 3] = -1
    r, c = (int(v) for v in np.unravel_index(int(np.argmax(h)), h.shape))
    ctrl.set_tool_settings(level=int(h[r, c]))
    ctrl.set_goal((r, c))
    ctrl.set_algorithm("iaca")
    ctrl.set_speed(math.inf)
    ctrl.start()
    ctrl.wait_idle(120)
    page.get_by_role("tab", name="Fly").click()
    page.get_by_text("Flies the smoothed path of", exact=False).wait_for(timeout=30_000)
    ctrl.flight.set_options(speed=6.0)
    page.get_by_role("button", name="Fly", exact=True).click()
    _wait(lambda: ctrl.flight.view().path is not None and ctrl.flight.view().playing)
    length = ctrl.flight.view().path.length
    _wait(lambda: ctrl.flight.view().distance >= 0.6 * length)
    page.get_by_role("button", name="Pause", exact=True).click()
    ctrl.set_tool("height")
    page.get_by_role("tab", name="Map").click()
    page.get_by_text("Start/goal level").first.scroll_into_view_if_needed()
    _settle(page)
    page.screenshot(path=str(out / "city3d.png"))
    ctrl.set_tool("obstacle")
    ctrl.flight.reset()


def classroom(browser: Any, out: Path) -> None:
    """A student's browser following the presenter's IACA run (private sessions, presenter broadcasting)."""
    from app.web.server import start_app
    from planner.maps.mapfile import load_map

    server, app = start_app(
        load_map("project_30x30_blocks"), host="127.0.0.1", port=0, sessions="private", presenter_port=0
    )
    try:
        assert app.presenter_server is not None
        teacher = _open(browser, f"http://127.0.0.1:{app.presenter_server.get_port()}/")
        _wait(lambda: any(k[0] for k in app.views))
        presenter = next(v for k, v in app.views.items() if k[0])
        student = _open(browser, f"http://127.0.0.1:{server.get_port()}/")
        _wait(lambda: len(app.views) == 2)
        presenter.own.set_speed(8.0)
        presenter.own.set_param("iaca", "iterations", 400)
        presenter.own.start()
        teacher.get_by_text("Broadcast to every browser").click()
        student.get_by_text("Following the presenter").wait_for(timeout=30_000)
        student.get_by_role("tab", name="Plan").click()
        _wait(lambda: len(presenter.own.view().run.best_so_far) >= 30)
        _settle(student)
        student.screenshot(path=str(out / "classroom.png"))
        presenter.own.stop()
        teacher.close()
        student.close()
    finally:
        app.close()
        server.stop()
        if app.presenter_server is not None:
            app.presenter_server.stop()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.cli.screenshots", description=__doc__.splitlines()[0])
    parser.add_argument("outdir", type=Path)
    parser.add_argument("--only", nargs="+", metavar="NAME", help="take only these (e.g. city3d classroom)")
    args = parser.parse_args(argv)
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("app.cli.screenshots needs the playwright package: pip install -e '.[test]'", file=sys.stderr)
        return 2
    if not Path(CHROMIUM).exists():
        print(f"app.cli.screenshots needs Chromium at {CHROMIUM} (apt-get install chromium)", file=sys.stderr)
        return 2
    from app.web.server import start_app
    from planner.maps.mapfile import DEFAULT_MAP, load_map
    from planner.warmup import warm_up

    warm_up()
    args.outdir.mkdir(parents=True, exist_ok=True)
    server, app = start_app(load_map(DEFAULT_MAP), host="127.0.0.1", port=0, sessions="shared")
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
            page = _open(browser, f"http://127.0.0.1:{server.get_port()}/")
            for shot in (map_editing, painted_maze, run_heatmap, compare, optimal_search, flight, explain, city3d):
                if args.only and shot.__name__ not in args.only:
                    continue
                shot(app, page, args.outdir)
                print(f"wrote {args.outdir / (shot.__name__ + '.png')}", flush=True)
            if not args.only or "classroom" in args.only:
                classroom(browser, args.outdir)
                print(f"wrote {args.outdir / 'classroom.png'}", flush=True)
            browser.close()
    finally:
        app.close()
        server.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
