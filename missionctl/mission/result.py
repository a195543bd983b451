"""The mission report: what ``missionctl run --report`` writes, a contract other tools read.

The JSON has exactly these top-level keys: ``duration_s``, ``total_distance_m``,
``distance_to_tasks_m``, ``rounds``, ``bytes_exchanged``, ``agents`` (``name``, ``distance_m``,
``tasks``, ``failed``), ``tasks`` (``id``, ``added_s``, ``assigned_s``, ``finished_s``,
``execution_s``, ``agent``, ``status``) and ``events``. Floats are rounded to millimetres and
milliseconds and keys are sorted, so the same mission gives the same bytes.

A mission that was stopped before its end (an operator's abort, SIGINT or SIGTERM, a fatal
error) has one more key, ``interrupted``: ``reason``, ``action`` (how the agents came down),
``at_s`` (when the stop began) and ``settled`` (whether every agent was down and disarmed when
the report was written).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from missionctl.spec.model import Vec3

if TYPE_CHECKING:
    from missionctl.mission.events import Event

__all__ = ["AgentReport", "MissionReport", "TaskReport", "report_json"]

#: Decimal places of every float in the JSON (1 mm, 1 ms).
_DIGITS = 3


def _r(value: float | None) -> float | None:
    return None if value is None else round(float(value), _DIGITS)


@dataclass(frozen=True)
class AgentReport:
    """One agent: distance flown [m], the tasks it finished in order, and whether it failed."""

    name: str
    distance_m: float
    tasks: tuple[str, ...]
    failed: bool


@dataclass(frozen=True)
class TaskReport:
    """One task's timeline [s of mission time]; ``execution_s`` = finished − first assigned.

    ``finished_s`` is None for a task that was cancelled, or closed under ``assume_done`` and
    never reported finished. ``agent`` is the agent that finished it (or last held it).
    """

    id: str
    added_s: float
    assigned_s: float | None
    finished_s: float | None
    agent: str | None
    location_m: Vec3 = (0.0, 0.0, 0.0)
    status: str = "finished"

    @property
    def execution_s(self) -> float | None:
        """``finished_s - assigned_s`` as the report writes them (each rounded to 1 ms first), so
        that the three figures a reader sees always add up."""
        finished, assigned = _r(self.finished_s), _r(self.assigned_s)
        if finished is None or assigned is None:
            return None
        return finished - assigned


@dataclass(frozen=True)
class MissionReport:
    """The outcome of one mission run.

    ``paths_m`` (each agent's flown polyline) and ``homes_m`` feed the plot; they are not part of
    the JSON contract.
    """

    duration_s: float
    total_distance_m: float
    distance_to_tasks_m: float
    rounds: int
    bytes_exchanged: int
    agents: tuple[AgentReport, ...]
    tasks: tuple[TaskReport, ...]
    events: tuple[Event, ...]
    paths_m: dict[str, tuple[Vec3, ...]] = field(default_factory=dict, hash=False)
    homes_m: dict[str, Vec3] = field(default_factory=dict, hash=False)
    interrupted: dict[str, Any] | None = field(default=None, hash=False)

    def to_json(self) -> dict[str, Any]:
        """The report as JSON-ready data (the documented contract)."""
        return {
            "duration_s": _r(self.duration_s),
            "total_distance_m": _r(self.total_distance_m),
            "distance_to_tasks_m": _r(self.distance_to_tasks_m),
            "rounds": self.rounds,
            "bytes_exchanged": self.bytes_exchanged,
            "agents": [
                {
                    "name": a.name,
                    "distance_m": _r(a.distance_m),
                    "tasks": list(a.tasks),
                    "failed": a.failed,
                }
                for a in self.agents
            ],
            "tasks": [
                {
                    "id": t.id,
                    "added_s": _r(t.added_s),
                    "assigned_s": _r(t.assigned_s),
                    "finished_s": _r(t.finished_s),
                    "execution_s": _r(t.execution_s),
                    "agent": t.agent,
                    "status": t.status,
                }
                for t in self.tasks
            ],
            "events": [e.to_json() for e in self.events],
            **({} if self.interrupted is None else {"interrupted": self.interrupted}),
        }


def _round_floats(value: Any) -> Any:
    if isinstance(value, float):
        return round(value, _DIGITS)
    if isinstance(value, dict):
        return {k: _round_floats(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_round_floats(v) for v in value]
    return value


def report_json(report: MissionReport) -> str:
    """The report as deterministic JSON text: rounded floats, sorted keys, a final newline."""
    return json.dumps(_round_floats(report.to_json()), indent=2, sort_keys=True) + "\n"
