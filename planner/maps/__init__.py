"""Maps: the one map model (a grid of columns with heights over levels), its movement rules and move tables,
map files (versions 1 and 2, Moving AI ``.map``), bundled maps and seeded generators.

The public surface; callers may import these from ``planner.maps``::

    from planner.maps import Grid, MapFile, Rule, load_map
"""

from planner.maps.generate import GENERATORS as GENERATORS
from planner.maps.generate import generate as generate
from planner.maps.grid import Grid as Grid
from planner.maps.grid import MoveTables as MoveTables
from planner.maps.grid import Rule as Rule
from planner.maps.grid import UnreachableGoal as UnreachableGoal
from planner.maps.grid import rule_names as rule_names
from planner.maps.mapfile import MapError as MapError
from planner.maps.mapfile import MapFile as MapFile
from planner.maps.mapfile import bundled_map_names as bundled_map_names
from planner.maps.mapfile import load_map as load_map
from planner.maps.mapfile import parse_map_json as parse_map_json
