"""``missionctl map query`` and ``map points``: exact output, and points that validate accepts."""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import yaml

from tests.conftest import FIELD_DEMO, CliRun
from tests.maps.test_pointcheck import field_demo


def test_query_a_free_point(cli: CliRun) -> None:
    assert cli("map", "query", str(FIELD_DEMO), "30,30,2") == (
        0,
        "point_m: (30.00, 30.00, 2.00)\n"
        "state: free\n"
        "voxel: [60, 60, 4]\n"
        "clearance_m: 1.50 m\n"
        "floor_z_m: 0.75 m (1.25 m below the point)\n"
        "nearest_free_m: (30.00, 30.00, 2.00), 0.00 m away\n"
        "ceiling_m: none\n"
        "usable: yes\n",
        "",
    )


def test_query_a_point_outside_written_with_a_minus_sign(cli: CliRun) -> None:
    code, out, _ = cli("map", "query", str(FIELD_DEMO), "-3,30,2", "--json")
    assert code == 0
    doc = json.loads(out)
    assert list(doc) == [
        "point_m",
        "voxel",
        "state",
        "clearance_m",
        "floor_z_m",
        "height_above_floor_m",
        "nearest_free_m",
        "nearest_free_distance_m",
        "ceiling_m",
        "usable",
        "problem",
    ]
    assert (doc["state"], doc["voxel"], doc["usable"]) == ("outside", None, False)
    assert doc["problem"] == (
        "(-3.00, 30.00, 2.00) is outside the map (bounds (-0.25, -0.25, -0.25) to "
        "(119.75, 59.75, 7.75)), 3.5 m from free space; nearest free point (0.50, 30.00, 2.00)"
    )


def test_query_usage_errors_exit_2(cli: CliRun) -> None:
    code, _, err = cli("map", "query", str(FIELD_DEMO), "30,30")
    assert code == 2 and "'30,30' is not a point x,y,z" in err


def test_points_are_yaml_tasks_that_validate_accepts(cli: CliRun, tmp_path: Path) -> None:
    code, out, err = cli("map", "points", str(FIELD_DEMO), "--count", "12", "--clearance-m", "1")
    assert (code, err) == (0, "")
    assert out.splitlines()[0] == (
        f"# 12 points of {FIELD_DEMO}: free, at least 1 m from rock, spread over the agents' "
        "free region (away from the mission's 7 tasks and 3 starts)"
    )
    tasks = yaml.safe_load(out)["tasks"]
    assert [t["id"] for t in tasks] == [f"P{i}" for i in range(1, 13)]
    points = [t["location_m"] for t in tasks]
    # Spread: 12 points over ~200 m of drifts are never bunched together.
    assert min(math.dist(a, b) for a, b in itertools.combinations(points, 2)) > 8.0
    # Pasted into the mission in place of its tasks, every point passes the map check.
    body = "".join(f"  - {{id: {t['id']}, location_m: {t['location_m']}}}\n" for t in tasks)
    text = field_demo(tmp_path).read_text()
    mission = tmp_path / "pasted.yaml"
    mission.write_text(text[: text.index("tasks:\n")] + "tasks:\n" + body)
    assert cli("validate", str(mission)) == (0, "", "1 file valid\n")
    for p in points:
        code, out, _ = cli("map", "query", str(mission), ",".join(map(str, p)), "--json")
        doc = json.loads(out)
        assert doc["usable"] and doc["clearance_m"] >= 1.0


def test_points_json_and_too_many(cli: CliRun, tmp_path: Path) -> None:
    code, out, _ = cli("map", "points", str(FIELD_DEMO), "-n", "2", "--seed", "3", "--json")
    assert code == 0
    doc = json.loads(out)
    assert (doc["map"], doc["clearance_m"], doc["ceiling_m"], doc["seed"]) == (
        str(FIELD_DEMO),
        1.5,
        None,
        3,
    )
    assert [t["id"] for t in doc["tasks"]] == ["P1", "P2"]
    code, out, err = cli("map", "points", str(FIELD_DEMO), "-n", "5", "--clearance-m", "3")
    assert (code, out) == (1, "")
    assert err == (
        "error: only 0 voxels of the agents' free region are 3 m or more from rock; need 5 "
        "(ask for fewer points or less clearance)\n"
    )


def test_points_under_a_ceiling(cli: CliRun) -> None:
    code, out, _ = cli(
        "map",
        "points",
        str(FIELD_DEMO),
        "-n",
        "6",
        "--clearance-m",
        "0.5",
        "--ceiling-m",
        "1.0",
        "--json",
    )
    assert code == 0
    # The drifts' floor is the top of the rock at z = 0.75 m: a 1 m ceiling leaves the voxels
    # centred at 1.0 and 1.5 m.
    assert {t["location_m"][2] for t in json.loads(out)["tasks"]} <= {1.0, 1.5}
    code, _, err = cli("map", "points", str(FIELD_DEMO), "-n", "6", "--ceiling-m", "1.0")
    assert code == 1
    assert err == (
        "error: only 0 voxels of the agents' free region are 1.5 m or more from rock under the "
        "1 m ceiling; need 6 (ask for fewer points or less clearance)\n"
    )


def test_points_for_a_mission_keep_away_from_its_tasks_and_ids(cli: CliRun, tmp_path: Path) -> None:
    from missionctl.spec import load_mission

    mission = load_mission(FIELD_DEMO)
    path = field_demo(tmp_path, ("{id: T1,", "{id: P1,"))  # an id the points would take
    code, out, _ = cli("map", "points", str(path), "-n", "5", "--clearance-m", "1", "--json")
    assert code == 0
    tasks = json.loads(out)["tasks"]
    assert [t["id"] for t in tasks] == ["P2", "P3", "P4", "P5", "P6"]
    old = [*(t.location_m for t in mission.tasks), *(a.start_m for a in mission.agents)]
    nearest_old = min(math.dist(p["location_m"], q) for p in tasks for q in old)
    # Spread away from what the mission has: no candidate next to a task or a start.
    assert nearest_old > 5.0
