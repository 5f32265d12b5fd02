"""Fixtures every test family may use: where the official Foxglove JSON schemas are.

The log tests validate each message against Foxglove's own published schemas (the
`schemas/jsonschema` folder of github.com/foxglove/schemas), which this repository does
not vendor. Point `UAVCOVER_FOXGLOVE_SCHEMAS` at such a folder to run them; without it
they skip and say so. CI (`.ci/run`) sets `UAVCOVER_REQUIRE_FOXGLOVE_SCHEMAS=1`, which
turns that skip into a failure, so the check can never silently stop running there.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SCHEMAS_ENV = "UAVCOVER_FOXGLOVE_SCHEMAS"
REQUIRE_ENV = "UAVCOVER_REQUIRE_FOXGLOVE_SCHEMAS"


def _find_official_schemas() -> tuple[Path | None, str]:
    """The schema folder, or None and the reason it is not usable."""
    value = os.environ.get(SCHEMAS_ENV, "")
    if not value:
        return None, (
            f"the official Foxglove JSON schemas are missing: set {SCHEMAS_ENV} to a checkout "
            "of github.com/foxglove/schemas' schemas/jsonschema folder"
        )
    folder = Path(value)
    if not (folder / "LocationFix.json").is_file():
        return None, (
            f"{SCHEMAS_ENV}={value} holds no LocationFix.json: point it at the "
            "schemas/jsonschema folder of github.com/foxglove/schemas"
        )
    return folder, ""


@pytest.fixture(scope="session")
def official_schemas_or_none() -> Path | None:
    """The official Foxglove schema folder, or None where it is absent (a failure in CI)."""
    folder, reason = _find_official_schemas()
    if folder is None and os.environ.get(REQUIRE_ENV) == "1":
        pytest.fail(f"{REQUIRE_ENV}=1 but {reason}")
    return folder


@pytest.fixture(scope="session")
def official_schemas(official_schemas_or_none: Path | None) -> Path:
    """The official Foxglove schema folder; the test skips (or fails in CI) without it."""
    if official_schemas_or_none is None:
        pytest.skip(_find_official_schemas()[1])
    return official_schemas_or_none
