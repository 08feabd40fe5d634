"""The 26-move walk on a legal-move bit mask and constant offsets instead of the neighbour table (a prototype,
not in the planner): the same paths as :func:`planner.algorithms.colony.walk_colony`, timed against it on the ants of
iteration 31 (median of 14 calls, twice each; the figures of docs/SPEED.md). It reads 4 bytes of table per step
instead of 104. Usage: ``.venv/bin/python docs/speed/mask_walk.py``
"""

import time

import numba
import numpy as np

from benchmarks.walk_limit import THREAD_ITERATIONS, thread_map
from planner.algorithms.baca import baca
from planner.algorithms.colony import (
    _argmax_wide,
    _best_move,
    _counted_length,
    _pick_allowed,
    _roulette_wide,
    _uniform,
    walk_colony,
)
from planner.algorithms.explain import iteration_inputs
from planner.algorithms.iaca import iaca
from planner.algorithms.registry import make_config


@numba.njit(nogil=True, inline="always")
def _weights_mask(cur, mask, offsets, visited, tau, eta_pow, eta_scale, weights, cum):
    total = 0.0
    n_cand = 0
    m = mask[cur]
    for k in range(offsets.shape[0]):
        ok = (m >> k) & 1 == 1
        nb = cur + offsets[k]
        ok = ok and not visited[nb if ok else 0]
        w = tau[cur, k] * (eta_pow[cur, k] * eta_scale)
        weights[k] = w if ok else -1.0
        total += w if ok else 0.0
        cum[k] = total
        n_cand += 1 if ok else 0
    return total, n_cand


@numba.njit(nogil=True)
def walk_mask(
    mask,
    offsets,
    tau,
    eta_pow,
    alpha,
    eta_scale,
    q0,
    start,
    goal,
    backtrack,
    seeds,
    paths,
    dirs,
    path_lens,
    lengths,
    visited,
    marked,
    ant_steps,
    dir_class,
    class_len,
):
    n_dirs = offsets.shape[0]
    weights = np.empty(n_dirs)
    cum = np.empty(n_dirs)
    counts = np.zeros(class_len.shape[0], dtype=np.int64)
    succeeded = 0
    for a in range(paths.shape[0]):
        state = seeds[a]
        cur = start
        visited[cur] = True
        marked[0] = cur
        n_marked = 1
        paths[a, 0] = cur
        dirs[a, 0] = -1
        n = 1
        moves = 0
        walked = 1
        while cur != goal:
            total, n_cand = _weights_mask(cur, mask, offsets, visited, tau, eta_pow, eta_scale, weights, cum)
            if n_cand == 0:
                if not backtrack or n == 1:
                    walked = n
                    n = 0
                    break
                n -= 1
                cur = paths[a, n - 1]
                moves += 1
                continue
            choice = -1
            exploit = False
            if q0 > 0.0:
                q, state = _uniform(state)
                if q < q0:
                    choice = _argmax_wide(weights)
                    exploit = True
            if not exploit:
                u, state = _uniform(state)
                if total > 0.0:
                    choice = _roulette_wide(cum, weights, u * total)
                else:
                    choice = _pick_allowed(weights, int(u * n_cand))
                    if choice < 0:
                        choice = _best_move(-1, weights)
            cur = cur + offsets[choice]
            visited[cur] = True
            if backtrack:
                marked[n_marked] = cur
                n_marked += 1
            paths[a, n] = cur
            dirs[a, n] = choice
            n += 1
            moves += 1
        if n > 0:
            walked = n
        if backtrack:
            for i in range(n_marked):
                visited[marked[i]] = False
        else:
            for i in range(walked):
                visited[paths[a, i]] = False
        path_lens[a] = n
        ant_steps[a] = moves
        if n > 0:
            lengths[a] = _counted_length(dirs[a], n, dir_class, class_len, counts)
            succeeded += 1
        else:
            lengths[a] = np.inf
    return succeeded


for name, alg in (
    ("city_32x32x8", "iaca"),
    ("city_64x64x16", "iaca"),
    ("city_32x32x8", "baca"),
    ("city_64x64x16", "baca"),
):
    g = thread_map(name)
    config = make_config(alg, ants=50, iterations=THREAD_ITERATIONS + 1)
    fn = iaca if alg == "iaca" else baca
    for snap in fn(g, config, np.random.default_rng(1), threads=1):
        if snap.iteration == THREAD_ITERATIONS:
            break
    inp = iteration_inputs(g, alg, config, np.array(snap.tau), snap.run_key, THREAD_ITERATIONS + 1)
    t = g.tables
    n = inp.n_ants
    nbr = t.neighbors
    legal = nbr >= 0
    mask = (legal.astype(np.uint32) << np.arange(nbr.shape[1], dtype=np.uint32)[None, :]).sum(axis=1).astype(np.uint32)
    c = np.arange(nbr.shape[0])
    offs = np.array([np.unique(nbr[legal[:, k], k] - c[legal[:, k]])[0] for k in range(nbr.shape[1])], dtype=np.int64)
    assert all((nbr[legal[:, k], k] - c[legal[:, k]] == offs[k]).all() for k in range(nbr.shape[1]))

    def bufs():
        return (
            np.zeros((n, g.n_free), np.int32),
            np.zeros((n, g.n_free), np.int8),
            np.zeros(n, np.int32),
            np.zeros(n),
            np.zeros(g.n_cells, np.bool_),
            np.zeros(g.n_cells, np.int32),
            np.zeros(n, np.int64),
        )

    res = {}
    for label in ("table", "mask", "table2", "mask2"):
        times = []
        out = bufs()
        tau = np.array(inp.tau)
        for _rep in range(15):
            t0 = time.perf_counter()
            if label.startswith("table"):
                ok = walk_colony(
                    nbr,
                    tau,
                    inp.eta_pow,
                    inp.alpha,
                    inp.eta_scale,
                    inp.q0,
                    g.start_index,
                    g.goal_index,
                    inp.backtrack,
                    inp.seeds,
                    *out,
                    t.dir_class,
                    t.class_len,
                )
            else:
                ok = walk_mask(
                    mask,
                    offs,
                    tau,
                    inp.eta_pow,
                    inp.alpha,
                    inp.eta_scale,
                    inp.q0,
                    g.start_index,
                    g.goal_index,
                    inp.backtrack,
                    inp.seeds,
                    *out,
                    t.dir_class,
                    t.class_len,
                )
            times.append(time.perf_counter() - t0)
        res[label] = (np.median(times[1:]) * 1e3, ok, [x.copy() for x in out])
    o1, o2 = res["table"][2], res["mask"][2]
    same = all(np.array_equal(o1[i], o2[i]) for i in (2, 3, 6)) and all(
        np.array_equal(o1[0][a, : o1[2][a]], o2[0][a, : o2[2][a]]) for a in range(n)
    )
    print(
        f"{name} {alg}: table {res['table'][0]:.3f}/{res['table2'][0]:.3f} ms, mask {res['mask'][0]:.3f}/{res['mask2'][0]:.3f} ms, same={same}"
    )
