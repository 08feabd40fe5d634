"""``uav-aco swarm``: its JSON, agents from a map file, a MAPF scenario or at random, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.cli.main import main
from planner.maps.mapfile import MapError, load_map, parse_map_json, scenario_agents
from planner.swarm import Agent, check_plan

DATA = Path(__file__).resolve().parents[2] / "data" / "movingai"
KEYS = {
    "solver",
    "agents",
    "solved",
    "paths",
    "sum_of_costs",
    "makespan",
    "lengths",
    "conflicts",
    "elapsed_s",
    "expanded",
}


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("solver", ["prioritized", "cbs", "aco"])
def test_swarm_json_on_a_mapf_scenario(capsys: pytest.CaptureFixture[str], solver: str) -> None:
    code, out, err = run(
        capsys,
        "swarm",
        str(DATA / "maze-32-32-2.map"),
        "--scen",
        str(DATA / "maze-32-32-2-random-1.scen"),
        "--agents",
        "6",
        "--solver",
        solver,
        "--json",
    )
    assert code == 0, err
    d = json.loads(out)
    assert set(d) >= KEYS and d["solver"] == solver and d["solved"] and d["rule"] == "4"
    scen = (DATA / "maze-32-32-2-random-1.scen").read_text().splitlines()[1:7]
    for agent, line in zip(d["agents"], scen):  # the first K lines, x = column and y = row
        f = line.split("\t")
        assert agent["start"] == [int(f[5]), int(f[4])] and agent["goal"] == [int(f[7]), int(f[6])]
    assert [p[0] for p in d["paths"]] == [a["start"] for a in d["agents"]]
    assert [p[-1] for p in d["paths"]] == [a["goal"] for a in d["agents"]]
    grid = load_map(str(DATA / "maze-32-32-2.map")).to_grid("4")
    check = check_plan(grid, [a["start"] for a in d["agents"]], [a["goal"] for a in d["agents"]], d["paths"], 0.5)
    assert check.ok and d["conflicts"] == []
    assert d["sum_of_costs"] == check.sum_of_costs == sum(len(p) - 1 for p in d["paths"])
    assert d["makespan"] == check.makespan and d["lengths"] == [round(x, 6) for x in check.lengths]
    assert d["smoothed"]["min_separation"] > 0 and len(d["smoothed"]["collision_free"]) == 6


def test_cbs_is_no_worse_than_the_others_and_the_summary_reads(capsys: pytest.CaptureFixture[str]) -> None:
    socs = {}
    for solver in ("cbs", "prioritized", "aco"):
        code, out, _ = run(capsys, "swarm", "--agents", "5", "--seed", "2", "--solver", solver, "--json")
        assert code == 0
        socs[solver] = json.loads(out)["sum_of_costs"]
    assert socs["cbs"] <= min(socs["prioritized"], socs["aco"])
    code, out, _ = run(capsys, "swarm", "--agents", "5", "--seed", "2")
    assert code == 0
    assert "cbs on classic_matlab_aco_20x20_G (20x20, rule corner), 5 agents" in out
    assert f"sum of costs     {socs['cbs']}" in out and "min separation" in out


def test_swarm_on_a_3d_map_with_downwash(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "swarm", "city_32x32x8", "--agents", "4", "--downwash", "2", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["downwash"] == 2.0 and all(len(c) == 3 for p in d["paths"] for c in p)


def test_agents_from_the_map_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    m = json.loads(load_map("classic_matlab_aco_20x20_G").to_json())
    m["agents"] = [
        {"name": "red", "start": [0, 0], "goal": [19, 19]},
        {"name": "blue", "start": [19, 0], "goal": [0, 19]},
    ]
    f = tmp_path / "two.json"
    f.write_text(json.dumps(m))
    code, out, _ = run(capsys, "swarm", str(f), "--json")
    assert code == 0
    d = json.loads(out)
    assert [a["name"] for a in d["agents"]] == ["red", "blue"] and d["solved"]
    code, _, err = run(capsys, "swarm", str(f), "--agents", "3")
    assert code == 2 and "--agents 3: the map has 2 agents" in err


@pytest.mark.parametrize(
    ("agents", "message"),
    [
        (
            [{"name": "a", "start": [0, 0], "goal": [19, 19]}, {"name": "b", "start": [0, 0], "goal": [19, 18]}],
            "agents[1] (b).start [0, 0] is also a's start: two agents on one start",
        ),
        ([{"name": "a", "start": [0, 0], "goal": [0, 7]}], "agents[0] (a).goal [0, 7] is on an obstacle"),
        ([{"name": "a", "start": [0, 0]}], "agents[0].goal must be [row, col] (integers)"),
        ([{"name": "a", "start": [0, 0], "goal": [19, 19], "speed": 3}], "agents[0]: unknown field 'speed'"),
        (
            [{"name": "a", "start": [0, 0], "goal": [19, 19]}, {"name": "a", "start": [1, 0], "goal": [19, 18]}],
            "agents[1].name 'a' is also agent 0's",
        ),
        ([{"name": "a", "start": [True, 0], "goal": [19, 19]}], "agents[0].start must be [row, col] (integers)"),
    ],
)
def test_bad_agents_in_a_map_file_get_one_line_and_status_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], agents: list[dict[str, object]], message: str
) -> None:
    m = json.loads(load_map("classic_matlab_aco_20x20_G").to_json())
    m["agents"] = agents
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(m))
    code, out, err = run(capsys, "swarm", str(f))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and message in err, err


def test_bad_command_line_input_gets_one_line_and_status_2(capsys: pytest.CaptureFixture[str]) -> None:
    scen = str(DATA / "maze-32-32-2-random-1.scen")
    cases = [
        (["swarm", str(DATA / "maze-32-32-2.map"), "--scen", scen, "--agents", "5000"], "--agents 5000: "),
        (["swarm", "--agents", "300"], "--agents must be from 1 to 256"),
        (
            ["swarm", str(DATA / "empty-32-32.map"), "--scen", str(DATA / "Berlin_1_256-random-1.scen")],
            "the scenario is for a 256x256 map",
        ),
        (["swarm", "--agents", "0"], "argument --agents: must be at least 1"),
        (["swarm", "--separation", "nan"], "argument --separation"),
        (["swarm", "--downwash", "0.5"], "--downwash must be at least 1"),
        (["swarm", "--solver", "magic"], "argument --solver: invalid choice"),
        (["swarm", "--scen", "/nonexistent.scen"], "--scen /nonexistent.scen: no such file"),
        (["swarm", "--time-limit", "-1"], "argument --time-limit"),
    ]
    for argv, message in cases:
        code, out, err = run(capsys, *argv)
        assert code == 2, argv
        assert out == "" and err.count("\n") == 1 and message in err, (argv, err)


def test_k_larger_than_the_free_cells_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "tiny.json"
    f.write_text(
        json.dumps(
            {
                "format": "uav-aco-map",
                "version": 1,
                "name": "tiny",
                "rows": 2,
                "cols": 3,
                "start": [0, 0],
                "goal": [0, 2],
                "grid": ["000", "010"],
            }
        )
    )
    code, _, err = run(capsys, "swarm", str(f), "--agents", "3")
    assert code == 2 and "--agents 3: the map has 5 free cells, fewer than 2 x 3" in err


def test_not_solved_in_the_limit_is_status_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "line.json"
    f.write_text(
        json.dumps(
            {
                "format": "uav-aco-map",
                "version": 1,
                "name": "line",
                "rows": 1,
                "cols": 3,
                "rule": "4",
                "start": [0, 0],
                "goal": [0, 2],
                "grid": ["000"],
                "agents": [
                    {"name": "a", "start": [0, 0], "goal": [0, 2]},
                    {"name": "b", "start": [0, 2], "goal": [0, 0]},
                ],
            }
        )
    )
    code, out, _ = run(capsys, "swarm", str(f), "--time-limit", "0.5", "--json")
    d = json.loads(out)
    assert code == 1 and not d["solved"] and d["paths"] == [] and d["sum_of_costs"] is None
    assert "not solved in the limit" in d["message"]


def test_scenario_agents_and_the_map_file_round_trip() -> None:
    grid = load_map(str(DATA / "room-32-32-4.map")).to_grid("4")
    text = (DATA / "room-32-32-4-random-1.scen").read_text()
    agents = scenario_agents(text, 10, grid, "room.scen")
    assert len(agents) == 10 and len({a.start for a in agents}) == 10
    with pytest.raises(MapError, match=r"room.scen has \d+ problems"):
        scenario_agents(text, 100_000, grid, "room.scen")
    m = load_map("classic_matlab_aco_20x20_G")
    assert parse_map_json(m.with_agents(()).to_json()).to_json() == m.to_json()  # no agents: the file as it was
    two = (Agent("p", (0, 0), (19, 19)), Agent("q", (19, 0), (0, 19)))
    assert parse_map_json(m.with_agents(two).to_json()).swarm_agents == two
