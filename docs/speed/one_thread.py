"""One-thread ant-steps/s of BACA and IACA on the 3-D maps, 3 repeats (the figures of docs/SPEED.md).

Run from the root of the tree to measure: ``.venv/bin/python docs/speed/one_thread.py`` (or, for another tree,
``cd TREE && PYTHONPATH=TREE /work/main/.venv/bin/python /work/main/docs/speed/one_thread.py``).
"""

from benchmarks.walk_limit import ours_once, thread_map

CASES = (("city_64x64x16", "baca", 50), ("city_64x64x16", "iaca", 200), ("city_32x32x8", "iaca", 50),
         ("city_32x32x8", "baca", 50))  # fmt: skip

for name, alg, ants in CASES:
    g = thread_map(name)
    ours_once(alg, g, 1, 1, ants)
    runs = [ours_once(alg, g, 1, 1, ants) for _ in range(3)]
    print(name, alg, ants, " ".join(f"{steps / s / 1e6:.2f}" for s, steps in runs), "M ant-steps/s")
