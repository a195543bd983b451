"""Local-search moves on a fleet's task queues, shared by the ``bundle`` policy's objectives.

Every function works in place on ``queues`` (lists of task indices, head first), with ``fixed[a]``
head tasks of agent ``a`` that may not move (a task in execution). Lengths come from the agents'
``starts`` rows and the task-to-task matrix ``D`` [m]. An agent's *finish* is its route length
over its speed plus the dwell times of its queue [s]; ``cap_s`` bounds the finish of any agent
that receives work, so the ``distance`` objective can lower the total without stretching the
mission beyond its makespan bound.
"""

from __future__ import annotations

import math

import numpy as np

from missionctl.allocation.routes import (
    EXACT_TOUR_MAX,
    held_karp_path,
    improve_route,
    insertion_deltas,
    route_length,
)

__all__ = ["balance_makespan", "finish_s", "merge_queues", "relocate_tasks", "reorder_queue"]


def finish_s(
    start: np.ndarray, D: np.ndarray, queue: list[int], speed: float, dwell: np.ndarray
) -> float:
    """When the agent finishes its queue [s]: route length / speed + the dwell times."""
    if not queue:
        return 0.0
    return route_length(start, D, queue) / speed + float(dwell[np.asarray(queue, dtype=int)].sum())


def reorder_queue(start: np.ndarray, D: np.ndarray, queue: list[int], fixed: int) -> list[int]:
    """The queue's movable tail in the best order found (exact up to 12 tasks).

    A shorter route is also an earlier finish (the dwell times do not change), so this move
    serves every objective.
    """
    tail = queue[fixed:]
    if len(tail) < 2:
        return queue
    if len(tail) > EXACT_TOUR_MAX:
        return improve_route(start, D, queue, first=fixed)
    head = queue[:fixed]
    row = D[head[-1]] if head else start
    order, _ = held_karp_path(row[tail], D[np.ix_(tail, tail)])
    better = head + [tail[i] for i in order]
    if route_length(start, D, better) < route_length(start, D, queue) - 1e-9:
        return better
    return queue


def relocate_tasks(
    starts: np.ndarray,
    D: np.ndarray,
    queues: list[list[int]],
    fixed: np.ndarray,
    allowed: np.ndarray,
    scale: np.ndarray,
    *,
    speed: np.ndarray,
    dwell: np.ndarray,
    cap_s: float = math.inf,
    max_passes: int = 20,
) -> None:
    """Move single tasks between places and agents while the total bid cost drops.

    A move to another agent is taken only if that agent still finishes by ``cap_s``.
    """
    for _ in range(max_passes):
        moved = False
        for a in range(len(queues)):
            pos = int(fixed[a])
            while pos < len(queues[a]):
                task = queues[a][pos]
                rest = queues[a][:pos] + queues[a][pos + 1 :]
                saving = (
                    route_length(starts[a], D, queues[a]) - route_length(starts[a], D, rest)
                ) * scale[a]
                best: tuple[float, int, int] | None = None
                for b in np.flatnonzero(allowed[:, task]):
                    qb = rest if b == a else queues[b]
                    d, p = insertion_deltas(starts[b], D, qb, np.array([task]), first=int(fixed[b]))
                    cost = float(d[0] * scale[b])
                    if not (cost < saving - 1e-9 and (best is None or cost < best[0])):
                        continue
                    if b != a and math.isfinite(cap_s):
                        after = (route_length(starts[b], D, qb) + d[0]) / speed[b]
                        if after + float(dwell[qb].sum()) + dwell[task] > cap_s + 1e-9:
                            continue
                    best = (cost, int(b), int(p[0]))
                if best is None:
                    pos += 1
                    continue
                _, to, at = best
                queues[a] = rest
                queues[to].insert(at, task)
                moved = True
                if to != a:
                    continue  # the next task slid into ``pos``
                pos += 1
        if not moved:
            return


def merge_queues(
    starts: np.ndarray,
    D: np.ndarray,
    queues: list[list[int]],
    fixed: np.ndarray,
    allowed: np.ndarray,
    scale: np.ndarray,
    *,
    speed: np.ndarray,
    dwell: np.ndarray,
    cap_s: float = math.inf,
) -> bool:
    """Hand one agent's whole movable queue to another while that lowers the total.

    Single-task moves cannot empty a queue whose tasks only pay off together (one agent
    chaining a cluster another agent also reaches); this move can. The receiver must still
    finish by ``cap_s``. Returns whether any merge was made.
    """
    merged = False
    while True:
        best: tuple[float, int, int, list[int]] | None = None
        for b, qb in enumerate(queues):
            tail = qb[int(fixed[b]) :]
            if not tail:
                continue
            before_b = route_length(starts[b], D, qb) * scale[b]
            after_b = route_length(starts[b], D, qb[: int(fixed[b])]) * scale[b]
            for a, qa in enumerate(queues):
                if a == b or not allowed[a, tail].all():
                    continue
                joined = reorder_queue(starts[a], D, qa + tail, int(fixed[a]))
                gain = (
                    before_b
                    - after_b
                    + route_length(starts[a], D, qa) * scale[a]
                    - route_length(starts[a], D, joined) * scale[a]
                )
                if gain <= 1e-9 or (best is not None and gain <= best[0]):
                    continue
                if finish_s(starts[a], D, joined, speed[a], dwell) > cap_s + 1e-9:
                    continue
                best = (gain, a, b, joined)
        if best is None:
            return merged
        _, a, b, joined = best
        queues[a] = joined
        queues[b] = queues[b][: int(fixed[b])]
        merged = True


def balance_makespan(
    starts: np.ndarray,
    D: np.ndarray,
    queues: list[list[int]],
    fixed: np.ndarray,
    allowed: np.ndarray,
    *,
    speed: np.ndarray,
    dwell: np.ndarray,
    max_moves: int = 200,
) -> None:
    """Move tasks off the agent that finishes last while that makes the mission end earlier.

    Each step tries every movable task of the latest agent at the best place of every other
    agent that may take it, and takes the move after which the pair's later finish is earliest
    (ties: less added length). Sequential MiniMax insertion is greedy; this repairs its worst
    choices, which matters because the ``distance`` objective's bound is this plan's makespan.
    """
    n = len(queues)
    fin = np.array([finish_s(starts[a], D, queues[a], speed[a], dwell) for a in range(n)])
    for _ in range(max_moves):
        late = int(np.argmax(fin))
        worst = fin[late]
        best: tuple[float, float, int, int, int] | None = None
        for pos in range(int(fixed[late]), len(queues[late])):
            task = queues[late][pos]
            rest = queues[late][:pos] + queues[late][pos + 1 :]
            left = finish_s(starts[late], D, rest, speed[late], dwell)
            for b in np.flatnonzero(allowed[:, task]):
                if b == late:
                    continue
                d, p = insertion_deltas(
                    starts[b], D, queues[b], np.array([task]), first=int(fixed[b])
                )
                if not math.isfinite(d[0]):
                    continue
                got = fin[b] + d[0] / speed[b] + dwell[task]
                pair = max(left, got)
                key = (pair, float(d[0]))
                if pair < worst - 1e-9 and (best is None or key < best[:2]):
                    best = (pair, float(d[0]), pos, int(b), int(p[0]))
        if best is None:
            return
        _, _, pos, to, at = best
        task = queues[late].pop(pos)
        queues[to].insert(at, task)
        queues[late] = reorder_queue(starts[late], D, queues[late], int(fixed[late]))
        queues[to] = reorder_queue(starts[to], D, queues[to], int(fixed[to]))
        fin[late] = finish_s(starts[late], D, queues[late], speed[late], dwell)
        fin[to] = finish_s(starts[to], D, queues[to], speed[to], dwell)
