"""Where a one-thread run's planner time goes: the walk, eq. (4)'s update and the rest (set-up, Python), and the
ant-steps/s of the walk alone (the figures of docs/SPEED.md).

The walk and the update are timed as two calls (the run's one-call iteration is switched off), so the whole run is
a little slower here than in ``benchmarks.walk_limit``. Usage: ``.venv/bin/python docs/speed/where_the_time_goes.py``
"""

import time

import numpy as np

import planner.algorithms.colony as colony
from planner.algorithms.baca import baca
from planner.algorithms.iaca import iaca
from planner.algorithms.registry import make_config
from planner.maps.mapfile import load_map

spent = {"walk": 0.0, "update": 0.0}
walk, update = colony._Walker.walk, colony._Walker.update


def timed(name, fn):
    def inner(self, *a):
        t = time.perf_counter()
        out = fn(self, *a)
        spent[name] += time.perf_counter() - t
        return out

    return inner


colony._Walker.walk, colony._Walker.update = timed("walk", walk), timed("update", update)
colony._Walker.serial = property(lambda self: False)
for name, alg in (("city_32x32x8", "iaca"), ("city_64x64x16", "iaca"), ("city_32x32x8", "baca"),
                  ("city_64x64x16", "baca")):  # fmt: skip
    g = load_map(name).to_grid()
    fn = iaca if alg == "iaca" else baca
    for rep in range(3):
        spent.update(walk=0.0, update=0.0)
        steps = 0
        for s in fn(g, make_config(alg, ants=50, iterations=100), np.random.default_rng(1), threads=1):
            steps += s.ant_steps
        if rep:  # the first loads the kernels
            rest = s.elapsed_s - spent["walk"] - spent["update"]
            print(f"{name} {alg}: planner {s.elapsed_s * 1e3:.1f} ms = walk {spent['walk'] * 1e3:.1f} + update "
                  f"{spent['update'] * 1e3:.1f} + rest {rest * 1e3:.1f}; run {steps / s.elapsed_s / 1e6:.2f} M/s, "
                  f"walk alone {steps / spent['walk'] / 1e6:.2f} M/s")  # fmt: skip
