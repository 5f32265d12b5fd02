"""Task instances (area, obstacles, start cells) for a batch of seeds, without a loop per seed.

Random maps draw every cell's key from the counter-based hash in `rng`, so environment e's
instance depends only on its seed. Free space is made 4-connected by turning the free cells
outside the largest component into obstacles (so every start can reach every free cell);
with the no-corner-cutting move rule, 4-connectivity is exactly reachability.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from uavcover.env import rng
from uavcover.env.config import TaskConfig
from uavcover.errors import ConfigError

_STREAM_OBSTACLES = 11
_STREAM_STARTS = 12

# 4-connectivity inside each (H, W) plane, nothing across the batch axis.
_PLANE_CROSS = np.zeros((3, 3, 3), dtype=bool)
_PLANE_CROSS[1] = ndimage.generate_binary_structure(2, 1)


@dataclass(frozen=True, eq=False)
class MapSpec:
    """A fixed map, shared by every environment of a batch (all optional).

    area:      (H, W) bool, True where the cell belongs to the area (must be covered,
               may be entered). None = the whole rectangle.
    obstacles: (H, W) bool, True where the cell cannot be entered (still needs coverage).
               None = random obstacles at the task's density.
    starts:    (n, 2) int (row, col) start cell per agent. None = random free cells.
    """

    area: np.ndarray | None = None
    obstacles: np.ndarray | None = None
    starts: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Instances:
    """A batch of instances; all arrays have the batch axis E first.

    area:      (E, H, W) bool     cells in the area.
    obstacles: (E, H, W) bool     in-area cells that cannot be entered.
    starts:    (E, n, 2) int64    start (row, col) per agent.
    needed:    (E, H, W) bool     cells that must be seen: in the area and within some
                                  agent's sensor reach of a cell that agent can reach.
    """

    area: np.ndarray
    obstacles: np.ndarray
    starts: np.ndarray
    needed: np.ndarray


def generate(config: TaskConfig, seeds: np.ndarray, spec: MapSpec | None = None) -> Instances:
    """Instances for seeds (E,) under config; deterministic per seed."""
    spec = spec or MapSpec()
    h, w, n = config.height, config.width, config.agents
    e = len(seeds)
    seeds = np.asarray(seeds, dtype=np.uint64)
    area = _check_mask(spec.area, (h, w), "area", default=True)
    if spec.obstacles is not None:
        obstacles = np.broadcast_to(
            _check_mask(spec.obstacles, (h, w), "obstacles", default=False) & area, (e, h, w)
        ).copy()
    else:
        obstacles = _random_obstacles(config, area, seeds, spec.starts)
    free = area[None] & ~obstacles
    if spec.starts is not None:
        starts = np.broadcast_to(_check_starts(spec.starts, free[0], n), (e, n, 2)).copy()
    else:
        starts = _random_starts(free, seeds, n)
    needed = _coverable(config, area, free, starts)
    return Instances(np.broadcast_to(area, (e, h, w)).copy(), obstacles, starts, needed)


def _check_mask(mask: np.ndarray | None, shape: tuple[int, int], name: str, default: bool):
    if mask is None:
        return np.full(shape, default, dtype=bool)
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != shape:
        raise ConfigError(name, f"map of shape {mask.shape} does not match the grid {shape}")
    return mask


def _check_starts(starts: np.ndarray, free: np.ndarray, n: int) -> np.ndarray:
    starts = np.asarray(starts, dtype=np.int64)
    if starts.shape != (n, 2):
        raise ConfigError("starts", f"shape {starts.shape} should be ({n}, 2): one cell per agent")
    h, w = free.shape
    for i, (r, c) in enumerate(starts):
        if not (0 <= r < h and 0 <= c < w) or not free[r, c]:
            raise ConfigError(
                f"starts[{i}]", f"cell ({r}, {c}) is outside the area or on an obstacle"
            )
    if len({(int(r), int(c)) for r, c in starts}) != n:
        raise ConfigError("starts", "two agents start on one cell; give each its own cell")
    return starts


def _random_obstacles(
    config: TaskConfig, area: np.ndarray, seeds: np.ndarray, starts: np.ndarray | None
) -> np.ndarray:
    h, w = area.shape
    e = len(seeds)
    keys = rng.uniform(seeds, 0, h * w, _STREAM_OBSTACLES).reshape(e, h, w)
    allowed = area.copy()
    if starts is not None:
        allowed[np.asarray(starts)[:, 0], np.asarray(starts)[:, 1]] = False
    count = round(config.obstacle_density * int(area.sum()))
    count = min(count, int(allowed.sum()) - config.agents)
    obstacles = np.zeros((e, h, w), dtype=bool)
    if count > 0:
        keys = np.where(allowed[None], keys, np.inf).reshape(e, -1)
        chosen = np.argpartition(keys, count - 1, axis=1)[:, :count]
        np.put_along_axis(obstacles.reshape(e, -1), chosen, True, axis=1)
    free = area[None] & ~obstacles
    # Keep the largest 4-connected free component (and any holding a given start).
    labels, _ = ndimage.label(free, structure=_PLANE_CROSS)
    flat = labels.reshape(e, -1)
    keep = _largest_component(flat, e)
    if starts is not None:
        start_flat = np.asarray(starts)[:, 0] * w + np.asarray(starts)[:, 1]
        held = flat[:, start_flat]  # (E, n) labels of the start cells
        keep |= (flat[:, :, None] == held[:, None, :]).any(axis=2) & (flat > 0)
    return obstacles | (free & ~keep.reshape(free.shape))


def _largest_component(flat: np.ndarray, e: int) -> np.ndarray:
    """Per env, True on the cells of its largest labelled component, shape (E, H*W)."""
    sizes = np.bincount(flat.ravel())
    sizes[0] = 0
    env_of = np.zeros(len(sizes), dtype=np.int64)
    env_idx = np.broadcast_to(np.arange(e)[:, None], flat.shape)
    env_of[flat.ravel()] = env_idx.ravel()
    best = np.zeros(e, dtype=np.int64)
    best_size = np.zeros(e, dtype=np.int64)
    labels = np.arange(1, len(sizes))
    order = np.lexsort((sizes[labels], env_of[labels]))  # by env, then size ascending
    labels = labels[order]
    # The last label of each env in this order is its largest component.
    best[env_of[labels]] = labels
    best_size[env_of[labels]] = sizes[labels]
    return (flat == best[:, None]) & (best_size[:, None] > 0)


def _random_starts(free: np.ndarray, seeds: np.ndarray, n: int) -> np.ndarray:
    e, h, w = free.shape
    if int(free.reshape(e, -1).sum(axis=1).min()) < n:
        raise ConfigError("agents", f"{n} agents do not fit on the free cells of the map")
    keys = rng.uniform(seeds, 0, h * w, _STREAM_STARTS)
    keys = np.where(free.reshape(e, -1), keys, np.inf)
    first = np.argpartition(keys, n - 1, axis=1)[:, :n]  # the n smallest keys, unordered
    order = np.argsort(np.take_along_axis(keys, first, axis=1), axis=1, kind="stable")
    chosen = np.take_along_axis(first, order, axis=1)
    return np.stack([chosen // w, chosen % w], axis=-1).astype(np.int64)


def _coverable(
    config: TaskConfig, area: np.ndarray, free: np.ndarray, starts: np.ndarray
) -> np.ndarray:
    """Cells some agent can see: its k-window dilation of the free component it starts in."""
    e, h, w = free.shape
    labels, _ = ndimage.label(free, structure=_PLANE_CROSS)
    env = np.arange(e)[:, None]
    start_labels = labels[env, starts[..., 0], starts[..., 1]]  # (E, n)
    reach = np.zeros((e, h, w), dtype=bool)
    for k in config.sensor_types:
        agents = [i for i, s in enumerate(config.sensors) if s == k]
        comp = np.zeros((e, h, w), dtype=bool)
        for i in agents:  # a handful of agents at reset, not per step
            comp |= labels == start_labels[:, i, None, None]
        reach |= ndimage.maximum_filter(comp, size=(1, k, k), mode="constant", cval=0)
    return reach & area[None]
