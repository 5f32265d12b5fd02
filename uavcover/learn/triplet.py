"""The multi-view time-contrastive triplet loss on observation embeddings (EMAC, after
Sermanet et al. 2018).

Anchor: agent i's embedding at step t. Positive: a teammate j != i at the same step (a
second "view" of the same moment). Negative: agent i itself at a step t' with
|t - t'| > buffer (temporally near observations look alike but mean something else).
Embeddings are L2-normalized and the loss is [|a - p|^2 - |a - n|^2 + margin]_+ with
margin 0.2 (Sermanet et al.'s FaceNet default). Among `candidates` sampled negatives, the
semi-hard one is used (the closest that is farther than the positive; the hardest if none
is), as TF's triplet_semihard_loss does.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def sample_triplets(
    valid: torch.Tensor, count: int, buffer: int, candidates: int, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor] | None:
    """Pick anchor, positive and negative indices into a (T, E, n) grid of embeddings.

    valid: (T, E, n) bool, the agent acted at that step. Returns three index tensors, each
    (count, 3) of (t, e, i) for anchors and positives and (count, candidates, 3) for
    negatives, or None when no anchor has a valid teammate and a valid far-away step.
    """
    t_len, _, n = valid.shape
    if n < 2 or t_len <= buffer + 1:
        return None
    teammates = valid.sum(dim=2, keepdim=True) - valid.long()  # valid teammates per entry
    anchor_ok = valid & (teammates > 0)
    idx = anchor_ok.nonzero()
    if len(idx) == 0:
        return None
    pick = idx[torch.randint(len(idx), (count,), generator=generator)]
    t, e, i = pick[:, 0], pick[:, 1], pick[:, 2]
    # positive: a random valid teammate at the same (t, e)
    scores = torch.rand((count, n), generator=generator) * valid[t, e].float()
    scores[torch.arange(count), i] = -1.0
    j = scores.argmax(dim=1)
    positive = torch.stack([t, e, j], dim=1)
    # negatives: the same agent at steps outside the buffer (re-drawn until valid, else t)
    steps = torch.randint(t_len, (count, candidates), generator=generator)
    far = (steps - t[:, None]).abs() > buffer
    ok = far & valid[steps, e[:, None].expand_as(steps), i[:, None].expand_as(steps)]
    keep = ok.any(dim=1)
    if not keep.any():
        return None
    # replace invalid candidates by a valid one of the same anchor
    first_ok = ok.float().argmax(dim=1, keepdim=True)
    steps = torch.where(ok, steps, steps.gather(1, first_ok).expand_as(steps))
    negative = torch.stack([steps, e[:, None].expand_as(steps), i[:, None].expand_as(steps)], dim=2)
    return pick[keep], positive[keep], negative[keep]


def triplet_loss(
    anchor: torch.Tensor, positive: torch.Tensor, negatives: torch.Tensor, margin: float = 0.2
) -> torch.Tensor:
    """Mean semi-hard triplet loss. anchor, positive: (B, d); negatives: (B, C, d)."""
    a = F.normalize(anchor, dim=-1)
    p = F.normalize(positive, dim=-1)
    n = F.normalize(negatives, dim=-1)
    d_pos = (a - p).pow(2).sum(-1)  # (B,)
    d_neg = (a[:, None, :] - n).pow(2).sum(-1)  # (B, C)
    farther = d_neg > d_pos[:, None]
    semi = torch.where(farther, d_neg, torch.full_like(d_neg, float("inf"))).min(dim=1).values
    hardest = d_neg.min(dim=1).values
    chosen = torch.where(torch.isfinite(semi), semi, hardest)
    return F.relu(d_pos - chosen + margin).mean()
