"""End to end: the field demo (3 vehicles, 7 tasks, T7 added at 116 s) flown by the real mission
loop through Px4Vehicle, against 3 emulated PX4s over MAVLink on loopback, time compressed."""

from __future__ import annotations

import json
import math

from missionctl.dry_run import run_mission
from missionctl.maps import load_map
from missionctl.px4_session import px4_session
from missionctl.report import report_json
from missionctl.spec import load_mission
from tests.conftest import FIELD_DEMO
from tests.vehicles.px4.rig import MISSION_TIME_SCALE


def test_field_demo_over_mavlink() -> None:
    mission = load_mission(FIELD_DEMO)
    grid = load_map(mission.map, FIELD_DEMO.parent)
    # The example's links are PX4 SITL's fixed ports; tests running in parallel need free ones.
    with px4_session(
        mission, emulate=True, voxel_map=grid, time_scale=MISSION_TIME_SCALE, free_ports=True
    ) as session:
        vehicles, clock, emulators = session.vehicles, session.clock, session.emulators
        assert [v.link.url for v in vehicles.values()] == emulators.urls
        report = run_mission(
            session.mission,
            vehicles=vehicles,
            clock=clock,
            voxel_map=grid,
            max_duration_s=900.0,
        )
        # The mission ends once every vehicle is on the ground; PX4 disarms 2 s later.
        deadline = clock.now_s() + 5.0
        while any(v.is_armed() for v in vehicles.values()) and clock.now_s() < deadline:
            clock.sleep(0.1)
        faults = {name: v.fault() for name, v in vehicles.items()}
        final = {name: (v.position_m(), v.home_m(), v.is_armed()) for name, v in vehicles.items()}
        collided = [s.system_id for s in emulators.servers if s.call(lambda m: m.collided)]
    assert faults == {"uav1": None, "uav2": None, "uav3": None}
    assert collided == []
    assert sorted(t.id for t in report.tasks) == [f"T{i}" for i in range(1, 8)]
    assert all(t.status == "finished" and t.finished_s is not None for t in report.tasks)
    t7 = next(t for t in report.tasks if t.id == "T7")
    assert t7.added_s >= 116.0 and t7.finished_s is not None and t7.finished_s > 116.0
    for name, (position, home, armed) in final.items():
        assert home is not None and not armed, name
        assert math.dist(position[:2], home[:2]) < 0.4, name  # landed at home
    doc = json.loads(report_json(report))
    assert doc["duration_s"] > 116.0
    assert doc["total_distance_m"] > doc["distance_to_tasks_m"] > 100.0
    assert sum(len(a["tasks"]) for a in doc["agents"]) == 7
    assert not any(a["failed"] for a in doc["agents"])
