"""Eq. (4)'s evaporation over a whole table, three ways (best of 30): as the planner does it (each row's sum again
after it evaporates, four running sums), the same fused into one loop (the same floats), and with the row sums kept
by ``sums *= keep`` (no second pass; the sums differ in their last bits, so the per-cell map would). The figures of
docs/SPEED.md. Usage: ``.venv/bin/python docs/speed/evaporation_sums.py``
"""

import time

import numba
import numpy as np

from planner.algorithms.colony import cache_aligned_empty, legal_move_weights
from planner.maps.mapfile import load_map


@numba.njit(cache=False, nogil=True)
def evap_old(tau, keep, sums, inv_moves, lo, hi):
    n_dirs = tau.shape[1]
    for c in range(lo, hi):
        if inv_moves[c] == 0.0:
            sums[c] = 0.0
            continue
        for k in range(n_dirs):
            tau[c, k] *= keep
        s0 = s1 = s2 = s3 = 0.0
        k = 0
        while k + 4 <= n_dirs:
            s0 += tau[c, k]
            s1 += tau[c, k + 1]
            s2 += tau[c, k + 2]
            s3 += tau[c, k + 3]
            k += 4
        while k < n_dirs:
            s0 += tau[c, k]
            k += 1
        sums[c] = (s0 + s1) + (s2 + s3)


@numba.njit(cache=False, nogil=True)
def evap_fused(tau, keep, sums, inv_moves, lo, hi):
    n_dirs = tau.shape[1]
    main = n_dirs - n_dirs % 4
    for c in range(lo, hi):
        if inv_moves[c] == 0.0:
            sums[c] = 0.0
            continue
        s0 = s1 = s2 = s3 = 0.0
        for k in range(0, main, 4):
            a = tau[c, k] * keep
            b = tau[c, k + 1] * keep
            d = tau[c, k + 2] * keep
            e = tau[c, k + 3] * keep
            tau[c, k] = a
            tau[c, k + 1] = b
            tau[c, k + 2] = d
            tau[c, k + 3] = e
            s0 += a
            s1 += b
            s2 += d
            s3 += e
        for k in range(main, n_dirs):
            a = tau[c, k] * keep
            tau[c, k] = a
            s0 += a
        sums[c] = (s0 + s1) + (s2 + s3)


@numba.njit(cache=False, nogil=True)
def evap_only(tau, keep, sums, inv_moves, lo, hi):
    n_dirs = tau.shape[1]
    for c in range(lo, hi):
        if inv_moves[c] == 0.0:
            continue
        sums[c] *= keep
        for k in range(n_dirs):
            tau[c, k] *= keep


for name in ("city_32x32x8", "city_64x64x16", "classic_matlab_aco_20x20_G"):
    g = load_map(name).to_grid()
    nbr = g.tables.neighbors
    inv = legal_move_weights(nbr)
    base = np.where(nbr >= 0, np.random.default_rng(0).random(nbr.shape) + 0.5, 0.0)
    res = {}
    for fn in (evap_old, evap_fused, evap_only):
        tau = cache_aligned_empty(nbr.shape)
        tau[:] = base
        sums = np.zeros(g.n_cells)
        fn(tau, 0.9, sums, inv, 0, g.n_cells)
        best = 1e9
        for _ in range(30):
            t0 = time.perf_counter()
            fn(tau, 0.999, sums, inv, 0, g.n_cells)
            best = min(best, time.perf_counter() - t0)
        res[fn.__name__] = (best * 1e3, tau.copy(), sums.copy())
    same = np.array_equal(res["evap_old"][1], res["evap_fused"][1]) and np.array_equal(
        res["evap_old"][2], res["evap_fused"][2]
    )
    print(name, " ".join(f"{k} {v[0]:.3f} ms" for k, v in res.items()), "fused==old:", same)
