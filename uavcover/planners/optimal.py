"""`optimal`: the clairvoyant centralized optimum T* by a time-expanded CP-SAT model.

For small instances only (OR-tools, the optional extra `uavcover[oracle]`). Following
the bound's model (`bound.py`), with horizon T:

- x[i, t, p] (bool): agent i stands on free cell p after step t; exactly one p per (i, t);
  x[i, 0, start_i] = 1; cells farther than t BFS steps from start_i are left out.
- Moves: x[i, t+1, q] implies the OR of x[i, t, p] over q and its legal neighbours p
  (8-connected, no corner cutting).
- Coverage: v[i, p] (agent i ever stands on p) implies the OR of x[i, t, p] over t; each
  needed cell c needs the OR of v[i, p] over p in agent i's k_i-window around c.
- Teammates never collide as the evaluation task ("deactivate") defines it: at most one
  agent per cell and step, nobody enters a cell a teammate held the step before (this
  also forbids swaps), and no two diagonal moves cross one corner.

T grows from the lower bound LB until the model is feasible; T* is that T, proven optimal
when every smaller horizon was proven infeasible within the time limit. The plan is then
flown step by step; it is optimal only without wind and dropout (clairvoyance covers the
map, not the dice), and under them an agent pushed off its plan steers back by BFS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from uavcover.env.actions import action_from_delta
from uavcover.env.core import CoverageEnv
from uavcover.errors import ConfigError, InputError
from uavcover.planners.bound import lower_bounds
from uavcover.planners.grid import bfs_distance, neighbour_cells
from uavcover.planners.steer import choose_actions, target_costs


@dataclass(frozen=True)
class OptimalPlan:
    """T* for one instance and its joint plan.

    horizon: T*, the steps the plan needs to see every needed cell.
    paths:   (n, T* + 1, 2) int cell of each agent after each step (t = 0 is the start).
    proven:  every shorter horizon was proven infeasible (else T* is an upper bound).
    """

    horizon: int
    paths: np.ndarray
    proven: bool


def _cp_model() -> Any:
    try:
        from ortools.sat.python import cp_model
    except ImportError:  # pragma: no cover - depends on the installed extras
        raise InputError("planner optimal needs OR-tools: pip install 'uavcover[oracle]'") from None
    return cp_model


def solve_instance(
    free: np.ndarray,
    needed: np.ndarray,
    starts: np.ndarray,
    sensors: np.ndarray,
    t_min: int = 0,
    t_max: int = 100,
    time_limit_s: float = 30.0,
    workers: int = 1,
) -> OptimalPlan | None:
    """Smallest horizon in t_min..t_max with a collision-free covering plan (None if none).

    free, needed: (H, W) bool; starts: (n, 2) int; sensors: (n,) odd k per agent.
    time_limit_s: per horizon; a horizon that runs out counts as not proven infeasible.
    """
    proven = True
    for horizon in range(max(t_min, 0), t_max + 1):
        status, paths = _solve_horizon(
            free, needed, starts, sensors, horizon, time_limit_s, workers
        )
        if paths is not None:
            return OptimalPlan(horizon, paths, proven)
        if status != "infeasible":
            proven = False
    return None


def _solve_horizon(
    free: np.ndarray,
    needed: np.ndarray,
    starts: np.ndarray,
    sensors: np.ndarray,
    horizon: int,
    time_limit_s: float,
    workers: int,
) -> tuple[str, np.ndarray | None]:
    cp_model = _cp_model()
    h, w = free.shape
    n = len(starts)
    model = cp_model.CpModel()
    src = np.zeros((n, h, w), dtype=bool)
    src[np.arange(n), starts[:, 0], starts[:, 1]] = True
    dist = bfs_distance(np.broadcast_to(free, (n, h, w)), src)
    cells = [tuple(int(v) for v in c) for c in np.argwhere(free)]
    nbrs = {c: [*neighbour_cells(*c, free), c] for c in cells}
    x: list[list[dict[tuple[int, int], Any]]] = []
    for i in range(n):
        xi = []
        for t in range(horizon + 1):
            xi.append({c: model.NewBoolVar("") for c in cells if dist[i][c] <= t})
            model.AddExactlyOne(xi[t].values())
        x.append(xi)
        model.Add(x[i][0][tuple(int(v) for v in starts[i])] == 1)
        for t in range(horizon):
            for q, var in x[i][t + 1].items():
                model.AddBoolOr([var.Not()] + [x[i][t][p] for p in nbrs[q] if p in x[i][t]])
    # coverage
    visit: list[dict[tuple[int, int], Any]] = []
    for i in range(n):
        vi = {}
        for c in cells:
            stands = [x[i][t][c] for t in range(horizon + 1) if c in x[i][t]]
            if stands:
                vi[c] = model.NewBoolVar("")
                model.AddBoolOr([vi[c].Not(), *stands])
        visit.append(vi)
    for r, c in np.argwhere(needed):
        seers = []
        for i in range(n):
            rad = int(sensors[i]) // 2
            for p, var in visit[i].items():
                if abs(p[0] - r) <= rad and abs(p[1] - c) <= rad:
                    seers.append(var)
        if not seers:
            return "infeasible", None
        model.AddBoolOr(seers)
    if n > 1:
        _no_collisions(model, x, free, horizon)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit_s)
    solver.parameters.num_workers = int(workers)
    status = solver.Solve(model)
    if status == cp_model.INFEASIBLE:
        return "infeasible", None
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return "unknown", None
    paths = np.zeros((n, horizon + 1, 2), dtype=np.int64)
    for i in range(n):
        for t in range(horizon + 1):
            paths[i, t] = next(c for c, v in x[i][t].items() if solver.Value(v))
    return "feasible", paths


def _no_collisions(model: Any, x: list, free: np.ndarray, horizon: int) -> None:
    n = len(x)
    h, w = free.shape
    for t in range(horizon + 1):
        cells = set().union(*(x[i][t].keys() for i in range(n)))
        for c in cells:
            here = [x[i][t][c] for i in range(n) if c in x[i][t]]
            if len(here) > 1:
                model.AddAtMostOne(here)
            if t < horizon:
                for i in range(n):
                    for j in range(n):
                        if i != j and c in x[j][t] and c in x[i][t + 1]:
                            model.AddBoolOr([x[j][t][c].Not(), x[i][t + 1][c].Not()])
    blocks = [
        (r, c) for r in range(h - 1) for c in range(w - 1) if free[r : r + 2, c : c + 2].all()
    ]
    for t in range(horizon):
        for r, c in blocks:
            a, b, cc, d = (r, c), (r, c + 1), (r + 1, c), (r + 1, c + 1)
            diag1 = [(a, d), (d, a)]
            diag2 = [(b, cc), (cc, b)]
            for i in range(n):
                for j in range(n):
                    if i == j:
                        continue
                    for p, q in diag1:
                        for p2, q2 in diag2:
                            lits = [
                                x[i][t].get(p),
                                x[i][t + 1].get(q),
                                x[j][t].get(p2),
                                x[j][t + 1].get(q2),
                            ]
                            if all(v is not None for v in lits):
                                model.AddBoolOr([v.Not() for v in lits])


class OptimalPlanner:
    """Clairvoyant joint plan of minimum length per environment, solved at reset.

    max_cells:    refuse grids larger than this (H * W); the model grows as n * T * cells.
    time_limit_s: CP-SAT time per horizon.
    """

    name = "optimal"
    learned = False

    def __init__(
        self, max_cells: int = 144, time_limit_s: float = 30.0, workers: int = 1, seed: int = 0
    ) -> None:
        self.max_cells = max_cells
        self.time_limit_s = time_limit_s
        self.workers = workers
        self.seed = seed
        self.plans: list[OptimalPlan | None] = []

    def reset(self, env: CoverageEnv) -> None:
        if env.h * env.w > self.max_cells:
            raise ConfigError(
                "planner",
                f"optimal is for small grids: {env.h} x {env.w} is over {self.max_cells} cells",
                "use --size 8 or smaller",
            )
        inst = env.instances
        assert inst is not None, "reset the env before the planner"
        lbs = lower_bounds(inst, env.sensor_k)
        free = inst.area & ~inst.obstacles
        self.plans = [
            solve_instance(
                free[e],
                inst.needed[e],
                inst.starts[e],
                env.sensor_k,
                int(lbs[e]),
                env.config.max_steps,
                self.time_limit_s,
                self.workers,
            )
            for e in range(env.num_envs)
        ]
        self.free = free
        self.rng = np.random.default_rng([self.seed, int(env.seeds[0])])

    @property
    def horizons(self) -> np.ndarray:
        """(E,) T* per environment (-1 where no plan fits max_steps)."""
        return np.array([p.horizon if p else -1 for p in self.plans], dtype=np.int64)

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        e, n, t = env.num_envs, env.n, env.t
        here = env.pos.copy()
        nxt = env.pos.copy()
        for ei, plan in enumerate(self.plans):
            if plan is not None:
                here[ei] = plan.paths[:, min(t, plan.horizon)]
                nxt[ei] = plan.paths[:, min(t + 1, plan.horizon)]
        on_plan = (env.pos == here).all(axis=-1)
        actions = np.zeros((e, n), dtype=np.int64)
        if not on_plan.all():
            actions = choose_actions(env, target_costs(env, nxt, self.free), self.rng)
        for ei, i in np.argwhere(on_plan):
            d = nxt[ei, i] - here[ei, i]
            actions[ei, i] = action_from_delta(int(d[0]), int(d[1]))
        return actions
