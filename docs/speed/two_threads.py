"""Two threads over one in planner time, 3 repeats, 1 and 2 threads back to back (the figures of docs/SPEED.md).

Run from the root of the tree to measure: ``.venv/bin/python docs/speed/two_threads.py``.
"""

from benchmarks.walk_limit import ours_once, thread_map

CASES = (("city_64x64x16", "baca", 50), ("terrain_64x64x16", "baca", 50), ("city_64x64x16", "iaca", 200),
         ("terrain_64x64x16", "iaca", 200), ("city_64x64x16", "iaca", 50))  # fmt: skip

for name, alg, ants in CASES:
    g = thread_map(name)
    ours_once(alg, g, 1, 2, ants)
    ratios = []
    for _ in range(3):
        t1, _ = ours_once(alg, g, 1, 1, ants)
        t2, _ = ours_once(alg, g, 1, 2, ants)
        ratios.append(t1 / t2)
    print(name, alg, ants, " ".join(f"{r:.2f}x" for r in ratios))
