import math

import numpy as np
import pytest

from planner.experiments.functions import FUNCTIONS, alpine, get_function, sphere


def test_sphere_known_points():
    assert sphere(np.zeros(30)) == 0.0
    assert sphere(np.array([1.0, 2.0, 3.0])) == 14.0
    np.testing.assert_array_equal(sphere(np.array([[1.0, -1.0], [3.0, 4.0]])), [2.0, 25.0])


def test_alpine_known_points():
    assert alpine(np.zeros(30)) == 0.0
    # x sin x + 0.1 x at pi/2: pi/2 + 0.1 pi/2 = 1.1 pi/2; at -pi/2: pi/2 - 0.1 pi/2 = 0.9 pi/2
    assert alpine(np.array([math.pi / 2])) == pytest.approx(1.1 * math.pi / 2)
    assert alpine(np.array([-math.pi / 2])) == pytest.approx(0.9 * math.pi / 2)
    assert alpine(np.array([math.pi / 2, -math.pi / 2])) == pytest.approx(2.0 * math.pi / 2)
    # a non-zero root: sin x = -0.1
    assert alpine(np.array([math.pi + math.asin(0.1)])) == pytest.approx(0.0, abs=1e-12)


def test_domains_are_the_papers():
    assert (FUNCTIONS["sphere"].lower, FUNCTIONS["sphere"].upper, FUNCTIONS["sphere"].dim) == (-100, 100, 30)
    assert (FUNCTIONS["alpine"].lower, FUNCTIONS["alpine"].upper, FUNCTIONS["alpine"].dim) == (-10, 10, 30)


def test_get_function_errors():
    assert get_function("sphere", 2).dim == 2
    with pytest.raises(ValueError, match="unknown test function"):
        get_function("rosenbrock")
    with pytest.raises(ValueError, match="dimension"):
        get_function("sphere", 0)
