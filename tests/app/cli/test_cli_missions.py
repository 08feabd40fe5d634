"""``uav-aco convert`` of real buildings and ``uav-aco plan --export``: what they write, and one line for bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavwp

from app.cli.main import main
from planner.maps.mapfile import load_map

ROOT = Path(__file__).resolve().parents[3]
HELSINKI = ROOT / "docs" / "examples" / "helsinki_buildings.geojson"


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_the_real_sample_converts_to_the_bundled_map_and_reports_the_imputed_share(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "h.json"
    code, _, err = run(
        capsys,
        "convert",
        str(HELSINKI),
        "--cell-size",
        "6",
        "--level-height",
        "3",
        "--name",
        "helsinki_centre",
        "-o",
        str(out),
    )
    assert code == 0, err
    assert "124 buildings, 98.4% of heights imputed (2 from height, 46 from building:levels, 76 default)" in err
    assert f"wrote {out} (136x101x19, origin 60.165071, 24.936835" in err
    made = load_map(str(out))
    assert made.geo_origin is not None and made.to_grid().ndim == 3
    bundled = load_map("helsinki_centre")  # the bundled map is this command's output
    assert made.model_dump() == bundled.model_dump()
    assert oct(out.stat().st_mode & 0o777) != "0o600"  # an ordinary file, not mkstemp's private one


@pytest.mark.parametrize(
    ("content", "flags", "message"),
    [
        ('{"type": "Feature"}', ["--cell-size", "2"], "not a GeoJSON FeatureCollection"),
        ('{"type": "FeatureCollection", "features": []}', ["--cell-size", "2"], "holds no building"),
        (None, [], "--cell-size (metres per cell) is required"),
        (
            None,
            ["--cell-size", "0.5"],
            "the buildings span 1624x1203 cells at --cell-size 0.5, over the map limit of 256",
        ),
        (
            None,
            ["--cell-size", "6", "--scen", str(ROOT / "tests/data/movingai/maze-32-32-2-random-1.scen")],
            "--scen applies to a Moving AI .map only",
        ),
    ],
)
def test_bad_buildings_get_one_line_and_nothing_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str | None, flags: list[str], message: str
) -> None:
    src = HELSINKI
    if content is not None:
        src = tmp_path / "b.geojson"
        src.write_text(content)
    out = tmp_path / "city.json"
    code, stdout, err = run(capsys, "convert", str(src), *flags, "-o", str(out))
    assert code == 2 and stdout == "" and err.count("\n") == 1 and message in err, err
    assert not out.exists() and list(tmp_path.glob(".city.json*")) == []


def test_colliders_csv_converts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "colliders.csv"
    f.write_text(
        "lat0 37.792480, lon0 -122.397450\nposX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ\n10,20,5,2,3,5\n-10,0,2,1,1,2\n"
    )
    code, _, err = run(capsys, "convert", str(f), "--cell-size", "1", "-o", str(tmp_path / "c.json"))
    assert code == 0, err
    m = load_map(str(tmp_path / "c.json"))
    assert m.levels == 12 and np.array(m.heights).max() == 10  # 10 m at 1 m a level, + 2 levels of room
    f.write_text("lat0 37.792480, lon0 -122.397450\nposX,posY,posZ,halfSizeX,halfSizeY,halfSizeZ\n10,20,5\n")
    code, _, err = run(capsys, "convert", str(f), "--cell-size", "1", "-o", str(tmp_path / "d.json"))
    assert code == 2 and "colliders.csv: line 3 has 3 fields" in err and not (tmp_path / "d.json").exists()


def test_plan_exports_a_plan_and_a_waypoints_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    plan_file = tmp_path / "m.plan"
    code, out, err = run(
        capsys, "plan", "helsinki_centre", "-a", "optimal", "--rule", "no-corner-cut", "--export", str(plan_file)
    )
    assert code == 0, err
    assert f"wrote {plan_file} (" in err and "least clearance" in err
    plan = json.loads(plan_file.read_text())
    items = plan["mission"]["items"]
    assert plan["mission"]["vehicleType"] == 2 and plan["mission"]["firmwareType"] == 12
    assert items[0]["command"] == 22 and items[-1]["command"] == 21
    wpl = tmp_path / "m.waypoints"
    code, _, err = run(
        capsys,
        "plan",
        "--seed",
        "1",
        "--origin",
        "60.1699,24.9384",
        "--altitude",
        "15",
        "--firmware",
        "ardupilot",
        "--end",
        "rtl",
        "--export",
        str(wpl),
    )
    assert code == 0, err
    loader = mavwp.MAVWPLoader()
    n = loader.load(str(wpl))
    assert n >= 4 and loader.wp(n - 1).command == 20
    assert all(loader.wp(i).z == pytest.approx(15.0) for i in range(1, n - 1) if loader.wp(i).command == 16)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (
            ["plan", "--seed", "1", "--export", "{d}/m.plan"],
            'the map classic_matlab_aco_20x20_G has no "origin"; give --origin',
        ),
        (["plan", "--origin", "95,0", "--export", "{d}/m.plan"], "argument --origin: lat 95.0 is out of range"),
        (["plan", "--origin", "60,24", "--export", "{d}/m.kml"], "the file must end in .plan"),
        (["plan", "--origin", "60,24"], "--origin applies to --export only"),
        (
            ["plan", "city_32x32x8", "--origin", "60,24", "--altitude", "5", "--export", "{d}/m.plan"],
            "--altitude applies to a map of one level",
        ),
        (
            [
                "plan",
                "movingai_maze-32-32-2",
                "-a",
                "baca",
                "--ants",
                "1",
                "--iterations",
                "1",
                "--origin",
                "60,24",
                "--export",
                "{d}/m.plan",
            ],
            "the run found no path, so there is no flight to export",
        ),
    ],
)
def test_bad_exports_get_one_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    code, out, err = run(capsys, *[a.format(d=tmp_path) for a in argv])
    assert code == 2 and out == "" and err.count("\n") == 1 and message in err, err
    assert list(tmp_path.iterdir()) == []
