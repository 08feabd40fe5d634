import math

import pytest

from planner.experiments.stats import describe, hit_rate, mann_whitney_p, relative_change


def test_describe_hand_checked():
    s = describe([3.0, 1.0, 4.0, 2.0, math.inf])
    # finite values 1, 2, 3, 4: mean 2.5; squared deviations 2.25 + 0.25 + 0.25 + 2.25 = 5; /(n-1) = 5/3
    assert (s.n, s.mean, s.best, s.worst, s.failures) == (4, 2.5, 1.0, 4.0, 1)
    assert s.std == pytest.approx(math.sqrt(5 / 3))


def test_describe_edge_cases():
    one = describe([7.0])
    assert (one.mean, one.best, one.worst) == (7.0, 7.0, 7.0) and math.isnan(one.std)
    none = describe([math.inf, math.nan])
    assert none.n == 0 and none.failures == 2 and math.isnan(none.mean)


def test_relative_change():
    assert relative_change(90.0, 100.0) == pytest.approx(-10.0)
    assert relative_change(30.47, 36.04) == pytest.approx(-15.455, abs=1e-3)
    assert math.isnan(relative_change(1.0, 0.0)) and math.isnan(relative_change(math.inf, 1.0))


def test_mann_whitney_hand_checked():
    # complete separation of 3 vs 3: U = 0; exact two-sided p = 2 / C(6, 3) = 0.1
    assert mann_whitney_p([1, 2, 3], [4, 5, 6]) == pytest.approx(0.1)
    assert mann_whitney_p([4, 5, 6], [1, 2, 3]) == pytest.approx(0.1)
    assert mann_whitney_p([1, 1], [1, 1, 1]) == 1.0
    assert math.isnan(mann_whitney_p([], [1.0]))
    assert mann_whitney_p([1, 2, math.inf], [4, 5, 6]) == pytest.approx(0.2)  # inf dropped: 2 vs 3, p = 2/10


def test_hit_rate():
    assert hit_rate([34.3848, 35.0, 34.38480000001, 40], 34.3848) == 0.5
