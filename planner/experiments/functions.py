"""Continuous test functions of the paper's Table 3: Sphere (f1) and Alpine (f2).

Both are minimised; both have their global minimum 0 at the origin.

* Sphere, ``f1(x) = sum_i x_i**2`` on ``[-100, 100]**D``.
* Alpine (No. 1), ``f2(x) = sum_i |x_i sin(x_i) + 0.1 x_i|`` on ``[-10, 10]**D``
  (zero also wherever every ``x_i`` is 0 or solves ``sin(x_i) = -0.1``).

The paper uses ``D = 30``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


def sphere(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sphere f1 of the rows of ``x``.

    Args:
        x: ``(n, D) float64`` points (a single ``(D,)`` point is also accepted).

    Returns:
        ``(n,) float64`` values (a 0-d array for a single point).
    """
    x = np.asarray(x, dtype=np.float64)
    return np.sum(x * x, axis=-1)


def alpine(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Alpine f2 of the rows of ``x``: ``sum |x sin x + 0.1 x|``.

    Args:
        x: ``(n, D) float64`` points (a single ``(D,)`` point is also accepted).

    Returns:
        ``(n,) float64`` values.
    """
    x = np.asarray(x, dtype=np.float64)
    return np.sum(np.abs(x * np.sin(x) + 0.1 * x), axis=-1)


@dataclass(frozen=True)
class TestFunction:
    """A benchmark function with its box domain ``[lower, upper]**dim``."""

    name: str
    label: str
    func: Callable[[NDArray[np.float64]], NDArray[np.float64]]
    lower: float
    upper: float
    dim: int = 30

    __test__ = False  # not a pytest class, despite the name


FUNCTIONS: dict[str, TestFunction] = {
    "sphere": TestFunction("sphere", "Sphere f1", sphere, -100.0, 100.0),
    "alpine": TestFunction("alpine", "Alpine f2", alpine, -10.0, 10.0),
}
"""The functions of Table 3, by name, in 30 dimensions."""


def get_function(name: str, dim: int | None = None) -> TestFunction:
    """The named test function, optionally in another dimension.

    Raises:
        ValueError: for an unknown name or a dimension below 1.
    """
    try:
        fn = FUNCTIONS[name]
    except KeyError:
        raise ValueError(f"unknown test function {name!r}; choose one of: {', '.join(FUNCTIONS)}") from None
    if dim is None:
        return fn
    if dim < 1:
        raise ValueError(f"dimension must be at least 1, got {dim}")
    return TestFunction(fn.name, fn.label, fn.func, fn.lower, fn.upper, dim)
