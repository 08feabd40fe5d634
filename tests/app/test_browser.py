"""The real app in headless Chromium (Debian's /usr/bin/chromium driven by the playwright package).

Each test starts the real server on a free port with a small map and drives
it with mouse clicks on the WebGL canvas (cell centres projected with the
camera the browser reports), GUI controls, downloads and uploads. Waits are on
state (the server's, or the page's), never fixed sleeps.
"""

from __future__ import annotations

import io
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from planner.grid import Grid
from planner.mapfile import MapFile, parse_map_json

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
]
VIEWPORT = {"width": 960, "height": 640}

pytestmark = [
    pytest.mark.browser,
    pytest.mark.xdist_group("browser"),
    pytest.mark.skipif(not CHROMIUM.exists(), reason="needs Debian's Chromium at /usr/bin/chromium (apt-get install chromium)"),
]

sync_api = pytest.importorskip("playwright.sync_api", reason="needs the playwright Python package")


def tiny_map() -> MapFile:
    """8 x 10 cells with a short wall, start bottom-left, goal top-right."""
    occ = np.zeros((8, 10), dtype=bool)
    occ[2:6, 5] = True
    return MapFile.from_grid(Grid(occ, (7, 0), (0, 9)), name="tiny")


def wait_for(predicate: Callable[[], bool], timeout: float = 30.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} not reached within {timeout} s")
        time.sleep(0.02)


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=FLAGS)
        yield b
        b.close()


@pytest.fixture
def app() -> Iterator[Any]:
    from app.server import start_app

    server, application = start_app(tiny_map(), host="127.0.0.1", port=0)
    yield application
    application.close()
    server.stop()


class Page:
    """One browser tab on the app, with the viser client it became."""

    def __init__(self, browser: Any, app: Any) -> None:
        self.app = app
        self.context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        self.page = self.context.new_page()
        self.requests: list[str] = []
        self.page.on("request", lambda r: self.requests.append(r.url))
        before = set(app.server.get_clients())
        self.url = f"http://127.0.0.1:{app.server.get_port()}/"
        self.page.goto(self.url)
        self.page.wait_for_function(
            "() => window.__viserMutable?.nodeRefFromName?.['/map/cells'] !== undefined"
            " && window.__viserTestpoints?.rendererInfo?.render?.frame > 2",
            timeout=60_000,
        )
        wait_for(lambda: set(app.server.get_clients()) - before, what="the client's connection")
        self.client = app.server.get_clients()[max(set(app.server.get_clients()) - before)]
        wait_for(lambda: self.client.camera.update_timestamp > 0 and self.client.camera.image_width > 0,
                 what="the client's camera")
        notice = self.page.locator("#webgl-software-rendering button")
        if notice.count():
            notice.first.click()

    def close(self) -> None:
        self.context.close()

    def frame(self) -> int:
        return int(self.page.evaluate("() => window.__viserTestpoints.rendererInfo.render.frame"))

    def wait_frames(self, n: int = 3) -> None:
        """Wait until the renderer has drawn ``n`` more frames (so the latest scene is on screen)."""
        start = self.frame()
        self.page.wait_for_function(f"() => window.__viserTestpoints.rendererInfo.render.frame >= {start + n}", timeout=60_000)

    def screen_xy(self, cell: tuple[int, int]) -> tuple[float, float]:
        """Page pixel of a cell's top centre, by the camera the browser reports."""
        from app.screenshots import cell_xy

        return cell_xy(self.app, self.client, cell, VIEWPORT)

    def click_cell(self, cell: tuple[int, int]) -> None:
        """Hover, let the renderer draw (viser picks what is under the pointer per frame), then click."""
        u, v = self.screen_xy(cell)
        self.page.mouse.move(u, v)
        self.wait_frames(2)
        self.page.mouse.click(u, v)

    def pixel(self, cell: tuple[int, int]) -> np.ndarray:
        """Mean RGB of a 5x5 patch around a cell's top centre, from a screenshot."""
        import imageio.v3 as iio

        u, v = self.screen_xy(cell)
        img = iio.imread(io.BytesIO(self.page.screenshot()))[..., :3].astype(float)
        r, c = int(round(v)), int(round(u))
        return img[r - 2 : r + 3, c - 2 : c + 3].reshape(-1, 3).mean(axis=0)

    def choose(self, label: str, option: str) -> None:
        self.page.get_by_label(label).click()
        self.page.get_by_role("option", name=option, exact=True).click()

    def tab(self, name: str) -> None:
        self.page.get_by_role("tab", name=name).click()

    def download_map(self) -> MapFile:
        with self.page.expect_download(timeout=30_000) as info:
            self.page.get_by_role("button", name="Download map (JSON)").click()
        return parse_map_json(Path(info.value.path()).read_bytes())


@pytest.fixture
def open_page(browser: Any, app: Any) -> Iterator[Callable[[], Page]]:
    pages: list[Page] = []

    def make() -> Page:
        pages.append(Page(browser, app))
        return pages[-1]

    yield make
    for p in pages:
        p.close()


def red_mask(png: bytes) -> np.ndarray:
    """Pixels of the best-so-far red (#e61e28; lines are unlit): strongly red, little green or blue."""
    import imageio.v3 as iio

    img = iio.imread(io.BytesIO(png))[..., :3].astype(int)
    return (img[..., 0] > 170) & (img[..., 1] < 80) & (img[..., 2] < 90)


def red_pixels(png: bytes) -> int:
    return int(red_mask(png).sum())


def red_extent(png: bytes) -> int:
    """Rightmost column holding red (-1 if none): how far the best-so-far curve reaches."""
    cols = np.flatnonzero(red_mask(png).any(axis=0))
    return int(cols.max()) if len(cols) else -1


# The convergence chart as the browser holds it (viser's uPlot test hook): its point count and its box on the page.
CHART = """() => {
    const charts = Object.values(window.__viserTestpoints?.uplots ?? {});
    const c = charts.find((t) => t.chart.series[1]?.label === "best so far");
    if (!c) return null;
    const r = c.chart.root.getBoundingClientRect();
    return {n: c.chart.data[0].length, x: r.x, y: r.y, width: r.width, height: r.height};
}"""


def chart_points(p: Page, at_least: int) -> tuple[int, int]:
    """Wait until the browser's convergence chart holds ``at_least`` points; return them and the red curve's reach."""
    p.page.wait_for_function(f"() => (({CHART})()?.n ?? 0) >= {at_least}", timeout=60_000)
    p.wait_frames()
    box = p.page.evaluate(CHART)
    clip = {k: box[k] for k in ("x", "y", "width", "height")}
    return int(box["n"]), red_extent(p.page.screenshot(clip=clip))


def test_page_loads_and_the_grid_renders(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    assert p.page.get_by_text("tiny", exact=False).first.is_visible()
    free, wall = p.pixel((7, 2)), p.pixel((3, 5))
    assert free.mean() > wall.mean() + 25  # light tile vs the top of a dark obstacle box
    outside = [u for u in p.requests if not u.startswith((p.url, "blob:", "data:"))]
    assert outside == []  # the app makes no outside requests


def test_a_click_on_a_free_cell_makes_it_an_obstacle(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    cell = (6, 2)
    assert not app.ctrl.grid.occupancy[cell]
    before = p.pixel(cell)
    p.click_cell(cell)
    wait_for(lambda: bool(app.ctrl.grid.occupancy[cell]), what="the obstacle in the server's map")
    p.wait_frames()
    assert p.pixel(cell).mean() < before.mean() - 25  # the browser now draws a dark box there
    assert p.download_map().to_grid().occupancy[cell]


def test_start_and_goal_move_by_clicking(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    p.choose("Click tool", "Set start")
    wait_for(lambda: app.ctrl.view().tool == "start", what="the start tool")
    p.click_cell((6, 1))
    wait_for(lambda: app.ctrl.grid.start == (6, 1), what="the new start")
    p.page.get_by_text("S [6, 1]").wait_for(timeout=30_000)
    p.choose("Click tool", "Set goal")
    wait_for(lambda: app.ctrl.view().tool == "goal", what="the goal tool")
    p.click_cell((1, 8))
    wait_for(lambda: app.ctrl.grid.goal == (1, 8), what="the new goal")
    p.page.get_by_text("E [1, 8]").wait_for(timeout=30_000)
    p.click_cell((3, 5))  # an obstacle: refused, with a notification
    p.page.get_by_text("Edit refused").wait_for(timeout=30_000)
    assert app.ctrl.grid.goal == (1, 8)


def test_a_run_shows_a_path_and_a_growing_convergence_chart(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    app.ctrl.set_speed(6.0)  # slow enough to see the chart grow
    app.ctrl.set_param("iaca", "iterations", 40)
    p.tab("Plan")
    red_before = red_pixels(p.page.screenshot())
    p.page.get_by_role("button", name="Run", exact=True).click()
    early_n, early = chart_points(p, at_least=3)
    late_n, late = chart_points(p, at_least=12)
    assert late_n > early_n and late > early >= 0  # the best-so-far curve grows to the right
    visible = p.page.evaluate("() => window.__viserMutable.nodeRefFromName['/plan/best']?.visible === true")
    assert visible and red_pixels(p.page.screenshot()) > red_before + 50  # the red best path is on the map
    app.ctrl.stop()


def test_the_download_equals_the_map_the_server_holds(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    app.ctrl.random_obstacles(0.2, seed=5)
    app.ctrl.set_rule("no-corner-cut")
    got = p.download_map()
    held = app.ctrl.view().map
    assert got == MapFile.from_grid(held.grid, name=held.name)


def test_a_malformed_upload_shows_an_error_and_leaves_the_map(app: Any, open_page: Callable[[], Page]) -> None:
    p = open_page()
    before = app.ctrl.view().map
    p.page.locator("input[type=file]").first.set_input_files(
        files=[{"name": "broken.json", "mimeType": "application/json", "buffer": b'{"format": "uav-aco-map", "rows": 8,'}]
    )
    p.page.get_by_text("Upload refused").wait_for(timeout=30_000)
    p.page.get_by_text("not valid JSON", exact=False).first.wait_for(timeout=30_000)
    assert app.ctrl.view().map is before


def test_a_second_browser_sees_an_edit_made_in_the_first(app: Any, open_page: Callable[[], Page]) -> None:
    first, second = open_page(), open_page()
    cell = (6, 3)
    count = int(app.ctrl.grid.occupancy.sum())
    before = second.pixel(cell)
    first.click_cell(cell)
    second.page.get_by_text(f"{count + 1} obstacles").wait_for(timeout=30_000)
    second.wait_frames()
    assert second.pixel(cell).mean() < before.mean() - 25


def test_a_browser_that_joins_mid_run_sees_the_current_state(app: Any, open_page: Callable[[], Page]) -> None:
    app.ctrl.set_speed(4.0)
    app.ctrl.set_param("iaca", "iterations", 60)
    app.ctrl.toggle_obstacle((6, 4))  # an edit made before the newcomer arrives
    app.ctrl.start()
    wait_for(lambda: len(app.ctrl.view().run.best_so_far) >= 4, what="a few iterations of the run")
    late = open_page()
    late.tab("Plan")
    n, reach = chart_points(late, at_least=4)  # the chart already holds the iterations run so far
    assert n >= 4 and reach >= 0
    assert late.page.evaluate("() => window.__viserMutable.nodeRefFromName['/plan/best']?.visible === true")
    late.page.get_by_text(f"{int(app.ctrl.grid.occupancy.sum())} obstacles").wait_for(timeout=30_000)
    assert app.ctrl.view().run.active  # it joined while the run was still going
    app.ctrl.stop()
