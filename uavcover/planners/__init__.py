"""Classical planners and the evaluation harness, behind one planner interface.

`get_planner(name, **options)` builds one of `planner_names()`: `nrl` (the paper's static
Voronoi baseline), `frontier` (coordinated frontier exploration), `lawnmower` (the
parallel-strip survey), `random` and `optimal` (the CP-SAT optimum, small grids). Every
planner is a `Planner`: `reset(env)` after `env.reset`, then `planner(env) -> (E, n)`.
"""

from uavcover.planners.base import (
    Planner,
    get_planner,
    planner_info,
    planner_names,
    register,
    rollout,
)
from uavcover.planners.bound import bound_parts, lower_bounds

__all__ = [
    "Planner",
    "bound_parts",
    "get_planner",
    "lower_bounds",
    "planner_info",
    "planner_names",
    "register",
    "rollout",
]
