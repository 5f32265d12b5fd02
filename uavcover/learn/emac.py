"""EMAC: embedded multi-agent actor-critic (Wakilpoor et al., Algorithm 1), in one file.

The paper's algorithm (`variant="paper"`): E parallel environments play a batch of
episodes to the end; Monte-Carlo returns R_t; a centralized critic V(s) on the global
state with loss (R_t - V(s_t))^2; the shared actor on per-sensor-type embeddings with loss
-log pi(u|o) A + entropy bonus, A = R_t - V(s_t); the triplet loss on the embeddings; one
pass of mini-batch updates at the end of each batch of episodes.

The shipped variant (`variant="ppo"`, named `emac-ppo`) keeps the architecture and the
triplet loss and adds what MAPPO found to matter (Yu et al. 2022, arXiv:2103.01955):
GAE(lambda) advantages, PPO's clipped surrogate over a few epochs, value normalization,
and an agent-specific state for the critic; the actor scores each action from its
embedding and that action's planner features (`uavcover.env.features`), warm-started by
imitating the moves toward frontier's coordinated assignment; the critic reads the state
pooled to 8 x 8 bins, so `task_mix="general"` can train one policy on randomized tasks.
docs/learning.md says what each choice did to the completion time.

One file over 400 lines on purpose: the loop, its update and their helpers read top to
bottom as one algorithm (the CleanRL layout), and splitting them would scatter it.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from uavcover.env.config import RewardWeights, TaskConfig
from uavcover.env.features import FEATURES, NUM_FEATURES
from uavcover.env.observe import obs_dim
from uavcover.env.teammates import teammate_dim
from uavcover.errors import ConfigError
from uavcover.learn.common import (
    FEATURES_KEY,
    PPO_TRAINING,
    ActFn,
    ActorCriticSettings,
    Batch,
    Curve,
    Rollout,
    RunningNorm,
    TrainResult,
    anneal,
    clip_each,
    discounted_returns,
    gae,
    row_score,
    start_run,
)
from uavcover.learn.inputs import far_field_slices
from uavcover.learn.networks import (
    NEG_INF,
    Critic,
    EmacActor,
    choose_actions,
    scatter_groups,
)
from uavcover.learn.selection import FamilySelection
from uavcover.learn.tasks import GENERAL_SENSORS, draw_task
from uavcover.learn.triplet import sample_triplets, triplet_loss

#: index of the `assigned` action feature (the imitation target)
ASSIGNED = FEATURES.index("assigned")


@dataclass(frozen=True)
class EmacConfig(ActorCriticSettings):
    """Every setting of an EMAC run (defaults: the paper's task and our choices); the
    optimisation settings are `ActorCriticSettings`'."""

    agent_state: bool = False
    """critic input = global state + own-position map (the ppo preset turns it on)"""
    pooled_critic: bool = False
    """the critic reads the state pooled to 8 x 8 bins (`common.pooled_state`) and the
    agent's bin instead of the full H x W maps: the same network for every grid size"""
    # networks
    embed_dim: int = 64
    """length d of the embedding every sensor type maps to"""
    hidden: int = 64
    """actor hidden width"""
    critic_hidden: int = 128
    """critic hidden width"""
    bf16: bool = False
    """run the update's forward passes in bfloat16 (torch.autocast on the CPU)"""
    far_flags: bool = False
    """the embeddings also read one flag per far-field bin: "still holds a cell to cover"
    (derived from the observation; `networks.EmacActor`). False: the paper's input"""
    task_mix: str = "none"
    """"general": every batch draws a randomized task (`learn.tasks`: sides 12-64, areas
    with L, U and holes, teams of 1-8 with mixed sensors 3-11, obstacles, wind, delay,
    dropout) for one policy that plans any mission; needs action_features and
    pooled_critic. "none": the run's own task (the greedy curve always uses it)"""
    imitation_coef: float = 0.0
    """weight of a warm-start imitation loss: -log of the probability the actor gives the
    moves toward the target frontier's coordinated assignment picks for the agent (the
    `assigned` action feature); needs action_features. 0: none"""
    imitation_episodes: int = 0
    """the imitation weight decays linearly over this many episodes ..."""
    imitation_floor: float = 0.0
    """... to this weight, kept for the rest of the run (a pull toward the teacher that
    lets the policy gradient change its ties and close calls, not undo it)"""
    init_from: str = ""
    """a policy checkpoint (.pt) whose actor starts this run (same architecture): to go on
    training a shipped policy. "": fresh weights"""
    overlap: bool = False
    """collect the next batch on a second thread while this one updates (the env's
    kernels and torch release the GIL, so the two stages share the two cores): that
    batch is played with the parameters from before this update, one update of policy
    lag, which the PPO ratio against the stored log-probabilities accounts for. False:
    collect, then update (Algorithm 1)"""
    keep_best: bool = False
    """the returned actor is the one with the best greedy evaluation of the run (the
    curve's seeds, disjoint from training and from held-out evaluation seeds)"""
    select_on: str = "task"
    """what keep_best judges an evaluation by: "task", the run's own task (the curve);
    "families", the mean over several task families of the greedy score relative to
    frontier's (`learn/selection.py`), for a generalist"""
    # triplet loss (Sermanet et al. 2018 defaults where the paper is silent)
    triplet_coef: float = 0.01
    """weight of the triplet loss in the total loss"""
    triplet_margin: float = 0.2
    """margin alpha between positive and negative squared distances (L2-normalized)"""
    triplet_buffer: int = 4
    """negatives come from steps more than this many steps away from the anchor"""
    triplet_batch: int = 256
    """anchors per update"""
    triplet_candidates: int = 8
    """negatives sampled per anchor for semi-hard mining"""

    def __post_init__(self) -> None:
        for name, allowed in (
            ("task_mix", ("none", "general")),
            ("select_on", ("task", "families")),
        ):
            value = getattr(self, name)
            if value not in allowed:
                raise ConfigError(name, f"unknown value {value!r}", f"use {' or '.join(allowed)}")
        if self.select_on == "families" and (self.task_mix != "general" or not self.keep_best):
            # the families' sensor sizes need the embeddings a general mix trains, and the
            # selection is what keep_best keeps by
            raise ConfigError("select_on", "families needs task_mix=general and keep_best=true")

    @staticmethod
    def ppo(**changes: Any) -> EmacConfig:
        """The emac-ppo preset (its settings are the ones this returns)."""
        base = dict(
            PPO_TRAINING,
            far_flags=True,
            agent_state=True,
            action_features=True,
            pooled_critic=True,
            critic_hidden=64,
            imitation_coef=1.0,
            imitation_episodes=4096,
            imitation_floor=0.1,
            keep_best=True,
            eval_every=2048,
            eval_episodes=100,
            entropy_coef=0.002,
            envs=256,
            rewards=RewardWeights(step_cost=0.05),
            # one epoch of 8 minibatches beside the collection: on the default task seeds
            # 0-2 reach 12.69, 12.71, 12.79 on held-out seeds 5000-5099 (2 epochs of 4:
            # 12.74, 12.77, 12.82; frontier 13.39) in 28 s instead of 39 (docs/learning.md)
            epochs=1,
            minibatches=8,
            overlap=True,
            # a 32-wide embedding and head: on held-out seeds 5000-5099 seeds 0-2 reach
            # 12.79, 12.77, 12.76 (64 wide: 12.69, 12.78, 12.81), and the head over every
            # agent and action costs half (docs/learning.md, throughput); the shipped
            # policies are 64 wide (their checkpoints say so)
            embed_dim=32,
            hidden=32,
        )
        return EmacConfig(**{**base, **changes})


def make_act(
    actor: EmacActor, groups: list[tuple[int, np.ndarray]], n: int, gen: torch.Generator
) -> ActFn:
    """The rollout's act function: sample (or argmax) the shared actor on embeddings."""

    single = len(groups) == 1

    def act(obs: dict[int, torch.Tensor], mask: torch.Tensor, greedy: bool):
        feats = obs.get(FEATURES_KEY)
        embs = actor.embeddings({k: v for k, v in obs.items() if k != FEATURES_KEY})
        # one sensor type: its agents are 0..n-1 in order, no scatter needed
        emb = next(iter(embs.values())) if single else scatter_groups(embs, groups, n)
        logits = actor.logits(emb, mask, feats)
        a, logp = choose_actions(logits, greedy, gen)
        return a, logp, logits

    return act


def train(
    config: EmacConfig, progress: Callable[[dict[str, float]], None] | None = None
) -> TrainResult:
    """Train EMAC under `config`; `progress` is called after every batch with its stats."""
    gen = start_run(config)
    task = config.task()
    rollout_kw: dict[str, Any] = dict(
        with_state=True,
        teammates=config.teammates,
        features=config.action_features,
        pooled=config.pooled_critic,
    )
    rollout = Rollout(task, config.envs, **rollout_kw)
    env = rollout.env
    groups = rollout.groups
    n, hw = task.agents, task.height * task.width
    far = (
        far_field_slices([g.k for g in env.groups], task.near_field, task.far_field)
        if config.far_flags
        else None
    )
    mixed = config.task_mix == "general"
    if mixed:
        if not (config.action_features and config.pooled_critic):
            raise ConfigError(
                "task_mix", "general needs action_features=true and pooled_critic=true"
            )
        sensors = list(GENERAL_SENSORS)
        extra = teammate_dim(task.near_field, task.far_field) if config.teammates else 0
        obs_dims = {k: obs_dim(k, task.near_field, task.far_field) + extra for k in sensors}
        if config.far_flags:
            far = far_field_slices(sensors, task.near_field, task.far_field)
        task_rng = np.random.default_rng([config.seed, 7])
    else:
        obs_dims = rollout.obs_dims
    actor = EmacActor(
        obs_dims,
        config.embed_dim,
        config.hidden,
        far_fields=far,
        action_features=NUM_FEATURES if config.action_features else 0,
    )
    if config.init_from:
        from uavcover.learn.common import load_checkpoint

        actor.load_state_dict(load_checkpoint(config.init_from)["state"]["actor"])
    if config.pooled_critic:
        critic = Critic(rollout.state.shape[-1], config.critic_hidden, agent_cells=64)
    else:
        critic = Critic(
            env.state_dim, config.critic_hidden, agent_cells=hw if config.agent_state else 0
        )
    params = list(actor.parameters()) + list(critic.parameters())
    optim = torch.optim.Adam(params, lr=config.lr, eps=1e-5)  # one optimizer, clipped apart
    home_groups = groups  # the run's own task, which the greedy curve evaluates
    # with overlap the collector plays a snapshot of the actor with its own generator, and
    # alternates between two rollouts' storage (the update reads the other one)
    behave = copy.deepcopy(actor) if config.overlap else actor
    act_gen = torch.Generator().manual_seed(config.seed * 1_000_003 + 17) if config.overlap else gen
    rollouts = [rollout, Rollout(task, config.envs, **rollout_kw)] if config.overlap else [rollout]

    def collect_batch(it: int) -> tuple[Rollout, Batch, float]:
        """Batch `it` (with its rollout) and the seconds it took to collect."""
        tick = time.perf_counter()
        if mixed:  # this batch's task
            drawn = draw_task(
                task_rng, config.rewards, agent_steps=config.envs * 300, collision=config.collision
            )
            r = Rollout(drawn.task, drawn.envs, **{**rollout_kw, "map_spec": drawn.spec})
        else:
            r = rollouts[it % len(rollouts)]
        a = make_act(behave, r.groups, r.task.agents, act_gen)
        b = r.collect(a, seed=config.seed * 1_000_003 + it * 256)
        return r, b, time.perf_counter() - tick

    pool = ThreadPoolExecutor(1, thread_name_prefix="collect") if config.overlap else None
    pending: Future | None = None
    norm = RunningNorm()
    curve = Curve()
    selection = None
    if config.keep_best and config.select_on == "families":
        selection = FamilySelection.start(config.eval_episodes)
    episodes = agent_steps = 0
    next_eval = 0
    start = time.perf_counter()
    iteration = 0
    collect_s = update_s = 0.0  # busy time collecting, and in returns plus update
    best: tuple[float, dict[str, torch.Tensor]] | None = None

    def out_of_time() -> bool:
        limit = config.time_limit_s
        return limit is not None and time.perf_counter() - start > limit

    while episodes < config.episodes:
        if out_of_time():
            break
        # evaluate (the paper's curve: greedy episodes every eval_every training episodes)
        if episodes >= next_eval:
            _evaluate(curve, actor, home_groups, task, config, episodes, gen, selection)
            best = _keep_if_best(curve, actor, best, config)
            next_eval += config.eval_every

        anneal(optim, config, episodes)

        # collect rollout: one batch of E episodes played to the end (or take the one the
        # collector played during the last update)
        if pending is None:
            rollout, batch, took = collect_batch(iteration)
        else:
            rollout, batch, took = pending.result()
            pending = None
        tock = time.perf_counter()
        collect_s += took
        groups, n = rollout.groups, rollout.task.agents
        iteration += 1
        episodes += rollout.env.num_envs
        agent_steps += batch.agent_steps
        if pool is not None and episodes < config.episodes and not out_of_time():
            behave.load_state_dict(actor.state_dict())  # the parameters before this update
            pending = pool.submit(collect_batch, iteration)

        # compute returns and advantages
        torch.set_num_threads(config.update_threads)
        data = _flatten(batch, groups, n)
        with torch.no_grad():
            values = _values(critic, data, batch)
            if config.value_norm:
                values = values * norm.std + norm.mean
        if config.variant == "paper":
            returns_grid = discounted_returns(batch.rewards, config.gamma)
            returns = torch.from_numpy(returns_grid[data["t"], data["e"], data["i"]])
            adv = returns - values
        else:
            adv, returns = _gae(batch, data, values, config)
        if config.value_norm:
            norm.update(returns)
        imitate = 0.0
        if config.imitation_coef > 0:
            left = max(0.0, 1.0 - episodes / max(config.imitation_episodes, 1))
            floor = config.imitation_floor
            imitate = floor + (config.imitation_coef - floor) * left
        stats = _update(actor, critic, optim, data, batch, adv, returns, norm, gen, config, imitate)
        update_s += time.perf_counter() - tock
        torch.set_num_threads(config.torch_threads)

        # log
        stats.update(
            episodes=episodes,
            agent_steps=agent_steps,
            completion=float(batch.completion.mean()),
            coverage=float(batch.coverage.mean()),
            wall_s=time.perf_counter() - start,
            collect_s=collect_s,
            update_s=update_s,
        )
        if progress is not None:
            progress(stats)
    if pending is not None:  # the time limit fell while a batch was being played: unused
        pending.result()
    if pool is not None:
        pool.shutdown()
    _evaluate(curve, actor, home_groups, task, config, episodes, gen, selection)
    best = _keep_if_best(curve, actor, best, config)
    if best is not None:
        actor.load_state_dict(best[1])
    nets = {"actor": actor, "critic": critic}
    wall_s = time.perf_counter() - start
    return TrainResult(nets, ("actor",), curve, episodes, agent_steps, wall_s, config)


def imitation_loss(logp_all: torch.Tensor, teacher: torch.Tensor) -> torch.Tensor:
    """-log of the probability the actor gives the teacher's moves, averaged over the
    entries that have any (a scalar; 0 when none has). logp_all (B, 9) log-probabilities,
    teacher (B, 9) bool: the moves the teacher would make (several when they tie)."""
    has = teacher.any(-1)
    if not bool(has.any()):
        return logp_all.new_zeros(())
    picked = torch.logsumexp(torch.where(teacher, logp_all, torch.full_like(logp_all, NEG_INF)), -1)
    return -picked[has].mean()


def _evaluate(
    curve: Curve,
    actor: EmacActor,
    groups: list[tuple[int, np.ndarray]],
    task: TaskConfig,
    config: EmacConfig,
    episodes: int,
    gen: torch.Generator,
    selection: FamilySelection | None,
) -> None:
    """The curve's greedy evaluation on the run's task, and with a family selection its
    score over the families, in the same row."""
    curve.evaluate(make_act(actor, groups, task.agents, gen), task, config, episodes)
    if selection is not None:
        scores = selection.score(
            lambda g, n: make_act(actor, g, n, gen), config.action_features, config.teammates
        )
        curve.rows[-1].update(scores)


def _keep_if_best(curve: Curve, actor: EmacActor, best, config: EmacConfig):
    """(completion, actor state) of the best evaluation so far, when keep_best; the curve's
    last row is the newest evaluation."""
    if not config.keep_best:
        return None
    row = curve.rows[-1]
    score = row_score(row, config.max_steps)
    if best is None or score < best[0]:
        return score, {k: v.detach().clone() for k, v in actor.state_dict().items()}
    return best


def _flatten(batch: Batch, groups: list[tuple[int, np.ndarray]], n: int) -> dict[str, Any]:
    """Valid (t, e, agent) entries, grouped by sensor type, as torch tensors."""
    parts: dict[str, list[np.ndarray]] = {"t": [], "e": [], "i": [], "g": [], "local": []}
    obs = {}
    for gi, (k, agents) in enumerate(groups):
        t, e, slot = np.nonzero(batch.valid[:, :, agents])
        obs[k] = torch.from_numpy(_gather(batch.obs[k], t, e, slot))
        if FEATURES_KEY in batch.obs:  # stored in agent order
            parts.setdefault("features", []).append(
                _gather(batch.obs[FEATURES_KEY], t, e, agents[slot])
            )
        parts["t"].append(t)
        parts["e"].append(e)
        parts["i"].append(agents[slot])
        parts["g"].append(np.full(len(t), gi))
        parts["local"].append(np.arange(len(t)))
    data: dict[str, Any] = {key: np.concatenate(v) for key, v in parts.items()}
    if "features" in data:
        data["features"] = torch.from_numpy(data["features"])
    data["obs"] = obs
    data["actions"] = torch.from_numpy(batch.actions[data["t"], data["e"], data["i"]])
    data["mask"] = torch.from_numpy(batch.mask[data["t"], data["e"], data["i"]])
    data["logp"] = torch.from_numpy(batch.logp[data["t"], data["e"], data["i"]])
    data["groups"] = groups
    return data


def _gather(x: np.ndarray, t: np.ndarray, e: np.ndarray, i: np.ndarray) -> np.ndarray:
    """x[t, e, i] for x (T, E, n, ...): one take along the flattened first three axes
    (half the time of indexing with three arrays)."""
    flat = np.ravel_multi_index((t, e, i), x.shape[:3])
    return x.reshape(-1, *x.shape[3:]).take(flat, axis=0)


def _values(critic: Critic, data: dict[str, Any], batch: Batch, sel: np.ndarray | None = None):
    """Critic values of the flattened entries sel (all when None); each distinct state is
    encoded once, however many agents share it."""
    t, e, i = data["t"], data["e"], data["i"]
    if sel is not None:
        t, e, i = t[sel], e[sel], i[sel]
    keys = t * batch.state.shape[1] + e
    uniq, which = np.unique(keys, return_inverse=True)
    # the (t, e) key is the row of the (T * E, S) view: one take along it
    states = torch.from_numpy(batch.state.reshape(-1, batch.state.shape[-1]).take(uniq, axis=0))
    cell = torch.from_numpy(batch.pos_flat[t, e, i]) if critic.cell is not None else None
    return critic(states, torch.from_numpy(which), cell)


def _gae(batch: Batch, data: dict[str, Any], values: torch.Tensor, config: EmacConfig):
    """GAE advantages and returns of the flattened entries."""
    t, e, i = data["t"], data["e"], data["i"]
    grid = np.zeros(batch.valid.shape, np.float32)
    grid[t, e, i] = values.numpy()
    adv = gae(batch.rewards, batch.valid, grid, config.gamma, config.gae_lambda)
    a = torch.from_numpy(adv[t, e, i])
    return a, a + values


def _embed_entries(actor: EmacActor, data: dict[str, Any], sel: np.ndarray) -> torch.Tensor:
    """Embeddings (len(sel), d) of the flattened entries sel."""
    g_of = data["g"][sel]
    if len(data["groups"]) == 1:  # one sensor type: the entries are that type's, in order
        k = data["groups"][0][0]
        return actor.embed_one(k, rows_of(data["obs"][k], data["local"][sel]))
    parts, where = [], []
    for gi, (k, _) in enumerate(data["groups"]):
        rows = np.flatnonzero(g_of == gi)
        if len(rows):
            parts.append(actor.embed_one(k, rows_of(data["obs"][k], data["local"][sel[rows]])))
            where.append(rows)
    order = np.argsort(np.concatenate(where), kind="stable")
    return torch.cat(parts)[torch.from_numpy(order)]


def _embed_grid(actor: EmacActor, batch: Batch, groups, tei: torch.Tensor) -> torch.Tensor:
    """Embeddings of agents at (t, e, i) index triples (..., 3) read from the batch grid."""
    flat = tei.reshape(-1, 3).numpy()
    out = torch.zeros((len(flat), actor.embed_dim))
    n = sum(len(a) for _, a in groups)
    for k, agents in groups:
        slot_of = np.full(n, -1)
        slot_of[agents] = np.arange(len(agents))
        rows = np.flatnonzero(slot_of[flat[:, 2]] >= 0)
        if len(rows):
            x = torch.from_numpy(
                _gather(batch.obs[k], flat[rows, 0], flat[rows, 1], slot_of[flat[rows, 2]])
            )
            out[torch.from_numpy(rows)] = actor.embed_one(k, x)
    return out.reshape(*tei.shape[:-1], actor.embed_dim)


def rows_of(x: torch.Tensor, rows: torch.Tensor | np.ndarray) -> torch.Tensor:
    """x[rows] for int64 row indices (len(rows), ...): `index_select`, which copies whole
    rows, where indexing with an index array takes 4-5 times as long on the CPU (a
    mini-batch's features and observations were a quarter of the update)."""
    return torch.index_select(x, 0, torch.as_tensor(rows))


def _update(actor, critic, optim, data, batch, adv, returns, norm, gen, config, imitate=0.0):
    """Mini-batch updates of actor, embeddings and critic on one batch; returns loss stats.

    imitate: this batch's weight of the imitation loss (`EmacConfig.imitation_coef`)."""
    total = len(adv)
    ppo = config.variant == "ppo"
    if config.normalize_advantages:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    targets = (returns - norm.mean) / norm.std if config.value_norm else returns
    stats = {
        "loss/actor": 0.0,
        "loss/critic": 0.0,
        "loss/triplet": 0.0,
        "loss/entropy": 0.0,
        "loss/imitation": 0.0,
    }
    updates = 0
    valid_grid = torch.from_numpy(batch.valid)
    for _ in range(config.epochs):
        order = torch.randperm(total, generator=gen).numpy()
        for sel in np.array_split(order, config.minibatches):
            if len(sel) == 0:
                continue
            # the forward passes in bfloat16 where asked (AMX / AVX-512 BF16 matrix units);
            # losses, gradients' accumulation and the optimizer stay float32
            sel_t = torch.from_numpy(sel)
            mask = rows_of(data["mask"], sel_t)
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=config.bf16):
                emb = _embed_entries(actor, data, sel)
                feats = rows_of(data["features"], sel_t) if "features" in data else None
                logits = actor.logits(emb, mask, feats).float()
                value = _values(critic, data, batch, sel).float()
            logp_all = F.log_softmax(logits, dim=-1)
            logp = logp_all.gather(-1, rows_of(data["actions"], sel_t)[:, None]).squeeze(-1)
            entropy = -(logp_all.exp() * logp_all).sum(-1).mean()
            a = rows_of(adv, sel_t)
            if ppo:
                ratio = (logp - rows_of(data["logp"], sel_t)).exp()
                pg = -torch.min(ratio * a, ratio.clamp(1 - config.clip, 1 + config.clip) * a).mean()
            else:
                pg = -(logp * a).mean()
            v_loss = F.mse_loss(value, rows_of(targets, sel_t))
            trip = torch.zeros(())
            if config.triplet_coef > 0:
                picked = sample_triplets(
                    valid_grid,
                    max(8, config.triplet_batch // config.minibatches),
                    config.triplet_buffer,
                    config.triplet_candidates,
                    gen,
                )
                if picked is not None:
                    anc, pos, neg = picked
                    trip = triplet_loss(
                        _embed_grid(actor, batch, data["groups"], anc),
                        _embed_grid(actor, batch, data["groups"], pos),
                        _embed_grid(actor, batch, data["groups"], neg),
                        config.triplet_margin,
                    )
            bc = torch.zeros(())
            if imitate > 0 and feats is not None:
                target = (feats[..., ASSIGNED] > 0.5) & mask
                bc = imitation_loss(logp_all, target)
            loss = (
                pg
                + imitate * bc
                + config.value_coef * v_loss
                - config.entropy_coef * entropy
                + config.triplet_coef * trip
            )
            optim.zero_grad()
            loss.backward()
            clip_each([actor, critic], config.max_grad_norm)
            optim.step()
            stats["loss/actor"] += float(pg.detach())
            stats["loss/critic"] += float(v_loss.detach())
            stats["loss/triplet"] += float(trip.detach())
            stats["loss/entropy"] += float(entropy.detach())
            stats["loss/imitation"] += float(bc.detach())
            updates += 1
    return {k: v / max(updates, 1) for k, v in stats.items()}
