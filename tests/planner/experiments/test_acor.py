import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from planner.algorithms.iaca import rho_next
from planner.experiments.acor import VARIANTS, _schedules, acor, archive_spread, rank_weights, variant_config
from planner.experiments.functions import alpine, sphere


def test_rank_weights_are_normalised_gaussian_ranks():
    w = rank_weights(10, 0.1)
    assert w.sum() == np.float64(1.0) or abs(w.sum() - 1) < 1e-12
    assert np.all(np.diff(w) < 0)
    # w_l proportional to exp(-(l-1)^2 / (2 q^2 k^2)); q k = 1 here
    assert w[1] / w[0] == np.exp(-0.5) or abs(w[1] / w[0] - math.exp(-0.5)) < 1e-12


@settings(max_examples=40, deadline=None)
@given(arrays(np.float64, st.tuples(st.integers(2, 12), st.integers(1, 4)), elements=st.floats(-1e3, 1e3)))
def test_archive_spread_matches_the_definition(archive):
    k = archive.shape[0]
    brute = np.abs(archive[None, :, :] - archive[:, None, :]).sum(axis=1) / (k - 1)
    np.testing.assert_allclose(archive_spread(archive), brute, rtol=1e-9, atol=1e-9)


def test_schedules_follow_eqs_7_and_8():
    q0, xi = _schedules(variant_config("iacor", iterations=5))
    assert q0[0] == 0.25 * math.e and abs(q0[1] - 0.25 * math.exp(0.5)) < 1e-12
    assert xi[0] == 0.8 and abs(xi[1] - rho_next(0.8, 1, 5)) < 1e-12
    q0b, xib = _schedules(variant_config("acor", iterations=5))
    assert q0b == [0.0] * 5 and xib == [0.85] * 5


def test_acor_converges_near_zero_on_2d_sphere():
    for variant in ("acor", "iacor"):
        cfg = variant_config(variant, iterations=100, ants=10, archive=20)
        res = acor(sphere, -100, 100, 2, cfg, np.random.default_rng(3))
        assert res.best_value < 1e-8, variant
        assert np.all(np.abs(res.best_x) <= 1e-4)
        assert np.all(np.diff(res.history) <= 0)  # best-so-far never gets worse
        assert res.evaluations == 20 + 10 * 100


def test_acor_stays_in_the_box_and_is_deterministic():
    cfg = variant_config("iacor", iterations=30, ants=5, archive=10)
    a = acor(alpine, -10, 10, 5, cfg, np.random.default_rng(7))
    b = acor(alpine, -10, 10, 5, cfg, np.random.default_rng(7))
    c = acor(alpine, -10, 10, 5, cfg, np.random.default_rng(8))
    assert np.all(np.abs(a.best_x) <= 10)
    np.testing.assert_array_equal(a.history, b.history)
    assert not np.array_equal(a.history, c.history)


def test_variants_differ_only_in_the_mapped_improvements():
    # Each variant switches on exactly the improvements its name says, and nothing else differs from ACO_R:
    # eq. (7) is q0_mode "dynamic" (ACO_R: "none"), eq. (8) is xi_mode "adaptive" (ACO_R: "fixed").
    base = VARIANTS["acor"].as_dict()
    assert (base["q0_mode"], base["xi_mode"]) == ("none", "fixed")
    expected = {
        "acor": {},
        "acor+eq7": {"q0_mode": "dynamic"},
        "acor+eq8": {"xi_mode": "adaptive"},
        "iacor": {"q0_mode": "dynamic", "xi_mode": "adaptive"},
    }
    assert set(VARIANTS) == set(expected)
    for name, cfg in VARIANTS.items():
        diff = {k: v for k, v in cfg.as_dict().items() if base[k] != v}
        assert diff == expected[name], name
