import numpy as np
import pytest
from experiment_maps import tiny_spec

from planner.experiments.bench import algorithm_parameters, path_tasks
from planner.experiments.runner import MapSpec, default_iterations, run_seeds, run_task


@pytest.fixture
def spec() -> MapSpec:
    return tiny_spec()


def test_run_seeds_depend_only_on_seed_and_index():
    assert run_seeds(0, 5)[:3] == run_seeds(0, 3)
    assert len(set(run_seeds(0, 50))) == 50
    assert run_seeds(1, 3) != run_seeds(0, 3)
    # the i-th child of SeedSequence(seed).spawn(...)
    child = np.random.SeedSequence(0, spawn_key=(2,))
    assert run_seeds(0, 3)[2] == int(child.generate_state(1, dtype=np.uint64)[0])
    with pytest.raises(ValueError):
        run_seeds(-1, 2)


def test_default_iterations_follow_section_5_2():
    assert default_iterations(20, 20) == 100
    assert default_iterations(10, 12) == 100
    assert default_iterations(30, 30) == 300
    classic, big = MapSpec.load("classic_matlab_aco_20x20_G"), MapSpec.load("project_30x30_blocks")
    assert dict(algorithm_parameters("iaca", classic))["iterations"] == 100
    assert dict(algorithm_parameters("ga", big))["generations"] == 300
    assert dict(algorithm_parameters("baca", big, iterations=7))["iterations"] == 7


def test_tasks_share_seeds_across_algorithms(spec):
    tasks = path_tasks([spec], ["baca", "iaca"], 3, 5, iterations=4)
    by_alg = {a: [t.seed for t in tasks if t.algorithm == a] for a in ("baca", "iaca")}
    assert by_alg["baca"] == by_alg["iaca"] == run_seeds(5, 3)


def test_a_run_repeats_uav_aco_plan(spec):
    """The record's seed reproduces the run through the ordinary pipeline."""
    from planner.algorithms.registry import make_config
    from planner.pipeline import plan

    (task,) = path_tasks([spec], ["iaca"], 1, 11, iterations=6)
    rec = run_task(task)
    rep = plan(spec.grid(), "iaca", make_config("iaca", iterations=6), rec.seed)
    assert rec.best_length == rep.best_length
    np.testing.assert_array_equal(rec.best_path, rep.best_path)
    assert rec.path_cells == len(rep.best_path) and rec.best_found_at == rep.result.best_found_at
    assert rec.successes == sum(rep.result.history["successes"])
    assert 0 < rec.success_rate <= 1
