"""Baselines to compare the policies with: ``tour`` (one agent visits every task) and ``greedy``.

``tour`` is the reference system's single-drone baseline. The agent is the one that may take the
most announced tasks (ties: the shortest tour, then fleet order). Its route is an exact open-path
Held-Karp dynamic program up to :data:`EXACT_TOUR_MAX` tasks; above that, networkx's Christofides
(up to :data:`CHRISTOFIDES_MAX` tasks, greedy beyond) on the symmetrized lengths, refined by 2-opt
on the exact ones, and a nearest-neighbour path, each refined by 2-opt and or-opt. Other agents
get nothing.

``greedy`` is "nearest free agent first": repeatedly the globally smallest bid among free agents
and unawarded tasks wins, one task per agent.
"""

from __future__ import annotations

import numpy as np

from missionctl.allocation.policy import Allocation, AllocationPolicy, RoundProblem, register_policy
from missionctl.allocation.reactive import free_bids
from missionctl.allocation.routes import EXACT_TOUR_MAX, held_karp_path, improve_route, route_length

__all__ = [
    "CHRISTOFIDES_MAX",
    "GreedyPolicy",
    "TourPolicy",
    "greedy_pairs",
    "tour_path",
]

#: Above this, Christofides' matching step is too slow in pure Python; greedy_tsp takes over.
CHRISTOFIDES_MAX = 80


def tour_path(start: np.ndarray, D: np.ndarray) -> tuple[list[int], float]:
    """A short open path through every task: exact up to 12 tasks, else TSP heuristic + 2-opt."""
    n = len(start)
    if n <= EXACT_TOUR_MAX:
        return held_karp_path(start, D)
    import networkx as nx

    big = 1e9
    W = np.zeros((n + 1, n + 1))
    W[:n, :n] = (D + D.T) / 2
    W[n, :n] = W[:n, n] = start
    W = np.where(np.isfinite(W), W, big)
    graph = nx.Graph()
    graph.add_weighted_edges_from(
        (i, j, float(W[i, j])) for i in range(n + 1) for j in range(i + 1, n + 1)
    )
    if n <= CHRISTOFIDES_MAX:
        cycle = nx.approximation.christofides(graph, weight="weight")
    else:
        cycle = nx.approximation.greedy_tsp(graph, weight="weight", source=n)
    cycle = cycle[:-1]
    k = cycle.index(n)
    path = cycle[k + 1 :] + cycle[:k]
    # The cycle may be walked either way from the agent; the nearest-neighbour path is a third
    # start. Each is refined by 2-opt and or-opt; the shortest wins.
    best: list[int] = []
    best_len = np.inf
    for seed in (path, path[::-1], _nearest_neighbour(start, D)):
        refined = improve_route(start, D, seed)
        length = route_length(start, D, refined)
        if length < best_len:
            best, best_len = refined, length
    return best, best_len


def _nearest_neighbour(start: np.ndarray, D: np.ndarray) -> list[int]:
    left = np.ones(len(start), dtype=bool)
    row = start
    path = []
    for _ in range(len(start)):
        j = int(np.argmin(np.where(left, row, np.inf)))
        path.append(j)
        left[j] = False
        row = D[j]
    return path


@register_policy
class TourPolicy(AllocationPolicy):
    """One agent visits every task it may take, on a (near-)optimal open tour."""

    name = "tour"
    summary = "one agent visits every task, the baseline of a single drone"
    plans_queues = True

    def allocate(self, problem: RoundProblem) -> Allocation:
        queues: dict[str, tuple[str, ...]] = {a.name: () for a in problem.agents}
        if not problem.agents or not problem.tasks:
            return Allocation(queues, "distance", 0.0)
        every, D = problem.task_lengths()
        n_ann = len(problem.tasks)
        reach = np.isfinite(problem.lengths_m)
        count = reach.sum(axis=1)
        best: tuple[float, int, list[int]] | None = None
        for a in np.flatnonzero(count == count.max()):
            agent = problem.agents[a]
            tasks = np.flatnonzero(reach[a])
            kept = problem.kept.get(agent.name)
            if kept is None:
                start = problem.lengths_m[a, tasks]
                lead = 0.0
            else:
                k = next(i for i, t in enumerate(every) if t.id == kept.id)
                start = D[k, tasks]
                lead = problem.oracle.agent_to_task(agent, kept)
            order, length = tour_path(start, D[np.ix_(tasks, tasks)])
            cost = (lead + length) * float(problem.scale[a])
            if best is None or cost < best[0]:
                best = (cost, int(a), [int(tasks[i]) for i in order])
        if best is None or not np.isfinite(best[0]):
            return Allocation(queues, "distance", 0.0)
        cost, winner, order = best
        queues[problem.agents[winner].name] = tuple(every[k].id for k in order if k < n_ann)
        return Allocation(queues, "distance", cost)


def greedy_pairs(bids: np.ndarray) -> list[tuple[int, int]]:
    """Pairs by increasing bid, each agent and task once (ties: lower agent, then task, index)."""
    rows, cols = np.nonzero(np.isfinite(bids))
    order = np.lexsort((cols, rows, bids[rows, cols]))
    used_r: set[int] = set()
    used_c: set[int] = set()
    pairs = []
    for k in order:
        r, c = int(rows[k]), int(cols[k])
        if r not in used_r and c not in used_c:
            used_r.add(r)
            used_c.add(c)
            pairs.append((r, c))
    return sorted(pairs)


@register_policy
class GreedyPolicy(AllocationPolicy):
    """Nearest free agent first: the smallest bid wins, then the next among the rest."""

    name = "greedy"
    summary = "a baseline, the nearest free agent gets a task first"

    def allocate(self, problem: RoundProblem) -> Allocation:
        bids = free_bids(problem)
        queues: dict[str, tuple[str, ...]] = {a.name: () for a in problem.agents}
        total = 0.0
        for i, j in greedy_pairs(bids):
            queues[problem.agents[i].name] = (problem.tasks[j].id,)
            total += float(bids[i, j])
        return Allocation(queues, "cost", total)
