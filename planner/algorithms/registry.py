"""One registry of the planners, so the CLI, the app and the benchmarks build them alike."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from planner.algorithms.baca import BACAConfig, baca
from planner.maps.grid import Grid
from planner.algorithms.iaca import IACAConfig, iaca
from planner.algorithms.stream import Snapshot
from planner.maps.voxel import AnyGrid

ALGORITHM_NAMES = ("baca", "iaca", "ga", "optimal")


@dataclasses.dataclass(frozen=True)
class OptimalConfig:
    """The exact optimum (A*) has no parameters."""

    def validate(self) -> None:
        return None

    def as_dict(self) -> dict[str, object]:
        return {}


def _config_class(name: str) -> type:
    if name == "baca":
        return BACAConfig
    if name == "iaca":
        return IACAConfig
    if name == "ga":
        from planner.algorithms.ga import GAConfig

        return GAConfig
    if name == "optimal":
        return OptimalConfig
    raise ValueError(f"unknown algorithm {name!r}; choose one of: {', '.join(ALGORITHM_NAMES)}")


def parameter_names(name: str) -> list[str]:
    """Names of the parameters the algorithm takes."""
    return [f.name for f in dataclasses.fields(_config_class(name))]


def make_config(name: str, **params: Any) -> Any:
    """The algorithm's config with the paper's defaults, overridden by ``params``.

    Raises:
        ValueError: for an unknown algorithm or parameter, or a value out of range.
    """
    cls = _config_class(name)
    known = set(parameter_names(name))
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"{name} has no parameter {', '.join(unknown)}; it takes: {', '.join(sorted(known)) or 'none'}")
    config = cls(**params)
    config.validate()
    return config


def make_stream(name: str, grid: AnyGrid, config: Any, rng: np.random.Generator) -> Iterator[Snapshot]:
    """The snapshot stream of ``name`` on ``grid``.

    Raises:
        UnreachableGoal: at once if E cannot be reached from S.
    """
    factory: Callable[..., Iterator[Snapshot]]
    if name == "baca":
        factory = baca
    elif name == "iaca":
        factory = iaca
    elif name == "ga":
        from planner.algorithms.ga import ga

        factory = ga
    elif name == "optimal":
        from planner.algorithms.optimal import optimal_stream

        return optimal_stream(grid)
    else:
        raise ValueError(f"unknown algorithm {name!r}; choose one of: {', '.join(ALGORITHM_NAMES)}")
    return factory(grid, config, rng)
