"""Two ants walked at once on one thread, step by step (a prototype, not in the planner): the same paths as
:func:`planner.algorithms.colony.walk_colony`, timed against it on the ants of iteration 31 (median of 14 calls;
the figures of docs/SPEED.md). Interleaving two independent ants was to hide the latency of each step behind the
other's; it was slower. Usage: ``.venv/bin/python docs/speed/two_lanes.py``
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
    _move_weights_wide,
    _pick_allowed,
    _roulette_wide,
    _uniform,
    walk_colony,
)
from planner.algorithms.explain import iteration_inputs
from planner.algorithms.iaca import iaca
from planner.algorithms.registry import make_config


@numba.njit(nogil=True, inline="always")
def _start(a, seeds, start, visited, marked, paths, dirs):
    visited[start] = True
    marked[0] = start
    paths[a, 0] = start
    dirs[a, 0] = -1
    return start, 1, 0, 1, seeds[a]  # cur, n, moves, n_marked, state


@numba.njit(nogil=True, inline="always")
def _step(
    a,
    cur,
    n,
    moves,
    n_marked,
    state,
    neighbors,
    tau,
    eta_pow,
    alpha,
    eta_scale,
    q0,
    goal,
    backtrack,
    paths,
    dirs,
    visited,
    marked,
    weights,
    cum,
):
    """One step of ant a. Returns (cur, n, moves, n_marked, state, status): 0 walking, 1 at E, 2 died (n = 0)."""
    total, n_cand = _move_weights_wide(cur, neighbors, visited, tau, eta_pow, alpha, eta_scale, weights, cum)
    if n_cand == 0:
        if not backtrack or n == 1:
            return cur, n, moves, n_marked, state, 2
        n -= 1
        cur = paths[a, n - 1]
        return cur, n, moves + 1, n_marked, state, 0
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
    cur = neighbors[cur, choice]
    visited[cur] = True
    if backtrack:
        marked[n_marked] = cur
        n_marked += 1
    paths[a, n] = cur
    dirs[a, n] = choice
    return cur, n + 1, moves + 1, n_marked, state, 1 if cur == goal else 0


@numba.njit(nogil=True, inline="always")
def _finish(
    a,
    n,
    moves,
    n_marked,
    died,
    backtrack,
    visited,
    marked,
    paths,
    dirs,
    path_lens,
    lengths,
    ant_steps,
    dir_class,
    class_len,
    counts,
):
    walked = n
    if died:
        n = 0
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
        return 1
    lengths[a] = np.inf
    return 0


@numba.njit(nogil=True)
def walk2(
    neighbors,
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
    n_dirs = neighbors.shape[1]
    n_ants = paths.shape[0]
    w0 = np.empty(n_dirs)
    c0 = np.empty(n_dirs)
    w1 = np.empty(n_dirs)
    c1 = np.empty(n_dirs)
    vis1 = np.zeros(visited.shape[0], dtype=np.bool_)
    mark1 = np.empty(marked.shape[0] if backtrack else 1, dtype=np.int32)
    counts = np.zeros(class_len.shape[0], dtype=np.int64)
    ok = 0
    # lane 0 and lane 1: ant, cur, n, moves, n_marked, state
    a0 = 0
    cur0, n0, m0, k0, s0 = _start(0, seeds, start, visited, marked, paths, dirs)
    a1 = 1 if n_ants > 1 else -1
    cur1, n1, m1, k1, s1 = cur0, 1, 0, 1, seeds[0]
    if a1 >= 0:
        cur1, n1, m1, k1, s1 = _start(1, seeds, start, vis1, mark1, paths, dirs)
    nxt = 2
    while a0 >= 0 or a1 >= 0:
        if a0 >= 0:
            cur0, n0, m0, k0, s0, st0 = _step(
                a0,
                cur0,
                n0,
                m0,
                k0,
                s0,
                neighbors,
                tau,
                eta_pow,
                alpha,
                eta_scale,
                q0,
                goal,
                backtrack,
                paths,
                dirs,
                visited,
                marked,
                w0,
                c0,
            )
            if st0 != 0:
                ok += _finish(
                    a0,
                    n0,
                    m0,
                    k0,
                    st0 == 2,
                    backtrack,
                    visited,
                    marked,
                    paths,
                    dirs,
                    path_lens,
                    lengths,
                    ant_steps,
                    dir_class,
                    class_len,
                    counts,
                )
                if nxt < n_ants:
                    a0 = nxt
                    nxt += 1
                    cur0, n0, m0, k0, s0 = _start(a0, seeds, start, visited, marked, paths, dirs)
                else:
                    a0 = -1
        if a1 >= 0:
            cur1, n1, m1, k1, s1, st1 = _step(
                a1,
                cur1,
                n1,
                m1,
                k1,
                s1,
                neighbors,
                tau,
                eta_pow,
                alpha,
                eta_scale,
                q0,
                goal,
                backtrack,
                paths,
                dirs,
                vis1,
                mark1,
                w1,
                c1,
            )
            if st1 != 0:
                ok += _finish(
                    a1,
                    n1,
                    m1,
                    k1,
                    st1 == 2,
                    backtrack,
                    vis1,
                    mark1,
                    paths,
                    dirs,
                    path_lens,
                    lengths,
                    ant_steps,
                    dir_class,
                    class_len,
                    counts,
                )
                if nxt < n_ants:
                    a1 = nxt
                    nxt += 1
                    cur1, n1, m1, k1, s1 = _start(a1, seeds, start, vis1, mark1, paths, dirs)
                else:
                    a1 = -1
    return ok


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
    for label, kern in (("one", walk_colony), ("two", walk2)):
        times = []
        out = bufs()
        tau = np.array(inp.tau)
        for _rep in range(15):
            t0 = time.perf_counter()
            ok = kern(
                t.neighbors,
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
        res[label] = (np.median(times[1:]) * 1e3, ok, out)
    o1, o2 = res["one"][2], res["two"][2]
    same = all(np.array_equal(a, b) for a, b in zip((o1[2], o1[3], o1[6]), (o2[2], o2[3], o2[6])))
    same = same and all(np.array_equal(o1[0][a, : o1[2][a]], o2[0][a, : o2[2][a]]) for a in range(n))
    print(
        f"{name} {alg}: one lane {res['one'][0]:.3f} ms, two lanes {res['two'][0]:.3f} ms, x{res['one'][0] / res['two'][0]:.2f}, same={same}, ok {res['one'][1]} {res['two'][1]}"
    )
