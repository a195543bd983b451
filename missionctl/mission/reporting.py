"""From the state at the end of a mission to the :class:`~missionctl.report.MissionReport`."""

from __future__ import annotations

import math
from collections.abc import Mapping

from missionctl.mission.agent import MissionAgent
from missionctl.mission.coordinator import Coordinator
from missionctl.mission.events import EventLog
from missionctl.mission.result import AgentReport, MissionReport, TaskReport
from missionctl.spec.model import Mission, Vec3

__all__ = ["Tracker", "build_report"]


class Tracker:
    """Paths flown and the distance at each agent's last finished task (distance to tasks)."""

    def __init__(self, agents: Mapping[str, MissionAgent]) -> None:
        self.agents = agents
        self.paths: dict[str, list[Vec3]] = {n: [a.position_m()] for n, a in agents.items()}
        self.track_m: dict[str, float] = dict.fromkeys(agents, 0.0)
        self.to_tasks_m: dict[str, float] = dict.fromkeys(agents, 0.0)
        self._finished: dict[str, int] = dict.fromkeys(agents, 0)

    def distance_m(self, name: str) -> float:
        value = self.agents[name].vehicle.odometer_m()
        return float(value) if value is not None else self.track_m[name]

    def record(self, now_s: float) -> None:
        for name, agent in self.agents.items():
            p = agent.position_m()
            last = self.paths[name][-1]
            step = math.dist(p, last)
            if step > 1e-9:
                self.track_m[name] += step
                self.paths[name].append(p)
            if len(agent.finished) != self._finished[name]:
                self._finished[name] = len(agent.finished)
                self.to_tasks_m[name] = self.distance_m(name)


def build_report(
    *,
    duration_s: float,
    mission: Mission,
    coordinator: Coordinator,
    agents: Mapping[str, MissionAgent],
    tracker: Tracker,
    log: EventLog,
    bytes_exchanged: int,
) -> MissionReport:
    """The report: per-agent distance and finished tasks, per-task timeline, the event log.

    ``distance_to_tasks_m`` sums, per agent, the distance flown until it finished its last task
    (so it leaves out the flight home); ``total_distance_m`` includes the return home.
    """
    agent_reports = tuple(
        AgentReport(
            name=a.name,
            distance_m=tracker.distance_m(a.name),
            tasks=tuple(
                tid
                for tid, _ in agents[a.name].finished
                if coordinator.tasks[tid].agent == a.name
                and coordinator.tasks[tid].status == "finished"
            ),
            failed=agents[a.name].failed,
        )
        for a in mission.agents
    )
    task_reports = tuple(
        TaskReport(
            id=r.task.id,
            added_s=r.added_s,
            assigned_s=r.assigned_s,
            finished_s=r.finished_s,
            agent=r.agent,
            location_m=r.task.location_m,
            status=r.status,
        )
        for r in coordinator.tasks.values()
    )
    return MissionReport(
        duration_s=duration_s,
        total_distance_m=sum(a.distance_m for a in agent_reports),
        distance_to_tasks_m=sum(tracker.to_tasks_m.values()),
        rounds=coordinator.rounds,
        bytes_exchanged=bytes_exchanged,
        agents=agent_reports,
        tasks=task_reports,
        events=tuple(log),
        paths_m={n: tuple(p) for n, p in tracker.paths.items()},
        homes_m={n: a.primitives.home_m() for n, a in agents.items()},
    )
