"""The operator's requests on a running mission: checked, then applied to the coordinator.

Each function refuses a bad request with an :class:`~missionctl.errors.OperatorError` that names
the task or agent and says why (:class:`UnknownEntity`, :class:`Conflict`, :class:`BadLocation`),
and otherwise changes the task pool or commands an agent, logging what it did. They run on the
coordinator's side only: agents hear of them through messages.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

from missionctl.errors import BadLocation, Conflict, UnknownEntity
from missionctl.mission.coordinator import Coordinator
from missionctl.mission.views import TaskRecord
from missionctl.protocol import AgentCommand
from missionctl.spec.model import Task, Vec3

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = [
    "add_task",
    "cancel_task",
    "check_location",
    "check_task",
    "command_agent",
    "edit_task",
]


def check_location(
    grid: VoxelMap, point_m: Vec3, what: str, *, ceiling_m: float | None = None
) -> None:
    """Refuse a point that cannot be a task, in the words every command uses
    (:mod:`missionctl.maps.diagnosis`), naming the nearest free point under ``ceiling_m``."""
    from missionctl.maps.diagnosis import diagnose

    problem = diagnose(grid, point_m, ceiling_m=ceiling_m)
    if problem is not None:
        raise BadLocation(f"{what}: {problem}", nearest_free_m=problem.nearest_free_m)


def _record(coordinator: Coordinator, task_id: str) -> TaskRecord:
    rec = coordinator.tasks.get(task_id)
    if rec is None:
        raise UnknownEntity(f"no task '{task_id}' in this mission")
    return rec


def add_task(
    coordinator: Coordinator,
    grid: VoxelMap,
    task: Task,
    now_s: float,
    *,
    ceiling_m: float | None = None,
) -> None:
    """Add a task now; refused if its id is taken or its location is not free (under the
    flight ceiling ``ceiling_m`` of the agents that can do it)."""
    if task.id in coordinator.tasks:
        raise Conflict(f"task id '{task.id}' is already taken")
    check_task(coordinator, grid, task, ceiling_m=ceiling_m)
    coordinator.add_task(task, now_s)


def check_task(
    coordinator: Coordinator, grid: VoxelMap, task: Task, *, ceiling_m: float | None = None
) -> None:
    """What :func:`add_task` checks of a task apart from its id: a capability some agent has and
    a free location. It reads only what a mission never changes (the fleet, the map), so it may
    run without the mission's lock."""
    if task.requires is not None and not any(
        task.requires in a.capabilities for a in coordinator.specs.values()
    ):
        raise Conflict(f"task '{task.id}' requires '{task.requires}', which no agent carries")
    check_location(grid, task.location_m, f"task '{task.id}': location_m", ceiling_m=ceiling_m)


def edit_task(
    coordinator: Coordinator,
    grid: VoxelMap,
    task_id: str,
    now_s: float,
    *,
    location_m: Vec3 | None = None,
    priority: float | None = None,
    dwell_s: float | None = None,
    ceiling_m: float | None = None,
) -> Task:
    """Move a task or change its priority or dwell, before it starts; it is auctioned again.

    A new location is checked as :func:`add_task` checks it, under ``ceiling_m``."""
    rec = _record(coordinator, task_id)
    if rec.closed or rec.status == "executing":
        raise Conflict(f"task '{task_id}' is {rec.status}: only a task not yet started can change")
    changes: dict[str, object] = {}
    if location_m is not None:
        check_location(grid, location_m, f"task '{task_id}': location_m", ceiling_m=ceiling_m)
        changes["location_m"] = tuple(float(c) for c in location_m)
    if priority is not None:
        if priority < 0:
            raise Conflict(f"task '{task_id}': priority must be >= 0, not {priority:g}")
        changes["priority"] = float(priority)
    if dwell_s is not None:
        if dwell_s < 0:
            raise Conflict(f"task '{task_id}': dwell_s must be >= 0, not {dwell_s:g}")
        changes["dwell_s"] = float(dwell_s)
    rec.task = dataclasses.replace(rec.task, **changes)  # type: ignore[arg-type]
    holder = rec.agent if rec.status == "queued" else None
    if holder is not None:
        coordinator.send_cancel(holder, task_id, "edited")
    rec.agent = None
    coordinator.log.append(
        now_s,
        "task_edited",
        task=task_id,
        agent=holder,
        **{k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()},
    )
    coordinator.reopen(rec)
    return rec.task


def cancel_task(coordinator: Coordinator, task_id: str, now_s: float) -> None:
    """Cancel a task: it is never awarded again, and its holder drops it."""
    rec = _record(coordinator, task_id)
    if rec.closed:
        raise Conflict(f"task '{task_id}' is already {rec.status}")
    coordinator.cancel_task(task_id, now_s)


def command_agent(coordinator: Coordinator, name: str, command: AgentCommand, now_s: float) -> None:
    """Send ``command`` to the agent and take it out of (or back into) the auction."""
    view = coordinator.views.get(name)
    if view is None:
        known = ", ".join(coordinator.views)
        raise UnknownEntity(f"no agent '{name}' in this mission (agents: {known})")
    view.command = None if command is AgentCommand.RESUME else command
    coordinator.log.append(now_s, "agent_command", agent=name, command=command.value)
    coordinator.send_command(name, command)
    if command is AgentCommand.EXCLUDE:
        # Its queue goes back to the pool now; the task in execution it finishes.
        for rec in coordinator.tasks.values():
            if rec.agent == name and rec.status == "queued":
                coordinator.log.append(
                    now_s, "unassigned", task=rec.task.id, agent=name, reason="excluded"
                )
                rec.agent = None
                coordinator.reopen(rec)
    coordinator.request_round()
