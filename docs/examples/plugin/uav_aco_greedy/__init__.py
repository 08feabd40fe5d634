"""uav-aco-greedy: a planner plugin for uav-aco, registered through the entry point ``uav_aco.algorithms``.

The entry point ``greedy = "uav_aco_greedy:GREEDY"`` in ``pyproject.toml`` loads :data:`GREEDY`, the
planner's one :class:`~planner.algorithms.registry.Algorithm` object: its name, title, config class, specs,
stream function and what the app shows of it.
"""

from __future__ import annotations

from planner.algorithms.registry import Algorithm, GuiInfo
from uav_aco_greedy.greedy import SPECS, GreedyConfig, greedy

GREEDY = Algorithm(
    name="greedy",
    title="greedy best-first descent on the goal distance (a teaching foil: it may fail)",
    config_class=GreedyConfig,
    stream=greedy,
    specs=SPECS,
    gui=GuiInfo(
        "Greedy",
        colony=False,
        compare=True,
        color=(20, 160, 90),
        note="Greedy always takes the free neighbour closest to E, and gives up when it has none.",
    ),
)

__all__ = ["GREEDY", "GreedyConfig", "greedy"]
