"""Policy ``reactive``: the reference system's one-step auction, exactly.

Every free agent (one with no task kept in execution) gets at most one announced task and every
task at most one agent, by the linear program of :mod:`missionctl.allocation.assignment`.
"""

from __future__ import annotations

import numpy as np

from missionctl.allocation.assignment import solve_assignment
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy

__all__ = ["ReactivePolicy", "free_bids"]


def free_bids(problem: RoundProblem) -> np.ndarray:
    """The bid matrix with the rows of agents that keep a task in execution forbidden."""
    bids = problem.bids.copy()
    for i, agent in enumerate(problem.agents):
        if agent.name in problem.kept:
            bids[i, :] = np.inf
    return bids


@register_policy
class ReactivePolicy(AllocationPolicy):
    """The reference LIP: maximize total profit ``(max_c - c + 1) + w * priority``."""

    name = "reactive"
    summary = "the reference one-task linear assignment"

    def allocate(self, problem: RoundProblem) -> Allocation:
        priorities = np.array([t.priority for t in problem.tasks], dtype=float)
        result = solve_assignment(free_bids(problem), priorities, self.settings.priority_weight)
        queues: dict[str, tuple[str, ...]] = {a.name: () for a in problem.agents}
        for i, j in result.pairs:
            queues[problem.agents[i].name] = (problem.tasks[j].id,)
        return Allocation(queues, "profit", result.objective)
