"""Mission-level PX4 faults over MAVLink: the vehicle's fault() reaches the coordinator, whose
reallocation policy then decides (3 emulated GPS-denied vehicles, the field demo's T1, T3, T4)."""

from __future__ import annotations

import dataclasses
import json

from missionctl.dry_run import run_mission
from missionctl.emulator import FaultPlan, VehicleFaults
from missionctl.maps import load_map
from missionctl.mavlink import Px4Mode
from missionctl.px4_session import px4_session
from missionctl.report import report_json
from missionctl.spec import load_mission
from tests.conftest import FIELD_DEMO
from tests.vehicles.px4.rig import MISSION_TIME_SCALE


def fly(policy: str, faults: FaultPlan) -> dict[str, object]:
    mission = load_mission(FIELD_DEMO)
    mission = dataclasses.replace(
        mission,
        tasks=tuple(t for t in mission.tasks if t.id in ("T1", "T3", "T4")),
        auction=dataclasses.replace(
            mission.auction, reallocation=policy, reallocation_timeout_s=5.0
        ),
    )
    grid = load_map(mission.map, FIELD_DEMO.parent)
    with px4_session(
        mission, emulate=True, voxel_map=grid, faults=faults, time_scale=MISSION_TIME_SCALE,
        free_ports=True,
    ) as s:  # fmt: skip
        report = run_mission(
            s.mission, vehicles=s.vehicles, clock=s.clock, voxel_map=grid,
            max_duration_s=600.0,
        )  # fmt: skip
    doc: dict[str, object] = json.loads(report_json(report))
    return doc


def test_unrequested_mode_change_mid_task_is_reported_and_the_task_reassigned() -> None:
    change = VehicleFaults(mode_change_after_takeoff_s=12.0, mode_change_to=Px4Mode.POSCTL)
    doc = fly("reassign", FaultPlan(vehicles={1: change}))
    events = doc["events"]
    assert isinstance(events, list)
    failed = [e for e in events if e["type"] == "agent_failed"]
    assert [e["agent"] for e in failed] == ["uav1"]
    assert "PX4 left OFFBOARD unasked (now POSCTL" in json.dumps(failed[0])
    assert any(e["type"] == "reassigned" for e in events)
    tasks = {t["id"]: t for t in doc["tasks"]}  # type: ignore[attr-defined]
    assert all(t["finished_s"] is not None for t in tasks.values())
    assert tasks["T1"]["agent"] != "uav1"


def test_link_loss_is_handled_by_the_mission_policy() -> None:
    loss = VehicleFaults(link_loss_s=(20.0, None))  # uav1's radio dies mid-flight, for good
    doc = fly("assume_done", FaultPlan(vehicles={1: loss}))
    events = doc["events"]
    assert isinstance(events, list)
    assert any(e["type"] == "agent_lost" and e["agent"] == "uav1" for e in events)
    statuses = {t["id"]: t["finished_s"] for t in doc["tasks"]}  # type: ignore[attr-defined]
    # assume_done: uav1's task is closed without a finish time; the others are finished.
    assert sum(v is None for v in statuses.values()) == 1
