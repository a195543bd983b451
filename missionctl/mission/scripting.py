"""Faults and operator events written on the command line: ``AGENT@T``, ``ID:x,y,z@T``, ...

Each parser checks the syntax and the names against the mission, and raises
:class:`~missionctl.errors.MissionError` naming the flag and the offending value.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

from missionctl.errors import MissionError
from missionctl.mission.events import AddTask, CancelTask
from missionctl.spec.model import Fault, Mission, Task
from missionctl.spec.numbers import number_problem

__all__ = ["parse_add_task", "parse_cancel_task", "parse_comm_loss", "parse_fail", "parse_script"]

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)"
#: Mission times are never negative (an unsigned number also keeps ``T0-T1`` unambiguous).
_TIME = r"(?:\d+\.?\d*|\.\d+)"


def _number(flag: str, field: str, text: str, whole: str) -> float:
    """A number of a flag, under the same rule as the document field it stands for."""
    value = float(text)
    problem = number_problem(field, value)
    if problem is not None:
        raise MissionError(f"{flag}: {field} {problem} in '{whole}'")
    return value


def _agent(mission: Mission, flag: str, name: str) -> str:
    names = [a.name for a in mission.agents]
    if name not in names:
        raise MissionError(f"{flag}: unknown agent '{name}' (agents: {', '.join(names)})")
    return name


def parse_fail(text: str, mission: Mission) -> Fault:
    """``--fail AGENT@T``: the agent stops dead at mission time T [s]."""
    m = re.fullmatch(rf"([^@\s]+)@({_TIME})", text.strip())
    if not m:
        raise MissionError(f"--fail: expected AGENT@T (for example uav2@120), got '{text}'")
    at_s = _number("--fail", "fail_at_s", m.group(2), text)
    return Fault(agent=_agent(mission, "--fail", m.group(1)), fail_at_s=at_s)


def parse_comm_loss(text: str, mission: Mission) -> Fault:
    """``--comm-loss AGENT@T0-T1``: the agent's radio is down from T0 to T1 [s]."""
    m = re.fullmatch(rf"([^@\s]+)@({_TIME})-({_TIME})", text.strip())
    if not m:
        raise MissionError(
            f"--comm-loss: expected AGENT@T0-T1 (for example uav1@60-90), got '{text}'"
        )
    t0 = _number("--comm-loss", "comm_loss_s", m.group(2), text)
    t1 = _number("--comm-loss", "comm_loss_s", m.group(3), text)
    if t1 <= t0:
        raise MissionError(f"--comm-loss: end {t1:g} must be after start {t0:g} in '{text}'")
    return Fault(agent=_agent(mission, "--comm-loss", m.group(1)), comm_loss_s=(t0, t1))


def parse_add_task(
    text: str, mission: Mission, added: tuple[AddTask, ...] = (), *, dwell_s: float = 5.0
) -> AddTask:
    """``--add-task ID:x,y,z@T``: the operator adds an inspection task at mission time T [s].

    ``added`` are the tasks of earlier ``--add-task`` flags, whose ids are taken too.
    """
    m = re.fullmatch(rf"([^:@\s]+):({_NUM}),({_NUM}),({_NUM})@({_TIME})", text.strip())
    if not m:
        raise MissionError(
            f"--add-task: expected ID:x,y,z@T (for example T8:30,12,2@150), got '{text}'"
        )
    tid = m.group(1)
    if any(t.id == tid for t in mission.tasks):
        raise MissionError(f"--add-task: task id '{tid}' already exists in the mission")
    if any(a.task.id == tid for a in added):
        raise MissionError(f"--add-task: task id '{tid}' is added twice")
    at_s = _number("--add-task", "added_at_s", m.group(5), text)
    x, y, z = (_number("--add-task", "location_m", m.group(i), text) for i in (2, 3, 4))
    location = (x, y, z)
    return AddTask(at_s, Task(id=tid, location_m=location, dwell_s=dwell_s, added_at_s=at_s))


def parse_cancel_task(text: str, mission: Mission, added: tuple[AddTask, ...] = ()) -> CancelTask:
    """``--cancel-task ID@T``: the operator cancels task ID at mission time T [s]."""
    m = re.fullmatch(rf"([^@\s]+)@({_TIME})", text.strip())
    if not m:
        raise MissionError(f"--cancel-task: expected ID@T (for example T3@60), got '{text}'")
    ids = [t.id for t in mission.tasks] + [a.task.id for a in added]
    if m.group(1) not in ids:
        raise MissionError(f"--cancel-task: unknown task '{m.group(1)}' (tasks: {', '.join(ids)})")
    return CancelTask(_number("--cancel-task", "cancel_at_s", m.group(2), text), m.group(1))


def parse_script(
    mission: Mission,
    *,
    fail: Sequence[str] = (),
    comm_loss: Sequence[str] = (),
    add_task: Sequence[str] = (),
    cancel_task: Sequence[str] = (),
) -> tuple[list[Fault], list[AddTask | CancelTask]]:
    """Every ``--fail``, ``--comm-loss``, ``--add-task`` and ``--cancel-task`` of one run.

    Returns the faults and the operator events; a cancel may name a task added by a flag.
    """
    faults = [parse_fail(f, mission) for f in fail]
    faults += [parse_comm_loss(c, mission) for c in comm_loss]
    adds: tuple[AddTask, ...] = ()
    for a in add_task:
        adds += (parse_add_task(a, mission, adds),)
    cancels = [parse_cancel_task(c, mission, adds) for c in cancel_task]
    return faults, [*adds, *cancels]
