"""Mission invariants on the canonical field demo: tasks, rock, faults, operator, idle, determinism."""

from __future__ import annotations

import dataclasses
import itertools
from collections import Counter

import numpy as np
import pytest

from missionctl.dry_run import run_mission
from missionctl.errors import MissionError
from missionctl.maps import FREE, OCCUPIED, VoxelMap
from missionctl.mission import AddTask, CancelTask
from missionctl.report import MissionReport, report_json
from missionctl.spec import Fault, Mission, Task
from tests.conftest import FIELD_DEMO
from tests.mission.conftest import RunFn


def _events(report: MissionReport, type_: str) -> list:
    return [e for e in report.events if e.type == type_]


def _finished_counts(report: MissionReport) -> Counter[str]:
    return Counter(e.task for e in _events(report, "finished"))


def _window(report: MissionReport, agent: str) -> tuple[str, float, float]:
    """The agent's first task, when it started it and when it arrived there."""
    started = next(e for e in _events(report, "started") if e.agent == agent)
    arrived = next(
        e for e in _events(report, "arrived") if e.agent == agent and e.task == started.task
    )
    assert started.task is not None
    return started.task, started.t_s, arrived.t_s


def test_every_task_finished_exactly_once(nominal: MissionReport) -> None:
    counts = _finished_counts(nominal)
    ids = [t.id for t in nominal.tasks]
    assert sorted(ids) == [f"T{i}" for i in range(1, 8)]
    assert all(counts[t] == 1 for t in ids), counts
    assert all(t.finished_s is not None and t.execution_s is not None for t in nominal.tasks)
    assert sorted(sum((a.tasks for a in nominal.agents), ())) == sorted(ids)


def test_capability_is_respected(nominal: MissionReport) -> None:
    # T4 requires gas_sensor, which only uav2 carries.
    assert next(t for t in nominal.tasks if t.id == "T4").agent == "uav2"


def _enters_rock(grid: VoxelMap, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether segment a-b enters the inside of an occupied voxel, by a slab test per voxel.

    Independent of the simulator's own check (an exact traversal): every occupied voxel in the
    segment's bounding box is a cube, and the segment enters it if its parameter intervals
    inside the cube's three slabs overlap within [0, 1]. Touching a face does not count.
    """
    res, origin = grid.resolution_m, np.asarray(grid.origin_m)
    lo_idx = np.floor((np.minimum(a, b) - origin) / res - 0.5).astype(int)
    hi_idx = np.ceil((np.maximum(a, b) - origin) / res + 0.5).astype(int)
    lo_idx = np.maximum(lo_idx, 0)
    hi_idx = np.minimum(hi_idx, np.asarray(grid.state.shape) - 1)
    box = grid.state[
        lo_idx[0] : hi_idx[0] + 1, lo_idx[1] : hi_idx[1] + 1, lo_idx[2] : hi_idx[2] + 1
    ]
    cells = np.argwhere(box == OCCUPIED) + lo_idx
    if len(cells) == 0:
        return False
    eps = 1e-9
    lo = origin + (cells - 0.5) * res + eps
    hi = origin + (cells + 0.5) * res - eps
    d = b - a
    t_in, t_out = np.zeros(len(cells)), np.ones(len(cells))
    for k in range(3):
        if abs(d[k]) < 1e-12:
            inside = (lo[:, k] < a[k]) & (a[k] < hi[:, k])
            t_out = np.where(inside, t_out, -1.0)
            continue
        u, w = (lo[:, k] - a[k]) / d[k], (hi[:, k] - a[k]) / d[k]
        t_in, t_out = np.maximum(t_in, np.minimum(u, w)), np.minimum(t_out, np.maximum(u, w))
    return bool(np.any(t_in < t_out))


def test_no_agent_is_ever_inside_rock(nominal: MissionReport, field_map: VoxelMap) -> None:
    lo = np.asarray(field_map.origin_m) - field_map.resolution_m / 2
    hi = lo + np.asarray(field_map.state.shape) * field_map.resolution_m
    for name, path in nominal.paths_m.items():
        pts = np.asarray(path)
        assert len(pts) > 10, name
        assert ((pts >= lo) & (pts <= hi)).all(), name  # inside the map
        for a, b in itertools.pairwise(pts):
            assert not _enters_rock(field_map, a, b), (name, a, b)


def test_the_rock_check_sees_a_segment_through_rock(field_map: VoxelMap) -> None:
    # The method above must be able to fail: from T4 (30, 10) south into the rock at y <= 6.
    assert not _enters_rock(field_map, np.array([30.0, 10.0, 2.0]), np.array([30.0, 12.0, 2.0]))
    assert _enters_rock(field_map, np.array([30.0, 10.0, 2.0]), np.array([30.0, 4.0, 2.0]))


def test_operator_task_is_awarded_within_one_round(
    field_mission: Mission, nominal: MissionReport
) -> None:
    period = 1.0 / field_mission.auction.rate_hz
    t7 = next(t for t in nominal.tasks if t.id == "T7")
    assert t7.added_s == pytest.approx(116.0)
    assert t7.assigned_s is not None and 116.0 <= t7.assigned_s <= 116.0 + period
    first_award = next(e for e in _events(nominal, "awarded") if e.task == "T7")
    assert first_award.t_s <= 116.0 + period


def test_task_added_from_outside_is_awarded_within_one_round(
    field_mission: Mission, run_field: RunFn
) -> None:
    extra = AddTask(150.0, Task(id="T8", location_m=(30.0, 30.0, 2.0), added_at_s=150.0))
    report = run_field(field_mission, operator_events=[extra])
    t8 = next(t for t in report.tasks if t.id == "T8")
    assert t8.assigned_s is not None and t8.assigned_s <= 150.0 + 5.0
    assert _finished_counts(report)["T8"] == 1


def test_cancelled_task_is_never_finished(field_mission: Mission, run_field: RunFn) -> None:
    report = run_field(field_mission, operator_events=[CancelTask(10.0, "T5")])
    t5 = next(t for t in report.tasks if t.id == "T5")
    assert t5.status == "cancelled" and t5.finished_s is None
    assert _finished_counts(report)["T5"] == 0
    assert all(_finished_counts(report)[t.id] == 1 for t in report.tasks if t.id != "T5")


def test_failed_agents_task_is_finished_by_another_under_reassign(
    field_mission: Mission, nominal: MissionReport, run_field: RunFn
) -> None:
    task, started, arrived = _window(nominal, "uav3")
    fail_at = round((started + arrived) / 2)
    mission = dataclasses.replace(
        field_mission,
        auction=dataclasses.replace(field_mission.auction, reallocation="reassign"),
    )
    report = run_field(mission, faults=[Fault(agent="uav3", fail_at_s=fail_at)])
    rec = next(t for t in report.tasks if t.id == task)
    assert rec.agent not in (None, "uav3") and rec.finished_s is not None
    assert all(n == 1 for n in _finished_counts(report).values())
    assert len(_finished_counts(report)) == 7
    lost = next(e for e in _events(report, "agent_lost") if e.agent == "uav3")
    reassigned = next(e for e in _events(report, "reassigned") if e.task == task)
    timeouts = mission.auction.heartbeat_timeout_s + mission.auction.reallocation_timeout_s
    assert lost.t_s == pytest.approx(fail_at + mission.auction.heartbeat_timeout_s, abs=0.3)
    assert reassigned.t_s == pytest.approx(fail_at + timeouts, abs=0.3)
    failed = next(a for a in report.agents if a.name == "uav3")
    assert failed.failed and task not in failed.tasks


def test_failed_agents_task_is_assumed_done_under_assume_done(
    field_mission: Mission, nominal: MissionReport, run_field: RunFn
) -> None:
    task, started, arrived = _window(nominal, "uav3")
    report = run_field(
        field_mission, faults=[Fault(agent="uav3", fail_at_s=round((started + arrived) / 2))]
    )
    rec = next(t for t in report.tasks if t.id == task)
    assert rec.status == "assumed_done" and rec.finished_s is None
    assert _finished_counts(report)[task] == 0
    others = [t.id for t in report.tasks if t.id != task]
    assert all(_finished_counts(report)[t] == 1 for t in others)


def test_assumed_done_task_is_finished_at_most_once_by_its_holder(
    field_mission: Mission, run_field: RunFn
) -> None:
    # The documented assume_done exception: uav1 is lost on its way to T1, T1 is closed as
    # assumed done and nobody else flies to it; uav1 finishes it out of contact and reports it
    # when the link returns, so the real finish time is kept, once, under uav1.
    report = run_field(field_mission, faults=[Fault(agent="uav1", comm_loss_s=(5.0, 80.0))])
    assumed = [e for e in _events(report, "assumed_done") if e.task == "T1"]
    assert [e.agent for e in assumed] == ["uav1"]
    assert [e.agent for e in _events(report, "started") if e.task == "T1"] == ["uav1"]
    finish = [e for e in _events(report, "finished") if e.task == "T1"]
    assert [e.agent for e in finish] == ["uav1"] and finish[0].t_s > assumed[0].t_s
    t1 = next(t for t in report.tasks if t.id == "T1")
    assert (t1.status, t1.agent) == ("finished", "uav1")
    assert t1.finished_s == pytest.approx(finish[0].data["finished_at_s"])
    assert t1.finished_s < finish[0].t_s
    assert set(_finished_counts(report).values()) == {1}


def test_comm_loss_does_not_abort_the_current_task(
    field_mission: Mission, nominal: MissionReport, run_field: RunFn
) -> None:
    task, started, _arrived = _window(nominal, "uav1")
    nominal_finish = next(t for t in nominal.tasks if t.id == task).finished_s
    assert nominal_finish is not None
    # The link drops during the flight and comes back only after the task would be done.
    window = (started + 2.0, nominal_finish + 15.0)
    report = run_field(field_mission, faults=[Fault(agent="uav1", comm_loss_s=window)])
    rec = next(t for t in report.tasks if t.id == task)
    assert rec.agent == "uav1"
    assert rec.finished_s == pytest.approx(nominal_finish)
    assert [e.type for e in report.events if e.agent == "uav1" and e.type.startswith("comm")] == [
        "comm_lost",
        "comm_restored",
    ]
    assert all(n == 1 for n in _finished_counts(report).values())


def test_idle_agents_return_home_after_the_idle_timeout_and_land(
    field_mission: Mission, nominal: MissionReport
) -> None:
    idle = field_mission.default_behaviour.idle_timeout_s
    for agent in nominal.agents:
        last_finish = max(e.t_s for e in _events(nominal, "finished") if e.agent == agent.name)
        landed = [e for e in _events(nominal, "landed") if e.agent == agent.name]
        home = [e for e in _events(nominal, "returned_home") if e.agent == agent.name]
        assert landed and landed[-1].data["at_home"] is True
        assert home and home[-1].t_s >= last_finish + idle
        path = np.asarray(nominal.paths_m[agent.name])
        assert np.allclose(path[-1], nominal.homes_m[agent.name])
    assert nominal.duration_s >= max(t.finished_s or 0 for t in nominal.tasks) + idle


def test_agent_without_tasks_stays_landed(field_mission: Mission, run_field: RunFn) -> None:
    mission = dataclasses.replace(field_mission, tasks=field_mission.tasks[:1])
    report = run_field(mission)
    flown = {a.name: a.distance_m for a in report.agents}
    assert sum(1 for d in flown.values() if d > 0) == 1
    assert len(_events(report, "landed")) == 1


def test_report_is_deterministic(
    field_mission: Mission, nominal: MissionReport, field_map: VoxelMap
) -> None:
    # A fresh planner (no cached fields) must not change a single byte.
    again = run_mission(field_mission, voxel_map=field_map)
    assert report_json(again) == report_json(nominal)


def test_task_in_rock_is_refused_before_the_mission(
    field_mission: Mission, run_field: RunFn
) -> None:
    rock = Task(id="TX", location_m=(100.0, 5.0, 2.0))  # inside rock in the generated mine
    mission = dataclasses.replace(field_mission, tasks=(*field_mission.tasks, rock))
    with pytest.raises(MissionError) as info:
        run_field(mission)
    # tasks[7] is not in the file (the task is added in code), so the line names it.
    assert str(info.value) == (
        "tasks[7].location_m (task 'TX'): (100.00, 5.00, 2.00) is inside rock, 18.6 m from free "
        "space; nearest free point (82.00, 9.50, 2.00)"
    )


def test_agent_starting_in_rock_is_refused_before_the_mission(
    field_mission: Mission, run_field: RunFn
) -> None:
    uav2 = dataclasses.replace(field_mission.agents[1], start_m=(100.0, 5.0, 2.0))
    agents = (field_mission.agents[0], uav2, *field_mission.agents[2:])
    with pytest.raises(MissionError) as info:
        run_field(dataclasses.replace(field_mission, agents=agents))
    # The line validate prints for this field of the file.
    assert str(info.value) == (
        f"{FIELD_DEMO}:19:14: agents[1].start_m: (100.00, 5.00, 2.00) is inside rock, 18.6 m "
        "from free space; nearest free point (82.00, 9.50, 2.00)"
    )


def test_task_no_agent_can_reach_is_refused_before_the_mission(field_mission: Mission) -> None:
    # A room for the fleet and, behind solid rock, a sealed pocket with a task in it.
    state = np.full((40, 20, 12), OCCUPIED, dtype=np.uint8)
    state[1:30, 1:19, 1:11] = FREE
    state[34:38, 5:10, 2:8] = FREE
    grid = VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)
    agents = tuple(
        dataclasses.replace(a, start_m=(2.0, 2.0 + 2 * i, 0.5))
        for i, a in enumerate(field_mission.agents)
    )
    tasks = (
        Task(id="A", location_m=(5.0, 5.0, 2.0)),
        Task(id="B", location_m=(18.0, 3.5, 2.0)),
    )
    mission = dataclasses.replace(field_mission, agents=agents, tasks=tasks)
    with pytest.raises(MissionError) as info:
        run_mission(mission, voxel_map=grid)
    assert str(info.value) == (
        "task 'B' (tasks[1] of mission.yaml): location_m (18.00, 3.50, 2.00) cannot be reached "
        "from the start of any agent that can do it (uav1, uav2, uav3)"
    )


def test_task_nobody_can_do_hits_the_duration_guard(
    field_mission: Mission, run_field: RunFn
) -> None:
    # T4 needs the gas sensor, and its only carrier fails before reaching it.
    mission = dataclasses.replace(
        field_mission,
        auction=dataclasses.replace(field_mission.auction, reallocation="reassign"),
    )
    with pytest.raises(
        MissionError,
        match=r"did not end within 400 s of mission time; tasks not done: T4 \(open\); "
        r"no agent left that can do: T4 needs 'gas_sensor'",
    ):
        run_field(mission, faults=[Fault(agent="uav2", fail_at_s=5.0)], max_duration_s=400)


def test_an_added_task_id_already_taken_is_named(field_mission: Mission, run_field: RunFn) -> None:
    again = AddTask(50.0, Task(id="T3", location_m=(30.0, 30.0, 2.0), added_at_s=50.0))
    with pytest.raises(MissionError, match=r"^add task: task id 'T3' is already taken$"):
        run_field(field_mission, operator_events=[again])


def test_a_fleet_that_all_failed_ends_the_mission_at_once(
    field_mission: Mission, run_field: RunFn
) -> None:
    # Not an hour of mission time to the guard: once the coordinator has concluded (here
    # assume_done closed the tasks in execution), what is still open can never be done.
    every = [Fault(agent=a.name, fail_at_s=5.0) for a in field_mission.agents]
    with pytest.raises(MissionError) as info:
        run_field(field_mission, faults=every)
    assert str(info.value) == (
        "every agent has failed (the last at 5 s); tasks that cannot be done: "
        "T2 (open), T5 (open), T6 (open)"
    )
    # With the open work cancelled by the operator, the same mission ends normally.
    cancels = [CancelTask(1.0, t) for t in ("T2", "T5", "T6")] + [CancelTask(116.0, "T7")]
    report = run_field(field_mission, faults=every, operator_events=cancels)
    assert all(a.failed for a in report.agents)
    assert {t.status for t in report.tasks} == {"assumed_done", "cancelled"}


def test_unknown_fault_agent_is_named(field_mission: Mission, run_field: RunFn) -> None:
    with pytest.raises(MissionError, match="unknown agent 'uav9'"):
        run_field(field_mission, faults=[Fault(agent="uav9", fail_at_s=3)])


@pytest.mark.parametrize("window", [(5.0, 80.0), (30.0, 200.0)])
def test_reassigned_task_of_a_returning_agent_is_finished_once(
    field_mission: Mission, run_field: RunFn, window: tuple[float, float]
) -> None:
    # uav1 loses its link on its way to T1 for longer than heartbeat + reallocation timeouts:
    # T1 is reassigned, and uav1 still finishes it out of contact. Exactly one finish counts.
    mission = dataclasses.replace(
        field_mission,
        auction=dataclasses.replace(field_mission.auction, reallocation="reassign"),
    )
    report = run_field(mission, faults=[Fault(agent="uav1", comm_loss_s=window)])
    assert any(e.type == "reassigned" and e.task == "T1" for e in report.events)
    counts = _finished_counts(report)
    assert sorted(counts) == [f"T{i}" for i in range(1, 8)]
    assert set(counts.values()) == {1}
    late = [e for e in report.events if e.type in ("cancelled", "finish_ignored")]
    assert late and all(e.task == "T1" for e in late)


def test_skipping_repeated_ticks_changes_nothing(
    field_mission: Mission, nominal: MissionReport, field_map: VoxelMap, run_field: RunFn
) -> None:
    from missionctl.mission import VirtualClock
    from missionctl.vehicles.sim import SimVehicle

    class EveryTick(SimVehicle):
        def busy(self) -> None:  # cannot tell, as VehicleBackend's default: tick every step
            return None

    vehicles = {
        a.name: EveryTick(a.name, start_m=a.start_m, grid=field_map, speed_mps=a.speed_mps)
        for a in field_mission.agents
    }
    every_tick = run_field(field_mission, vehicles=vehicles, clock=VirtualClock())
    assert report_json(every_tick) == report_json(nominal)
