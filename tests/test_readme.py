"""README.md's commands, run as written.

Every line of every fenced code block of README.md that has no language (the shell blocks) is a
command; they are read from README.md when the tests are collected, so changing the README
changes what runs. Each distinct command runs through bash, verbatim, with a timeout, in a
scratch folder that holds symlinks to the repository's files (``.venv``, ``Makefile``,
``docs/``, ``tests/``, ...), so that what the commands write (``run.json``, ``maze.json``,
``bench_out/``) lands there and never in the tree. It must exit 0; :func:`check_output` then
checks what it printed or wrote, by the command's own arguments (parsed with the console
script's own parser).

Exceptions, each for a reason:

* ``make test`` would run this suite again, from inside itself. ``make -n test`` must show
  what the README says it does: Debian's chromium, ruff (lint and format check), mypy over ``planner`` and
  ``app``, pytest.
* ``make bench`` and ``make results`` take many minutes, and ``make results`` rewrites
  ``docs/RESULTS.md`` in the tree. ``make -n`` must show ``benchmarks.run`` and
  ``uav-aco results``, and that recipe line, run with ``--help``, must exit 0. Any other
  ``make`` target but ``serve`` gets the same dry run.
* ``make serve``, ``uav-aco serve ...`` and ``docker run ...`` serve until Ctrl-C. Each is
  started verbatim; it must print its URL (and the presenter's) and answer an HTTP request
  there with the app's page, then it gets SIGINT, as from Ctrl-C, and must stop, saying so,
  without a traceback. ``make serve`` runs only when make would not reinstall first
  (``make -q .venv/.installed``): a reinstall from the scratch folder would point the editable
  install at it. Under ``make test`` the install is always current, so it runs there.
* ``docker ...`` needs a container engine: skipped when ``docker info`` fails (none runs on
  the development machines). Where one answers, it runs in the repository itself, since a
  build context does not follow symlinks.
* ``--dask tcp://HOST:8786``: HOST is the reader's scheduler. The test starts a local Dask
  scheduler with one in-process worker and puts its address in place of ``tcp://HOST:8786``;
  the rows must equal those of the same ``bench`` run without Dask (README: "identical rows").

The README's arguments are small on purpose (the whole file runs in well under a minute on
the 2-core development machine); its text says how to get the paper's full settings.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import queue
import re
import shlex
import shutil
import signal
import subprocess
import threading
import time
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
SHELL_LANGUAGES = ("", "sh", "bash", "shell", "console")
LINKED = (
    "app",
    "planner",
    "static_maps",
    "docs",
    "tests",
    "benchmarks",
    "Makefile",
    "pyproject.toml",
    "README.md",
    "Dockerfile",
    ".venv",
)
"""What the scratch folder links to (never an output name such as bench_out)."""
TIMEOUT_S = 120.0
SERVER_START_S = 90.0

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("readme")]


def fenced_blocks(text: str) -> Iterator[tuple[str, str]]:
    """``(language, body)`` of every fenced code block."""
    for m in re.finditer(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", text, re.S | re.M):
        yield m.group(1).strip(), m.group(2)


def readme_commands() -> list[str]:
    """Every distinct line of README.md's shell blocks, in order."""
    lines = [
        line.strip()
        for lang, body in fenced_blocks(README.read_text())
        if lang in SHELL_LANGUAGES
        for line in body.splitlines()
    ]
    distinct: dict[str, str] = {}  # the same command with another comment runs once
    for line in lines:
        if line and not line.startswith("#"):
            distinct.setdefault(shlex.join(shlex.split(line, comments=True)), line)
    return list(distinct.values())


COMMANDS = readme_commands()


def words(command: str) -> list[str]:
    """The command's words, without its comment and without a redirection (``> file``) and what follows."""
    out = []
    for w in shlex.split(command, comments=True):
        if w in (">", ">>", "|", "&&", ";"):
            break
        out.append(w)
    return out


def redirect_target(command: str) -> str | None:
    ws = shlex.split(command, comments=True)
    return ws[ws.index(">") + 1] if ">" in ws else None


def cli_args(command: str) -> argparse.Namespace | None:
    """The parsed arguments of a ``.../uav-aco ...`` command (None for any other)."""
    ws = words(command)
    if not ws or not ws[0].endswith("uav-aco"):
        return None
    from app.cli.main import build_parser

    return build_parser().parse_args(ws[1:])


def kind(command: str) -> str:
    ws = words(command)
    if ws[0] == "docker":
        return "docker-server" if ws[1:2] == ["run"] else "docker"
    if ws[0] == "make":
        return "server" if "serve" in ws[1:] else "make-dry"
    if cli_args(command) is not None and cli_args(command).command == "serve":  # type: ignore[union-attr]
        return "server"
    if "tcp://HOST:" in command:
        return "dask"
    return "run"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder whose entries link to the repository's: commands read the tree and write here."""
    path = tmp_path_factory.mktemp("readme")
    for name in LINKED:
        if (ROOT / name).exists():
            (path / name).symlink_to(ROOT / name)
    return path


RECORDED: dict[tuple[Any, ...], list[dict[str, str]]] = {}
"""Rows of the bench runs so far, by what determines them (for the Dask comparison)."""


def bench_key(args: argparse.Namespace) -> tuple[Any, ...]:
    return (tuple(args.maps), args.algorithms, args.runs, args.seed, args.iterations, args.rule, args.functions)


def bench_rows(path: Path) -> list[dict[str, str]]:
    """runs.csv without the timing column (the one thing that may differ between two identical runs)."""
    return [{k: v for k, v in row.items() if k != "time_s"} for row in csv.DictReader(path.open())]


# Under `make test` the suite inherits make's variables; a nested make would then print "make[1]: Entering
# directory" lines and take the outer make's flags. The README's commands are run as a user types them.
_MAKE_VARS = ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES", "MAKE_TERMOUT", "MAKE_TERMERR")
USER_ENV = {k: v for k, v in os.environ.items() if k not in _MAKE_VARS}


def run(command: str, cwd: Path, timeout: float = TIMEOUT_S) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["bash", "-c", command], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=USER_ENV
    )


def check_exit(proc: subprocess.CompletedProcess[str], command: str) -> None:
    assert proc.returncode == 0, f"{command!r} exited {proc.returncode}:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]


def check_output(command: str, proc: subprocess.CompletedProcess[str], cwd: Path) -> None:
    """What a command of the README must have printed or written, by its own arguments."""
    from planner.maps.mapfile import load_map

    args = cli_args(command)
    if args is None:
        return
    if args.command == "plan" and args.run is not None:  # a replay: the run file names map, algorithm and seed
        from planner.runfile import parse_run_json

        rf = parse_run_json((cwd / args.run).read_bytes())
        assert proc.stdout.splitlines()[0].startswith(f"{rf.algorithm} on {rf.mapfile.name} ("), proc.stdout
        assert "\nreproduced: " in proc.stdout and "(same as the run file)" in proc.stdout, proc.stdout
    elif args.command == "plan":
        from planner.maps.mapfile import DEFAULT_MAP

        # map, --algorithm and --seed parse as None when not given (so that --run can refuse them): the defaults
        args.map = args.map or DEFAULT_MAP
        args.algorithm = args.algorithm or "iaca"
        args.seed = 0 if args.seed is None else args.seed
        ref = args.map if not (cwd / args.map).is_file() else str(cwd / args.map)
        name = load_map(ref).name
        if args.save_run is not None:
            from planner.runfile import parse_run_json

            rf = parse_run_json((cwd / args.save_run).read_bytes())
            assert (rf.algorithm, rf.mapfile.name, rf.seed) == (args.algorithm, name, args.seed)
            assert f"wrote {args.save_run}" in proc.stderr
        target = redirect_target(command)
        if getattr(args, "export", None) is not None:
            text = (cwd / args.export).read_text()
            assert f"wrote {args.export} (" in proc.stderr, proc.stderr
            if args.export.suffix == ".plan":
                plan = json.loads(text)
                assert plan["fileType"] == "Plan" and plan["mission"]["vehicleType"] == 2
                assert plan["mission"]["items"][0]["command"] == 22
            else:
                assert text.startswith("QGC WPL 110\n"), text[:40]
        if args.json:
            d = json.loads((cwd / target).read_text() if target else proc.stdout)
            assert (d["algorithm"], d["map"], d["seed"]) == (args.algorithm, name, args.seed)
            for dest in ("ants", "alpha", "beta", "rho", "q", "tau0", "iterations"):
                if getattr(args, dest, None) is not None and dest in d["parameters"]:
                    assert d["parameters"][dest] == getattr(args, dest), dest
            assert d["best_length"] >= d["optimal_length"] - 1e-9 and d["best_path"]
        else:
            first = proc.stdout.splitlines()[0]
            assert first.startswith(f"{args.algorithm} on {name} ("), first
            events = load_map(ref).scripted
            changed = [line for line in proc.stdout.splitlines() if "map changed before iteration" in line]
            assert len(changed) == len([e for e in events if e.iteration <= 100]), proc.stdout
            if args.rule:
                assert f"rule {args.rule}," in first, first
            assert "best length" in proc.stdout
            if args.algorithm == "optimal":
                assert "gap 0.00%" in proc.stdout
    elif args.command == "swarm":
        from planner.swarm import check_plan

        target = redirect_target(command)
        if args.json:
            d = json.loads((cwd / target).read_text() if target else proc.stdout)
            k = args.agents or 4
            assert d["solver"] == args.solver and d["solved"] and len(d["agents"]) == len(d["paths"]) == k, d
            ref = args.map if not (cwd / args.map).is_file() else str(cwd / args.map)
            grid = load_map(ref).to_grid(d["rule"])
            starts, goals = [a["start"] for a in d["agents"]], [a["goal"] for a in d["agents"]]
            check = check_plan(grid, starts, goals, d["paths"], d["separation"], d["downwash"])
            assert check.ok and check.sum_of_costs == d["sum_of_costs"], check
        else:
            first = proc.stdout.splitlines()[0]
            assert first.startswith(f"{args.solver} on ") and f"{args.agents or 4} agents" in first, first
            assert "  solved " in proc.stdout and "min separation" in proc.stdout, proc.stdout
    elif args.command == "convert":
        from planner.algorithms.optimal import shortest_path

        assert args.output is not None and f"wrote {args.output}" in proc.stderr
        mf = load_map(str(cwd / args.output))
        if args.file.suffix == ".geojson":  # real buildings: a geo-referenced 3-D map, the imputed share printed
            assert mf.geo_origin is not None and mf.version == 2, mf
            assert "% of heights imputed" in proc.stderr, proc.stderr
        if args.file.suffix == ".png":  # a height map: a 3-D map of the PNG's size whose E is reachable
            assert mf.version == 2 and mf.levels == args.levels, mf
            grid = mf.to_grid()
            assert grid.ndim == 3 and grid.reachable()
        if args.scen:
            lines = [x for x in (cwd / args.scen).read_text().splitlines()[1:] if x.strip()]
            f = lines[args.index].split("\t")
            assert (list(mf.start), list(mf.goal)) == ([int(f[5]), int(f[4])], [int(f[7]), int(f[6])])
            assert abs(shortest_path(mf.to_grid()).length - float(f[8])) < 1e-6
    elif args.command == "generate":
        from planner.maps.generate import GENERATORS_3D, generate

        assert args.output is not None and f"wrote {args.output}" in proc.stderr
        written = load_map(str(cwd / args.output))
        if args.kind in GENERATORS_3D:
            made = generate(args.kind, rows=args.rows, cols=args.cols, levels=args.levels, seed=args.seed)
            assert written.heights == made.heights and list(written.start) == list(made.start)
        else:
            made = generate(args.kind, rows=args.rows, cols=args.cols, seed=args.seed, method=args.method)
            if args.moving_box is None:
                assert written == made
            else:  # the same map, with the box's events: each one blocks or frees only free columns, never S or E
                assert written.grid == made.grid and written.scripted
                assert all(made.grid[r][c] == "0" for e in written.scripted for r, c in e.change.block)
    elif args.command == "bench":
        out = cwd / args.out
        ablation = getattr(args, "ablation", False)
        if args.scale:
            from planner.experiments.scale import SCALE_ALGORITHMS

            assert {"scale.md", "scale_runs.csv", "scale.png"} <= {p.name for p in out.iterdir()}
            rows = list(csv.DictReader((out / "scale_runs.csv").open()))
            algorithms = args.algorithms.split(",") if args.algorithms else list(SCALE_ALGORITHMS)
            assert len(rows) == (10 if args.runs is None else args.runs) * len(args.maps) * len(algorithms)
            assert all(float(r["best_length"]) >= float(r["optimal_length"]) - 1e-9 for r in rows)
            assert "| map | size | variant | mean gap |" in proc.stdout
            return
        names = (
            {"functions.csv", "table3.md", "functions.png"}
            if args.functions
            else {"ablation.md", "ablation.csv", "ablation_runs.csv"}
            if ablation
            else {"runs.csv", "summary.md", "convergence.png", "paths.png"}
        )
        from app.cli.experiments import DEFAULT_BENCH_MAPS
        from planner.experiments.bench3d import BUNDLED_3D_MAPS

        args.maps = args.maps or list(BUNDLED_3D_MAPS if args.three_d else DEFAULT_BENCH_MAPS)  # None: the default maps
        if args.three_d:
            names |= {"gain_3d.md"}
            assert "3-D shorter by" in proc.stdout
        assert names <= {p.name for p in out.iterdir()}, sorted(p.name for p in out.iterdir())
        assert proc.stdout.strip(), "bench prints its summary"
        if not (args.functions or ablation):
            rows = bench_rows(out / "runs.csv")
            algorithms = len(args.algorithms.split(",")) if args.algorithms else 3
            runs = 20 if args.runs is None else args.runs  # bench's default (10 with --scale)
            assert len(rows) == runs * len(args.maps) * algorithms
            if args.dask:
                earlier = RECORDED.get(bench_key(args))
                if earlier is not None:
                    assert rows == earlier, "a Dask run gives the rows of a local one"
            else:
                RECORDED[bench_key(args)] = rows
    elif args.command == "record":
        from app.session.recording import read_replay

        assert f"wrote {args.output}" in proc.stderr
        if args.output.suffix == ".viser":
            assert read_replay((cwd / args.output).read_bytes()).duration_s > 0
    elif args.command == "replay" and args.export:
        assert (cwd / args.export / "index.html").is_file()
        assert (cwd / args.export / args.file.name).read_bytes() == (cwd / args.file).read_bytes()
    elif args.command == "sweep":
        rows = list(csv.DictReader((cwd / args.out / "sweep.csv").open()))
        counts = [len(getattr(args, d).split(",")) for d in ("alpha", "beta", "ants") if getattr(args, d, None)]
        assert len(rows) == math.prod(counts) and all(r["runs"] == str(args.runs) for r in rows)
        assert proc.stdout.strip()


# ------------------------------------------------------------------- servers
class Server:
    """A command that serves until Ctrl-C, its output read line by line."""

    def __init__(self, command: str, cwd: Path) -> None:
        self.command = command
        self.proc = subprocess.Popen(
            ["bash", "-c", command],
            cwd=cwd,
            env=USER_ENV,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._queue.put(line)
        self._queue.put(None)

    def wait_for(self, pattern: str, timeout: float) -> re.Match[str]:
        deadline = time.monotonic() + timeout
        for seen in self.lines:
            if m := re.search(pattern, seen):
                return m
        while time.monotonic() < deadline:
            try:
                line = self._queue.get(timeout=0.2)
            except queue.Empty:
                continue
            if line is None:
                break
            self.lines.append(line)
            if m := re.search(pattern, line):
                return m
        raise AssertionError(
            f"{self.command!r}: no line matching {pattern!r} (exit {self.proc.poll()}):\n" + "".join(self.lines[-40:])
        )

    def interrupt(self, timeout: float = 30.0) -> int:
        """Ctrl-C to the whole process group; the exit status once everything has stopped."""
        os.killpg(self.proc.pid, signal.SIGINT)
        try:
            rc = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
            raise AssertionError(f"{self.command!r} did not stop on Ctrl-C within {timeout} s") from None
        try:  # what it printed while stopping
            while (line := self._queue.get(timeout=5)) is not None:
                self.lines.append(line)
        except queue.Empty:
            pass
        return rc

    def kill(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)


def fetch(url: str) -> str:
    with urllib.request.urlopen(url, timeout=10) as resp:  # noqa: S310 - a local URL the server printed
        assert resp.status == 200
        return resp.read().decode("utf-8", "replace")


def check_server(command: str, cwd: Path, docker: bool = False) -> None:
    from planner.maps.mapfile import DEFAULT_MAP, load_map

    args = cli_args(command)
    make_vars = dict(w.split("=", 1) for w in words(command)[1:] if "=" in w) if words(command)[0] == "make" else {}
    map_ref = (args.map if args is not None else make_vars.get("MAP")) or DEFAULT_MAP
    sessions = (args.sessions if args is not None else make_vars.get("SESSIONS")) or "private"
    host = (args.host if args is not None else make_vars.get("HOST")) or "127.0.0.1"
    name = load_map(str(cwd / map_ref) if (cwd / map_ref).is_file() else map_ref).name
    server = Server(command, cwd)
    try:
        m = server.wait_for(
            r"uav-aco: serving (\S+) at (http://\S+) \((\w+) sessions\)", 600.0 if docker else SERVER_START_S
        )
        assert (m.group(1), m.group(3)) == (name, sessions), m.group(0)
        presenter = server.wait_for(r"presenter: open (http://\S+) on this machine", 10).group(1)
        server.wait_for(r"uav-aco: press Ctrl-C to stop", 10)
        assert "<html" in fetch(m.group(2)).lower()
        if not docker:  # the presenter's port is the container's own 127.0.0.1
            assert "<html" in fetch(presenter).lower()
        if host not in ("127.0.0.1", "localhost", "::1"):
            assert any("WARNING: bound to" in line for line in server.lines), "".join(server.lines)
        rc = server.interrupt()
    finally:
        server.kill()
    text = "".join(server.lines)
    assert "uav-aco: stopping" in text and "Traceback" not in text, text[-3000:]
    # make passes Ctrl-C on to the app, which stops cleanly, and then ends itself by the signal
    allowed = {0} if words(command)[0] != "make" else {0, 2, 130, -signal.SIGINT}
    assert rc in allowed, f"{command!r} exited {rc} on Ctrl-C:\n{text[-3000:]}"


# ------------------------------------------------------------------- the tests
def engine_answers() -> bool:
    if shutil.which("docker") is None:
        return False
    try:
        return subprocess.run(["docker", "info"], capture_output=True, timeout=20).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


MAKE_DRY = {
    "test": ("chromium", "-m ruff check .", "-m ruff format --check .", "-m mypy planner app", "-m pytest"),
    "bench": ("-m benchmarks.run",),
    "results": ("uav-aco results",),
}
"""What ``make -n TARGET`` must show, beside exiting 0 (see the module docstring)."""


def test_readme_has_commands() -> None:
    assert len(COMMANDS) >= 10 and {kind(c) for c in COMMANDS} >= {"run", "server", "make-dry", "dask"}


@pytest.mark.parametrize("command", COMMANDS, ids=[f"{i:02d}" for i in range(len(COMMANDS))])
def test_readme_command(command: str, scratch: Path) -> None:
    k = kind(command)
    if k.startswith("docker") and not engine_answers():
        pytest.skip("no container engine answers (docker info failed): see the module docstring")
    if k == "docker":
        check_exit(run(command, ROOT, timeout=1800), command)
    elif k == "docker-server":
        check_server(command, ROOT, docker=True)
    elif k == "make-dry":
        ws = words(command)
        targets = [w for w in ws[1:] if "=" not in w and not w.startswith("-")]
        proc = run(shlex.join(["make", "-n", *ws[1:]]), scratch)
        check_exit(proc, f"make -n {' '.join(ws[1:])}")
        for target in targets:
            for needed in MAKE_DRY.get(target, ()):
                assert needed in proc.stdout, f"make -n {target} does not run {needed!r}:\n{proc.stdout}"
            if target in ("bench", "results"):
                recipe = proc.stdout.strip().splitlines()[-1]
                check_exit(run(recipe + " --help", scratch, timeout=60), recipe + " --help")
    elif k == "server":
        if words(command)[0] == "make":
            stale = run("make -q .venv/.installed", scratch, timeout=30).returncode
            if stale != 0:
                pytest.skip("make would reinstall first (the install is older than pyproject.toml): run make install")
        check_server(command, scratch)
    elif k == "dask":
        distributed = pytest.importorskip("dask.distributed")
        with distributed.LocalCluster(
            n_workers=1,
            threads_per_worker=2,
            processes=False,
            protocol="tcp",
            host="127.0.0.1",
            scheduler_port=0,
            dashboard_address=None,
        ) as cluster:
            real = re.sub(r"tcp://HOST:\d+", cluster.scheduler_address, command)
            proc = run(real, scratch)
        check_exit(proc, real)
        check_output(real, proc, scratch)
    else:
        args = cli_args(command)
        if args is not None and args.command in ("bench", "sweep", "results"):
            for module in ("matplotlib", "tqdm"):  # the README says these need the bench extra
                pytest.importorskip(module, reason="the bench extra is not installed (make test installs it)")
        proc = run(command, scratch)
        check_exit(proc, command)
        check_output(command, proc, scratch)


def test_the_readme_map_example_is_a_real_file() -> None:
    """The "Maps" section's JSON is docs/examples/demo.json, which `plan` reads (see the commands)."""
    from planner.maps.mapfile import load_map

    (example,) = [body for lang, body in fenced_blocks(README.read_text()) if lang == "json"]
    path = ROOT / "docs" / "examples" / "demo.json"
    assert json.loads(example) == json.loads(path.read_text())
    assert load_map(str(path)).name == "demo"
    assert "docs/examples/demo.json" in " ".join(COMMANDS)
