"""Networks of the learned planners (torch).

EMAC (paper, "Technical Approach"): one fully connected embedding network per sensor type
maps that type's observation to a fixed-length vector; one actor, shared by every agent,
acts on the embedding; a centralized critic V(s) reads the global state (training only).
IAC and IQL give every agent its own networks on its own observation.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from uavcover.env.actions import NUM_ACTIONS
from uavcover.learn.inputs import NEG_INF


class _SigmoidTanh(torch.autograd.Function):
    """tanh(x) computed as 2 sigmoid(2x) - 1, with tanh's own backward."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor) -> torch.Tensor:
        y = torch.mul(x, 2.0).sigmoid_().mul_(2.0).sub_(1.0)
        ctx.save_for_backward(y)
        return y

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> torch.Tensor:
        (y,) = ctx.saved_tensors
        return torch.ops.aten.tanh_backward(grad, y)


def tanh(x: torch.Tensor) -> torch.Tensor:
    """tanh, elementwise (within 2e-7 of torch.tanh). Why not torch.tanh: on this CPU
    build its tanh kernel costs 3-5 ns per float32 against sigmoid's 0.8-1.4, and the
    hidden layers' tanh over every agent and action was half of the acting time
    (docs/learning.md, throughput)."""
    return _SigmoidTanh.apply(x)


class Tanh(nn.Module):
    """`tanh` as a layer (no parameters, so state dicts are those of nn.Tanh's)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return tanh(x)


#: The features' linear path to the logits is scaled so that Adam's steps (about lr per
#: weight) move a logit by a few units within a few hundred updates.
_DIRECT_SCALE = 8.0


def mlp(sizes: list[int], out_gain: float = 1.0) -> nn.Sequential:
    """Tanh MLP with orthogonal init (the PPO implementation details); last layer linear."""
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        lin = nn.Linear(sizes[i], sizes[i + 1])
        last = i == len(sizes) - 2
        nn.init.orthogonal_(lin.weight, out_gain if last else np.sqrt(2))
        nn.init.zeros_(lin.bias)
        layers.append(lin)
        if not last:
            layers.append(Tanh())
    return nn.Sequential(*layers)


class EmacActor(nn.Module):
    """Embeddings per sensor type k plus the shared actor.

    obs_dims: {k: observation length}; embed_dim d; hidden: actor width.
    far_fields: {k: (start, end)} of the far-field block in that type's observation, to
    give the embedding, besides the observation, one flag per far-field bin: 1 where the
    bin still holds a cell to cover (its "needs nothing" fraction is below 1). The flag is
    a function of the observation, but a fraction of 15/16 against 16/16 is a faint input
    for a policy gradient to find, and the last cells of an area sit in such bins.
    None: the observation alone (the paper).
    action_features: F > 0 scores each of the 9 actions from the embedding and that
    action's planner features (`uavcover.env.features`, (..., 9, F)): the logit of action
    a is MLP(tanh(A emb + B phi_a)) + u . phi_a, one shared head over every agent and
    action.
    0: the paper's head (embedding -> 9 logits).
    """

    def __init__(
        self,
        obs_dims: dict[int, int],
        embed_dim: int = 128,
        hidden: int = 128,
        far_fields: dict[int, tuple[int, int]] | None = None,
        action_features: int = 0,
    ) -> None:
        super().__init__()
        self.obs_dims = dict(obs_dims)
        self.embed_dim = embed_dim
        self.far_fields = dict(far_fields) if far_fields else {}
        extra = {k: hi - lo for k, (lo, hi) in self.far_fields.items()}
        # "The embedding network is a fully connected layer" (paper); ReLU keeps it simple.
        self.embed = nn.ModuleDict(
            {
                str(k): nn.Sequential(nn.Linear(dim + extra.get(k, 0), embed_dim), nn.ReLU())
                for k, dim in obs_dims.items()
            }
        )
        self.action_features = int(action_features)
        if self.action_features:
            # the first layer sums a part from the embedding (computed once per agent) and
            # one from the action's features, so 9 actions cost 9 small products there
            self.from_embed = nn.Linear(embed_dim, hidden)
            self.from_features = nn.Linear(self.action_features, hidden)
            for lin in (self.from_embed, self.from_features):
                nn.init.orthogonal_(lin.weight, np.sqrt(2))
                nn.init.zeros_(lin.bias)
            self.actor = mlp([hidden, hidden, 1], out_gain=0.01)
            # and a linear path from the features to the logit, which imitation and the
            # policy gradient can scale fast (a strong feature needs a logit gap of ~5)
            self.direct = nn.Linear(self.action_features, 1, bias=False)
            nn.init.zeros_(self.direct.weight)
        else:
            self.actor = mlp([embed_dim, hidden, hidden, NUM_ACTIONS], out_gain=0.01)

    def embed_one(self, k: int, x: torch.Tensor) -> torch.Tensor:
        """(..., d) embeddings of type-k observations x (..., obs_dim(k))."""
        lin = self.embed[str(k)][0]
        if k not in self.far_fields:
            return F.relu(lin(x))
        lo, hi = self.far_fields[k]
        flags = (x[..., lo:hi] < 1.0 - 1e-4).to(x.dtype)
        # the layer reads [x, flags]: its two column blocks apply to each part apart, which
        # spares the copy of every observation that concatenating them would make
        dim = x.shape[-1]
        own = F.linear(x, lin.weight[:, :dim], lin.bias)
        return F.relu(own + F.linear(flags, lin.weight[:, dim:]))

    def embeddings(self, obs: dict[int, torch.Tensor]) -> dict[int, torch.Tensor]:
        """k -> (..., d) embeddings of that type's observations (..., obs_dim(k))."""
        return {k: self.embed_one(k, x) for k, x in obs.items()}

    def logits(
        self,
        emb: torch.Tensor,
        mask: torch.Tensor | None = None,
        features: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Action logits (..., 9) from embeddings (..., d) and, for a per-action head, the
        action features (..., 9, F); masked actions get NEG_INF."""
        if self.action_features:
            if features is None:
                raise ValueError("this actor scores actions from their features; pass them")
            out = self._action_scores(emb, features)
        else:
            out = self.actor(emb)
        if mask is not None:
            out = torch.where(mask, out, torch.full_like(out, NEG_INF))
        return out

    def _action_scores(self, emb: torch.Tensor, features: torch.Tensor) -> torch.Tensor:
        """(..., 9) MLP(tanh(A emb + B phi_a)) + u . phi_a for embeddings (..., d) and
        features (..., 9, F), with tanh(z) = 2 sigmoid(2 z) - 1 and its affine parts folded
        into the neighbouring layers' weights: each hidden layer is then one sigmoid over
        the (..., 9, hidden) tensor, where `tanh` makes four passes (the head is most of
        acting and of the update). The same function of the same parameters."""
        first, last = self.actor[0], self.actor[2]
        # z1 = A emb + B phi + (a + b), and sigmoid(2 z1) = (1 + tanh(z1)) / 2
        a, b = self.from_embed, self.from_features
        z1 = F.linear(emb, 2.0 * a.weight, 2.0 * (a.bias + b.bias))
        s1 = torch.sigmoid(z1[..., None, :] + F.linear(features, 2.0 * b.weight))
        # z2 = W tanh(z1) + c = 2 W s1 + (c - W 1)
        w2 = first.weight
        s2 = torch.sigmoid(F.linear(s1, 4.0 * w2, 2.0 * (first.bias - w2.sum(dim=1))))
        w3 = last.weight
        out = F.linear(s2, 2.0 * w3, last.bias - w3.sum(dim=1))
        return (out + F.linear(features, _DIRECT_SCALE * self.direct.weight)).squeeze(-1)


class Critic(nn.Module):
    """The centralized critic: V(s) on the global state (paper), or V(s, i) (agent_cells > 0).

    The state is encoded once per (step, environment); an agent-specific value adds a
    learned vector for the agent's own cell (MAPPO's agent-specific global state) before
    the value head, so the expensive part is not repeated for every agent.
    """

    def __init__(self, state_dim: int, hidden: int = 128, agent_cells: int = 0) -> None:
        super().__init__()
        self.encode = mlp([state_dim, hidden, hidden])
        self.agent_cells = agent_cells
        extra = 32 if agent_cells else 0
        self.cell = nn.Embedding(agent_cells, extra) if agent_cells else None
        self.head = mlp([hidden + extra, hidden, 1], out_gain=1.0)

    def forward(
        self,
        state: torch.Tensor,
        which: torch.Tensor | None = None,
        cell: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """Values (B,) for B entries; state (U, S) holds the distinct states, `which` (B,)
        the state of each entry (None: one entry per state), `cell` (B,) the agent's cell."""
        h = tanh(self.encode(state))
        if which is not None:
            h = h[which]
        if self.cell is not None:
            h = torch.cat([h, self.cell(cell)], dim=-1)
        return self.head(h).squeeze(-1)


class PerAgentActorCritic(nn.Module):
    """IAC: agent i has its own actor and critic on its own observation, nothing shared."""

    def __init__(self, obs_dims: list[int], hidden: int = 128) -> None:
        super().__init__()
        self.actors = nn.ModuleList([mlp([d, hidden, hidden, NUM_ACTIONS], 0.01) for d in obs_dims])
        self.critics = nn.ModuleList([mlp([d, hidden, hidden, 1], 1.0) for d in obs_dims])


class PerAgentQ(nn.Module):
    """IQL: agent i has its own deep Q-network on its own observation."""

    def __init__(self, obs_dims: list[int], hidden: int = 128) -> None:
        super().__init__()
        self.q = nn.ModuleList([mlp([d, hidden, hidden, NUM_ACTIONS], 1.0) for d in obs_dims])


def choose_actions(
    logits: torch.Tensor, greedy: bool, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor]:
    """Actions (...) and their log-probabilities from masked logits (..., 9): the argmax
    when greedy, else one draw from the softmax."""
    logp_all = F.log_softmax(logits, dim=-1)
    if greedy:
        a = logits.argmax(dim=-1)
    else:
        # by the inverse of the cumulative distribution: the first action whose cumulative
        # probability reaches a uniform draw (scaled to the total, so that rounding never
        # runs past the last action). A masked action adds nothing to the sum, so it is
        # never the first to reach it. A third of torch.multinomial's time on 9 actions.
        cum = logp_all.exp().cumsum(dim=-1)
        u = torch.rand((*cum.shape[:-1], 1), generator=generator) * cum[..., -1:]
        a = (cum < u).sum(dim=-1)
    return a, logp_all.gather(-1, a[..., None]).squeeze(-1)


def scatter_groups(
    per_group: dict[int, torch.Tensor], groups: list[tuple[int, np.ndarray]], n: int
) -> torch.Tensor:
    """Assemble per-group tensors (..., n_k, F) into one (..., n, F) in agent order."""
    first = next(iter(per_group.values()))
    out = first.new_zeros((*first.shape[:-2], n, first.shape[-1]))
    for k, agents in groups:
        out[..., torch.as_tensor(agents), :] = per_group[k]
    return out
