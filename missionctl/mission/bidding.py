"""Bids made by the agents themselves, seen by the allocation layer as a cost oracle.

The auctioneer never plans for an agent: :class:`FleetOracle` forwards each agent-to-task question
to that agent's own :meth:`~missionctl.mission.agent.MissionAgent.bid_lengths_m` (its planner, its
cached cost-to-go fields). Task-to-task lengths, which queue policies need to chain tasks, come
from the coordinator's planner.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from missionctl.allocation.oracle import PlannerCostOracle
from missionctl.allocation.state import AgentState, TaskState
from missionctl.mission.agent import MissionAgent

__all__ = ["FleetOracle"]


class FleetOracle:
    """A ``CostOracle`` whose agent-to-task lengths are the agents' own bids [m]."""

    def __init__(self, agents: Mapping[str, MissionAgent], planner: Any) -> None:
        self._agents = agents
        self._tasks = PlannerCostOracle(planner)

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        return float(self._agents[agent.name].bid_lengths_m([task.location_m])[0])

    def agents_to_task(self, agents: Sequence[AgentState], task: TaskState) -> np.ndarray:
        return np.array(
            [self._agents[a.name].bid_lengths_m([task.location_m])[0] for a in agents], dtype=float
        )

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        if a.id == b.id:
            return 0.0
        value = self._tasks.task_to_task(a, b)
        return value if math.isfinite(value) else math.inf

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> np.ndarray:
        return self._tasks.tasks_to_task(tasks, b)
