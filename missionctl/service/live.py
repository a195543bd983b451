"""What the operator API needs of a live mission: the interface :func:`create_app` is built on.

:class:`~missionctl.service.served.ServedMission` implements it over a
:class:`~missionctl.mission.runner.MissionRun`; the distributed coordinator of a fleet over
Zenoh can implement it too. Refusals are :class:`~missionctl.errors.OperatorError`:
:class:`~missionctl.errors.UnknownEntity` → 404, :class:`~missionctl.errors.Conflict` → 409,
:class:`~missionctl.errors.BadLocation` → 422 (with the nearest free point) and
:class:`JournalUnavailable` → 503.
"""

from __future__ import annotations

from typing import Any, Protocol

from missionctl.errors import OperatorError
from missionctl.service.hub import EventHub
from missionctl.service.models import (
    AgentView,
    CommandResult,
    EventView,
    MissionView,
    NewTask,
    TaskEdit,
    TaskView,
)

__all__ = ["JournalUnavailable", "LiveMission"]


class JournalUnavailable(OperatorError):
    """A command was applied but its journal write failed (the disk is full, ...): 503."""


class LiveMission(Protocol):
    """A running mission as the operator sees it and commands it."""

    hub: EventHub
    """Notified (from any thread) whenever :meth:`last_seq` grows."""

    def mission_view(self) -> MissionView: ...

    def agents_view(self) -> list[AgentView]: ...

    def agents_json(self) -> bytes:
        """:meth:`agents_view` as JSON (the most polled answer: it may be cached)."""
        ...

    def tasks_view(self) -> list[TaskView]: ...

    def task_view(self, task_id: str) -> TaskView: ...

    def tasks_since(self, rev: int) -> tuple[int, list[TaskView]]:
        """The latest task revision (a number that grows with every change of any task), and
        the tasks changed after revision ``rev`` (every task for 0)."""
        ...

    def trails(self, step_m: float) -> dict[str, list[list[float]]]:
        """Each agent's path flown so far [m], thinned to about one point per ``step_m``."""
        ...

    def events_since(self, seq: int, limit: int) -> list[EventView]:
        """Events with sequence numbers after ``seq`` (at most ``limit``), oldest first."""
        ...

    def last_seq(self) -> int: ...

    def report(self) -> dict[str, Any]:
        """The report so far, in the contract of ``run --report``."""
        ...

    def add_task(self, body: NewTask) -> TaskView: ...

    def edit_task(self, task_id: str, body: TaskEdit) -> TaskView: ...

    def cancel_task(self, task_id: str) -> TaskView: ...

    def command_agent(self, name: str, command: str) -> CommandResult: ...

    def control(self, action: str) -> CommandResult:
        """``start``, ``pause``, ``resume`` or ``abort``."""
        ...
