"""Learned planners: a trained checkpoint acting through the one planner interface.

`LearnedPlanner(policy="builtin:emac")` loads a checkpoint (a path, or `builtin:NAME`
for the policies shipped as package data) and acts greedily (argmax over valid actions)
unless `sample=True`, through the conflict shield (`shield.py`) unless `shield=False`;
under wind the shield also prices each move's chance of a gust collision (`gust_penalty`).
EMAC's observation does not depend on the grid or the team size, so one EMAC policy plans
any area and team; a sensor size the checkpoint has no embedding for is served by the
nearest trained size, its terrain window centre-cropped or zero-padded (near and far
fields are identical for every k). IAC and IQL checkpoints have one network per agent and
serve only teams of the size they were trained with.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from uavcover.env.core import CoverageEnv
from uavcover.env.features import NUM_FEATURES
from uavcover.env.observe import obs_dim
from uavcover.env.teammates import teammate_dim
from uavcover.errors import ConfigError
from uavcover.learn.inputs import (
    FEATURES_KEY,
    NEG_INF,
    far_field_slices,
    moves_first,
    policy_obs,
)
from uavcover.learn.npactor import NumpyEmacActor, load_npz
from uavcover.learn.shield import GUST_PENALTY, gumbel_argmax, shielded_actions
from uavcover.learn.tasks import GENERAL_SENSORS

BUILTIN_PREFIX = "builtin:"
#: What a mission's `policy: builtin` and `eval --planner emac` mean: the generalist,
#: trained on randomized areas, teams, sensors and factors.
DEFAULT_BUILTIN = "builtin:emac"


def builtin_names() -> list[str]:
    """Names of the shipped policies."""
    folder = resources.files("uavcover.learn") / "builtin"
    if not folder.is_dir():
        return []
    names = {p.name.rsplit(".", 1)[0] for p in folder.iterdir() if p.suffix in (".pt", ".npz")}
    return sorted(names)


def resolve_policy(spec: str) -> Path:
    """The policy file of a spec: `builtin:NAME`, `builtin` (= builtin:emac, the default of
    mission files) or a path. A builtin shipped as a numpy export (.npz) resolves to it,
    so that acting needs no torch."""
    if spec == "builtin":
        spec = DEFAULT_BUILTIN
    if spec.startswith(BUILTIN_PREFIX):
        name = spec[len(BUILTIN_PREFIX) :]
        folder = resources.files("uavcover.learn") / "builtin"
        path = Path(str(folder / f"{name}.npz"))
        if not path.is_file():
            path = Path(str(folder / f"{name}.pt"))
        if not path.is_file():
            known = ", ".join(builtin_names()) or "none shipped"
            raise ConfigError("policy", f"no builtin policy {name!r}", f"use one of: {known}")
        return path
    return Path(spec)


class LoadedPolicy:
    """A checkpoint's networks, rebuilt and in eval mode."""

    def __init__(self, spec: str) -> None:
        self.spec = spec
        path = resolve_policy(spec)
        #: the numpy forward pass (a .npz export of an EMAC actor), else torch networks
        self.numpy = path.suffix == ".npz"
        if self.numpy:
            data, weights = load_npz(path)
        else:
            from uavcover.learn.common import load_checkpoint

            data = load_checkpoint(path)
        self.algo: str = data["algo"]
        #: emac, iac or iql, whatever the variant (emac-ppo, iac-ppo, ...)
        self.family: str = self.algo.split("-")[0]
        self.config: dict[str, Any] = data["config"]
        self.task: dict[str, Any] = data["task"]
        self.meta: dict[str, Any] = data["meta"]
        cfg = self.config
        near, far = self.task["near_field"], self.task["far_field"]
        sensors = self.task["sensors"]
        if cfg.get("task_mix", "none") == "general":  # an embedding for every trained k
            sensors = list(GENERAL_SENSORS)
        self.near_field, self.far_field = near, far
        self.teammates = bool(cfg.get("teammates", False))
        self.features = bool(cfg.get("action_features", False)) and self.family == "emac"
        self.sensors: list[int] = list(sensors)
        extra = teammate_dim(near, far) if self.teammates else 0
        dims = {k: obs_dim(k, near, far) + extra for k in sorted(set(sensors))}
        flags = None
        if self.family == "emac" and cfg.get("far_flags"):
            flags = far_field_slices(sensors, near, far)
        feature_dim = NUM_FEATURES if self.features else 0
        if self.numpy:
            if self.family != "emac":
                raise ConfigError("policy", f"{path}: only EMAC actors have a numpy export")
            self.net: Any = NumpyEmacActor(weights, cfg["embed_dim"], flags, feature_dim)
            return
        from uavcover.learn.networks import EmacActor, PerAgentActorCritic, PerAgentQ

        if self.family == "emac":
            self.net = EmacActor(
                dims,
                cfg["embed_dim"],
                cfg["hidden"],
                far_fields=flags,
                action_features=feature_dim,
            )
            self.net.load_state_dict(data["state"]["actor"])
        elif self.family == "iac":
            self.net = PerAgentActorCritic([dims[k] for k in sensors], cfg["hidden"])
            self.net.load_state_dict(data["state"]["nets"])
        elif self.family == "iql":
            self.net = PerAgentQ([dims[k] for k in sensors], cfg["hidden"])
            self.net.load_state_dict(data["state"]["nets"])
        else:
            raise ConfigError("policy", f"{spec}: unknown algorithm {self.algo!r} in checkpoint")
        self.net.eval()


class LearnedPlanner:
    """The planner interface over a trained policy (see the module docstring)."""

    learned = True

    def __init__(
        self,
        policy: str = DEFAULT_BUILTIN,
        sample: bool = False,
        seed: int = 0,
        name: str = "emac",
        shield: bool = True,
        greedy_first: bool = False,
        gust_penalty: float = GUST_PENALTY,
    ) -> None:
        self.name = name
        self.gust_penalty = float(gust_penalty)
        self.policy = LoadedPolicy(policy)
        self.sample = sample
        self.shield = shield
        self.seed = seed
        # with sample, environment 0 still acts greedily: a plan search's first candidate
        # is the greedy plan (`mission.plan`)
        self.greedy_first = greedy_first
        self._gen: Any = None  # made when sampling needs one
        # added to the logits before the mask: a plan search's steer (`searching`)
        self.bias: Callable[[CoverageEnv], np.ndarray] | None = None
        self._plan: list[tuple[int, int, np.ndarray]] = []

    def reset(self, env: CoverageEnv) -> None:
        cfg = env.config
        pol = self.policy
        if (cfg.near_field, cfg.far_field) != (pol.near_field, pol.far_field):
            raise ConfigError(
                "policy",
                f"{pol.spec} was trained with near/far fields {pol.near_field}/{pol.far_field}, "
                f"the task has {cfg.near_field}/{cfg.far_field}",
            )
        if pol.family in ("iac", "iql") and list(cfg.sensors) != pol.sensors:  # type: ignore[arg-type]
            raise ConfigError(
                "policy",
                f"{pol.spec} ({pol.algo}) has one network per agent for sensors {pol.sensors}; "
                f"the task has {list(cfg.sensors)}",  # type: ignore[arg-type]
                "train it for this team, or use an EMAC policy",
            )
        trained = sorted(set(pol.sensors))
        # For each sensor group of the env: which trained k serves it.
        self._plan = [
            (g.k, min(trained, key=lambda t, k=g.k: (abs(t - k), -t)), g.agents) for g in env.groups
        ]

    @property
    def independent_trials(self) -> bool:
        """Greedy decisions read only each trial's own state, so a trial acts the same in
        any batch (`uavcover eval --ray` splits the trials); sampling draws from one
        generator for the whole batch."""
        return not self.sample

    def searching(
        self, seed: int = 0, bias: Callable[[CoverageEnv], np.ndarray] | None = None
    ) -> LearnedPlanner:
        """A copy for a plan search (`mission.plan.search_rollout`): it samples from the
        policy with its own generator, environment 0 acting greedily. bias: called each
        step, an (E, n, 9) float32 array added to the logits (`mission.dispatch`)."""
        other = copy.copy(self)
        other.sample, other.greedy_first, other.seed, other._gen = True, True, seed, None
        other.bias = bias
        return other

    @property
    def gen(self) -> Any:
        """What sampling draws from: a numpy Generator for a numpy policy (planning stays
        torch-free), else a torch.Generator (torch is imported only here)."""
        if self._gen is None:
            if self.policy.numpy:
                self._gen = np.random.default_rng(self.seed)
            else:
                import torch

                self._gen = torch.Generator().manual_seed(self.seed)
        return self._gen

    def __call__(self, env: CoverageEnv) -> np.ndarray:
        raw_mask = env.action_mask()
        mask = moves_first(raw_mask)
        sample = self.sample and self.policy.family != "iql"
        greedy = None
        if sample and self.greedy_first:
            greedy = np.arange(env.num_envs) == 0
        bias = None if self.bias is None else self.bias(env)
        if self.policy.numpy:
            logits = self._numpy_logits(env, raw_mask)
            if bias is not None:
                logits = logits + bias
            logits = np.where(mask, logits, np.float32(NEG_INF))
            if not self.shield and not sample:
                return logits.argmax(-1)
            if self.shield:
                return shielded_actions(
                    env, logits, sample, self.gen if sample else None, greedy, self.gust_penalty
                )
            picks = gumbel_argmax(logits, self.gen)
            return picks if greedy is None else np.where(greedy[:, None], logits.argmax(-1), picks)
        else:
            import torch

            with torch.no_grad():
                logits = self._logits(env, raw_mask)
            if bias is not None:
                logits = logits + torch.from_numpy(bias)
            logits = torch.where(torch.from_numpy(mask), logits, torch.full_like(logits, NEG_INF))
            if self.shield:
                return shielded_actions(
                    env, logits, sample, self.gen if sample else None, greedy, self.gust_penalty
                )
            if not sample:
                return logits.argmax(-1).numpy()
        import torch

        probs = torch.softmax(torch.as_tensor(logits), -1).reshape(-1, logits.shape[-1])
        picks = torch.multinomial(probs, 1, generator=self.gen).reshape(logits.shape[:-1]).numpy()
        if greedy is not None:
            picks = np.where(greedy[:, None], torch.as_tensor(logits).argmax(-1).numpy(), picks)
        return picks

    def _numpy_logits(self, env: CoverageEnv, raw_mask: np.ndarray | None = None) -> np.ndarray:
        """(E, n, 9) logits of a numpy EMAC actor; raw_mask: this step's env.action_mask(),
        where the caller has it (the features need it too)."""
        net = self.policy.net
        all_obs = policy_obs(env, self.policy.teammates, self.policy.features, raw_mask)
        # only the environments still playing: a batch runs until its longest episode ends
        rows = np.flatnonzero(~env.done)
        emb = np.zeros((len(rows), env.n, net.embed_dim), np.float32)
        for k, k_net, agents in self._plan:
            emb[:, agents] = net.embed_one(k_net, adapt_sensor(all_obs[k][rows], k, k_net))
        feats = all_obs.get(FEATURES_KEY)
        out = np.zeros((env.num_envs, env.n, 9), np.float32)
        out[rows] = net.logits(emb, None if feats is None else feats[rows])
        return out

    def _logits(self, env: CoverageEnv, raw_mask: np.ndarray | None = None) -> Any:
        import torch

        e, n = env.num_envs, env.n
        net = self.policy.net
        all_obs = policy_obs(env, self.policy.teammates, self.policy.features, raw_mask)
        if self.policy.family in ("iac", "iql"):
            heads = net.actors if self.policy.family == "iac" else net.q
            out = torch.zeros((e, n, 9))
            for k, _, agents in self._plan:
                obs = torch.from_numpy(env.obs[k])
                for slot, i in enumerate(agents):
                    out[:, i] = heads[int(i)](obs[:, slot])
            return out
        rows = np.flatnonzero(~env.done)  # as `_numpy_logits`: the environments still playing
        emb = torch.zeros((len(rows), n, net.embed_dim))
        for k, k_net, agents in self._plan:
            obs = adapt_sensor(all_obs[k][rows], k, k_net)
            emb[:, torch.from_numpy(agents)] = net.embed_one(k_net, torch.from_numpy(obs))
        feats = all_obs.get(FEATURES_KEY)
        out = torch.zeros((e, n, 9))
        out[torch.from_numpy(rows)] = net.logits(
            emb, None, None if feats is None else torch.from_numpy(feats[rows])
        )
        return out


def adapt_sensor(obs: np.ndarray, k: int, k_net: int) -> np.ndarray:
    """Observations (..., obs_dim(k)) re-cut for a network trained on k_net x k_net terrain.

    The terrain window is centre-cropped (k > k_net) or zero-padded (k < k_net: cells the
    sensor does not see read as free); the rest of the vector is unchanged.
    """
    if k == k_net:
        return obs
    terrain = obs[..., : k * k].reshape(*obs.shape[:-1], k, k)
    rest = obs[..., k * k :]
    if k > k_net:
        lo = (k - k_net) // 2
        terrain = terrain[..., lo : lo + k_net, lo : lo + k_net]
    else:
        lo = (k_net - k) // 2
        pad = [(0, 0)] * (terrain.ndim - 2) + [(lo, lo), (lo, lo)]
        terrain = np.pad(terrain, pad)
    flat = terrain.reshape(*obs.shape[:-1], k_net * k_net)
    return np.ascontiguousarray(np.concatenate([flat, rest], axis=-1), dtype=np.float32)
