"""The learned planners' pieces: triplet sampling and loss, shared actor, gradients."""

from __future__ import annotations

import numpy as np
import torch

from uavcover.learn.networks import Critic, EmacActor, scatter_groups
from uavcover.learn.triplet import sample_triplets, triplet_loss


def test_triplets_pick_teammates_at_the_same_step_and_negatives_outside_the_buffer() -> None:
    gen = torch.Generator().manual_seed(0)
    valid = torch.ones((30, 4, 3), dtype=torch.bool)
    valid[:, 1, 2] = False  # one agent of env 1 never acts
    valid[20:, 3] = False  # env 3 ended at step 20
    anc, pos, neg = sample_triplets(valid, 500, buffer=4, candidates=6, generator=gen)
    assert anc.shape == pos.shape == (len(anc), 3) and neg.shape == (len(anc), 6, 3)
    assert torch.equal(anc[:, :2], pos[:, :2])  # same step, same environment
    assert torch.all(anc[:, 2] != pos[:, 2])  # a teammate, not itself
    assert torch.all(valid[pos[:, 0], pos[:, 1], pos[:, 2]])
    assert torch.all(neg[..., 1] == anc[:, 1, None]) and torch.all(neg[..., 2] == anc[:, 2, None])
    assert torch.all((neg[..., 0] - anc[:, 0, None]).abs() > 4)
    assert torch.all(valid[neg[..., 0], neg[..., 1], neg[..., 2]])
    assert torch.all(anc[:, 2][anc[:, 1] == 1] != 2)


def test_no_triplets_for_a_single_agent() -> None:
    gen = torch.Generator().manual_seed(0)
    assert sample_triplets(torch.ones((10, 2, 1), dtype=torch.bool), 8, 2, 4, gen) is None


def test_triplet_loss_value_and_gradients() -> None:
    a = torch.tensor([[1.0, 0.0]], requires_grad=True)
    p = torch.tensor([[1.0, 0.0]])
    n = torch.tensor([[[0.0, 1.0], [1.0, 0.1]]])  # far one (d=2) and a close one
    # semi-hard: the closest negative farther than the positive (d_pos = 0): the close one
    close = (
        (torch.tensor([1.0, 0.0]) - torch.nn.functional.normalize(torch.tensor([1.0, 0.1]), dim=0))
        ** 2
    ).sum()
    loss = triplet_loss(a, p, n, margin=0.2)
    assert torch.isclose(loss, torch.relu(0 - close + 0.2))
    loss.backward()
    assert a.grad is not None and torch.isfinite(a.grad).all()
    far = triplet_loss(torch.tensor([[1.0, 0.0]]), p, torch.tensor([[[-1.0, 0.0]]]), margin=0.2)
    assert far.item() == 0.0  # d_neg = 4 > d_pos + margin


def test_one_actor_is_shared_by_heterogeneous_agents() -> None:
    actor = EmacActor({7: 243, 9: 275}, embed_dim=16, hidden=16)
    assert set(actor.embed) == {"7", "9"}
    obs = {7: torch.rand(5, 2, 243), 9: torch.rand(5, 1, 275)}
    emb = scatter_groups(actor.embeddings(obs), [(7, np.array([0, 2])), (9, np.array([1]))], 3)
    assert emb.shape == (5, 3, 16)
    logits = actor.logits(emb)
    logits.sum().backward()
    # every agent's gradient flows into the same actor parameters, and each type's embedding
    assert all(p.grad is not None for p in actor.actor.parameters())
    assert (
        actor.embed["7"][0].weight.grad.abs().sum() > 0
        and actor.embed["9"][0].weight.grad.abs().sum() > 0
    )
    # an agent with the same embedding gets the same logits whatever its type
    e = torch.rand(4, 16)
    assert torch.allclose(actor.logits(e[:2]), actor.logits(e)[:2])


def test_masked_logits_and_critic_shapes() -> None:
    actor = EmacActor({7: 243}, 8, 8)
    mask = torch.zeros(3, 9, dtype=torch.bool)
    mask[:, 0] = True
    logits = actor.logits(torch.rand(3, 8), mask)
    assert torch.all(logits.argmax(-1) == 0)
    critic = Critic(769, 16, agent_cells=256)
    v = critic(torch.rand(4, 769), torch.tensor([0, 0, 1, 3, 3]), torch.tensor([1, 2, 3, 4, 5]))
    assert v.shape == (5,)
    v.sum().backward()
    assert critic.cell.weight.grad is not None
    plain = Critic(769, 16)
    assert plain(torch.rand(6, 769)).shape == (6,)


def test_far_flags_mark_bins_that_still_hold_a_cell_to_cover() -> None:
    from uavcover.learn.inputs import far_field_slices

    slices = far_field_slices([7], near_field=11, far_field=8)
    lo, hi = slices[7]
    assert (lo, hi) == (49 + 121, 49 + 121 + 64)
    torch.manual_seed(0)
    actor = EmacActor({7: 243}, 8, 8, far_fields=slices)
    assert actor.embed["7"][0].in_features == 243 + 64
    x = torch.ones((2, 243))
    x[1, lo + 5] = 15 / 16  # one unseen cell in bin 5
    lin = actor.embed["7"][0]
    flags = torch.zeros((2, 64))
    flags[1, 5] = 1.0
    want = torch.relu(lin(torch.cat([x, flags], dim=-1)))
    torch.testing.assert_close(actor.embed_one(7, x), want)
    assert not torch.equal(actor.embed_one(7, x)[0], actor.embed_one(7, x)[1])


def test_imitation_loss_value_shape_and_gradients() -> None:
    from uavcover.learn.emac import imitation_loss

    logits = torch.zeros((3, 9), requires_grad=True)
    teacher = torch.zeros((3, 9), dtype=torch.bool)
    teacher[0, 1] = True  # one teacher move
    teacher[1, [2, 3]] = True  # two tied teacher moves
    # entry 2 has no teacher move: it does not count
    loss = imitation_loss(torch.log_softmax(logits, -1), teacher)
    assert loss.shape == ()
    expected = -(np.log(1 / 9) + np.log(2 / 9)) / 2
    assert abs(float(loss.detach()) - expected) < 1e-5
    loss.backward()
    g = logits.grad
    assert g[0, 1] < 0 and g[1, 2] < 0 and g[1, 3] < 0  # raising them lowers the loss
    assert torch.all(g[2] == 0) and g[0, 0] > 0
    none = imitation_loss(torch.zeros((2, 9)), torch.zeros((2, 9), dtype=torch.bool))
    assert float(none) == 0.0
