"""The paper's unknown-environment coverage task as a batched environment.

`CoverageEnv` steps E environments at once on arrays; `parallel_env` is a PettingZoo
`ParallelEnv` over one of them. `TaskConfig` holds the task's settings and defaults.
"""

from uavcover.env.actions import ACTION_NAMES, NUM_ACTIONS
from uavcover.env.config import RewardWeights, TaskConfig
from uavcover.env.core import CoverageEnv, SensorGroup, StepResult
from uavcover.env.instances import MapSpec
from uavcover.env.observe import obs_dim

__all__ = [
    "ACTION_NAMES",
    "NUM_ACTIONS",
    "CoverageEnv",
    "MapSpec",
    "RewardWeights",
    "SensorGroup",
    "StepResult",
    "TaskConfig",
    "obs_dim",
]

from uavcover.env.pettingzoo_env import CoverageParallelEnv, parallel_env

__all__ += ["CoverageParallelEnv", "parallel_env"]
