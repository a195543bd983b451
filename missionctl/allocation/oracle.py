"""Cost oracles: path lengths between agents and tasks, the raw material of every bid.

An oracle answers in metres and returns ``math.inf`` where no path exists; it never raises for an
unreachable pair. Bids (scaled, possibly turned into time) are made from these lengths in
:mod:`missionctl.allocation.round`. Oracles may also offer the batch methods ``agents_to_task``
and ``tasks_to_task``; :func:`length_matrix` and :func:`task_length_matrix` use them when present,
so that a planner answers one goal with one cached cost-to-go field instead of one call per pair.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from missionctl.allocation.state import AgentState, TaskState
from missionctl.errors import AllocationError, NoPath

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = [
    "CostOracle",
    "EuclideanCostOracle",
    "MatrixCostOracle",
    "PlannerCostOracle",
    "length_matrix",
    "task_length_matrix",
]


@runtime_checkable
class CostOracle(Protocol):
    """Path lengths [m] for bids; ``math.inf`` where unreachable."""

    def agent_to_task(self, agent: AgentState, task: TaskState) -> float:
        """Length of the path from the agent's position to the task's location [m]."""
        ...

    def task_to_task(self, a: TaskState, b: TaskState) -> float:
        """Length of the path from task ``a``'s location to task ``b``'s [m]."""
        ...


def _as_lengths(values: Any, n: int) -> NDArray[np.float64]:
    out = np.asarray(values, dtype=float).reshape(n)
    # NaN or negative lengths would corrupt the profit; treat them as "no path".
    return np.where(np.isfinite(out) & (out >= 0), out, math.inf)


class EuclideanCostOracle:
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
        self, agents: Sequence[AgentState], tasks: Sequence[TaskState]
    ) -> NDArray[np.float64]:
        a = np.array([x.position_m for x in agents], dtype=float).reshape(-1, 3)
        t = np.array([x.location_m for x in tasks], dtype=float).reshape(-1, 3)
        return np.linalg.norm(a[:, None, :] - t[None, :, :], axis=2)

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        t = np.array([x.location_m for x in tasks], dtype=float).reshape(-1, 3)
        return np.linalg.norm(t[:, None, :] - t[None, :, :], axis=2)


class MatrixCostOracle:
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
        self, agents: Sequence[AgentState], tasks: Sequence[TaskState]
    ) -> NDArray[np.float64]:
        rows = [self._agent(a) for a in agents]
        return self._at[np.ix_(rows, [self._task(t) for t in tasks])]

    def task_task_lengths(self, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
        cols = [self._task(t) for t in tasks]
        return self._tt[np.ix_(cols, cols)]


class PlannerCostOracle:
    """Path lengths from the planning layer's cached cost-to-go fields.

    ``planner`` is a :class:`missionctl.planning.Planner`. One field is computed per goal (by the
    planner, which caches it), so all agents' bids on one task cost one array lookup each. The
    oracle also keeps its own map from goal point to field, so that a round of many tasks does
    not pay the planner's per-call point resolution again for every task; it follows the
    planner's ``max_cached_fields`` bound. A planner without ``nodes_at``/``field`` (a test
    double) is asked through ``lengths_m(starts (N,3), goal_m)`` instead.
    """

    def __init__(self, planner: Any) -> None:
        self.planner = planner
        self._direct = hasattr(planner, "nodes_at") and hasattr(planner, "field")
        self._fields: OrderedDict[tuple[float, ...], Any] = OrderedDict()
        self._limit: int | None = getattr(planner, "max_cached_fields", None)

    def clear_cache(self) -> None:
        """Forget the goal-to-field map (call it with the planner's ``clear_cache``)."""
        self._fields.clear()

    def _field(self, goal_m: Any) -> Any:
        key = tuple(float(v) for v in goal_m)
        if key in self._fields:
            self._fields.move_to_end(key)
            return self._fields[key]
        try:
            field = self.planner.field(key)
        except NoPath:
            field = None  # the goal is in rock or outside the map: nobody can bid on it
        self._fields[key] = field
        if self._limit is not None:
            while len(self._fields) > max(1, self._limit):
                self._fields.popitem(last=False)
        return field

    def _from_nodes(self, nodes: NDArray[np.int64], goal_m: Any) -> NDArray[np.float64]:
        field = self._field(goal_m)
        if field is None:
            return np.full(len(nodes), math.inf)
        out = field.length_m[np.maximum(nodes, 0)].astype(np.float64)
        out[nodes < 0] = math.inf
        return _as_lengths(out, len(nodes))

    def _lengths(self, starts: NDArray[np.float64], goal_m: Any) -> NDArray[np.float64]:
        if self._direct:
            return self._from_nodes(self.planner.nodes_at(starts), goal_m)
        try:
            values = self.planner.lengths_m(starts, tuple(goal_m))
        except NoPath:
            return np.full(len(starts), math.inf)
        return _as_lengths(values, len(starts))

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
        out = np.full((len(starts), len(goals)), math.inf)
        if not self._direct:
            for j, goal in enumerate(goals):
                rows = np.arange(len(starts)) if mask is None else np.flatnonzero(mask[:, j])
                if rows.size:
                    out[rows, j] = self._lengths(starts[rows], goal)
            return out
        # Resolve every start's voxel once, then one array lookup per goal field.
        nodes = self.planner.nodes_at(starts)
        for j, goal in enumerate(goals):
            sel = slice(None) if mask is None else np.flatnonzero(mask[:, j])
            out[sel, j] = self._from_nodes(nodes[sel], goal)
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


def length_matrix(
    oracle: CostOracle,
    agents: Sequence[AgentState],
    tasks: Sequence[TaskState],
    mask: NDArray[np.bool_] | None = None,
) -> NDArray[np.float64]:
    """Agent-to-task path lengths, shape (n_agents, n_tasks) [m]; ``inf`` where unreachable.

    Pairs where ``mask`` is False are not asked for (when the oracle can skip them) and come back
    as ``inf``. An oracle's ``agent_task_lengths`` (whole matrix) or ``agents_to_task`` (one
    column) is used when it has one.
    """
    n, m = len(agents), len(tasks)
    if n == 0 or m == 0:
        return np.full((n, m), math.inf)
    whole = getattr(oracle, "agent_task_lengths", None)
    if isinstance(oracle, PlannerCostOracle):
        out = oracle.agent_task_lengths(agents, tasks, mask)
    elif whole is not None:
        out = np.asarray(whole(agents, tasks), dtype=float).reshape(n, m)
    else:
        out = np.full((n, m), math.inf)
        column = getattr(oracle, "agents_to_task", None)
        for j, task in enumerate(tasks):
            rows = np.arange(n) if mask is None else np.flatnonzero(mask[:, j])
            if rows.size == 0:
                continue
            chosen = [agents[int(i)] for i in rows]
            values = (
                column(chosen, task)
                if column is not None
                else [oracle.agent_to_task(a, task) for a in chosen]
            )
            out[rows, j] = _as_lengths(values, rows.size)
    out = np.where(np.isfinite(out) & (out >= 0), out, math.inf)
    if mask is not None:
        out[~mask] = math.inf
    return out


def task_length_matrix(oracle: CostOracle, tasks: Sequence[TaskState]) -> NDArray[np.float64]:
    """Task-to-task path lengths, shape (n, n) [m], zero on the diagonal; ``inf`` if unreachable."""
    n = len(tasks)
    whole = getattr(oracle, "task_task_lengths", None)
    if whole is not None and n:
        out = np.asarray(whole(tasks), dtype=float).reshape(n, n)
    else:
        out = np.full((n, n), math.inf)
        column = getattr(oracle, "tasks_to_task", None)
        for j, goal in enumerate(tasks):
            values = (
                column(tasks, goal)
                if column is not None
                else [oracle.task_to_task(a, goal) for a in tasks]
            )
            out[:, j] = _as_lengths(values, n)
    out = np.where(np.isfinite(out) & (out >= 0), out, math.inf)
    np.fill_diagonal(out, 0.0)
    return out
