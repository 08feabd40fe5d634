"""Results do not depend on the number of workers or on the executor (local pool, Dask)."""

import pytest
from experiment_maps import tiny_spec

from planner.experiments.bench import function_tasks, path_tasks
from planner.experiments.executors import execute
from planner.experiments.runner import run_task


@pytest.fixture(scope="module")
def tasks():
    grid_tasks = path_tasks([tiny_spec()], ["baca", "iaca", "ga"], 3, 123, iterations=5)
    return grid_tasks + function_tasks(["sphere"], ["acor", "iacor"], 2, 123, iterations=10, dim=3)


@pytest.fixture(scope="module")
def serial(tasks):
    return [r.outcome() for r in execute(run_task, tasks, workers=1, progress=False)]


def test_serial_is_repeatable(tasks, serial):
    assert [r.outcome() for r in execute(run_task, tasks, workers=1, progress=False)] == serial


def test_process_pool_matches_serial(tasks, serial):
    assert [r.outcome() for r in execute(run_task, tasks, workers=2, progress=False)] == serial


def test_dask_local_cluster_matches_serial(tasks, serial):
    distributed = pytest.importorskip("dask.distributed")
    with (
        distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        got = execute(run_task, tasks, dask=client, progress=False)
    assert [r.outcome() for r in got] == serial


def test_runs_differ_between_seeds(serial):
    baca = [o for o in serial if o[1] == "baca"]
    assert len({o[3] for o in baca}) == 3
    assert len({o[15] for o in baca}) > 1  # best-so-far histories differ


def test_bad_workers_and_unreachable_scheduler(tasks):
    with pytest.raises(ValueError, match="workers"):
        execute(run_task, tasks[:1], workers=0, progress=False)
    with pytest.raises(OSError, match="Dask scheduler"):
        execute(run_task, tasks[:1], dask="tcp://127.0.0.1:9", progress=False, connect_timeout=1.0)
