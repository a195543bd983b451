"""A running mission as plain rows (what a journal keeps), and a new run restored from them.

:func:`task_row`, :func:`agent_row` and :func:`progress_row` give JSON-ready dicts of the live
state; :func:`restore_run` puts them back into a freshly built
:class:`~missionctl.mission.runner.MissionRun` of the same mission, so that it goes on where the
journal ends:

- finished, cancelled and assumed-done tasks stay closed, with their times and agents;
- open and queued tasks are open again and go to the next round;
- a task that was executing stays with its agent until the agent's next heartbeat: kept if the
  agent still holds it (an agent that outlived the coordinator), given back to the pool if not
  (an agent that restarted with it), so it is neither lost nor done twice;
- the event log, rounds, bytes, distances and each agent's finished tasks carry on; simulated
  vehicles are put back where they were (a real vehicle is where it is).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

from missionctl.mission.events import AddTask, Event
from missionctl.mission.views import TaskRecord
from missionctl.spec.model import Task, Vec3

if TYPE_CHECKING:
    from missionctl.mission.member import FleetMember
    from missionctl.mission.session import MissionRun

__all__ = ["agent_row", "progress_row", "restore_run", "task_from_json", "task_json", "task_row"]


def _vec(v: Sequence[float] | None) -> Vec3 | None:
    return None if v is None else (float(v[0]), float(v[1]), float(v[2]))


def task_json(task: Task) -> dict[str, Any]:
    """A task definition as JSON (``location_m`` a list)."""
    out = dataclasses.asdict(task)
    out["location_m"] = list(task.location_m)
    return out


def task_from_json(data: Mapping[str, Any]) -> Task:
    fields = {f.name for f in dataclasses.fields(Task)}
    values = {k: v for k, v in data.items() if k in fields}
    values["location_m"] = _vec(values["location_m"])
    return Task(**values)


def task_row(rec: TaskRecord) -> dict[str, Any]:
    """One task of the pool, as :meth:`Journal.tasks` keeps it."""
    return {
        "id": rec.task.id,
        "spec": task_json(rec.task),
        "added_s": rec.added_s,
        "status": rec.status,
        "agent": rec.agent,
        "assigned_s": rec.assigned_s,
        "finished_s": rec.finished_s,
    }


def agent_row(run: MissionRun, name: str) -> dict[str, Any]:
    """What a resume needs of one agent, and the figures its report line sums."""
    agent = run.agents[name]
    v = agent.vehicle
    return {
        "position_m": list(v.position_m()),
        "home_m": None if v.home_m() is None else list(v.home_m() or ()),
        "flying": v.is_flying(),
        "armed": v.is_armed(),
        "offboard": v.in_offboard(),
        "failed": agent.failed,
        "finished": [[tid, t] for tid, t in agent.finished],
        "distance_m": run.tracker.distance_m(name),
        "to_tasks_m": run.tracker.to_tasks_m[name],
    }


def progress_row(run: MissionRun) -> dict[str, Any]:
    # The wall time too: agents on other machines fly on while a coordinator is down, and a
    # resumed one takes up their clock (``serve --resume`` of a fleet over Zenoh).
    return {
        "t_s": run.clock.now_s(),
        "unix_s": time.time(),
        "rounds": run.coordinator.rounds,
        "bytes_exchanged": run.bytes_before + run.transport.bytes_sent,
    }


def restore_run(
    run: MissionRun,
    *,
    tasks: Sequence[Mapping[str, Any]],
    agents: Mapping[str, Mapping[str, Any]],
    progress: Mapping[str, Any],
    events: Sequence[Mapping[str, Any]],
) -> None:
    """Put the journaled state into ``run``, built from the same mission and not stepped yet;
    its clock starts at ``progress["t_s"]`` (see the module's doc)."""
    t_s = float(progress["t_s"])
    log = run.log
    # The new run logged its own start (the mission's tasks added at 0): the journal replaces it.
    log.restore(
        [
            Event(float(e["t_s"]), e["type"], e.get("agent"), e.get("task"), e.get("data") or {})
            for e in events
        ]
    )
    coordinator = run.coordinator
    coordinator.tasks = {}
    for row in tasks:
        rec = TaskRecord(
            task=task_from_json(row["spec"]),
            added_s=float(row["added_s"]),
            status=row["status"],
            agent=row["agent"],
            assigned_s=row["assigned_s"],
            finished_s=row["finished_s"],
        )
        if rec.status == "queued":
            rec.status, rec.agent = "open", None
        coordinator.tasks[rec.task.id] = rec
    coordinator.rounds = int(progress["rounds"])
    coordinator.restore_views(t_s, lost=_lost_agents(events))
    run.bytes_before = int(progress["bytes_exchanged"])
    # Scripted events up to the journaled step already happened: their effect is in the rows.
    run.pending[:] = [
        e
        for e in run.pending
        if e.at_s > t_s + 1e-9 and not (isinstance(e, AddTask) and e.task.id in coordinator.tasks)
    ]
    run.start_at(t_s)
    for name, row in agents.items():
        if name in run.agents:
            _restore_agent(run, run.agents[name], row, t_s)
    log.append(t_s, "resumed", open=[r.task.id for r in coordinator.tasks.values() if not r.closed])


def _restore_agent(run: MissionRun, agent: FleetMember, row: Mapping[str, Any], t_s: float) -> None:
    vehicle = agent.vehicle
    position = _vec(row["position_m"])
    assert position is not None
    vehicle.restore_state(
        position_m=position,
        home_m=_vec(row["home_m"]),
        flying=bool(row["flying"]),
        armed=bool(row["armed"]),
        offboard=bool(row["offboard"]),
    )
    agent.finished = [(str(tid), float(t)) for tid, t in row["finished"]]
    agent.restore_clock(t_s, flying=vehicle.is_flying())
    run.tracker.resume(
        agent.name, distance_m=float(row["distance_m"]), to_tasks_m=float(row["to_tasks_m"])
    )
    run.coordinator.views[agent.name].position_m = position
    if row["failed"]:
        # It stays failed and silent, without a second agent_failed event.
        agent.failed = True
        run.transport.silence(agent.name)


def _lost_agents(events: Sequence[Mapping[str, Any]]) -> set[str]:
    lost: set[str] = set()
    for e in events:
        if e["type"] == "agent_lost":
            lost.add(e["agent"])
        elif e["type"] == "agent_recovered":
            lost.discard(e["agent"])
    return lost
