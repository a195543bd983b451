"""Open routes over a length matrix: cost, best insertion and 2-opt, vectorized with numpy.

A route starts at an agent (a row ``start`` of lengths from the agent to every task) and visits
tasks in ``order`` (indices into the length matrix ``D``); it does not return. These are shared by
the ``bundle`` and ``tour`` policies, the playout estimate and ``missionctl plan``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "EXACT_TOUR_MAX",
    "held_karp_path",
    "improve_route",
    "insertion_deltas",
    "or_opt",
    "route_legs",
    "route_length",
    "two_opt",
]


#: Largest task count solved exactly by Held-Karp (2^12 * 12 states).
EXACT_TOUR_MAX = 12


def held_karp_path(start: np.ndarray, D: np.ndarray) -> tuple[list[int], float]:
    """The shortest open path from the agent through every task, by dynamic programming.

    ``start`` (n,) are lengths from the agent, ``D`` (n, n) between tasks. ``dp[S, j]`` is the
    cheapest way to visit set ``S`` ending at ``j``; subsets are processed by size, vectorized.

    Examples
    --------
    >>> held_karp_path(np.array([1.0, 5.0]), np.array([[0.0, 1.0], [1.0, 0.0]]))
    ([0, 1], 2.0)
    """
    n = len(start)
    if n == 0:
        return [], 0.0
    full = 1 << n
    dp = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, dtype=np.int64)
    bit = 1 << np.arange(n)
    dp[bit, np.arange(n)] = start
    masks = np.arange(full)
    popcount = np.array([bin(m).count("1") for m in range(full)])
    for size in range(2, n + 1):
        sized = masks[popcount == size]
        for j in range(n):
            mj = sized[(sized & bit[j]) != 0]
            prev = mj ^ bit[j]
            total = dp[prev] + D[:, j][None, :]
            best = np.argmin(total, axis=1)
            dp[mj, j] = total[np.arange(mj.size), best]
            parent[mj, j] = best
    last = int(np.argmin(dp[full - 1]))
    cost = float(dp[full - 1, last])
    order = []
    mask, j = full - 1, last
    while j >= 0:
        order.append(j)
        mask, j = mask ^ int(bit[j]), int(parent[mask, j])
    return order[::-1], cost


def route_legs(start: np.ndarray, D: np.ndarray, order: Sequence[int]) -> np.ndarray:
    """The length of each leg of the route [m]: agent to ``order[0]``, then task to task."""
    if len(order) == 0:
        return np.zeros(0)
    o = np.asarray(order, dtype=int)
    return np.concatenate([[start[o[0]]], D[o[:-1], o[1:]]])


def route_length(start: np.ndarray, D: np.ndarray, order: Sequence[int]) -> float:
    """Total length of the open route [m]; ``inf`` if a leg is unreachable."""
    return float(route_legs(start, D, order).sum())


def insertion_deltas(
    start: np.ndarray,
    D: np.ndarray,
    order: Sequence[int],
    candidates: np.ndarray,
    *,
    first: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The cheapest place to insert each candidate task into a route, and what it adds.

    Parameters
    ----------
    start : array (n,)
        Lengths from the agent to every task [m].
    D : array (n, n)
        Task-to-task lengths [m].
    order : sequence of int
        The route.
    candidates : array of int (c,)
        Tasks to price.
    first : int
        The smallest allowed position (1 keeps a task in execution at the head).

    Returns
    -------
    delta : array (c,)
        The added length [m] at the best position (``inf`` if no position is reachable).
    position : array of int (c,)
        The index in ``order`` at which the candidate would be inserted.
    """
    o = np.asarray(order, dtype=int)
    cand = np.asarray(candidates, dtype=int)
    n_pos = len(o) + 1
    # into[p, c]: from the node before position p to the candidate; out[p, c]: candidate onwards;
    # gone[p]: the edge that insertion at p replaces.
    into = np.vstack([start[cand][None, :], D[np.ix_(o, cand)]])
    out = np.vstack([D[np.ix_(cand, o)].T, np.zeros((1, cand.size))])
    gone = np.concatenate([[start[o[0]]] if o.size else [], D[o[:-1], o[1:]], [0.0]])
    with np.errstate(invalid="ignore"):
        delta = into + out - gone[:, None]
    delta = np.where(np.isnan(delta), np.inf, delta)
    delta[: min(first, n_pos)] = np.inf
    pos = np.argmin(delta, axis=0)
    return delta[pos, np.arange(cand.size)], pos


def two_opt(start: np.ndarray, D: np.ndarray, order: Sequence[int], *, first: int = 0) -> list[int]:
    """Improve an open route by segment reversals until none helps (first ``first`` stay fixed).

    Moves are priced on the symmetrized lengths ``(D + D.T) / 2``, because path lengths on a
    voxel map are symmetric up to discretization; a move is kept only if the exact length of the
    route drops, so the result is never longer than the input.
    """
    route = list(order)
    if len(route) - first < 2:
        return route
    n = D.shape[0]
    # Node n is the agent; W is symmetric with the agent as an extra node.
    W = np.zeros((n + 1, n + 1))
    W[:n, :n] = (D + D.T) / 2
    W[n, :n] = W[:n, n] = start
    W = np.where(np.isfinite(W), W, 1e18)
    best = route_length(start, D, route)
    improved = True
    while improved:
        improved = False
        p = np.array([n, *route])
        m = len(p)
        for i in range(first + 1, m - 1):
            j = np.arange(i + 1, m)
            nxt = np.append(p[j[:-1] + 1], -1)
            after = np.where(nxt >= 0, W[p[i], nxt] - W[p[j], nxt], 0.0)
            gain = W[p[i - 1], p[i]] - W[p[i - 1], p[j]] - after
            k = int(np.argmax(gain))
            if gain[k] > 1e-9:
                cand = p.tolist()
                cand[i : j[k] + 1] = cand[i : j[k] + 1][::-1]
                length = route_length(start, D, cand[1:])
                if length < best - 1e-9:
                    route, best, improved = cand[1:], length, True
                    break
    return route


def or_opt(
    start: np.ndarray, D: np.ndarray, order: Sequence[int], *, first: int = 0, max_segment: int = 3
) -> list[int]:
    """Improve an open route by moving segments of 1 to ``max_segment`` tasks, either way round.

    Each candidate segment is cut out and priced at every other place at once (numpy); the first
    move that shortens the exact route is taken, until none does.
    """
    route = list(order)
    best = route_length(start, D, route)
    improved = True
    while improved:
        improved = False
        for size in range(1, max_segment + 1):
            for i in range(first, len(route) - size + 1):
                seg = route[i : i + size]
                rest = route[:i] + route[i + size :]
                for piece in (seg, seg[::-1]) if size > 1 else (seg,):
                    cand = _best_segment_place(start, D, rest, piece, first)
                    if cand is not None:
                        length = route_length(start, D, cand)
                        if length < best - 1e-9:
                            route, best, improved = cand, length, True
                            break
                if improved:
                    break
            if improved:
                break
    return route


def _best_segment_place(
    start: np.ndarray, D: np.ndarray, rest: list[int], piece: list[int], first: int
) -> list[int] | None:
    """``rest`` with ``piece`` inserted where it adds least (positions >= ``first``)."""
    o = np.asarray(rest, dtype=int)
    a, b = piece[0], piece[-1]
    into = np.concatenate([[start[a]], D[o, a]])
    out = np.concatenate([D[b, o], [0.0]])
    gone = np.concatenate([[start[o[0]]] if o.size else [], D[o[:-1], o[1:]], [0.0]])
    with np.errstate(invalid="ignore"):
        delta = into + out - gone
    delta = np.where(np.isnan(delta), np.inf, delta)
    delta[: min(first, delta.size)] = np.inf
    p = int(np.argmin(delta))
    if not np.isfinite(delta[p]):
        return None
    return rest[:p] + piece + rest[p:]


def improve_route(
    start: np.ndarray, D: np.ndarray, order: Sequence[int], *, first: int = 0
) -> list[int]:
    """2-opt and or-opt in turn until neither shortens the route."""
    route = list(order)
    length = route_length(start, D, route)
    while True:
        route = or_opt(start, D, two_opt(start, D, route, first=first), first=first)
        new = route_length(start, D, route)
        if new >= length - 1e-9:
            return route
        length = new
