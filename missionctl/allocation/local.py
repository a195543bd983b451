"""Policy ``local``: agents bid only on nearby tasks, and the assignment is solved sparsely.

An agent bids on a task only if the path to it is at most ``radius_m`` long and/or the task is
among its ``k_nearest`` by path length (both given: both must hold; neither given:
``k_nearest`` = :data:`DEFAULT_K_NEAREST`). Because a path is never
shorter than the straight line, pairs farther apart than ``radius_m`` in a straight line are not
even asked of the planner. So that no task starves when it lies far from every agent, a task left
with no bidder is offered to its nearest capable agent.

The profit is the reference one (``max_c`` over the bids left after the filter), so that the
optimum is the reactive one on the same filtered bids. It is solved with
``scipy.sparse.csgraph.min_weight_full_bipartite_matching`` on the sparse bid graph, with one idle
column per agent so that a full matching of the agents always exists.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from missionctl.allocation.assignment import Assignment
from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.reactive import free_bids
from missionctl.allocation.state import AgentState, TaskState, capable
from missionctl.spec.model import AuctionSettings

__all__ = ["DEFAULT_K_NEAREST", "LocalPolicy", "local_mask", "solve_sparse_assignment"]

#: The ``k_nearest`` of a local policy given neither ``radius_m`` nor ``k_nearest``.
DEFAULT_K_NEAREST = 3


def local_mask(
    lengths_m: np.ndarray, *, radius_m: float | None, k_nearest: int | None
) -> np.ndarray:
    """Pairs an agent may bid on: within ``radius_m`` and/or among its ``k_nearest``.

    Every task with a finite length to someone keeps at least its nearest agent.
    """
    finite = np.isfinite(lengths_m)
    keep = finite.copy()
    if radius_m is not None:
        keep &= lengths_m <= radius_m
    if k_nearest is not None and lengths_m.shape[1] > k_nearest:
        # The k smallest per row; argpartition is O(n) per row and deterministic.
        idx = np.argpartition(lengths_m, k_nearest - 1, axis=1)[:, :k_nearest]
        near = np.zeros_like(keep)
        np.put_along_axis(near, idx, True, axis=1)
        keep &= near
    orphan = finite.any(axis=0) & ~keep.any(axis=0)
    if orphan.any():
        cols = np.flatnonzero(orphan)
        rows = np.argmin(np.where(finite[:, cols], lengths_m[:, cols], np.inf), axis=0)
        keep[rows, cols] = True
    return keep


def solve_sparse_assignment(
    costs: np.ndarray, priorities: np.ndarray | None = None, priority_weight: float = 0.0
) -> Assignment:
    """The reference LIP on a matrix whose finite entries are few, solved on a sparse graph."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import min_weight_full_bipartite_matching

    c = np.asarray(costs, dtype=float)
    n, m = c.shape
    rows, cols = np.nonzero(np.isfinite(c))
    if rows.size == 0:
        return Assignment((), 0.0)
    vals = c[rows, cols]
    rho = vals.max() - vals + 1.0
    if priorities is not None and priority_weight:
        rho = rho + priority_weight * np.asarray(priorities, dtype=float)[cols]
    # Minimize (top - rho) with every agent matched (to a task or its idle column): a constant
    # shift per matched row, so it maximizes total profit. Weights stay > 0 because scipy drops
    # explicit zeros from a sparse matrix.
    top = max(float(rho.max()), 0.0) + 1.0
    weights = np.concatenate([top - rho, np.full(n, top)])
    r = np.concatenate([rows, np.arange(n)])
    k = np.concatenate([cols, m + np.arange(n)])
    graph = coo_matrix((weights, (r, k)), shape=(n, m + n)).tocsr()
    r_match, c_match = min_weight_full_bipartite_matching(graph)
    profit = np.zeros((n, m + n))
    profit[rows, cols] = rho
    pairs = sorted(
        (int(i), int(j))
        for i, j in zip(r_match, c_match, strict=True)
        if j < m and profit[i, j] > 0
    )
    return Assignment(tuple(pairs), float(sum(profit[i, j] for i, j in pairs)))


@register_policy
class LocalPolicy(AllocationPolicy):
    """Local bidding by path radius or k nearest, with a sparse reference LIP."""

    name = "local"
    summary = "bid only on nearby tasks"

    def __init__(self, settings: AuctionSettings) -> None:
        if settings.radius_m is None and settings.k_nearest is None:
            settings = replace(settings, k_nearest=DEFAULT_K_NEAREST)
        super().__init__(settings)

    def bid_mask(
        self, agents: Sequence[AgentState], tasks: Sequence[TaskState]
    ) -> np.ndarray | None:
        if self.settings.radius_m is None or not agents or not tasks:
            return None
        a = np.array([x.position_m for x in agents], dtype=float).reshape(-1, 3)
        t = np.array([x.location_m for x in tasks], dtype=float).reshape(-1, 3)
        straight = np.linalg.norm(a[:, None, :] - t[None, :, :], axis=2)
        straight = np.where(capable(agents, tasks), straight, np.inf)
        mask = straight <= self.settings.radius_m
        # Keep the straight-line nearest capable agent of every task, so that a task far from
        # everyone can still be bid on.
        mask[np.argmin(straight, axis=0), np.arange(len(tasks))] = True
        return mask

    def filter_bids(self, lengths_m: np.ndarray) -> np.ndarray:
        keep = local_mask(
            lengths_m, radius_m=self.settings.radius_m, k_nearest=self.settings.k_nearest
        )
        return np.where(keep, lengths_m, np.inf)

    def allocate(self, problem: RoundProblem) -> Allocation:
        priorities = np.array([t.priority for t in problem.tasks], dtype=float)
        result = solve_sparse_assignment(
            free_bids(problem), priorities, self.settings.priority_weight
        )
        queues: dict[str, tuple[str, ...]] = {a.name: () for a in problem.agents}
        for i, j in result.pairs:
            queues[problem.agents[i].name] = (problem.tasks[j].id,)
        return Allocation(queues, "profit", result.objective)
