"""What the training loops share: task construction, rollouts into preallocated storage,
greedy evaluation, training curves (CSV + PNG) and checkpoints.

Checkpoints are plain dicts of tensors and primitives, so `torch.load(path,
weights_only=True)` opens them: {"format", "algo", "config", "task", "state", "meta"}.

Over 400 lines on purpose: these are the pieces every training loop shares, and each
algorithm file stays one readable loop because they live here.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch

from uavcover.env.config import RewardWeights, TaskConfig
from uavcover.env.core import CoverageEnv
from uavcover.env.features import NUM_FEATURES
from uavcover.env.instances import MapSpec
from uavcover.env.memory import keep_freed_memory
from uavcover.env.rollout import run_episodes
from uavcover.errors import ConfigError
from uavcover.learn.inputs import (
    FEATURES_KEY,
    moves_first,
    policy_obs,
    policy_obs_dims,
    pooled_cell,
    pooled_state,
)
from uavcover.learn.shield import GUST_PENALTY, shielded_actions

CHECKPOINT_FORMAT = "uavcover.policy.v1"
#: First seed of the greedy evaluations during training (training seeds stay far below).
EVAL_SEED = 10_000_000


@dataclass(frozen=True)
class RunSettings:
    """The settings every training run shares: its task and its budget."""

    # task (trained with the training collision rule: no-move plus penalty)
    size: int = 16
    """grid side M"""
    agents: int = 3
    """team size n"""
    sensors: tuple[int, ...] | None = None
    """sensor side k per agent; None = all 7"""
    obstacle_density: float = 0.1
    """fraction of random obstacle cells"""
    max_steps: int = 100
    """episode timeout"""
    comm_delay: int = 0
    """training-time communication delay (the paper trains without factors)"""
    wind: float = 0.0
    """training-time wind turbulence probability"""
    dropout_prob: float = 0.0
    """training-time per-step dropout probability"""
    rewards: RewardWeights = field(default_factory=RewardWeights)
    """reward weights of the training task"""
    collision: str = "stop"
    """the training collision rule: "stop" (no-move plus penalty) or "deactivate" (the
    agent is out, as in evaluation)"""
    teammates: bool = False
    """the policy also sees where its teammates are (`uavcover.env.teammates`; not in the
    paper, whose agents see each other only through the shared visit history)"""
    action_features: bool = False
    """the policy also reads planner features of each of its 9 actions (geodesic distance
    to frontiers, its own Voronoi share, gains, teammates, wind risk:
    `uavcover.env.features`); not in the paper"""
    # budget
    episodes: int = 15_000
    """training episodes (the paper trains 15,000)"""
    envs: int = 64
    """parallel environments E: one batch of E episodes per update"""
    seed: int = 0
    """seed of parameters, sampling and training instances"""
    time_limit_s: float | None = None
    """stop after this much wall time (None: run all episodes)"""
    torch_threads: int = 1
    """torch CPU threads while collecting episodes: 1, since the networks are small and the
    env's compiled kernels use the cores"""
    update_threads: int = 1
    """torch CPU threads during the update (the env is idle then); every preset uses 1: on a
    loaded 2-core machine 2 threads thrashed (docs/learning.md, throughput)"""
    # evaluation during training (the paper: every 100 episodes, 40 greedy episodes)
    eval_every: int = 100
    """episodes between greedy evaluations"""
    eval_episodes: int = 40
    """greedy episodes per evaluation"""

    def task(self) -> TaskConfig:
        """The training task."""
        return TaskConfig(
            size=self.size,
            agents=self.agents,
            sensors=self.sensors,
            obstacle_density=self.obstacle_density,
            max_steps=self.max_steps,
            comm_delay=self.comm_delay,
            wind=self.wind,
            dropout_prob=self.dropout_prob,
            collision=self.collision,  # type: ignore[arg-type]
            rewards=self.rewards,
        )


@dataclass(frozen=True)
class ActorCriticSettings(RunSettings):
    """The optimisation settings EMAC and IAC share (defaults: the paper's algorithm)."""

    variant: Literal["paper", "ppo"] = "paper"
    """"paper": Monte-Carlo returns, one update pass; "ppo": GAE + clipped PPO epochs"""
    lr: float = 5e-4
    """Adam learning rate"""
    gamma: float = 0.98
    """discount factor"""
    entropy_coef: float = 0.01
    """weight of the entropy bonus"""
    value_coef: float = 0.5
    """weight of the critic loss"""
    max_grad_norm: float = 0.5
    """gradient clipping: the norm of each actor (with EMAC's embeddings) and each critic"""
    normalize_advantages: bool = False
    """scale each batch's advantages (IAC: each agent's) to zero mean, unit variance"""
    anneal_lr: bool = False
    """decay the learning rate linearly to 0 over the episodes"""
    minibatches: int = 4
    """mini-batches per pass over a batch"""
    epochs: int = 1
    """passes over each batch ("paper": 1; the ppo presets use 4)"""
    gae_lambda: float = 0.95
    """GAE lambda (variant "ppo")"""
    clip: float = 0.2
    """PPO ratio clipping (variant "ppo")"""
    value_norm: bool = False
    """normalize value targets by running statistics (IAC: one per agent)"""


#: The training settings the ppo presets share (emac-ppo, iac-ppo): what MAPPO found to
#: matter (Yu et al. 2022, arXiv:2103.01955), on top of GAE and the clipped surrogate.
PPO_TRAINING: dict[str, Any] = dict(
    variant="ppo",
    epochs=4,
    value_norm=True,
    lr=7e-4,
    anneal_lr=True,
    normalize_advantages=True,
)


def anneal(optim: torch.optim.Optimizer, config: ActorCriticSettings, episodes: int) -> None:
    """Set the learning rate for the coming batch (linear decay to 0 when anneal_lr)."""
    if config.anneal_lr:
        for group in optim.param_groups:
            group["lr"] = config.lr * max(0.0, 1.0 - episodes / config.episodes)


def config_dict(config: RunSettings) -> dict[str, Any]:
    """A run's settings as plain data (for checkpoints and reports)."""
    out = asdict(config)
    out["sensors"] = list(config.sensors) if config.sensors is not None else None
    return out


#: act(obs {k: (E, n_k, L)}, mask (E, n, 9) bool, greedy) -> actions (E, n), their
#: log-probabilities (E, n), and the masked action scores (E, n, 9) (logits or Q-values)
ActFn = Callable[
    [dict[int, torch.Tensor], torch.Tensor, bool], tuple[torch.Tensor, torch.Tensor, torch.Tensor]
]


@dataclass
class TrainResult:
    """What a training run returns: its networks, curve and timing.

    networks: name -> module; `saved` names those a checkpoint keeps (what acting needs).
    """

    networks: dict[str, torch.nn.Module]
    saved: tuple[str, ...]
    curve: Curve
    episodes: int
    agent_steps: int
    wall_s: float
    config: RunSettings

    def state(self) -> dict[str, Any]:
        """The state dicts a checkpoint stores."""
        return {name: self.networks[name].state_dict() for name in self.saved}


@dataclass
class Batch:
    """One batch of E finished training episodes, time-major (T = steps run).

    obs: k -> (T, E, n_k, L_k); mask (T, E, n, 9); actions, logp, rewards, valid (T, E, n);
    state (T, E, S) global state; pos_flat (T, E, n) agent cell (row * W + col);
    episode_done (T, E) the episode ended at this step; completion (E,), coverage (E,).
    """

    obs: dict[int, np.ndarray]
    mask: np.ndarray
    actions: np.ndarray
    logp: np.ndarray
    rewards: np.ndarray
    valid: np.ndarray
    state: np.ndarray
    pos_flat: np.ndarray
    episode_done: np.ndarray
    completion: np.ndarray
    coverage: np.ndarray

    @property
    def agent_steps(self) -> int:
        return int(self.valid.sum())


class Rollout:
    """Runs E training environments and stores their episodes (storage allocated once)."""

    def __init__(
        self,
        task: TaskConfig,
        envs: int,
        with_state: bool,
        teammates: bool = False,
        features: bool = False,
        pooled: bool = False,
        map_spec: MapSpec | None = None,
    ) -> None:
        self.env = CoverageEnv(task, envs, map_spec)
        self.task = task
        self.teammates = teammates
        self.features = features
        self.pooled = pooled
        t, e, n = task.max_steps, envs, task.agents
        self.groups = [(g.k, g.agents) for g in self.env.groups]
        self.obs_dims = policy_obs_dims(self.env, teammates)
        self.obs = {
            g.k: np.zeros((t, e, len(g.agents), self.obs_dims[g.k]), np.float32)
            for g in self.env.groups
        }
        if features:
            self.obs[FEATURES_KEY] = np.zeros((t, e, n, 9, NUM_FEATURES), np.float32)
        self.mask = np.zeros((t, e, n, 9), bool)
        self.actions = np.zeros((t, e, n), np.int64)
        self.logp = np.zeros((t, e, n), np.float32)
        self.rewards = np.zeros((t, e, n), np.float32)
        self.valid = np.zeros((t, e, n), bool)
        self.with_state = with_state
        state_dim = (3 * 64 + 3 if pooled else self.env.state_dim) if with_state else 0
        self.state = np.zeros((t, e, state_dim), np.float32)
        self.pos_flat = np.zeros((t, e, n), np.int64)
        self.episode_done = np.zeros((t, e), bool)

    def collect(self, act: ActFn, seed: int) -> Batch:
        """Reset with seeds seed..seed+E-1 and step until every episode is over."""
        env = self.env
        env.reset(seed)
        steps = 0
        self.valid[:] = False
        self.rewards[:] = 0
        while not env.done.all():
            t = steps
            live = env.active & ~env.done[:, None]
            raw_mask = env.action_mask()
            mask = moves_first(raw_mask)
            obs = policy_obs(env, self.teammates, self.features, raw_mask)
            for k, arr in obs.items():
                self.obs[k][t] = arr
            self.mask[t] = mask
            # act only for the environments still playing: a batch runs until its longest
            # episode ends, and a trained policy finishes most long before (two thirds of
            # the rows were finished ones on the default task)
            playing = np.flatnonzero(~env.done)
            rows = slice(None) if len(playing) == len(env.done) else playing
            if self.with_state and self.pooled:  # finished rows are never read (not valid)
                self.state[t][rows] = pooled_state(env, rows=playing)
            elif self.with_state:
                self.state[t] = env.state()
            if self.pooled:
                self.pos_flat[t] = pooled_cell(env)
            else:
                self.pos_flat[t] = env.pos[..., 0] * env.w + env.pos[..., 1]
            with torch.no_grad():
                obs_t = {k: torch.from_numpy(v[rows]) for k, v in obs.items()}
                a, logp, _ = act(obs_t, torch.from_numpy(mask[rows]), False)
            self.actions[t] = 0  # finished environments stay (the env ignores them)
            self.actions[t][rows] = a.numpy()
            self.logp[t] = 0.0
            self.logp[t][rows] = logp.numpy()
            self.valid[t] = live
            was_done = env.done.copy()
            out = env.step(self.actions[t])
            self.rewards[t] = out.rewards
            self.episode_done[t] = env.done & ~was_done
            steps += 1
        sl = slice(0, steps)
        return Batch(
            obs={k: v[sl] for k, v in self.obs.items()},
            mask=self.mask[sl],
            actions=self.actions[sl],
            logp=self.logp[sl],
            rewards=self.rewards[sl],
            valid=self.valid[sl],
            state=self.state[sl],
            pos_flat=self.pos_flat[sl],
            episode_done=self.episode_done[sl],
            completion=env.completion_step.astype(np.float64).copy(),
            coverage=env.coverage().copy(),
        )


def discounted_returns(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Monte-Carlo returns R_t = sum_k gamma^k r_{t+k} over axis 0 of rewards (T, ...)."""
    out = np.zeros_like(rewards)
    running = np.zeros_like(rewards[0])
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


def gae(
    rewards: np.ndarray, valid: np.ndarray, values: np.ndarray, gamma: float, lam: float
) -> np.ndarray:
    """GAE(lambda) advantages (T, E, n) from rewards, valid and values (T, E, n); an agent's
    episode ends where it stops being valid (nothing is bootstrapped past it)."""
    t_len, e_len, n = valid.shape
    v = np.zeros((t_len + 1, e_len, n), np.float32)
    v[:t_len] = values * valid
    nxt = np.zeros_like(valid)
    nxt[:-1] = valid[1:]
    adv = np.zeros((t_len, e_len, n), np.float32)
    last = np.zeros((e_len, n), np.float32)
    for t in range(t_len - 1, -1, -1):
        cont = nxt[t].astype(np.float32)  # the agent acts again at t+1
        delta = rewards[t] + gamma * v[t + 1] * cont - v[t]
        last = delta + gamma * lam * cont * last
        adv[t] = last * valid[t]
    return adv


class RunningNorm:
    """Running mean and variance of value targets (Welford over batches)."""

    def __init__(self) -> None:
        self.mean, self.var, self.count = 0.0, 1.0, 1e-4

    def update(self, x: torch.Tensor) -> None:
        m, v, n = float(x.mean()), float(x.var(unbiased=False)), x.numel()
        delta, total = m - self.mean, self.count + n
        self.mean += delta * n / total
        self.var = (self.var * self.count + v * n + delta**2 * self.count * n / total) / total
        self.count = total

    @property
    def std(self) -> float:
        return max(self.var, 1e-8) ** 0.5


def greedy_evaluation(
    act: ActFn,
    task: TaskConfig,
    episodes: int,
    seed: int,
    teammates: bool = False,
    features: bool = False,
    map_spec: MapSpec | None = None,
) -> tuple[float, float]:
    """Mean completion time and coverage of `episodes` greedy episodes under the paper's
    evaluation rule (collisions deactivate), seeds seed..seed+episodes-1, with the
    conflict shield the learned planner acts with (`shield.py`); map_spec: a fixed area
    (or map) for every episode, as `CoverageEnv` takes it."""
    eval_task = task.with_(collision="deactivate")
    env = CoverageEnv(eval_task, episodes, map_spec)

    def policy(e: CoverageEnv) -> np.ndarray:
        raw_mask = e.action_mask()
        inputs = policy_obs(e, teammates, features, raw_mask)
        obs = {k: torch.from_numpy(v) for k, v in inputs.items()}
        with torch.no_grad():
            _, _, scores = act(obs, torch.from_numpy(moves_first(raw_mask)), True)
        return shielded_actions(e, scores, gust_penalty=GUST_PENALTY)

    ep = run_episodes(env, policy, seeds=seed)
    return float(ep.completion_time.mean()), float(ep.coverage.mean())


def eval_score(row: dict[str, float], max_steps: int) -> float:
    """How good a curve row is (lower is better): its mean completion time, plus the
    timeout times the share of cells left uncovered (so coverage decides first)."""
    return row["eval_completion"] + (1.0 - row["eval_coverage"]) * max_steps


def row_score(row: dict[str, float], max_steps: int) -> float:
    """What keep_best judges a curve row by (lower is better): its score over the task
    families where the run selects on them (`learn/selection.py`), else `eval_score`."""
    if "families_score" in row:
        return row["families_score"]
    return eval_score(row, max_steps)


@dataclass
class Curve:
    """The training curve: one row per evaluation."""

    rows: list[dict[str, float]] = field(default_factory=list)
    started: float = field(default_factory=time.perf_counter)

    def add(self, **row: float) -> None:
        self.rows.append({"wall_s": round(time.perf_counter() - self.started, 3), **row})

    def evaluate(self, act: ActFn, task: TaskConfig, config: RunSettings, episodes: int) -> None:
        """Add the row of a greedy evaluation after `episodes` training episodes: the mean
        completion time and coverage of config.eval_episodes episodes on seeds EVAL_SEED..
        (disjoint from the training seeds), the same seeds every time."""
        comp, cov = greedy_evaluation(
            act,
            task,
            config.eval_episodes,
            seed=EVAL_SEED,
            teammates=config.teammates,
            features=config.action_features,
        )
        self.add(episodes=episodes, eval_completion=comp, eval_coverage=cov)

    def write_csv(self, path: Path) -> None:
        if not self.rows:
            return
        with open(path, "w", newline="") as fh:
            writer = csv.DictWriter(fh, fieldnames=list(self.rows[0]))
            writer.writeheader()
            writer.writerows(self.rows)


def plot_curves(curves: dict[str, list[dict[str, float]]], path: Path, title: str) -> Path:
    """The paper's training figure: mean greedy completion time over training episodes;
    beside it, where the rows hold one, the score over the task families that a
    generalist run selects on (`learn/selection.py`; 1 is frontier's level), the kept
    row marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    families = any("families_score" in r for rows in curves.values() for r in rows)
    fig, axes = plt.subplots(1, 2 if families else 1, figsize=(11 if families else 6, 3.6), dpi=120)
    ax = axes[0] if families else axes
    for name, rows in curves.items():
        if rows:
            ax.plot([r["episodes"] for r in rows], [r["eval_completion"] for r in rows], label=name)
    ax.set_xlabel("training episodes")
    ax.set_ylabel("mean completion time (steps)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend()
    if families:
        right = axes[1]
        for name, rows in curves.items():
            scored = [r for r in rows if "families_score" in r]
            if not scored:
                continue
            right.plot([r["episodes"] for r in scored], [r["families_score"] for r in scored])
            kept = min(scored, key=lambda r: r["families_score"])
            right.plot([kept["episodes"]], [kept["families_score"]], "o", label=f"{name}: kept")
        right.axhline(1.0, color="grey", linestyle="--", label="frontier")
        # the untrained first row would flatten the rest: the scale starts after it
        later = [
            r["families_score"]
            for rows in curves.values()
            for r in rows[1:]
            if "families_score" in r
        ]
        if later:
            right.set_ylim(0.98 * min([*later, 1.0]), 1.02 * max([*later, 1.0]))
        right.set_xlabel("training episodes")
        right.set_ylabel("score / frontier's, mean over families")
        right.set_title("selection families (lower is better)", fontsize=10)
        right.grid(alpha=0.3)
        right.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def save_checkpoint(
    path: Path,
    algo: str,
    config: dict[str, Any],
    task: TaskConfig,
    state: dict[str, Any],
    meta: dict[str, Any],
) -> Path:
    """Write a checkpoint that `torch.load(path, weights_only=True)` reads back."""
    payload = {
        "format": CHECKPOINT_FORMAT,
        "algo": algo,
        "config": plain_data(config),
        "task": plain_data(task.describe()),
        "state": state,
        "meta": plain_data(meta),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)  # a checkpoint appears complete or not at all
    return path


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Read a checkpoint (weights only: no code is unpickled)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(
            "policy", f"no checkpoint at {path}", "give a .pt file written by uavcover train"
        )
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # torch raises several types for damaged files
        raise ConfigError(
            "policy", f"{path} is not a readable checkpoint ({type(err).__name__})"
        ) from err
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise ConfigError("policy", f"{path} is not a uavcover policy checkpoint")
    return data


def task_from_dict(d: dict[str, Any]) -> TaskConfig:
    """Rebuild a TaskConfig from `TaskConfig.describe()` output."""
    from uavcover.env.config import RewardWeights

    d = dict(d)
    d["size"] = tuple(d["size"])
    d["sensors"] = tuple(d["sensors"])
    d["rewards"] = RewardWeights(**d["rewards"])
    return TaskConfig(**d)


def plain_data(value: Any) -> Any:
    """Only primitives, lists and dicts (what weights_only loading accepts)."""
    if isinstance(value, dict):
        return {str(k): plain_data(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain_data(v) for v in value]
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (np.floating,)):
        return float(value)
    if isinstance(value, (Path, str)):
        return str(value)  # also str subclasses such as torch's TorchVersion
    return value


def clip_each(modules: list[torch.nn.Module], max_norm: float) -> None:
    """Clip the gradient norm of each module on its own (MAPPO clips actor and critic
    apart): under one global norm, a critic regressing unnormalized returns has the
    larger gradient and clipping shrinks the actor's step to almost nothing."""
    for module in modules:
        torch.nn.utils.clip_grad_norm_(module.parameters(), max_norm)


def start_numba_threads() -> None:
    """Start numba's OpenMP thread pool now. Its start-up (at the first parallel kernel)
    sets the OpenMP thread count that torch shares to every core, which undid a run's
    one torch thread: small torch ops on two threads beside a busy core ran 10-15 x
    slower. Setting torch's count after this call keeps it."""
    try:  # numba's own start-up call (internal: should it move, runs lose only speed)
        from numba.np.ufunc import parallel

        parallel._launch_threads()
    except (ImportError, AttributeError):
        pass


def start_run(config: RunSettings) -> torch.Generator:
    """Set torch's thread count, seed its global RNG (parameter init) and return the
    generator a run samples with. Also keeps freed memory for reuse
    (`env.memory.keep_freed_memory`): each batch allocates the same large arrays again."""
    keep_freed_memory()
    start_numba_threads()
    torch.set_num_threads(config.torch_threads)
    torch.manual_seed(config.seed)
    return torch.Generator().manual_seed(config.seed)
