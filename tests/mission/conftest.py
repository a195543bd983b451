"""Fixtures of the mission tests: the canonical field demo, its map and planner, built once."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from missionctl.dry_run import run_mission
from missionctl.maps import VoxelMap, load_map
from missionctl.planning import Planner
from missionctl.report import MissionReport
from missionctl.spec import Mission, load_mission
from tests.conftest import FIELD_DEMO


@pytest.fixture(scope="session")
def field_mission() -> Mission:
    return load_mission(FIELD_DEMO)


@pytest.fixture(scope="session")
def field_map(field_mission: Mission) -> VoxelMap:
    return load_map(field_mission.map)


@pytest.fixture(scope="session")
def field_planner(field_mission: Mission, field_map: VoxelMap) -> Planner:
    return Planner(field_map, field_mission.map.risk)


RunFn = Callable[..., MissionReport]


@pytest.fixture(scope="session")
def run_field(field_map: VoxelMap, field_planner: Planner) -> RunFn:
    """``run_field(mission, **kwargs)``: run on the shared map and planner (fields are cached)."""

    def run(mission: Mission, **kwargs: Any) -> MissionReport:
        return run_mission(mission, voxel_map=field_map, planner=field_planner, **kwargs)

    return run


@pytest.fixture(scope="session")
def nominal(field_mission: Mission, run_field: RunFn) -> MissionReport:
    """The field demo without faults, under its own settings (reactive, assume_done)."""
    return run_field(field_mission)
