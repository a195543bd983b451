"""Cost oracles: path lengths between agents and tasks, the raw material of every bid.

An oracle answers in metres and returns ``math.inf`` where no path exists; it never raises for an
unreachable pair. Bids (scaled, possibly turned into time) are made from these lengths in
:mod:`missionctl.allocation.round`. Every oracle is a :class:`CostOracle`: its batched methods
default to the per-pair ones, and an oracle over a planner overrides them so that it answers one
goal with one cached cost-to-go field instead of one call per pair.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from missionctl.allocation.state import AgentState, TaskState
from missionctl.errors import AllocationError, NoPath

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from missionctl.planning import Planner
    from missionctl.planning.field import CostToGoField

__all__ = [
    "CostOracle",
    "EuclideanCostOracle",
    "MatrixCostOracle",
    "PerAgentCostOracle",
    "PlannerCostOracle",
    "length_matrix",
    "task_length_matrix",
]


class CostOracle(ABC):
    """Path lengths [m] for bids; ``math.inf`` where unreachable.

    Only the per-pair :meth:`agent_to_task` and :meth:`task_to_task` are abstract. The batched
    methods default to calling them pair by pair; an oracle that can answer a whole column or
    matrix at once (one cost-to-go field per goal) overrides them.
    """

    @abstractmethod
    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        """Length of the path from the agent's position to the task's location [m]."""

    @abstractmethod
    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        """Length of the path from task ``a``'s location to task ``b``'s [m]."""

    def agents_to_task(self, agents: Sequence[AgentState], task: TaskState) -> NDArray[np.float64]:
        """Lengths [m] from each agent to one task."""
        return _as_lengths([self.agent_to_task(a, task) for a in agents], len(agents))

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> NDArray[np.float64]:
        """Lengths [m] from each of ``tasks`` to task ``b``."""
        return _as_lengths([self.task_to_task(a, b) for a in tasks], len(tasks))

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        """Lengths [m], shape (n_agents, n_tasks); only pairs where ``mask`` is True are asked."""
        n = len(agents)
        out = np.full((n, len(tasks)), math.inf)
        for j, task in enumerate(tasks):
            rows = np.arange(n) if mask is None else np.flatnonzero(mask[:, j])
            if rows.size:
                out[rows, j] = self.agents_to_task([agents[int(i)] for i in rows], task)
        return out

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        """Lengths [m] between tasks, shape (n, n)."""
        out = np.full((len(tasks), len(tasks)), math.inf)
        for j, goal in enumerate(tasks):
            out[:, j] = self.tasks_to_task(tasks, goal)
        return out


#: A goal the oracle has not asked the planner about yet.
_UNSEEN = object()


def _as_lengths(values: Any, n: int) -> NDArray[np.float64]:
    out = np.asarray(values, dtype=float).reshape(n)
    # NaN or negative lengths would corrupt the profit; treat them as "no path".
    return np.where(np.isfinite(out) & (out >= 0), out, math.inf)


class EuclideanCostOracle(CostOracle):
    """Straight-line distances: for tests, benchmarks and open spaces without a map."""

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        return math.dist(agent.position_m, task.location_m)

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        return math.dist(a.location_m, b.location_m)

    def agents_to_task(self, agents: Sequence[AgentState], task: TaskState) -> NDArray[np.float64]:
        starts = np.array([a.position_m for a in agents], dtype=float).reshape(-1, 3)
        return np.linalg.norm(starts - np.asarray(task.location_m, dtype=float), axis=1)

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> NDArray[np.float64]:
        starts = np.array([t.location_m for t in tasks], dtype=float).reshape(-1, 3)
        return np.linalg.norm(starts - np.asarray(b.location_m, dtype=float), axis=1)

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        a = np.array([x.position_m for x in agents], dtype=float).reshape(-1, 3)
        t = np.array([x.location_m for x in tasks], dtype=float).reshape(-1, 3)
        return np.linalg.norm(a[:, None, :] - t[None, :, :], axis=2)

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        t = np.array([x.location_m for x in tasks], dtype=float).reshape(-1, 3)
        return np.linalg.norm(t[:, None, :] - t[None, :, :], axis=2)


class MatrixCostOracle(CostOracle):
    """Lengths looked up by agent name and task id in given matrices (tests and benchmarks).

    Parameters
    ----------
    agent_names, task_ids : sequence of str
        Row and column labels.
    agent_task : array (n_agents, n_tasks)
        Agent-to-task lengths [m]; ``inf`` or ``nan`` for no path.
    task_task : array (n_tasks, n_tasks), optional
        Task-to-task lengths [m]; without it, ``task_to_task`` is ``inf`` except from a task to
        itself.
    """

    def __init__(
        self,
        agent_names: Sequence[str],
        task_ids: Sequence[str],
        agent_task: NDArray[np.float64],
        task_task: NDArray[np.float64] | None = None,
    ) -> None:
        at = np.asarray(agent_task, dtype=float)
        if at.shape != (len(agent_names), len(task_ids)):
            raise AllocationError(
                f"agent_task matrix has shape {at.shape}, expected "
                f"({len(agent_names)}, {len(task_ids)}) for the given agents and tasks"
            )
        n = len(task_ids)
        tt = np.full((n, n), math.inf) if task_task is None else np.asarray(task_task, dtype=float)
        if tt.shape != (n, n):
            raise AllocationError(f"task_task matrix has shape {tt.shape}, expected ({n}, {n})")
        if task_task is None:
            np.fill_diagonal(tt, 0.0)
        self._agents = {name: i for i, name in enumerate(agent_names)}
        self._tasks = {tid: j for j, tid in enumerate(task_ids)}
        self._at = np.where(np.isfinite(at) & (at >= 0), at, math.inf)
        self._tt = np.where(np.isfinite(tt) & (tt >= 0), tt, math.inf)

    def _task(self, task: TaskState) -> int:
        try:
            return self._tasks[task.id]
        except KeyError:
            raise AllocationError(f"task {task.id!r} is not in the cost matrix") from None

    def _agent(self, agent: AgentState) -> int:
        try:
            return self._agents[agent.name]
        except KeyError:
            raise AllocationError(f"agent {agent.name!r} is not in the cost matrix") from None

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        return float(self._at[self._agent(agent), self._task(task)])

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        return float(self._tt[self._task(a), self._task(b)])

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        rows = [self._agent(a) for a in agents]
        return self._at[np.ix_(rows, [self._task(t) for t in tasks])]

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        cols = [self._task(t) for t in tasks]
        return self._tt[np.ix_(cols, cols)]


class PlannerCostOracle(CostOracle):
    """Path lengths from the planning layer's cached cost-to-go fields.

    ``planner`` is a :class:`missionctl.planning.Planner`. One field is computed per goal (by the
    planner, which caches it), so all agents' bids on one task cost one array lookup each. The
    oracle also keeps its own map from goal point to field, so that a round of many tasks does
    not pay the planner's per-call point resolution again for every task; it follows the
    planner's ``max_cached_fields`` bound.
    """

    def __init__(self, planner: Planner) -> None:
        self.planner = planner
        self._fields: OrderedDict[tuple[float, ...], CostToGoField | None] = OrderedDict()
        self._limit = planner.max_cached_fields

    def clear_cache(self) -> None:
        """Forget the goal-to-field map (call it with the planner's ``clear_cache``)."""
        self._fields.clear()

    def _field(self, goal_m: Sequence[float]) -> CostToGoField | None:
        key = self._key(goal_m)
        found = self._fields.get(key, _UNSEEN)
        if found is not _UNSEEN:
            if self._limit is not None:
                self._fields.move_to_end(key)
            return found  # type: ignore[return-value]
        try:
            field = self.planner.field(key)
        except NoPath:
            field = None  # the goal is in rock or outside the map: nobody can bid on it
        self._fields[key] = field
        if self._limit is not None:
            while len(self._fields) > max(1, self._limit):
                self._fields.popitem(last=False)
        return field

    def _prefetch(self, goals: Sequence[Any]) -> None:
        """Ask the planner for every goal not seen yet at once (it may use a process pool)."""
        new = [g for g in goals if self._key(g) not in self._fields]
        if len(new) < 2:
            return
        for goal, field in zip(new, self.planner.fields(new), strict=True):
            self._fields[self._key(goal)] = field

    @staticmethod
    def _key(goal_m: Sequence[float]) -> tuple[float, ...]:
        # A task's location is already a tuple of floats: its own key, no conversion.
        return goal_m if type(goal_m) is tuple else tuple(float(v) for v in goal_m)

    def point_lengths(
        self, starts_m: Sequence[Sequence[float]], goals_m: Sequence[Sequence[float]]
    ) -> NDArray[np.float64]:
        """Lengths [m] from each start point to each goal point, shape (N, M)."""
        starts = np.asarray(starts_m, dtype=float).reshape(-1, 3)
        return self._matrix(starts, goals_m, None)

    def _from_nodes(self, nodes: NDArray[np.int64], goal_m: Sequence[float]) -> NDArray[np.float64]:
        field = self._field(goal_m)
        if field is None:
            return np.full(len(nodes), math.inf)
        out = field.length_m[np.maximum(nodes, 0)].astype(np.float64)
        out[nodes < 0] = math.inf
        return _as_lengths(out, len(nodes))

    def _lengths(self, starts: NDArray[np.float64], goal_m: Sequence[float]) -> NDArray[np.float64]:
        return self._from_nodes(self.planner.nodes_at(starts), goal_m)

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        starts = np.asarray([agent.position_m], dtype=float)
        return float(self._lengths(starts, task.location_m)[0])

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        starts = np.asarray([a.location_m], dtype=float)
        return float(self._lengths(starts, b.location_m)[0])

    def agents_to_task(self, agents: Sequence[AgentState], task: TaskState) -> NDArray[np.float64]:
        starts = np.array([a.position_m for a in agents], dtype=float).reshape(-1, 3)
        return self._lengths(starts, task.location_m)

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> NDArray[np.float64]:
        starts = np.array([t.location_m for t in tasks], dtype=float).reshape(-1, 3)
        return self._lengths(starts, b.location_m)

    def _matrix(
        self, starts: NDArray[np.float64], goals: Sequence[Any], mask: NDArray[np.bool_] | None
    ) -> NDArray[np.float64]:
        """Every start's voxel resolved once, then one lookup per goal field.

        One start (an agent's own bids: a round of 500 tasks for each of 50 agents) reads one
        element of each field; several read a column each. Pairs outside ``mask`` are read too
        (it costs less than selecting them) and set to ``inf``.
        """
        nodes = self.planner.nodes_at(starts)
        self._prefetch(goals)
        fields = [self._field(g) for g in goals]
        if len(nodes) == 1:
            node = int(nodes[0])
            if node < 0:
                out = np.full((1, len(goals)), math.inf)
            else:
                out = np.fromiter(
                    (math.inf if f is None else f.length_m[node] for f in fields),
                    dtype=np.float64,
                    count=len(fields),
                ).reshape(1, -1)
        else:
            out = np.full((len(nodes), len(goals)), math.inf)
            hit = np.maximum(nodes, 0)
            for j, f in enumerate(fields):
                if f is not None:
                    out[:, j] = f.length_m[hit]
            out[nodes < 0, :] = math.inf
        if mask is not None:
            out[~mask] = math.inf
        return out

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        """Lengths [m], shape (n_agents, n_tasks); only pairs where ``mask`` is True are read."""
        starts = np.array([a.position_m for a in agents], dtype=float).reshape(-1, 3)
        return self._matrix(starts, [t.location_m for t in tasks], mask)

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        """Lengths [m] between tasks, shape (n, n)."""
        starts = np.array([t.location_m for t in tasks], dtype=float).reshape(-1, 3)
        return self._matrix(starts, [t.location_m for t in tasks], None)

    def task_to_tasks(self, a: TaskState, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        """Lengths [m] from one task to each of ``tasks`` (its voxel resolved once)."""
        starts = np.asarray([a.location_m], dtype=float)
        return self._matrix(starts, [t.location_m for t in tasks], None)[0]


class PerAgentCostOracle(CostOracle):
    """Each agent's lengths from its own planner (its own flight ceiling); task-to-task lengths
    from ``tasks_planner`` (the map's).

    Agents that share a planner share one :class:`PlannerCostOracle`, so their bids on a task
    still cost one cached field.
    """

    def __init__(self, by_agent: Mapping[str, Any], tasks_planner: Any) -> None:
        oracles: dict[int, PlannerCostOracle] = {}
        self._tasks = oracles.setdefault(id(tasks_planner), PlannerCostOracle(tasks_planner))
        self._by_agent = {
            name: oracles.setdefault(id(p), PlannerCostOracle(p)) for name, p in by_agent.items()
        }

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        return self._by_agent[agent.name].agent_to_task(agent, task)

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        return self._tasks.task_to_task(a, b)

    def tasks_to_task(self, tasks: Sequence[TaskState], b: TaskState) -> NDArray[np.float64]:
        return self._tasks.tasks_to_task(tasks, b)

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        return self._tasks.task_task_lengths(tasks)

    def agent_task_lengths(
        self,
        agents: Sequence[AgentState],
        tasks: Sequence[TaskState],
        mask: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        """Lengths [m], shape (n_agents, n_tasks), each row from its agent's own planner."""
        out = np.full((len(agents), len(tasks)), math.inf)
        groups: dict[int, list[int]] = {}
        for i, a in enumerate(agents):
            groups.setdefault(id(self._by_agent[a.name]), []).append(i)
        for rows in groups.values():
            oracle = self._by_agent[agents[rows[0]].name]
            sub = None if mask is None else mask[rows]
            out[rows] = oracle.agent_task_lengths([agents[i] for i in rows], tasks, sub)
        return out


def length_matrix(
    oracle: CostOracle,
    agents: Sequence[AgentState],
    tasks: Sequence[TaskState],
    mask: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """Agent-to-task path lengths, shape (n_agents, n_tasks) [m]; ``inf`` where unreachable.

    Pairs where ``mask`` is False are not asked for (when the oracle can skip them) and come back
    as ``inf``.
    """
    n, m = len(agents), len(tasks)
    if n == 0 or m == 0:
        return np.full((n, m), math.inf)
    out = np.asarray(oracle.agent_task_lengths(agents, tasks, mask), dtype=float).reshape(n, m)
    out = np.where(np.isfinite(out) & (out >= 0), out, math.inf)
    if mask is not None:
        out[~mask] = math.inf
    return out


def task_length_matrix(oracle: CostOracle, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
    """Task-to-task path lengths, shape (n, n) [m], zero on the diagonal; ``inf`` if unreachable."""
    n = len(tasks)
    if n == 0:
        return np.zeros((0, 0))
    out = np.asarray(oracle.task_task_lengths(tasks), dtype=float).reshape(n, n)
    out = np.where(np.isfinite(out) & (out >= 0), out, math.inf)
    np.fill_diagonal(out, 0.0)
    return out
