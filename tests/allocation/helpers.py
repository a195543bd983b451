"""Small instance builders shared by the allocation tests."""

from __future__ import annotations

import numpy as np

from missionctl.allocation import AgentState, MatrixCostOracle, TaskState


def line_agents(*xs: float, **kw: object) -> list[AgentState]:
    """Agents named a0, a1, ... on the x axis."""
    return [AgentState(f"a{i}", (x, 0.0, 0.0), **kw) for i, x in enumerate(xs)]  # type: ignore[arg-type]


def line_tasks(*xs: float, **kw: object) -> list[TaskState]:
    """Tasks named t0, t1, ... on the x axis."""
    return [TaskState(f"t{j}", (x, 0.0, 0.0), **kw) for j, x in enumerate(xs)]  # type: ignore[arg-type]


def matrix_oracle(costs: np.ndarray) -> tuple[list[AgentState], list[TaskState], MatrixCostOracle]:
    """Agents and tasks labelled for a given agent x task matrix."""
    n, m = costs.shape
    agents = [AgentState(f"a{i}", (0.0, 0.0, 0.0)) for i in range(n)]
    tasks = [TaskState(f"t{j}", (0.0, 0.0, 0.0)) for j in range(m)]
    oracle = MatrixCostOracle([a.name for a in agents], [t.id for t in tasks], costs)
    return agents, tasks, oracle
