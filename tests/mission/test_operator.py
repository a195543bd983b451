"""The operator's API on a running mission: tasks added, moved, cancelled; agents commanded."""

from __future__ import annotations

import pytest

from missionctl.dry_run import dry_run
from missionctl.errors import BadLocation, Conflict, UnknownEntity
from missionctl.maps import VoxelMap
from missionctl.mission import Event, MissionRun, MissionState
from missionctl.planning import Planner
from missionctl.spec import Mission, Task


@pytest.fixture
def run(field_mission: Mission, field_map: VoxelMap, field_planner: Planner) -> MissionRun:
    return dry_run(field_mission, voxel_map=field_map, planner=field_planner)


def _until(run: MissionRun, t_s: float) -> None:
    while run.now_s() < t_s - 1e-9 and not run.done:
        run.step()
        run.advance()
    run.step()


def test_a_task_added_mid_mission_is_announced_at_once_and_finished(run: MissionRun) -> None:
    seen: list[Event] = []
    run.log.subscribe(seen.append)
    _until(run, 30.0)
    run.add_task(Task(id="OP1", location_m=(30.0, 30.0, 2.0), dwell_s=5.0))
    run.step()  # the same instant: the round the add asked for
    rounds = [e for e in run.log.since(0) if e.type == "announced" and "OP1" in e.data["tasks"]]
    assert rounds and rounds[0].t_s == pytest.approx(30.0)
    report = run.run()
    op1 = next(t for t in report.tasks if t.id == "OP1")
    assert op1.status == "finished"
    seqs = [e.seq for e in seen]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert run.log.since(seqs[-1] - 1) == [seen[-1]]


def test_adds_at_every_step_get_one_round_a_second_each_add_in_the_next(run: MissionRun) -> None:
    # An operator adding a task every step (5 a second): rounds an event asks for come at most
    # one a second, each with every task added since, so each is announced within a second.
    _until(run, 31.0)
    added: dict[str, float] = {}
    while run.now_s() < 34.0 - 1e-9:
        tid = f"OP{len(added)}"
        added[tid] = run.now_s()
        run.add_task(Task(id=tid, location_m=(30.0, 30.0, 2.0), dwell_s=1.0))
        run.step()
        run.advance()
    run.step()
    rounds = [e for e in run.log.since(0) if e.type == "announced" and e.t_s >= 31.0 - 1e-9]
    times = [e.t_s for e in rounds if e.t_s <= 34.0 + 1e-9]
    assert times == pytest.approx([31.0, 32.0, 33.0, 34.0])
    for tid, at_s in added.items():
        first = next(e.t_s for e in rounds if tid in e.data["tasks"])
        assert at_s - 1e-9 <= first <= at_s + 1.0 + 1e-9


def test_refused_requests_say_why(run: MissionRun) -> None:
    with pytest.raises(Conflict, match="task id 'T1' is already taken"):
        run.add_task(Task(id="T1", location_m=(30.0, 30.0, 2.0)))
    with pytest.raises(BadLocation) as info:
        run.add_task(Task(id="X", location_m=(0.0, 0.0, 2.0)))
    # The words of validate, plan and run (missionctl.maps.diagnosis).
    assert str(info.value) == (
        "task 'X': location_m: (0.00, 0.00, 2.00) is inside rock, 27.8 m from free space; "
        "nearest free point (4.00, 27.50, 2.00)"
    )
    assert info.value.nearest_free_m == (4.0, 27.5, 2.0)
    with pytest.raises(UnknownEntity, match="no task 'T99' in this mission"):
        run.cancel_task("T99")
    with pytest.raises(UnknownEntity, match="no agent 'uav9' in this mission"):
        run.command_agent("uav9", "hold")
    with pytest.raises(ValueError):
        run.command_agent("uav1", "fly")


def test_a_task_is_moved_before_it_starts_but_not_after(run: MissionRun) -> None:
    run.step()
    moved = run.edit_task("T5", location_m=(78.0, 30.0, 2.0), priority=2.0)
    assert moved.location_m == (78.0, 30.0, 2.0) and moved.priority == 2.0
    _until(run, 60.0)
    started = next(t for t in run.snapshot().tasks if t.status == "executing")
    with pytest.raises(Conflict, match=f"task '{started.id}' is executing"):
        run.edit_task(started.id, dwell_s=1.0)
    report = run.run()
    t5 = next(t for t in report.tasks if t.id == "T5")
    assert t5.status == "finished" and t5.location_m == (78.0, 30.0, 2.0)


def test_return_home_gives_the_task_to_another_agent(run: MissionRun) -> None:
    _until(run, 20.0)
    holder = next(t.agent for t in run.snapshot().tasks if t.status == "executing")
    assert holder is not None
    run.command_agent(holder, "return_home")
    _until(run, 21.0)
    held = [
        t for t in run.snapshot().tasks if t.agent == holder and t.status in ("queued", "executing")
    ]
    assert held == []
    agent = next(a for a in run.snapshot().agents if a.name == holder)
    assert agent.command is not None and agent.command.value == "return_home"
    report = run.run()
    assert all(t.status == "finished" for t in report.tasks)
    assert not any(holder == t.agent for t in report.tasks if (t.assigned_s or 0) > 21.0)


def test_a_snapshot_shows_each_agent_and_its_live_tree(run: MissionRun) -> None:
    _until(run, 10.0)
    snap = run.snapshot()
    assert snap.state is MissionState.RUNNING and snap.t_s == pytest.approx(10.0)
    agent = snap.agents[0]
    assert agent.link and not agent.lost and agent.last_heard_s == pytest.approx(10.0)
    names = [name for name, _ in agent.tree]
    assert names[:3] == ["Root", "Run task", "Has task"]
    assert {status for _, status in agent.tree} <= {"S", "F", "R", "-"}
    assert ("Follow path", "R") in agent.tree


def test_pause_holds_everyone_and_abort_brings_everyone_home(run: MissionRun) -> None:
    _until(run, 15.0)
    run.pause()
    before = {a.name: a.position_m for a in run.snapshot().agents}
    _until(run, 25.0)
    assert run.state is MissionState.PAUSED
    assert {a.name: a.position_m for a in run.snapshot().agents} == before
    assert {a.state for a in run.snapshot().agents} == {"holding"}
    run.resume()
    _until(run, 30.0)
    assert run.state is MissionState.RUNNING
    run.abort()
    report = run.run()
    assert run.state is MissionState.ABORTED
    assert any(t.status != "finished" for t in report.tasks)
    landed = {e.agent for e in report.events if e.type == "returned_home"}
    assert landed == {a.name for a in run.mission.agents}


def test_a_paused_start_waits_at_mission_time_zero(run: MissionRun, field_mission: Mission) -> None:
    paused = dry_run(field_mission, voxel_map=run.grid, planner=run.planner, paused=True)
    paused.step()
    paused.advance()
    paused.step()
    assert paused.now_s() == 0.0 and len(paused.log) == len(run.log)
    paused.resume()
    paused.step()
    assert any(e.type == "announced" for e in paused.log)
