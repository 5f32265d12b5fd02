"""Bad settings fail at construction with a message that names the setting and the fix."""

from __future__ import annotations

import numpy as np
import pytest

from uavcover.env import CoverageEnv, MapSpec, TaskConfig
from uavcover.errors import ConfigError, InputError


@pytest.mark.parametrize(
    ("kwargs", "field", "words"),
    [
        ({"sensors": (7, 8, 7)}, "sensors[1]", "odd"),
        ({"sensors": (7, 7, 33)}, "sensors[2]", "larger than allowed"),
        ({"sensors": (7, 7)}, "sensors", "one k per agent"),
        ({"obstacle_density": -0.1}, "obstacle_density", "outside"),
        ({"size": 2, "agents": 5, "sensors": (3,) * 5}, "agents", "do not fit"),
        ({"agents": 0, "sensors": ()}, "agents", "at least 1"),
        ({"size": 1}, "size", "too small"),
        ({"max_steps": 0}, "max_steps", "at least 1"),
        ({"wind": 1.5}, "wind", "outside [0, 1]"),
        ({"dropout_prob": -1}, "dropout_prob", "outside [0, 1]"),
        ({"drop_agents": 3}, "drop_agents", "one agent must remain"),
        ({"comm_delay": -1}, "comm_delay", ">= 0"),
        ({"near_field": 10}, "near_field", "odd"),
        ({"collision": "bounce"}, "collision", "deactivate"),
    ],
)
def test_bad_settings(kwargs, field, words) -> None:
    with pytest.raises(ConfigError) as info:
        TaskConfig(**kwargs)
    assert isinstance(info.value, InputError)
    assert str(info.value).startswith(field + ":")
    assert words in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_maps_and_actions() -> None:
    cfg = TaskConfig(size=6, agents=2, sensors=(3, 3))
    obstacles = np.zeros((6, 6), dtype=bool)
    obstacles[0, 0] = True
    with pytest.raises(
        ConfigError, match=r"starts\[0\]: cell \(0, 0\) is outside the area or on an obstacle"
    ):
        CoverageEnv(cfg, 1, MapSpec(obstacles=obstacles, starts=np.array([[0, 0], [1, 1]]))).reset(
            0
        )
    with pytest.raises(ConfigError, match="two agents start on one cell"):
        CoverageEnv(cfg, 1, MapSpec(starts=np.array([[2, 2], [2, 2]]))).reset(0)
    with pytest.raises(ConfigError, match="does not match the grid"):
        CoverageEnv(cfg, 1, MapSpec(area=np.ones((5, 6), dtype=bool))).reset(0)
    env = CoverageEnv(cfg, 2)
    env.reset(0)
    with pytest.raises(ConfigError, match="shape"):
        env.step(np.zeros((2, 3), dtype=int))
    with pytest.raises(ConfigError, match=r"0\.\.8"):
        env.step(np.full((2, 2), 9))
    with pytest.raises(ConfigError, match="envs"):
        CoverageEnv(cfg, 0)
