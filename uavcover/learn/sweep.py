"""The sweep file of `uavcover sweep`: what to train, which settings to vary, how to judge.

```yaml
algo: emac-ppo
task: {size: 8, agents: 2}          # any task field (env/config.py); default the default task
train: {envs: 16, eval_every: 50}   # training settings every trial shares (what --set takes)
budget: {episodes: 400}             # or {time_limit_s: 60}, or both (whichever comes first)
grid: {lr: [0.0003, 0.0007], entropy_coef: [0.0, 0.01]}
# or: random: {count: 8, seed: 0, space: {lr: {loguniform: [1e-4, 1e-3]}, epochs: [2, 4]}}
seeds: [0, 1]                        # training seeds: every point is trained once per seed
eval: {trials: 20, seed: 5000}       # held-out evaluation seeds 5000 .. 5019
```

A swept or fixed name is a training setting (`runner.make_config` checks it as it checks
`uavcover train --set`); a task field the training has goes to both the training and the
evaluation task, and the evaluation-only factors (`drop_agents`, `min_agents`,
`drop_window`) to the evaluation alone. The evaluation uses the evaluation collision
rule, as `uavcover eval` does. Every value is checked when the file is loaded, so a bad
one is a one-line `FILE:LINE field: problem`, as in a mission file (`uavcover.yamlfile`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from uavcover.env.config import TaskConfig
from uavcover.errors import ConfigError, InputError
from uavcover.learn import runner
from uavcover.yamlfile import Located, parse_mapping, problem, read_text

#: The learned planner that evaluates each algorithm's checkpoints.
PLANNER = {"emac": "emac", "emac-ppo": "emac", "iac": "iac", "iac-ppo": "iac", "iql": "iql"}
#: Task factors that only the evaluation has (training knows dropout only as a probability).
EVAL_ONLY = ("drop_agents", "min_agents", "drop_window")
#: Settings the sweep sets itself, and where.
RESERVED = {
    "seed": "the training seeds are the sweep's seeds: list",
    "episodes": "the budget: sets it",
    "time_limit_s": "the budget: sets it",
    "torch_threads": "every trial runs on one CPU (one torch thread)",
    "update_threads": "every trial runs on one CPU (one torch thread)",
}
UNKNOWN_KEY = (
    "unknown key (a sweep file has algo, task, train, budget, grid or random, seeds, eval)"
)

UNKNOWN_RANGE = "unknown key (a range is uniform, loguniform or int: [lo, hi])"


class SweepError(InputError):
    """A sweep file that cannot be run, with its file and line."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Budget(_Strict):
    episodes: int | None = Field(None, ge=1)
    time_limit_s: float | None = Field(None, gt=0)

    @model_validator(mode="after")
    def _one(self) -> _Budget:
        if self.episodes is None and self.time_limit_s is None:
            raise ValueError("give episodes: N or time_limit_s: S (or both)")
        return self


class _Eval(_Strict):
    trials: int = Field(100, ge=1)
    seed: int = Field(5000, ge=0)


class _Range(_Strict):
    """A random search's range for one name: exactly one of the three."""

    uniform: tuple[float, float] | None = None
    loguniform: tuple[float, float] | None = None
    integers: tuple[int, int] | None = Field(None, alias="int")

    @model_validator(mode="after")
    def _one(self) -> _Range:
        given = [k for k in ("uniform", "loguniform", "integers") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of uniform: [lo, hi], loguniform or int")
        lo, hi = getattr(self, given[0])
        if not lo <= hi:
            raise ValueError(f"lo {lo} is above hi {hi}")
        if given[0] == "loguniform" and lo <= 0:
            raise ValueError("loguniform: both ends must be above 0")
        return self


class _Random(_Strict):
    count: int = Field(ge=1)
    seed: int = Field(ge=0)
    space: dict[str, Any] = Field(min_length=1)  # choices [..] or a _Range, checked apart


class _SweepFile(_Strict):
    algo: str
    task: dict[str, Any] = {}
    train: dict[str, Any] = {}
    budget: _Budget
    grid: dict[str, list[Any]] | None = None
    random: _Random | None = None
    seeds: list[int] = Field(min_length=1)
    eval: _Eval = _Eval()

    @model_validator(mode="after")
    def _search(self) -> _SweepFile:
        if (self.grid is None) == (self.random is None):
            raise ValueError("give exactly one of grid: {name: [values]} or random: {count, ...}")
        return self


@dataclass(frozen=True)
class Trial:
    """One training and its evaluation: a point of the search and one training seed.

    settings: every training setting given to `runner.make_config` (point, task, budget,
    seed, one thread); eval_task: TaskConfig's arguments of the held-out evaluation.
    """

    id: str
    point: int
    values: dict[str, Any]
    seed: int
    algo: str
    settings: dict[str, Any]
    eval_task: dict[str, Any]
    eval_trials: int
    eval_seed: int

    def record(self) -> dict[str, Any]:
        """What a finished trial's result must match to be reused on resume."""
        return {
            "algo": self.algo,
            "settings": self.settings,
            "eval_task": self.eval_task,
            "eval_trials": self.eval_trials,
            "eval_seed": self.eval_seed,
        }


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: the swept names, the points, every trial, the file's text."""

    path: str
    text: str
    algo: str
    names: tuple[str, ...]
    points: tuple[dict[str, Any], ...]
    trials: tuple[Trial, ...]
    search: str  # "grid" or "random"


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; SweepError (`FILE:LINE field: problem`) if it is bad."""
    path = Path(path)
    text = read_text(path, SweepError, "the sweep file", "a sweep .yaml")
    return parse_sweep(text, path.name, str(path))


def parse_sweep(text: str, label: str = "sweep.yaml", path: str = "") -> Sweep:
    """Check sweep YAML text (`label` names it in messages) and expand it into trials."""
    where = parse_mapping(text, label, SweepError, "algo:, budget:, grid:, seeds:, ...")
    spec = where.validate(_SweepFile, UNKNOWN_KEY)
    if spec.algo not in runner.ALGORITHMS:
        raise where.error(("algo",), f"use one of {', '.join(runner.ALGORITHMS)}")
    train_fields = {f.name for f in fields(type(runner.make_config(spec.algo)))}
    task_fields = {f.name for f in fields(TaskConfig)}
    for key in spec.task:
        if key not in task_fields:
            raise where.error(("task", key), "not a task field (training settings go in train:)")
    for section, names in (("task", spec.task), ("train", spec.train)):
        for key in names:
            _check_name(where, (section, key), key, train_fields, task_fields)
    fixed = {**spec.task, **spec.train}
    budget = spec.budget.model_dump(exclude_none=True)
    base = Point(spec.algo, train_fields, task_fields, budget)
    _check_point(where, ("task",), base, fixed)
    if spec.grid is not None:
        search, section = "grid", ("grid",)
        swept = spec.grid
        for key, values in swept.items():
            _check_name(where, (*section, key), key, train_fields, task_fields)
            if not values:
                raise where.error((*section, key), "give at least one value")
            for i, value in enumerate(values):
                _check_point(where, (*section, key, i), base, {**fixed, key: value})
        points = [dict(zip(swept, combo, strict=True)) for combo in _product(list(swept.values()))]
    else:
        assert spec.random is not None
        search, section = "random", ("random", "space")
        swept = {}
        for key, value in spec.random.space.items():
            _check_name(where, (*section, key), key, train_fields, task_fields)
            swept[key] = _choices_or_range(where, (*section, key), value)
        for key, dist in swept.items():
            ends = dist if isinstance(dist, list) else _ends(dist)
            if not ends:
                raise where.error((*section, key), "give at least one value")
            for i, value in enumerate(ends):
                _check_point(where, (*section, key, i), base, {**fixed, key: value})
        points = _sample(swept, spec.random.count, spec.random.seed)
    if len(set(spec.seeds)) != len(spec.seeds):
        raise where.error(("seeds",), "a seed is listed twice")
    names = tuple(swept)
    trials = []
    for p, values in enumerate(points):
        settings, eval_task = _check_point(where, section, base, {**fixed, **values})
        for seed in spec.seeds:
            trials.append(
                Trial(
                    id=f"p{p:03d}-s{seed}",
                    point=p,
                    values=values,
                    seed=seed,
                    algo=spec.algo,
                    settings={**settings, "seed": seed},
                    eval_task=eval_task,
                    eval_trials=spec.eval.trials,
                    eval_seed=spec.eval.seed,
                )
            )
    return Sweep(path or label, text, spec.algo, names, tuple(points), tuple(trials), search)


@dataclass(frozen=True)
class Point:
    """How the names of one point become a training config and an evaluation task."""

    algo: str
    train_fields: set[str]
    task_fields: set[str]
    budget: dict[str, Any]

    def split(self, values: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        """(training settings, evaluation task arguments) of `values`."""
        settings = {k: v for k, v in values.items() if k in self.train_fields}
        # a time budget alone keeps the default episodes (their count also sets anneal_lr's
        # schedule), and the clock stops the training sooner
        settings |= self.budget | {"torch_threads": 1, "update_threads": 1}
        task = {k: v for k, v in values.items() if k in self.task_fields and k != "collision"}
        if "sensors" in task and task["sensors"] is not None:
            task["sensors"] = tuple(task["sensors"])
        return settings, task | {"collision": "deactivate"}


def _check_name(where: Located, loc: tuple, key: str, train: set[str], task: set[str]) -> None:
    if key in RESERVED:
        raise where.error(loc, f"the sweep sets {key} itself ({RESERVED[key]})")
    if key in train or key in EVAL_ONLY:
        return
    if key in task:  # near_field, far_field: the policy's inputs are trained at the default
        raise where.error(loc, "the training cannot vary this task field; leave it out")
    raise where.error(loc, "not a training setting or task field (see docs/learning.md)")


def _check_point(
    where: Located, loc: tuple, base: Point, values: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The point's (training settings, evaluation task), or its problem at `loc`."""
    settings, task = base.split(values)
    try:
        runner.make_config(base.algo, **settings)
        TaskConfig(**task)
    except ConfigError as err:
        raise where.error(loc, err.problem + (f" ({err.fix})" if err.fix else "")) from None
    except (TypeError, ValueError) as err:
        raise where.error(loc, f"bad value ({err})") from None
    return _plain(settings), _plain(task)


def _plain(values: dict[str, Any]) -> dict[str, Any]:
    """Tuples as lists: what a trial's JSON record holds, so records compare equal."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in values.items()}


def _choices_or_range(where: Located, loc: tuple, value: Any) -> list[Any] | _Range:
    """A random search's values for one name: a list of choices, or a range."""
    if isinstance(value, list):
        return value
    if not isinstance(value, dict):
        raise where.error(loc, "give a list of choices or {uniform|loguniform|int: [lo, hi]}")
    try:
        return _Range.model_validate(value)
    except ValidationError as err:
        first = err.errors(include_url=False)[0]
        raise where.error((*loc, *first["loc"]), problem(first, UNKNOWN_RANGE)) from None


def _product(lists: list[list[Any]]) -> list[tuple[Any, ...]]:
    out: list[tuple[Any, ...]] = [()]
    for values in lists:
        out = [(*head, v) for head in out for v in values]
    return out


def _ends(dist: _Range) -> list[Any]:
    for kind in ("uniform", "loguniform", "integers"):
        ends = getattr(dist, kind)
        if ends is not None:
            return list(ends)
    return []


def _sample(space: dict[str, list[Any] | _Range], count: int, seed: int) -> list[dict[str, Any]]:
    """`count` points drawn with seed `seed`: the same points on every run (resume)."""
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(count):
        point: dict[str, Any] = {}
        for key, dist in space.items():
            if isinstance(dist, list):
                point[key] = dist[int(rng.integers(len(dist)))]
            elif dist.uniform is not None:
                point[key] = float(rng.uniform(*dist.uniform))
            elif dist.loguniform is not None:
                lo, hi = dist.loguniform
                point[key] = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
            else:
                assert dist.integers is not None
                point[key] = int(rng.integers(dist.integers[0], dist.integers[1] + 1))
        points.append(point)
    return points
