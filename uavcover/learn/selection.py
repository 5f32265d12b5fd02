"""Which checkpoint a generalist run keeps: a greedy evaluation over several task families.

`keep_best` on the run's own task judges a generalist on the default 16 x 16 task only,
where it reaches frontier's level within a few thousand episodes and then stays flat,
so a run kept an early checkpoint however long it trained. With
`EmacConfig.select_on = "families"` every evaluation also plays the greedy policy on the
families below (`planners.families`: larger grids, mixed sensors, wind, delay, a U-shaped
area), on the curve's seeds (disjoint from the training, tuning and held-out seeds), and
the run keeps the checkpoint with the lowest mean over the families of its score
(`common.eval_score`: completion time, plus the timeout times the share left uncovered)
relative to frontier's on the same trials.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from uavcover.env.core import CoverageEnv
from uavcover.env.instances import MapSpec
from uavcover.learn.common import EVAL_SEED, ActFn, eval_score, greedy_evaluation
from uavcover.planners.families import Family, families

#: the families `select_on = "families"` judges on (names of `planners.families`)
SELECTION_FAMILIES: tuple[str, ...] = (
    "default 16x16, 3 x k7",
    "24x24, k 5,5,7",
    "32x32, k 5,7,7,9",
    "16x16, wind 0.2",
    "16x16, delay 2",
    "24x24 U-shaped area, 3 x k7",
)

#: act function of a task's sensor groups: groups [(k, agent indices)], team size -> act
ActFactory = Callable[[list, int], ActFn]


@dataclass(frozen=True)
class FamilySelection:
    """The families, each one's sensor groups [(k, agent indices)], and frontier's score
    on each (the normalizer), on `episodes` trials from EVAL_SEED."""

    families: tuple[Family, ...]
    groups: tuple[list, ...]
    frontier: tuple[float, ...]
    episodes: int

    @classmethod
    def start(cls, episodes: int) -> FamilySelection:
        """Frontier's score on every selection family (a few seconds, once per run)."""
        from uavcover.planners.evaluate import evaluate

        picked = tuple(f for f in families() if f.name in SELECTION_FAMILIES)
        groups = tuple(
            [(g.k, g.agents) for g in CoverageEnv(f.task, 1, _spec(f)).groups] for f in picked
        )
        ref = []
        for fam in picked:
            s = evaluate("frontier", fam.task, episodes, EVAL_SEED, None, _spec(fam)).summary
            row = {"eval_completion": s["completion_time_mean"]}
            row["eval_coverage"] = s["coverage_mean"]
            ref.append(eval_score(row, fam.task.max_steps))
        return cls(picked, groups, tuple(ref), episodes)

    def score(self, make: ActFactory, features: bool, teammates: bool = False) -> dict[str, float]:
        """The greedy policy on every family: `families_score` (mean over the families of
        its score / frontier's; 1 is frontier's level, lower is better) and each family's
        mean completion time (`T <family name>`)."""
        out: dict[str, float] = {}
        ratios = []
        for fam, groups, ref in zip(self.families, self.groups, self.frontier, strict=True):
            act = make(groups, fam.task.agents)
            comp, cov = greedy_evaluation(
                act, fam.task, self.episodes, EVAL_SEED, teammates, features, _spec(fam)
            )
            row = {"eval_completion": comp, "eval_coverage": cov}
            ratios.append(eval_score(row, fam.task.max_steps) / max(ref, 1e-9))
            out[f"T {fam.name}"] = comp
        out["families_score"] = sum(ratios) / len(ratios)
        return out


def _spec(fam: Family) -> MapSpec | None:
    return MapSpec(area=fam.area) if fam.area is not None else None
