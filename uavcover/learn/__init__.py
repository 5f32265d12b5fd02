"""Learned planners: EMAC (the paper's algorithm and the stronger emac-ppo variant), IAC
and IQL, their training loops, checkpoints, and the policies shipped as package data.

Importing this package registers the learned planners with `uavcover.planners`:
`emac` (EMAC checkpoints; default `builtin:emac`, the generalist), `iac` and `iql`.
"""

from uavcover.learn.policy import LearnedPlanner, builtin_names, resolve_policy
from uavcover.planners import register


def _emac(policy: str = "builtin:emac", **options) -> LearnedPlanner:
    return LearnedPlanner(policy, name="emac", **options)


def _iac(policy: str = "builtin:iac-16", **options) -> LearnedPlanner:
    return LearnedPlanner(policy, name="iac", **options)


def _iql(policy: str = "builtin:iql-16", **options) -> LearnedPlanner:
    return LearnedPlanner(policy, name="iql", **options)


register("emac", _emac, "EMAC: the learned team policy (a trained checkpoint)", learned=True)
register("iac", _iac, "IAC: independent actor-critic baseline (a trained checkpoint)", learned=True)
register("iql", _iql, "IQL: independent Q-learning baseline (a trained checkpoint)", learned=True)

__all__ = ["LearnedPlanner", "builtin_names", "resolve_policy"]
