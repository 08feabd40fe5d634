"""A swarm: several UAVs planned together, conflict-free under one exact separation rule (issue 17).

The model is :mod:`planner.swarm.problem`; the independent checker :mod:`planner.swarm.checker`; the
solvers prioritized planning and CBS (:mod:`planner.swarm.solvers`) and coevolving ant colonies
(:mod:`planner.swarm.colony`), by name in :mod:`planner.swarm.registry`; the smoothed flight
:mod:`planner.swarm.flight`.
"""

from planner.swarm.checker import Conflict as Conflict
from planner.swarm.checker import PlanCheck as PlanCheck
from planner.swarm.checker import check_plan as check_plan
from planner.swarm.flight import SwarmFlight as SwarmFlight
from planner.swarm.flight import position_at as position_at
from planner.swarm.flight import smooth_swarm as smooth_swarm
from planner.swarm.problem import Agent as Agent
from planner.swarm.problem import Swarm as Swarm
from planner.swarm.problem import SwarmError as SwarmError
from planner.swarm.problem import random_agents as random_agents
from planner.swarm.registry import DEFAULT_TIME_LIMIT_S as DEFAULT_TIME_LIMIT_S
from planner.swarm.registry import SOLVERS as SOLVERS
from planner.swarm.registry import solve as solve
from planner.swarm.registry import swarm_stream as swarm_stream
from planner.swarm.solvers import SwarmResult as SwarmResult
from planner.swarm.solvers import SwarmSnapshot as SwarmSnapshot
