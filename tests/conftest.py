"""Shared test fixtures: canonical paths of the repository and the shared real maps."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
LIBRARIES = ROOT / "capability_libraries"
#: Real third-party maps; CI has them beside the repository, as ``../shared/data``.
SHARED_DATA = ROOT.parent / "shared" / "data"
REFERENCE_LIBRARY = LIBRARIES / "px4_quadrotor.yaml"
FIELD_DEMO = EXAMPLES / "field_demo" / "mission.yaml"


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"shared real maps not found at {SHARED_DATA}; CI must provide ../shared/data")
    return SHARED_DATA
