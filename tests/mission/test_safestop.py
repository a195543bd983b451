"""The safe stop of a running mission, and a run restored mid-mission from its checkpoint rows."""

from __future__ import annotations

import json
from collections import Counter
from typing import Any

import pytest

from missionctl.dry_run import dry_run, run_mission
from missionctl.errors import MissionError, MissionStopped
from missionctl.maps import VoxelMap
from missionctl.mission import MissionRun
from missionctl.mission.checkpoint import agent_row, progress_row, restore_run, task_row
from missionctl.mission.clock import VirtualClock
from missionctl.mission.safestop import SafeStop, StopControl
from missionctl.planning import Planner
from missionctl.report.model import report_json
from missionctl.spec import Mission
from missionctl.spec.model import StopSettings

ALL = ["T1", "T2", "T3", "T4", "T5", "T6", "T7"]


@pytest.fixture
def make_run(field_mission: Mission, field_map: VoxelMap, field_planner: Planner) -> Any:
    def make(**kwargs: Any) -> MissionRun:
        return dry_run(field_mission, voxel_map=field_map, planner=field_planner, **kwargs)

    return make


def advance(run: MissionRun, n: int) -> None:
    for _ in range(n):
        run.step()
        if run.done:
            return
        run.advance()


def finished_once(run: MissionRun) -> Counter[str]:
    report = json.loads(report_json(run.report()))
    return Counter(e["task"] for e in report["events"] if e["type"] == "finished")


@pytest.mark.parametrize("action", ["return_home", "land", "hold_then_land"])
def test_a_stop_brings_every_agent_down_disarmed(make_run: Any, action: str) -> None:
    run = make_run()
    advance(run, 150)
    flying = [n for n, a in run.agents.items() if a.vehicle.is_flying()]
    assert flying
    where = {n: run.agents[n].position_m() for n in flying}
    t0 = run.clock.now_s()
    run.stop(action, reason="SIGTERM", hold_s=3.0)
    advance(run, 5000)
    assert run.done
    for name, agent in run.agents.items():
        assert agent.vehicle.is_landed() and not agent.vehicle.is_armed(), name
    if action == "return_home":
        assert all(a.at_rest_home() for a in run.agents.values())
    else:
        for name in flying:  # down where they were: only the descent moved them
            x, y, _ = run.agents[name].position_m()
            assert (x, y) == pytest.approx(where[name][:2], abs=0.6)
    report = run.report()
    assert report.interrupted == {
        "reason": "SIGTERM",
        "action": action,
        "at_s": round(t0, 3),
        "settled": True,
    }
    if action == "hold_then_land":
        landed = [e.t_s for e in report.events if e.type == "landed" and e.t_s >= t0]
        assert min(landed) >= t0 + 3.0


def test_signals_stop_a_run_then_a_second_lands_at_once(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    control = StopControl()
    seen: list[float] = []

    def progress(p: Any) -> None:
        seen.append(p.t_s)
        if len(seen) == 300:
            control.request("SIGINT")  # as the handler does
        if len(seen) == 310:
            control.request("SIGINT")

    report = run_mission(
        field_mission,
        voxel_map=field_map,
        planner=field_planner,
        progress=progress,
        stop=SafeStop(control, StopSettings(action="return_home")),
    )
    assert report.interrupted is not None
    assert report.interrupted["reason"] == "SIGINT"
    assert report.interrupted["action"] == "land"  # the second signal: land where they are
    assert report.interrupted["at_s"] == pytest.approx(seen[299] + 0.2)
    assert report.interrupted["settled"] is False  # no wait after the second signal
    assert len(seen) == 310  # no step after the second signal


def test_an_error_in_flight_lands_everyone_and_raises_with_the_report(
    field_mission: Mission, field_map: VoxelMap, field_planner: Planner
) -> None:
    with pytest.raises(MissionStopped) as info:
        run_mission(
            field_mission,
            voxel_map=field_map,
            planner=field_planner,
            max_duration_s=60.0,
            stop=SafeStop(StopControl(), StopSettings()),
        )
    assert str(info.value).startswith("mission did not end within 60 s of mission time")
    report = info.value.report
    assert report.interrupted["action"] == "land"
    assert report.interrupted["reason"].startswith("error: mission did not end within 60 s")
    assert report.interrupted["settled"] is True
    with pytest.raises(MissionError) as plain:  # without a safe stop, as before
        run_mission(field_mission, voxel_map=field_map, planner=field_planner, max_duration_s=60)
    assert not isinstance(plain.value, MissionStopped)


def test_a_task_given_back_is_planned_afresh(make_run: Any) -> None:
    run = make_run()
    advance(run, 50)
    held = run.agents["uav2"].task
    assert held is not None
    run.command_agent("uav2", "return_home")
    advance(run, 600)
    assert run.agents["uav2"].at_rest_home()
    run.command_agent("uav2", "resume")
    advance(run, 20000)  # it would fly on along its old path, through rock, and raise
    assert run.done
    assert finished_once(run) == dict.fromkeys(ALL, 1)


def test_a_restored_run_goes_on_where_it_was(make_run: Any) -> None:
    first = make_run()
    advance(first, 300)  # 60 s: some tasks finished, some in flight
    assert any(r.closed for r in first.coordinator.tasks.values())
    events = [e.to_json() for e in first.log]
    rows = {
        "tasks": [task_row(r) for r in first.coordinator.tasks.values()],
        "agents": {n: agent_row(first, n) for n in first.agents},
        "progress": progress_row(first),
    }
    second = make_run(clock=VirtualClock())
    restore_run(second, events=events, **rows)
    restored = [e.to_json() for e in second.log]
    assert restored[: len(events)] == events  # the journal's, nothing of the new run's start
    assert [e["type"] for e in restored[len(events) :]] == ["resumed"]
    assert [e.seq for e in second.log] == list(range(1, len(events) + 2))
    assert second.clock.now_s() == pytest.approx(first.clock.now_s())
    for name, agent in second.agents.items():
        assert agent.position_m() == first.agents[name].position_m()
    advance(second, 20000)
    assert second.done
    assert finished_once(second) == dict.fromkeys(ALL, 1)
    report = json.loads(report_json(second.report()))
    assert report["rounds"] > rows["progress"]["rounds"]
    assert report["total_distance_m"] > sum(r["distance_m"] for r in rows["agents"].values())
