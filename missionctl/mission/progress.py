"""What live progress shows of a mission, and why a mission that cannot end did not."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from missionctl.mission.coordinator import Coordinator
from missionctl.mission.member import FleetMember
from missionctl.mission.reporting import Tracker

__all__ = ["AgentProgress", "MissionProgress", "progress_of", "timeout_message"]


@dataclass(frozen=True)
class AgentProgress:
    """One agent in a progress snapshot."""

    name: str
    state: str
    task: str | None
    distance_m: float


@dataclass(frozen=True)
class MissionProgress:
    """What live progress shows: mission clock, tasks done out of the total, every agent."""

    t_s: float
    tasks_done: int
    tasks_total: int
    agents: tuple[AgentProgress, ...]


def progress_of(
    now_s: float, coordinator: Coordinator, agents: Mapping[str, FleetMember], tracker: Tracker
) -> MissionProgress:
    """The live-progress view of the mission at ``now_s``."""
    recs = coordinator.tasks.values()
    return MissionProgress(
        t_s=now_s,
        tasks_done=sum(1 for r in recs if r.closed),
        tasks_total=len(coordinator.tasks),
        agents=tuple(
            AgentProgress(
                name=n,
                state=a.state() if a.in_contact or a.failed else a.state() + " (no link)",
                task=None if a.task is None else a.task.id,
                distance_m=tracker.distance_m(n),
            )
            for n, a in agents.items()
        ),
    )


def timeout_message(
    now_s: float, coordinator: Coordinator, agents: Mapping[str, FleetMember]
) -> str:
    """Why a mission did not end by the duration guard: what is open, unreachable, away."""
    open_tasks = [f"{r.task.id} ({r.status})" for r in coordinator.tasks.values() if not r.closed]
    away = [n for n, a in agents.items() if not a.failed and not a.at_rest_home()]
    parts = [f"mission did not end within {now_s:.0f} s of mission time"]
    if open_tasks:
        parts.append("tasks not done: " + ", ".join(open_tasks))
        unreachable = [
            r.task.id
            for r in coordinator.tasks.values()
            if not r.closed
            and not any(
                math.isfinite(a.bid_lengths_m([r.task.location_m])[0])
                for a in agents.values()
                if not a.failed
            )
        ]
        if unreachable:
            parts.append("no agent can reach: " + ", ".join(unreachable))
        alive = [a for a in agents.values() if not a.failed]
        incapable = [
            f"{r.task.id} needs '{r.task.requires}'"
            for r in coordinator.tasks.values()
            if not r.closed
            and r.task.requires is not None
            and not any(r.task.requires in a.spec.capabilities for a in alive)
        ]
        if incapable:
            parts.append("no agent left that can do: " + ", ".join(incapable))
    if away:
        parts.append("agents not landed at home: " + ", ".join(away))
    return "; ".join(parts)
