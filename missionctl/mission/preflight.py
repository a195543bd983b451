"""Checks before a mission flies: every name, time, point and task it uses must make sense.

Each raises :class:`~missionctl.errors.MissionError` naming the entry of the mission file (or
the operator event) and what to fix, so a bad input never surfaces mid-mission or as the
``max_duration_s`` guard an hour of mission time later.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from missionctl.errors import MissionError
from missionctl.maps.voxelmap import format_point
from missionctl.mission.events import AddTask, CancelTask, OperatorEvent
from missionctl.spec.model import Fault, Mission, Task

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.planning import Planner

__all__ = [
    "check_behaviour",
    "check_ceilings",
    "check_faults",
    "check_points",
    "check_reachable",
    "check_trees",
    "mission_tasks",
    "scripted_events",
]


def check_faults(mission: Mission, faults: Sequence[Fault]) -> None:
    """Every fault names an agent of the mission."""
    names = {a.name for a in mission.agents}
    for f in faults:
        if f.agent not in names:
            raise MissionError(
                f"fault: unknown agent '{f.agent}' (agents: {', '.join(sorted(names))})"
            )


def scripted_events(mission: Mission, extra: Iterable[OperatorEvent]) -> list[OperatorEvent]:
    """The mission's own adds and cancels with ``extra``, checked, in the order they happen.

    An added id must be new, a cancel must name a known task and come no earlier than its add.
    """
    events: list[OperatorEvent] = []
    for t in mission.tasks:
        if t.added_at_s > 0:
            events.append(AddTask(t.added_at_s, t))
        if t.cancel_at_s is not None:
            events.append(CancelTask(t.cancel_at_s, t.id))
    added_at = {t.id: max(t.added_at_s, 0.0) for t in mission.tasks}
    for e in extra:
        if isinstance(e, AddTask):
            if e.task.id in added_at:
                raise MissionError(f"add task: task id '{e.task.id}' is already taken")
            added_at[e.task.id] = e.at_s
        events.append(e)
    for e in events:
        if not isinstance(e, CancelTask):
            continue
        if e.task_id not in added_at:
            raise MissionError(
                f"cancel: unknown task '{e.task_id}' (tasks: {', '.join(sorted(added_at))})"
            )
        if e.at_s < added_at[e.task_id]:
            raise MissionError(
                f"cancel: task '{e.task_id}' is cancelled at {e.at_s:g} s, before it is added "
                f"at {added_at[e.task_id]:g} s"
            )
    # Adds before cancels at the same instant, otherwise in time order; stable for equal keys.
    return sorted(events, key=lambda e: (e.at_s, isinstance(e, CancelTask)))


def _source(mission: Mission) -> str:
    return f" of {mission.source.name}" if mission.source is not None else ""


def mission_tasks(mission: Mission, pending: Sequence[OperatorEvent]) -> list[tuple[Task, str]]:
    """Every task of the run with where it comes from (``tasks[3] of mission.yaml``)."""
    source = _source(mission)
    tasks = [(t, f"tasks[{i}]{source}") for i, t in enumerate(mission.tasks)]
    added = {t.id for t in mission.tasks}
    tasks += [
        (e.task, "added task") for e in pending if isinstance(e, AddTask) and e.task.id not in added
    ]
    return tasks


def check_points(mission: Mission, pending: Sequence[OperatorEvent], grid: VoxelMap) -> None:
    """Every start and task point (the mission's and those ``pending`` adds bring) must lie in
    free space. All the bad ones are refused now, each on its own line, in the words and at the
    ``FILE:LINE:COLUMN`` that ``validate`` uses (:mod:`missionctl.maps.pointcheck`)."""
    from missionctl.maps.pointcheck import mission_points, point_lines

    known = {t.id for t in mission.tasks}
    added = [e.task for e in pending if isinstance(e, AddTask) and e.task.id not in known]
    lines = point_lines(grid, mission_points(mission, grid, added), mission.source)
    if lines:
        raise MissionError("\n".join(lines))


def check_ceilings(mission: Mission, grid: VoxelMap, planners: Mapping[str, Planner]) -> None:
    """An agent whose take-off would climb above its flight ceiling cannot fly: say so now."""
    from missionctl.maps.ceiling import above_ceiling, ceiling_words

    source = _source(mission)
    for i, a in enumerate(mission.agents):
        ceiling = planners[a.name].ceiling_m
        top = (a.start_m[0], a.start_m[1], a.start_m[2] + a.takeoff_height_m)
        if ceiling is not None and bool(above_ceiling(grid, [top], ceiling)[0]):
            raise MissionError(
                f"agent '{a.name}' (agents[{i}]{source}): takeoff_height_m "
                f"{a.takeoff_height_m:g} climbs to {format_point(top)}, "
                f"{ceiling_words(grid, top, ceiling)}; lower takeoff_height_m or raise ceiling_m"
            )


def check_reachable(
    mission: Mission, tasks: Sequence[tuple[Task, str]], planners: Mapping[str, Planner]
) -> None:
    """A task no capable agent can reach from its start is never reachable (the map is fixed).

    ``planners`` maps each agent to its planner (agents fly under their own ceilings). Refused
    now rather than at the ``max_duration_s`` guard, an hour of mission time later. The
    planners' connected regions answer it (:meth:`Planner.reachable`), so the check computes no
    cost-to-go field: the fields are computed when the tasks are first bid on.
    """
    for task, where in tasks:
        able = [
            a for a in mission.agents if task.requires is None or task.requires in a.capabilities
        ]
        if not able:
            continue  # the spec refuses a task whose capability no agent carries
        # The first capable agent that reaches it settles it: asking all 50 agents of a fleet
        # about each of 500 tasks was 25,000 lookups, a tenth of a mission's CPU.
        if not any(
            bool(planners[a.name].reachable(np.asarray([a.start_m], float), task.location_m)[0])
            for a in able
        ):
            point = ", ".join(f"{c:.2f}" for c in task.location_m)
            names = ", ".join(a.name for a in able)
            raise MissionError(
                f"task '{task.id}' ({where}): location_m ({point}) cannot be reached from the "
                f"start of any agent that can do it ({names})"
            )


def check_trees(mission: Mission, tasks: Sequence[tuple[Task, str]]) -> None:
    """Every tree an agent will build can be synthesized: for each library and task type whose
    goal the library produces, and the default behaviour. Raises the
    :class:`~missionctl.errors.SynthesisError` (a cycle, a tree too big or too deep) now, as
    ``validate`` reports it, rather than at an agent's first tick."""
    from missionctl.bt.mission_trees import mission_trees

    types = list(dict.fromkeys(task.type for task, _ in tasks)) or ["inspect"]
    seen: set[int] = set()
    for agent in mission.agents:
        library = agent.library
        if id(library) in seen:
            continue
        seen.add(id(library))
        for task_type in types:
            if set(library.goal_for_task_type(task_type)) <= library.produced_conditions:
                mission_trees(library, task_type)


def check_behaviour(mission: Mission, tasks: Sequence[tuple[Task, str]]) -> None:
    """What the agents will run: their trees can be synthesized (:func:`check_trees`), then every
    primitive the trees run is one the vehicles provide
    (:func:`~missionctl.mission.behaviour.check_primitives`), in ``validate``'s order: a library
    of 30 diamonds gets the one message that matters."""
    from missionctl.mission.behaviour import check_primitives

    check_trees(mission, tasks)
    check_primitives(mission)
