"""The agents' own bids, seen by the allocation layer as a cost oracle.

The auctioneer never plans for an agent: :class:`BidOracle` answers each agent-to-task question
with the length the agent itself bid in this round (its planner, its cached cost-to-go fields),
``inf`` where it made no bid. Task-to-task lengths, which queue policies need to chain tasks,
come from the coordinator's own oracle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import numpy.typing as npt

from missionctl.allocation.oracle import CostOracle
from missionctl.allocation.state import AgentState, TaskState

__all__ = ["BidOracle"]


class BidOracle(CostOracle):
    """A cost oracle whose agent-to-task lengths [m] are the bids of one round."""

    def __init__(self, bids: Mapping[str, Mapping[str, float]], tasks: CostOracle) -> None:
        self._bids = bids
        self._tasks = tasks

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        return self._bids.get(agent.name, {}).get(task.id, math.inf)

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: npt.NDArray[np.bool_] | None = None,
    ) -> npt.NDArray[np.float64]:
        return np.array(
            [[self._bids.get(a.name, {}).get(t.id, math.inf) for t in tasks] for a in agents],
            dtype=float,
        ).reshape(len(agents), len(tasks))

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        if a.id == b.id:
            return 0.0
        value = self._tasks.task_to_task(a, b)
        return value if math.isfinite(value) else math.inf

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> npt.NDArray[np.float64]:
        return self._tasks.tasks_to_task(tasks, b)

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> npt.NDArray[np.float64]:
        return self._tasks.task_task_lengths(tasks)
