"""The one planner interface, the registry of planner names, and a rollout that uses them.

A planner acts on a batched `CoverageEnv`: `reset(env)` after every `env.reset`, then
`planner(env) -> actions (E, n)` once per step. Classical planners here and learned ones
(registered by `uavcover.learn`) share it, so evaluation, logging and conversion into
missions treat them alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uavcover.env.core import CoverageEnv
from uavcover.env.rollout import Episodes, collect
from uavcover.errors import ConfigError


@runtime_checkable
class Planner(Protocol):
    """What every planner offers.

    name:    the registry name (e.g. "nrl").
    learned: True for planners that load a trained policy (they accept `policy=PATH`).
    """

    name: str
    learned: bool

    def reset(self, env: CoverageEnv) -> None:
        """Plan for (or forget) the episodes `env` has just been reset to."""

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        """Actions (E, n) int in 0..8 for the current step of every environment."""


@dataclass(frozen=True)
class PlannerInfo:
    """A registry entry: how to build a planner and one line about it."""

    name: str
    factory: Callable[..., Planner]
    summary: str
    learned: bool = False


_REGISTRY: dict[str, PlannerInfo] = {}


def register(
    name: str, factory: Callable[..., Planner], summary: str, learned: bool = False
) -> None:
    """Add (or replace) a planner name; learned planners register from their own layer."""
    _REGISTRY[name] = PlannerInfo(name, factory, summary, learned)


def planner_names() -> list[str]:
    """Registered names, in registration order."""
    _ensure_builtin()
    return list(_REGISTRY)


def planner_info(name: str) -> PlannerInfo:
    """The registry entry of `name`; ConfigError naming the known ones if there is none."""
    _ensure_builtin()
    if name not in _REGISTRY:
        raise ConfigError(
            "planner", f"unknown planner {name!r}", f"use one of {', '.join(_REGISTRY)}"
        )
    return _REGISTRY[name]


def get_planner(name: str, **options: Any) -> Planner:
    """A new planner by registry name; options go to its constructor (keyword only)."""
    info = planner_info(name)
    try:
        return info.factory(**options)
    except TypeError as err:
        raise ConfigError("planner", f"{name}: bad option ({err})") from None


def rollout(
    env: CoverageEnv,
    planner: Planner,
    seeds: int | np.ndarray | None = None,
    on_step: Callable[[CoverageEnv], None] | None = None,
) -> Episodes:
    """Reset env (seeds as `CoverageEnv.reset`), run `planner` until every episode ends.

    on_step: called after reset and after every step (progress bars, recording).
    """
    env.reset(seeds)
    planner.reset(env)
    end_step = np.where(env.done, 0, -1)
    if on_step:
        on_step(env)
    while not env.done.all():
        env.step(planner(env))
        end_step = np.where((end_step < 0) & env.done, env.t, end_step)
        if on_step:
            on_step(env)
    return collect(env, end_step)


def _ensure_builtin() -> None:
    if "nrl" in _REGISTRY:
        return
    from uavcover.planners import frontier, lawnmower, nrl, optimal, randomwalk

    register("nrl", nrl.NRLPlanner, "the paper's Voronoi baseline: static plans on the full map")
    register(
        "frontier", frontier.FrontierPlanner, "coordinated frontier exploration (Burgard 2005)"
    )
    register(
        "frontier-plus",
        frontier.frontier_plus,
        "frontier that picks up isolated cells and dead-reckons teammates under delay",
    )
    register("lawnmower", lawnmower.LawnmowerPlanner, "parallel-strip survey over the area outline")
    register("random", randomwalk.RandomPlanner, "uniform random valid actions (a floor)")
    register("optimal", optimal.OptimalPlanner, "clairvoyant CP-SAT optimum T* (small grids)")
