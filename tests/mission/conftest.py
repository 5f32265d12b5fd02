from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

SMALL = textwrap.dedent("""\
    name: small-test
    area:
      polygon: [[47.3769, 8.5417], [47.3790, 8.5470], [47.3745, 8.5502], [47.3731, 8.5440]]
    no_fly:
      - polygon: [[47.3760, 8.5450], [47.3765, 8.5460], [47.3755, 8.5465]]
    grid:
      cell_size_m: 40
      heading_deg: auto
    altitude_m: 60
    speed_m_s: 8
    home: [47.3735, 8.5420]
    team:
      - id: scout-1
        sensor: {hfov_deg: 84}
      - id: mapper-1
        sensor: {hfov_deg: 100}
        launch: [47.3733, 8.5425]
    planners: [nrl]
    max_steps: 60
    """)


@pytest.fixture
def small_text() -> str:
    return SMALL


@pytest.fixture
def small_file(tmp_path: Path) -> Path:
    p = tmp_path / "mission.yaml"
    p.write_text(SMALL)
    return p
