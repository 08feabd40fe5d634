"""Write static_maps/movingai_*.json from tests/data/movingai: `.venv/bin/python tests/data/make_movingai_static_maps.py` from the repo root."""
from pathlib import Path
from planner.mapfile import MapFile, movingai_to_mapfile, parse_scenario_line
from planner.optimal import shortest_path

SRC = Path("tests/data/movingai")
MAPS = [  # (map file, scenario file, kind)
    ("maze-32-32-2.map", "maze-32-32-2-random-1.scen", "A 32x32 maze with corridors 2 cells wide (Moving AI MAPF benchmark)"),
    ("room-32-32-4.map", "room-32-32-4-random-1.scen", "A 32x32 map of 3x3-cell rooms joined by doors (Moving AI MAPF benchmark)"),
    ("random-32-32-20.map", "random-32-32-20-random-1.scen", "A 32x32 map with 20% random obstacles (Moving AI MAPF benchmark)"),
    ("arena.map", "arena.map.scen", "The 49x49 Dragon Age: Origins map arena (Moving AI 2D dao set)"),
]
for map_name, scen_name, kind in MAPS:
    text = (SRC / scen_name).read_text()
    rows = [ln for ln in text.replace("\r\n", "\n").split("\n")[1:] if ln.strip()]
    opts = [float(r.split("\t")[8]) for r in rows]
    index = max(range(len(rows)), key=lambda i: (opts[i], i))  # longest; the last of equals
    start, goal, opt = parse_scenario_line(text, index)
    stem = Path(map_name).stem
    source = (f"Moving AI Lab grid benchmarks (N. R. Sturtevant, 'Benchmarks for Grid-Based Pathfinding', "
              f"IEEE TCIAIG 4(2):144-148, 2012; https://movingai.com/benchmarks/): {map_name}, "
              f"start/goal from {scen_name} line {index + 2} (problem {index}, 0-based), the longest problem of that file")
    mf = movingai_to_mapfile((SRC / map_name).read_bytes(), f"movingai_{stem}", text, index, source)
    desc = (f"{kind}. Start and goal of the benchmark problem with the longest optimal path: "
            f"{opt} under the Moving AI rule no-corner-cut (8-connected, no corner cutting).")
    mf = MapFile.model_validate({**mf.model_dump(), "description": desc})
    res = shortest_path(mf.to_grid())
    tol = 0.5 * 10.0 ** -len(rows[index].split("\t")[8].split(".")[1]) + 1e-6
    assert abs(res.length - opt) <= tol, (map_name, res.length, opt)
    Path("static_maps", f"movingai_{stem}.json").write_text(mf.to_json())
    print(f"movingai_{stem}.json: line {index + 2}, start {start}, goal {goal}, optimal {opt}, A* {res.length:.6f}")
