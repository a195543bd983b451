"""From the state at the end of a mission to the :class:`~missionctl.report.MissionReport`."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from missionctl.mission.coordinator import Coordinator
from missionctl.mission.events import Event, EventLog
from missionctl.mission.member import FleetMember
from missionctl.mission.result import AgentReport, MissionReport, TaskReport
from missionctl.spec.model import Mission, Vec3

__all__ = ["Tracker", "build_report"]


class Tracker:
    """Paths flown and the distance at each agent's last finished task (distance to tasks)."""

    def __init__(self, agents: Mapping[str, FleetMember]) -> None:
        self.agents = agents
        self.paths: dict[str, list[Vec3]] = {n: [a.position_m()] for n, a in agents.items()}
        self.track_m: dict[str, float] = dict.fromkeys(agents, 0.0)
        self.to_tasks_m: dict[str, float] = dict.fromkeys(agents, 0.0)
        self._finished: dict[str, int] = dict.fromkeys(agents, 0)
        self._before_m: dict[str, float] = dict.fromkeys(agents, 0.0)

    def distance_m(self, name: str) -> float:
        value = self.agents[name].vehicle.odometer_m()
        flown = float(value) if value is not None else self.track_m[name]
        return self._before_m[name] + flown

    def resume(self, name: str, *, distance_m: float, to_tasks_m: float) -> None:
        """A resumed mission: the agent flew ``distance_m`` before (its vehicle's odometer, like
        the process, starts again), and its finished list is already counted."""
        self._before_m[name] = distance_m
        self.to_tasks_m[name] = to_tasks_m
        self.paths[name] = [self.agents[name].position_m()]
        self._finished[name] = len(self.agents[name].finished)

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


def credited_tasks(
    name: str,
    finished: Sequence[tuple[str, float]],
    holders: Mapping[str, tuple[str | None, str]],
) -> tuple[str, ...]:
    """The tasks an agent's report line lists: those it finished that the coordinator credits
    to it (``holders``: task id -> (agent, status)), in the order it finished them."""
    return tuple(tid for tid, _ in finished if holders.get(tid) == (name, "finished"))


def interruption(
    events: Sequence[Event], *, action: str | None, reason: str | None, settled: bool
) -> dict[str, object] | None:
    """The report's ``interrupted`` marker of a stopped mission (None if it was not stopped):
    why, how the agents came down, when the stop began and whether they all were down."""
    if action is None:
        return None
    # The first stop since the last resume (an escalation, a second signal, comes later).
    last_resume = max((i for i, e in enumerate(events) if e.type == "resumed"), default=-1)
    began = next(e.t_s for e in events[last_resume + 1 :] if e.type == "mission_aborted")
    return {"reason": reason, "action": action, "at_s": round(began, 3), "settled": settled}


def build_report(
    *,
    duration_s: float,
    mission: Mission,
    coordinator: Coordinator,
    agents: Mapping[str, FleetMember],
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
            tasks=credited_tasks(
                a.name,
                agents[a.name].finished,
                {tid: (r.agent, r.status) for tid, r in coordinator.tasks.items()},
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
        homes_m={n: a.home_m() for n, a in agents.items()},
    )
