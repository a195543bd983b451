"""Open routes over a length matrix: cost, best insertion and 2-opt, vectorized with numpy.

A route starts at an agent (a row ``start`` of lengths from the agent to every task) and visits
tasks in ``order`` (indices into the length matrix ``D``); it does not return. These are shared by
the ``bundle`` and ``tour`` policies, the playout estimate and ``missionctl plan``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["insertion_deltas", "route_legs", "route_length", "two_opt"]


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
