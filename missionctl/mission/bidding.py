"""The agents' own bids, seen by the allocation layer as a cost oracle.

The auctioneer never plans for an agent: :class:`BidOracle` answers each agent-to-task question
with the length the agent itself bid in this round (its planner, its cached cost-to-go fields),
``inf`` where it made no bid. Task-to-task lengths, which queue policies need to chain tasks,
come from the coordinator's own oracle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from missionctl.allocation.oracle import CostOracle, PlannerCostOracle
from missionctl.allocation.state import AgentState, TaskState
from missionctl.protocol import Announce, TaskInfo

if TYPE_CHECKING:
    from missionctl.planning import Planner

__all__ = ["AgentPool", "BidOracle"]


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


class AgentPool:
    """The task pool as one agent was announced it, and the agent's bids on it.

    It applies each :class:`~missionctl.protocol.Announce` (the whole pool, or the change since
    the last one it applied) and keeps only the tasks the agent may do (its capabilities), with
    their graph nodes, so that a bid on the cheapest few (``Announce.best``) is one bounded
    search over a mask of task nodes, not a pass over the pool.
    """

    def __init__(self, planner: Planner, capabilities: frozenset[str]) -> None:
        self.planner = planner
        self.capabilities = capabilities
        self.tasks: dict[str, TaskInfo] = {}
        #: The last announce applied (-1: none yet).
        self.round = -1
        self._oracle = PlannerCostOracle(planner)
        self._node: dict[str, int] = {}
        self._at: dict[int, list[str]] = {}
        self._mask: npt.NDArray[np.bool_] | None = None

    def apply(self, announce: Announce) -> bool:
        """Apply an announce; False if it changes a pool this agent does not have."""
        if announce.since == 0:
            self.tasks.clear()
            self._node.clear()
            self._at.clear()
            self._mask = None
        elif announce.since != self.round:
            return False
        for tid in announce.withdrawn:
            self._drop(tid)
        can = self.capabilities
        mine = [t for t in announce.tasks if t.requires is None or t.requires in can]
        for t in announce.tasks:
            self._drop(t.id)
        if mine:
            nodes = self.planner.nodes_at([t.location_m for t in mine])
            for t, node in zip(mine, nodes.tolist(), strict=True):
                self.tasks[t.id] = t
                self._node[t.id] = node
                if node >= 0:
                    self._at.setdefault(node, []).append(t.id)
                    if self._mask is not None:
                        self._mask[node] = True
        self.round = announce.round
        return True

    def _drop(self, tid: str) -> None:
        if self.tasks.pop(tid, None) is None:
            return
        node = self._node.pop(tid)
        if node < 0:
            return
        here = self._at[node]
        here.remove(tid)
        if not here:
            del self._at[node]
            if self._mask is not None:
                self._mask[node] = False

    def lengths_m(
        self, position_m: Sequence[float], best: int, own: TaskInfo | None
    ) -> dict[str, float]:
        """Path lengths [m] to the tasks bid on: every task of the pool (``best`` 0) and
        ``own``, the task in execution; or those at the ``best`` cheapest task voxels."""
        if best > 0 and len(self.tasks) > best:
            if self._mask is None:
                self._mask = np.zeros(self.planner.graph.n_nodes, dtype=bool)
                self._mask[list(self._at)] = True
            nodes, lengths = self.planner.nearest(position_m, self._mask, best)
            return {
                tid: float(v)
                for node, v in zip(nodes.tolist(), lengths.tolist(), strict=True)
                for tid in self._at[node]
            }
        goals = list(self.tasks.values())
        if own is not None and own.id not in self.tasks:
            goals.append(own)  # a queue policy weighs the way to the task it keeps
        if not goals:
            return {}
        values = self._oracle.point_lengths([position_m], [t.location_m for t in goals])[0]
        return {t.id: float(v) for t, v in zip(goals, values, strict=True) if math.isfinite(v)}
