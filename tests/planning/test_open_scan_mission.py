"""A mission on a synthetic open-top scan (an STL with floors and walls, no roof) keeps every
path, bid and simulated position under the flight ceiling, and a second run reuses the map."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml

from missionctl.dry_run import run_mission
from missionctl.errors import MapError
from missionctl.maps import importers
from missionctl.maps.cache import MapCache
from missionctl.planning import cache as planning_cache
from missionctl.planning import planner as planner_module
from missionctl.spec import load_mission
from tests.conftest import REFERENCE_LIBRARY
from tests.maps.scans import drift_network, write_stl

MAP_CEILING_M = 2.0
LOW_CEILING_M = 1.5
#: The scan's floor is at z = 0; its voxels' top face, where heights count from, at 0.25 m.
FLOOR_TOP_M = 0.25


def write_mission(folder: Path, **map_extra: object) -> Path:
    write_stl(folder / "drifts.stl", drift_network().triangles)
    agent = {"library": str(REFERENCE_LIBRARY), "speed_mps": 2.0, "takeoff_height_m": 1.0}
    doc = {
        "kind": "Mission",
        "name": "open_top_drifts",
        "map": {"file": "drifts.stl", "resolution_m": 0.5, **map_extra},
        "agents": [
            {"name": "a1", "start_m": [2.0, 20.5, 0.5], **agent},
            {"name": "a2", "start_m": [30.0, 2.0, 0.5], **agent},
            {"name": "low", "start_m": [47.0, 38.0, 0.5], "ceiling_m": LOW_CEILING_M, **agent},
        ],
        "tasks": [
            {"id": "T1", "location_m": [58.0, 20.5, 1.2], "dwell_s": 2},
            {"id": "T2", "location_m": [30.0, 38.0, 1.2], "dwell_s": 2},
            # Near 'low', whose ceiling is below it: the auction must give it to another agent.
            {"id": "T3", "location_m": [47.0, 30.0, 1.9], "dwell_s": 2},
            {"id": "T4", "location_m": [15.0, 20.5, 1.2], "dwell_s": 2},
        ],
        "default_behaviour": {"idle_timeout_s": 5},
    }
    path = folder / "mission.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def mission_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_mission(tmp_path_factory.mktemp("open_top"), ceiling_m=MAP_CEILING_M)


def test_every_flown_position_stays_under_each_agents_ceiling(mission_file: Path) -> None:
    mission = load_mission(mission_file)
    report = run_mission(mission)
    assert {t.id for t in report.tasks if t.status == "finished"} == {"T1", "T2", "T3", "T4"}
    assert next(t.agent for t in report.tasks if t.id == "T3") != "low"
    for agent, path in report.paths_m.items():
        limit = LOW_CEILING_M if agent == "low" else MAP_CEILING_M
        z = np.asarray(path)[:, 2]
        assert z.max() <= FLOOR_TOP_M + limit + 1e-9, agent


def test_bids_come_from_each_agents_own_ceiling(mission_file: Path) -> None:
    from missionctl.allocation import plan_mission

    result = plan_mission(load_mission(mission_file))
    costs = dict(zip(result.agents, result.costs.tolist(), strict=True))
    # T3 at 1.9 m is under the map's 2 m ceiling and above the low agent's 1.5 m.
    t3 = result.tasks.index("T3")
    assert np.isfinite(costs["a1"][t3]) and np.isfinite(costs["a2"][t3])
    assert not np.isfinite(costs["low"][t3])
    assert all(np.isfinite(c) for j, c in enumerate(costs["low"]) if j != t3)


def test_a_takeoff_above_the_ceiling_is_refused_before_flying(tmp_path: Path) -> None:
    from missionctl.errors import MissionError

    mission = load_mission(write_mission(tmp_path, ceiling_m=1.2))
    # Every start and task is under the ceilings; only a1's and a2's climb is not.
    mission = dataclasses.replace(mission, tasks=tuple(t for t in mission.tasks if t.id != "T3"))
    with pytest.raises(MissionError) as err:
        run_mission(mission)
    assert str(err.value) == (
        "agent 'a1' (agents[0] of mission.yaml): takeoff_height_m 1 climbs to "
        "(2.00, 20.50, 1.50), above the flight ceiling (1.2 m above the floor, 1 m in whole "
        "voxels; 1.25 m here); lower takeoff_height_m or raise ceiling_m"
    )


def test_the_second_run_reuses_the_map_and_its_graphs(
    cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:  # type: ignore[no-untyped-def]
    path = write_mission(tmp_path, ceiling_m=MAP_CEILING_M)
    code, first, err = cli("run", str(path), "--json")
    assert code == 0, err
    assert (
        "free space: open-top rule, free space up to 3 m above the floor (auto: agent 'a1' "
        "start_m (2.00, 20.50, 0.50) is not enclosed under the closed rule)\n" in err
    )
    code, planned, _ = cli("plan", str(path), "--json")
    assert code == 0
    kinds = sorted(p.parent.name for p in MapCache.default().entries())
    assert kinds.count("voxels") >= 1 and kinds.count("graph") >= 2  # a ceiling per planner
    assert kinds.count("field") >= 4  # the tasks', for each planner that bids on them

    def fail(*args: object, **kwargs: object) -> None:
        # An error the command reports (exit 1), so that --no-cache below can show it too.
        raise MapError("the second run rebuilt what the cache holds")

    monkeypatch.setattr(importers, "import_map", fail)
    monkeypatch.setattr(planning_cache, "build_graph", fail)
    monkeypatch.setattr(planner_module, "compute_field", fail)
    code, second, err = cli("run", str(path), "--json")
    assert code == 0, err
    assert second == first
    code, again, _ = cli("plan", str(path), "--json")
    assert code == 0 and again == planned
    # --no-cache neither reads nor writes the cache: here it must import again.
    code, _, err = cli("run", str(path), "--json", "--no-cache")
    assert code == 1 and "the second run rebuilt what the cache holds" in err


def test_a_failed_import_names_the_file_and_the_agent(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = write_mission(tmp_path)
    doc = yaml.safe_load(path.read_text())
    doc["agents"][1]["start_m"] = [10.0, 10.0, 0.5]  # between the drifts: no floor, no walls
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    for command in ("plan", "run"):
        code, _, err = cli(command, str(path), "--no-cache")
        assert code == 1
        assert err == (
            f"error: {tmp_path / 'drifts.stl'}: agent 'a2' start_m (10.00, 10.00, 0.50) is not in "
            "open space under the closed or the open-top rule (no floor within 3 m below it): it "
            "is outside the mine, or in a gap narrower than the gap closing\n"
        )


def test_the_set_up_reports_its_progress_stage_by_stage(mission_file: Path) -> None:
    seen: list[tuple[str, float]] = []
    run_mission(load_mission(mission_file), report=lambda stage, f: seen.append((stage, f)))
    stages: dict[str, list[float]] = {}
    for stage, fraction in seen:
        stages.setdefault(stage.split(":")[0], []).append(fraction)
    assert list(stages) == [
        "reading drifts.stl",
        "voxelizing 30 triangles",
        "labelling free space",
        "building the planner's graph",
    ]
    for fractions in stages.values():
        assert fractions[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in fractions)


def test_validate_refuses_a_take_off_above_a_ceiling_it_sets(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    path = write_mission(tmp_path, ceiling_m=1.2)
    doc = yaml.safe_load(path.read_text())
    doc["agents"][1]["takeoff_height_m"] = 1.4
    doc["agents"][2]["ceiling_m"] = 1.0  # its take-off of 1.0 m still fits under it
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    code, out, _ = cli("validate", str(path), "--no-map")
    assert code == 1
    lines = out.splitlines()
    assert len(lines) == 1
    assert lines[0].endswith(
        "agents[1].takeoff_height_m: 1.4 m climbs above the flight ceiling of 1.2 m "
        "(map.ceiling_m); the agent could not take off"
    )
    del doc["agents"][2]["takeoff_height_m"]  # the default 1.5 m, above the agent's own 1 m
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    code, out, _ = cli("validate", str(path), "--no-map")
    assert [line.split(": ", 1)[1] for line in out.splitlines()] == [
        "agents[1].takeoff_height_m: 1.4 m climbs above the flight ceiling of 1.2 m "
        "(map.ceiling_m); the agent could not take off",
        "agents[2].takeoff_height_m: 1.5 m climbs above the flight ceiling of 1 m "
        "(agents[2].ceiling_m); the agent could not take off",
    ]
