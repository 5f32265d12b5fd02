"""Model selection over task families (`learn/selection.py`, `EmacConfig.select_on`)."""

from __future__ import annotations

from pathlib import Path

import torch

from uavcover.learn.common import Curve, row_score
from uavcover.learn.emac import EmacConfig, _keep_if_best, make_act
from uavcover.learn.networks import EmacActor
from uavcover.learn.policy import LoadedPolicy
from uavcover.learn.selection import SELECTION_FAMILIES, FamilySelection

SHIPPED = Path(__file__).parents[2] / "uavcover" / "learn" / "builtin" / "emac.pt"


def test_the_score_ranks_the_shipped_generalist_above_a_fresh_actor() -> None:
    """Frontier's own score normalizes each family; the shipped generalist is near or
    below frontier's level (1), an untrained actor far above it."""
    selection = FamilySelection.start(episodes=3)
    assert {f.name for f in selection.families} == set(SELECTION_FAMILIES)
    assert all(ref > 0 for ref in selection.frontier)
    shipped = LoadedPolicy(str(SHIPPED)).net
    torch.manual_seed(0)
    fresh = EmacActor(
        shipped.obs_dims,
        shipped.embed_dim,
        shipped.from_embed.out_features,
        far_fields=shipped.far_fields,
        action_features=shipped.action_features,
    )
    gen = torch.Generator().manual_seed(0)
    good = selection.score(lambda g, n: make_act(shipped, g, n, gen), True)
    bad = selection.score(lambda g, n: make_act(fresh, g, n, gen), True)
    assert set(good) == {"families_score", *(f"T {name}" for name in SELECTION_FAMILIES)}
    assert good["families_score"] < 1.05
    assert bad["families_score"] > good["families_score"] + 0.2


def test_keep_best_over_families_keeps_the_actor_of_the_lowest_score() -> None:
    """With a families score in the rows, keep_best keeps the actor of the lowest one,
    whatever the default-task completion says (the runner reports the same row)."""
    config = EmacConfig.ppo(task_mix="general", select_on="families")
    actor = torch.nn.Linear(1, 1)
    curve = Curve()
    best = None
    rows = [(14.0, 1.10), (13.0, 0.95), (12.5, 0.97), (15.0, 1.20)]
    for i, (completion, families_score) in enumerate(rows):
        torch.nn.init.constant_(actor.weight, float(i))
        curve.add(episodes=i, eval_completion=completion, eval_coverage=1.0)
        curve.rows[-1]["families_score"] = families_score
        best = _keep_if_best(curve, actor, best, config)
    assert best is not None and float(best[1]["weight"]) == 1.0
    kept = min(curve.rows, key=lambda r: row_score(r, config.max_steps))
    assert kept["episodes"] == 1
    # without the families score the default task's completion decides
    plain = Curve()
    for i, (completion, _) in enumerate(rows):
        plain.add(episodes=i, eval_completion=completion, eval_coverage=1.0)
    assert min(plain.rows, key=lambda r: row_score(r, config.max_steps))["episodes"] == 2
