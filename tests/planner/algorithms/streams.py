"""The ants' random streams written out again in plain Python (independent of planner.algorithms.colony's numba code).

SplitMix64 (Steele, Lea and Flood, OOPSLA 2014): the state advances by the golden-ratio constant and each
output is the state through the mix function; a double in [0, 1) is its top 53 bits. A run's key is the first
``uint64`` its ``numpy.random.Generator`` gives; ant ``a`` of iteration ``t`` starts at
``mix(mix(key ^ mix(t * golden)) + a * 2**32 + a)``.
"""

from __future__ import annotations

import numpy as np

MASK = 2**64 - 1
GOLDEN = 0x9E3779B97F4A7C15


def mix(z: int) -> int:
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
    return z ^ (z >> 31)


class Stream:
    """One ant's stream: ``random()`` like numpy's, from a 64-bit state."""

    def __init__(self, seed: int) -> None:
        self.state = int(seed) & MASK

    def random(self) -> float:
        self.state = (self.state + GOLDEN) & MASK
        return (mix(self.state) >> 11) * 2.0**-53


def run_key(seed: int) -> int:
    return int(np.random.default_rng(seed).integers(0, 2**64, dtype=np.uint64))


def ant_seed(key: int, iteration: int, ant: int) -> int:
    base = mix(key ^ mix((iteration * GOLDEN) & MASK))
    return mix((base + (ant << 32) + ant) & MASK)
