"""Moves, collisions, sensing, termination and metrics of the batched environment."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavcover.env import CoverageEnv, MapSpec, RewardWeights, TaskConfig
from uavcover.env.actions import DELTAS, action_from_delta

E, N, S, W_, NE, SE = 3, 1, 5, 7, 2, 4  # action indices used below


def _open(size=8, starts=((0, 0), (0, 2)), sensors=(3, 3), collision="deactivate", **kw):
    cfg = TaskConfig(
        size=size,
        agents=len(starts),
        sensors=sensors,
        obstacle_density=0.0,
        collision=collision,
        **kw,
    )
    return cfg, MapSpec(starts=np.array(starts))


def _footprint(r, c, k, h, w):
    out = np.zeros((h, w), dtype=bool)
    q = k // 2
    out[max(0, r - q) : r + q + 1, max(0, c - q) : c + q + 1] = True
    return out


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    delay=st.sampled_from([0, 1, 3]),
    wind=st.sampled_from([0.0, 0.3]),
    mode=st.sampled_from(["stop", "deactivate"]),
)
def test_coverage_is_monotone_and_the_union_of_footprints(seed, delay, wind, mode) -> None:
    cfg = TaskConfig(
        size=(11, 13),
        agents=3,
        sensors=(3, 5, 7),
        collision=mode,
        comm_delay=delay,
        wind=wind,
        max_steps=30,
    )
    env = CoverageEnv(cfg, 2)
    env.reset(seed)
    rng = np.random.default_rng(seed)
    union = np.zeros((2, 11, 13), dtype=bool)
    needed = env.needed_map()

    def add_footprints():
        for e in range(2):
            for i in range(3):
                if env.trail_active[e, env.t, i]:
                    r, c = env.pos[e, i]
                    union[e] |= _footprint(r, c, cfg.sensors[i], 11, 13)

    add_footprints()
    prev = env.seen_map().copy()
    while not env.done.all():
        live = ~env.done.copy()
        env.step(rng.integers(0, 9, (2, 3)))
        for e in np.flatnonzero(live):
            for i in range(3):
                if env.active[e, i]:
                    r, c = env.pos[e, i]
                    union[e] |= _footprint(r, c, cfg.sensors[i], 11, 13)
        seen = env.seen_map()
        assert np.all(seen >= prev), "coverage shrank"
        np.testing.assert_array_equal(seen, union & needed)
        prev = seen.copy()


def test_moves_follow_the_action_table() -> None:
    cfg, spec = _open(starts=((4, 4),), sensors=(3,))
    env = CoverageEnv(cfg, 1, spec)
    for a in range(9):
        env.reset(0)
        env.step(np.array([[a]]))
        np.testing.assert_array_equal(env.pos[0, 0], np.array([4, 4]) + DELTAS[a])
        assert action_from_delta(*DELTAS[a]) == a


@pytest.mark.parametrize("mode", ["stop", "deactivate"])
def test_collision_with_the_edge(mode: str) -> None:
    cfg, spec = _open(starts=((0, 0),), sensors=(3,), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    out = env.step(np.array([[N]]))
    assert tuple(env.pos[0, 0]) == (0, 0)
    assert env.collisions[0, 0] == 1
    assert out.rewards[0, 0] < 0
    assert env.active[0, 0] == (mode == "stop")
    assert env.done[0] == (mode == "deactivate")  # the only agent is gone


@pytest.mark.parametrize("mode", ["stop", "deactivate"])
def test_collision_with_an_obstacle_and_corner_cutting(mode: str) -> None:
    obstacles = np.zeros((6, 6), dtype=bool)
    obstacles[2, 3] = True
    cfg = TaskConfig(size=6, agents=2, sensors=(3, 3), collision=mode)
    spec = MapSpec(obstacles=obstacles, starts=np.array([[2, 2], [5, 5]]))
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    mask = env.action_mask()[0, 0]
    assert not mask[E] and not mask[NE] and not mask[SE]  # into it, or past its corner
    assert mask[S] and mask[W_]
    env.step(np.array([[NE, 0]]))  # diagonal past the obstacle's corner
    assert tuple(env.pos[0, 0]) == (2, 2)
    assert env.collisions[0, 0] == 1
    assert env.active[0, 0] == (mode == "stop")


@pytest.mark.parametrize("mode", ["stop", "deactivate"])
def test_agent_collisions_same_target_swap_and_crossing(mode: str) -> None:
    # same target: (0,0) E and (0,2) W both want (0,1)
    cfg, spec = _open(starts=((0, 0), (0, 2)), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[E, W_]]))
    assert env.collisions[0].tolist() == [1, 1]
    # swap: (0,0) E and (0,1) W
    cfg, spec = _open(starts=((0, 0), (0, 1)), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[E, W_]]))
    assert env.collisions[0].tolist() == [1, 1]
    assert env.pos[0].tolist() == [[0, 0], [0, 1]]
    # crossing diagonals: (1,1) NE -> (0,2) and (1,2) NW -> (0,1)
    cfg, spec = _open(starts=((1, 1), (1, 2)), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[NE, 8]]))
    assert env.collisions[0].tolist() == [1, 1]
    assert env.active[0].tolist() == [mode == "stop"] * 2
    # into a held cell (the other stays): only the mover collides
    cfg, spec = _open(starts=((0, 0), (0, 1)), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[E, 0]]))
    assert env.collisions[0].tolist() == [1, 0]
    assert env.active[0, 1]
    # moving side by side is fine
    cfg, spec = _open(starts=((0, 0), (0, 1)), collision=mode)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[S, S]]))
    assert env.collisions[0].tolist() == [0, 0]
    assert env.pos[0].tolist() == [[1, 0], [1, 1]]


def test_no_two_agents_ever_share_a_cell() -> None:
    for mode in ("stop", "deactivate"):
        env = CoverageEnv(TaskConfig(size=6, agents=8, sensors=(3,) * 8, collision=mode), 16)
        env.reset(0)
        rng = np.random.default_rng(0)
        while not env.done.all():
            env.step(rng.integers(0, 9, (16, 8)))
            for e in range(16):
                cells = {tuple(p) for p, a in zip(env.pos[e], env.active[e], strict=True) if a}
                assert len(cells) == env.active[e].sum()
                np.testing.assert_array_equal(env.occ[e].sum(), env.active[e].sum())


def test_episode_ends_on_full_coverage_with_the_terminal_reward() -> None:
    cfg, spec = _open(size=5, starts=((2, 2),), sensors=(5,))
    env = CoverageEnv(cfg, 1, spec)
    out = env.reset(0)
    assert out.done[0] and env.completion_step[0] == 0  # a 5x5 sensor sees all of 5x5 at once
    cfg, spec = _open(size=(3, 6), starts=((1, 1),), sensors=(3,))
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    assert env.coverage()[0] == pytest.approx(9 / 18)
    out = env.step(np.array([[E]]))
    assert not out.done[0]
    # progress: 3 of the 9 unseen cells
    assert out.rewards[0, 0] == pytest.approx(cfg.rewards.progress * 3 / 9 + cfg.rewards.discovery)
    out = env.step(np.array([[E]]))
    assert out.rewards[0, 0] == pytest.approx(cfg.rewards.progress * 3 / 6 + cfg.rewards.discovery)
    out = env.step(np.array([[E]]))
    assert out.done[0] and env.completion_step[0] == 3 and env.coverage()[0] == 1.0
    want = cfg.rewards.progress * 3 / 3 + cfg.rewards.discovery + cfg.rewards.terminal
    assert out.rewards[0, 0] == pytest.approx(want)
    frozen = env.pos.copy()
    out = env.step(np.array([[W_]]))  # a finished episode stays frozen
    np.testing.assert_array_equal(env.pos, frozen)
    assert out.rewards[0, 0] == 0


def test_timeout_counts_as_max_steps_and_revisit_penalty() -> None:
    cfg, spec = _open(size=10, starts=((0, 0),), sensors=(3,), max_steps=4)
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    out = env.step(np.array([[0]]))
    assert out.rewards[0, 0] == pytest.approx(-cfg.rewards.revisit)
    for _ in range(3):
        out = env.step(np.array([[0]]))
    assert out.done[0] and env.completion_step[0] == 4 and env.coverage()[0] < 1


def test_step_cost_is_charged_every_step_until_the_area_is_covered() -> None:
    cfg, spec = _open(size=(3, 6), starts=((1, 1),), sensors=(3,))
    cfg = cfg.with_(rewards=RewardWeights(step_cost=0.1))
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    out = env.step(np.array([[E]]))
    assert out.rewards[0, 0] == pytest.approx(3 / 9 + 0.05 - 0.1)
    env.step(np.array([[E]]))
    out = env.step(np.array([[E]]))  # the step that completes the area is not charged
    assert out.done[0] and out.rewards[0, 0] == pytest.approx(1 + 0.05 + 1)


def test_metrics_path_length_and_redundancy() -> None:
    cfg, spec = _open(size=10, starts=((0, 0),), sensors=(3,))
    env = CoverageEnv(cfg, 1, spec)
    env.reset(0)
    env.step(np.array([[SE]]))  # diagonal: sqrt 2; footprint 3x3 at (1,1) re-sees 4 cells
    env.step(np.array([[E]]))  # footprint at (1,2) re-sees 6 cells
    assert env.path_length[0, 0] == pytest.approx(1 + np.sqrt(2))
    assert env.redundant[0, 0] == 4 + 6


def test_area_mask_cells_are_blocked_and_need_no_coverage() -> None:
    area = np.zeros((8, 8), dtype=bool)
    area[2:6, 1:7] = True
    cfg = TaskConfig(size=8, agents=1, sensors=(3,), obstacle_density=0.0)
    env = CoverageEnv(cfg, 1, MapSpec(area=area, starts=np.array([[2, 1]])))
    env.reset(0)
    assert env.needed_total[0] == area.sum()
    assert not env.action_mask()[0, 0, 1]  # north leaves the area
    np.testing.assert_array_equal(env.needed_map()[0], area)


def test_random_instances_have_connected_free_space_and_exact_density() -> None:
    from scipy import ndimage

    cfg = TaskConfig(size=16, obstacle_density=0.25)
    env = CoverageEnv(cfg, 64)
    env.reset(0)
    inst = env.instances
    for e in range(64):
        free = inst.area[e] & ~inst.obstacles[e]
        _, count = ndimage.label(free)
        assert count == 1
        assert inst.obstacles[e].sum() >= round(0.25 * 256)
        for r, c in inst.starts[e]:
            assert free[r, c]
        assert len({tuple(s) for s in inst.starts[e]}) == 3


def _plain_collisions(env: CoverageEnv, a: np.ndarray) -> np.ndarray:
    """The collision rules of core.py's docstring, agent pair by agent pair, on the
    unpadded maps: off the grid, into an obstacle or an occupied cell, cutting a blocked
    corner, one target cell or one midpoint (a swap, or diagonals crossing) with a mover."""
    blocked = env.blocked_map()
    out = np.zeros(a.shape, dtype=bool)
    for e in range(env.num_envs):
        taken = {tuple(p) for p in env.pos[e]}
        free = {(r, c) for r in range(env.h) for c in range(env.w) if not blocked[e, r, c]}
        moves = []
        for i in range(env.n):
            dr, dc = DELTAS[a[e, i]]
            r, c = env.pos[e, i]
            moves.append(((r + dr, c + dc), (2 * r + dr, 2 * c + dc)))
            if a[e, i] == 0:
                continue
            hit = (r + dr, c + dc) not in free or (r + dr, c + dc) in taken
            if dr and dc:
                hit = hit or (r + dr, c) not in free or (r, c + dc) not in free
            out[e, i] = hit
        for i in range(env.n):
            for j in range(i + 1, env.n):
                if (
                    a[e, i]
                    and a[e, j]
                    and (moves[i][0] == moves[j][0] or moves[i][1] == moves[j][1])
                ):
                    out[e, i] = out[e, j] = True
    return out


def test_collisions_match_the_rules_pair_by_pair() -> None:
    """The batched collision kernel against the rules written out, on random moves of a
    crowded, obstacle-dense batch (edges, obstacles, corners and teammates all hit)."""
    cfg = TaskConfig(size=(7, 9), agents=6, sensors=(3,) * 6, obstacle_density=0.25)
    env = CoverageEnv(cfg, 48)
    env.reset(2)
    rng = np.random.default_rng(4)
    hits = 0
    for _ in range(12):
        a = rng.integers(0, 9, size=(env.num_envs, env.n))
        got = env._collisions(a)
        assert np.array_equal(got, _plain_collisions(env, a))
        hits += int(got.sum())
        env.step(np.where(got, 0, a))  # the colliding ones stay
    assert hits > 0


def test_action_mask_matches_the_rules_move_by_move() -> None:
    """Each move is allowed unless its target is off the grid, blocked or held by an
    agent, or it cuts a blocked corner; stay always is; a finished episode's or a lost
    agent's only move is to stay."""
    cfg = TaskConfig(size=(7, 9), agents=6, sensors=(3,) * 6, obstacle_density=0.25)
    env = CoverageEnv(cfg, 48)
    env.reset(3)
    env.active[0, 2] = False
    env.done[1] = True
    blocked = env.blocked_map()
    mask = env.action_mask()
    for e in range(env.num_envs):
        taken = {tuple(p) for p in env.pos[e]}
        for i in range(env.n):
            r, c = env.pos[e, i]
            for a, (dr, dc) in enumerate(DELTAS):

                def free(rr: int, cc: int, e: int = e) -> bool:
                    return 0 <= rr < env.h and 0 <= cc < env.w and not blocked[e, rr, cc]

                ok = free(r + dr, c + dc) and (r + dr, c + dc) not in taken
                if dr and dc:
                    ok = ok and free(r + dr, c) and free(r, c + dc)
                if a == 0:
                    ok = True
                elif not env.active[e, i] or env.done[e]:
                    ok = False
                assert mask[e, i, a] == ok, (e, i, a)
