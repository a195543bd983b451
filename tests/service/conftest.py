"""Shared parts of the service tests: the field demo's map and planner (built once), and
served missions built on them."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import FIELD_DEMO


@pytest.fixture(scope="session")
def field_parts() -> tuple[Any, Any, Any]:
    """The field demo mission, its voxel map and its planner (the slow part, ~3 s)."""
    from missionctl.mission import load_mission_map
    from missionctl.planning import Planner
    from missionctl.spec import load_mission

    mission = load_mission(FIELD_DEMO)
    grid = load_mission_map(mission)
    return mission, grid, Planner(grid, mission.map.risk)


MakeServed = Callable[..., Any]


@pytest.fixture
def make_served(field_parts: tuple[Any, Any, Any]) -> Iterator[MakeServed]:
    """``make_served(journal=None, started=True, mission=None)`` -> a ServedMission, not looping."""
    from missionctl.dry_run import dry_run
    from missionctl.service.served import ServedMission

    mission, grid, planner = field_parts
    made: list[Any] = []

    def make(*, journal: Any = None, started: bool = True, mission_: Any = None) -> Any:
        run = dry_run(mission_ or mission, voxel_map=grid, planner=planner, paused=not started)
        served = ServedMission(run, journal=journal)
        made.append(served)
        return served

    yield make
    for served in made:
        served._writer.close()


def steps(served: Any, n: int) -> None:
    """Step a served mission ``n`` times on its virtual clock, as its loop does (unpaced)."""
    for _ in range(n):
        served.step()
        if served.run.done:
            return
        served.run.advance()


def api_client(served: Any, **app_options: Any) -> Any:
    """A TestClient of the API of ``served`` (in-process ASGI, no socket)."""
    from fastapi.testclient import TestClient

    from missionctl.service.api import create_app
    from missionctl.service.mapview import MapSlicer, map_view

    homes = {n: a.primitives.home_m() for n, a in served.run.agents.items()}
    app = create_app(
        served,
        map_view=map_view(served.run.grid, homes),
        map_slicer=MapSlicer(served.run.grid),
        **app_options,
    )
    return TestClient(app, base_url="http://127.0.0.1:8765")


def field_demo_copy(tmp_path: Path, edit: Callable[[dict[str, Any]], None]) -> Path:
    """A copy of the field demo, changed by ``edit(document)``, with its library paths absolute."""
    import yaml

    doc = yaml.safe_load(FIELD_DEMO.read_text())
    edit(doc)
    for agent in doc["agents"]:
        agent["library"] = str((FIELD_DEMO.parent / agent["library"]).resolve())
    path = tmp_path / "mission.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def field_demo_without(tmp_path: Path, task_id: str) -> Path:
    """The field demo without one of its tasks (the test adds it through the API)."""

    def drop(doc: dict[str, Any]) -> None:
        doc["tasks"] = [t for t in doc["tasks"] if t["id"] != task_id]

    return field_demo_copy(tmp_path, drop)
