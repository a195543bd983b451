"""The reference system's linear integer program, solved as a padded linear assignment.

The program (one round)::

    maximize   sum_kj rho[k, j] * x[k, j]
    subject to sum_k x[k, j] <= 1,  sum_j x[k, j] <= 1,  x in {0, 1}

with the profit ``rho[k, j] = (max_c - c[k, j] + 1) + w_priority * priority[j]``, where ``max_c``
is the largest finite bid of the round. The profit reverses the order of the costs and is at least
1 for every allowed pair (priorities are >= 0), so an optimum never leaves an agent and a task that
could be paired both idle. A cost of 0 (an agent already at the task) is an ordinary bid.

Forbidden pairs (``inf`` or ``nan`` cost: unreachable, missing capability) are never assigned and
never make the solver raise: every agent also gets an *idle* column of profit 0, so a complete
assignment of the rows always exists. ``scipy.optimize.linear_sum_assignment`` then solves the
relaxation exactly (the assignment polytope is integral) and deterministically.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from missionctl.errors import AllocationError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = ["Assignment", "profit_matrix", "solve_assignment", "solve_profit"]


@dataclass(frozen=True)
class Assignment:
    """The solution of one assignment: ``(row, col)`` pairs in row order and the total profit."""

    pairs: tuple[tuple[int, int], ...]
    objective: float


def _costs(costs: ArrayLike) -> NDArray[np.float64]:
    c = np.asarray(costs, dtype=float)
    if c.ndim != 2:
        raise AllocationError(f"cost matrix must be 2-D (agents x tasks), got shape {c.shape}")
    if np.any(c[np.isfinite(c)] < 0):
        raise AllocationError("cost matrix has a negative bid; bids are lengths or times >= 0")
    return c


def profit_matrix(
    costs: ArrayLike,
    priorities: ArrayLike | None = None,
    priority_weight: float = 0.0,
    *,
    max_cost: float | None = None,
) -> NDArray[np.float64]:
    """The reference profit ``(max_c - c + 1) + w * priority``; ``nan`` where forbidden.

    Parameters
    ----------
    costs : array (n_agents, n_tasks)
        Bids, ``inf``/``nan`` for forbidden pairs.
    priorities : array (n_tasks,), optional
        Task priorities (>= 0).
    priority_weight : float
        ``auction.priority_weight``.
    max_cost : float, optional
        ``max_c``; default the largest finite bid. Given when a matrix is a block of a larger
        round, so that its profits equal the whole round's.
    """
    c = _costs(costs)
    ok = np.isfinite(c)
    if max_cost is None:
        max_cost = float(c[ok].max()) if ok.any() else 0.0
    with np.errstate(invalid="ignore"):
        rho = (max_cost + 1.0) - c  # inf costs give -inf, nan stays nan
    rho[~ok] = np.nan
    if priorities is not None and priority_weight:
        p = np.asarray(priorities, dtype=float).reshape(1, c.shape[1])
        rho += priority_weight * p
    return rho


def solve_profit(profit: ArrayLike, *, cardinality_first: bool = False) -> Assignment:
    """Maximize total profit with at most one column per row and one row per column.

    ``nan`` or ``-inf`` entries are forbidden. Rows may stay unassigned (an idle column of profit
    0), so this never raises for a forbidden pattern. With ``cardinality_first`` the number of
    assigned rows is maximized first and the profit second; the reference program does not do
    this (see docs/allocation.md for an instance where they differ).

    Examples
    --------
    >>> solve_profit([[3.0, float("nan")], [float("nan"), float("nan")]]).pairs
    ((0, 0),)
    """
    from scipy.optimize import linear_sum_assignment

    rho = np.asarray(profit, dtype=float)
    if rho.ndim != 2:
        raise AllocationError(f"profit matrix must be 2-D, got shape {rho.shape}")
    n, m = rho.shape
    ok = np.isfinite(rho)
    if n == 0 or m == 0 or not ok.any():
        return Assignment((), 0.0)
    gain = np.where(ok, rho, 0.0)
    if cardinality_first:
        # A bonus larger than any total profit difference makes every extra pair worth more.
        gain = gain + np.where(ok, np.abs(gain[ok]).sum() + 1.0, 0.0)
    # Minimize -gain; n idle columns (cost 0) let every agent stay unassigned, so a complete
    # assignment always exists. A forbidden pair costs +1: more than going idle, which is always
    # possible, so an optimum never uses one (a finite value keeps scipy on its fast path).
    cost = np.zeros((n, m + n))
    np.negative(gain, out=cost[:, :m])
    cost[:, :m][~ok] = 1.0
    rows, cols = linear_sum_assignment(cost)
    pairs = tuple(
        (int(r), int(c)) for r, c in zip(rows, cols, strict=True) if c < m and gain[r, c] > 0
    )
    return Assignment(pairs, float(sum(rho[r, c] for r, c in pairs)))


def solve_assignment(
    costs: ArrayLike,
    priorities: ArrayLike | None = None,
    priority_weight: float = 0.0,
    *,
    max_cost: float | None = None,
    cardinality_first: bool = False,
) -> Assignment:
    """The reference LIP on a bid matrix: :func:`profit_matrix` then :func:`solve_profit`.

    Examples
    --------
    >>> inf = float("inf")
    >>> solve_assignment([[0.0, 4.0], [0.5, inf]]).pairs
    ((0, 1), (1, 0))
    """
    rho = profit_matrix(costs, priorities, priority_weight, max_cost=max_cost)
    return solve_profit(rho, cardinality_first=cardinality_first)
