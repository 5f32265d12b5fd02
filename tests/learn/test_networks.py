"""The networks: their tanh (2 sigmoid(2x) - 1, for speed) is tanh, and the actor's head
and embeddings compute what they are documented to compute."""

import torch

from uavcover.learn.inputs import NEG_INF
from uavcover.learn.networks import _DIRECT_SCALE, EmacActor, Tanh, choose_actions, mlp, tanh


def test_tanh_matches_torch_forward_and_gradient() -> None:
    x = torch.linspace(-30.0, 30.0, 20_001)
    assert (tanh(x) - torch.tanh(x)).abs().max() < 3e-7
    assert tanh(torch.tensor([0.0])).item() == 0.0
    xd = (torch.randn(64, dtype=torch.float64) * 3).requires_grad_()
    assert torch.autograd.gradcheck(tanh, (xd,))
    xa = x.clone().requires_grad_()
    xb = x.clone().requires_grad_()
    tanh(xa).sum().backward()
    torch.tanh(xb).sum().backward()
    assert (xa.grad - xb.grad).abs().max() < 1e-6


def test_mlp_layers_keep_their_state_dict_names() -> None:
    net = mlp([4, 8, 8, 1])
    assert isinstance(net[1], Tanh)
    assert sorted(net.state_dict()) == [f"{i}.{p}" for i in (0, 2, 4) for p in ("bias", "weight")]


def _plain_logits(actor: EmacActor, k: int, x: torch.Tensor, feats: torch.Tensor) -> torch.Tensor:
    """The actor's logits written out as its docstring states them: the embedding of
    [x, far-field flags], then MLP(tanh(A emb + B phi)) + 8 u . phi with torch.tanh."""
    lo, hi = actor.far_fields[k]
    emb = actor.embed[str(k)](torch.cat([x, (x[..., lo:hi] < 1.0 - 1e-4).float()], dim=-1))
    h = torch.tanh(actor.from_embed(emb)[..., None, :] + actor.from_features(feats))
    first, last = actor.actor[0], actor.actor[2]
    out = last(torch.tanh(first(h))) + _DIRECT_SCALE * actor.direct(feats)
    return out.squeeze(-1)


def test_folded_head_and_split_embedding_are_the_plain_network() -> None:
    """The head folds tanh's affine parts into its layers' weights and the embedding
    applies its weight's column blocks apart: the same function of the same parameters,
    values and gradients."""
    torch.manual_seed(3)
    actor = EmacActor({5: 40}, 16, 24, far_fields={5: (25, 33)}, action_features=6)
    for p in actor.parameters():  # zero-initialised layers would hide a wrong fold
        torch.nn.init.normal_(p, std=0.4)
    x = torch.rand(7, 3, 40)
    x[..., 25:33] = (torch.rand(7, 3, 8) < 0.5).float()  # flags on and off
    feats = torch.rand(7, 3, 9, 6)
    got = actor.logits(actor.embed_one(5, x), None, feats)
    want = _plain_logits(actor, 5, x, feats)
    assert got.shape == (7, 3, 9)
    assert (got - want).abs().max() < 1e-5
    grads = torch.autograd.grad(got.square().sum(), list(actor.parameters()))
    plain = torch.autograd.grad(
        _plain_logits(actor, 5, x, feats).square().sum(), list(actor.parameters())
    )
    for g, p in zip(grads, plain, strict=True):
        assert (g - p).abs().max() <= 1e-4 * (1.0 + p.abs().max())


def test_sampled_actions_follow_the_softmax_and_never_a_masked_one() -> None:
    logits = torch.tensor([0.0, 1.0, NEG_INF, 2.0, -0.5, NEG_INF, 0.3, 0.0, 1.5])
    batch = logits.expand(100_000, 9).contiguous()
    gen = torch.Generator().manual_seed(0)
    a, logp = choose_actions(batch, False, gen)
    freq = torch.bincount(a, minlength=9).double() / len(a)
    p = torch.softmax(logits.double(), -1)
    assert freq[2] == 0 and freq[5] == 0
    assert (freq - p).abs().max() < 0.006  # about 4 standard errors of the largest share
    assert torch.allclose(logp, torch.log_softmax(logits, -1)[a])
    greedy, _ = choose_actions(batch[:3], True, gen)
    assert (greedy == 3).all()
