"""Policy ``reactive``: the reference system's one-step auction, exactly.

Every free agent (one with no task kept in execution) gets at most one announced task and every
task at most one agent, by the linear program of :mod:`missionctl.allocation.assignment`.
"""

from __future__ import annotations

import numpy as np

from missionctl.allocation.assignment import solve_assignment
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy

__all__ = ["BEST_BIDS", "BOUNDED_BIDS_FROM", "ReactivePolicy", "free_bids"]

#: Pools of more tasks than this are bid on by each agent's cheapest (see ``bids_wanted``).
BOUNDED_BIDS_FROM = 200
#: How many bids an agent makes then, at least (one per bidder is enough, see ``bids_wanted``).
BEST_BIDS = 2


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

    def bids_wanted(self, n_bidders: int, n_tasks: int) -> int:
        """In a mission of more than :data:`BOUNDED_BIDS_FROM` tasks, each agent's
        ``n_bidders`` cheapest (at least :data:`BEST_BIDS`); priorities weigh in the profit, so
        with a priority weight every bid counts.

        A task outside an agent's ``n_bidders`` cheapest never improves an assignment: one of
        those is always free for it. The profit's constant (``max_c``) is then taken over the
        bids made, so the awards can differ from those of all bids where two agents want one
        task; below the bound every bid is made, as the reference LIP says.
        """
        if n_tasks <= BOUNDED_BIDS_FROM or self.settings.priority_weight != 0:
            return 0
        return max(BEST_BIDS, n_bidders)

    def allocate(self, problem: RoundProblem) -> Allocation:
        priorities = np.array([t.priority for t in problem.tasks], dtype=float)
        result = solve_assignment(free_bids(problem), priorities, self.settings.priority_weight)
        queues: dict[str, tuple[str, ...]] = {a.name: () for a in problem.agents}
        for i, j in result.pairs:
            queues[problem.agents[i].name] = (problem.tasks[j].id,)
        return Allocation(queues, "profit", result.objective)
