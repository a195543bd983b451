"""The reference LIP: optimal against brute force, never raising on forbidden pairs, deterministic."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.allocation.assignment import profit_matrix, solve_assignment, solve_profit
from missionctl.allocation.local import solve_sparse_assignment
from missionctl.errors import AllocationError

INF = math.inf


@st.composite
def instances(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    n = draw(st.integers(1, 7))
    m = draw(st.integers(1, 7))
    cell = st.one_of(
        st.just(INF),
        st.just(0.0),
        st.integers(0, 60).map(float),
        st.floats(0.0, 200.0, allow_nan=False),
    )
    costs = np.array(draw(st.lists(cell, min_size=n * m, max_size=n * m))).reshape(n, m)
    prio = np.array(draw(st.lists(st.integers(0, 3).map(float), min_size=m, max_size=m)))
    weight = draw(st.sampled_from([0.0, 0.5, 10.0]))
    return costs, prio, weight


def brute_force(rho: np.ndarray) -> tuple[float, int]:
    """Exhaustive search over partial matchings: best profit, and most pairs among the optima."""
    n, m = rho.shape

    @cache
    def best(i: int, used: int) -> tuple[float, int]:
        if i == n:
            return 0.0, 0
        top = best(i + 1, used)
        for j in range(m):
            if not used >> j & 1 and math.isfinite(rho[i, j]):
                value, count = best(i + 1, used | 1 << j)
                cand = (value + rho[i, j], count + 1)
                if cand[0] > top[0] + 1e-9 or (abs(cand[0] - top[0]) <= 1e-9 and cand[1] > top[1]):
                    top = cand
        return top

    return best(0, 0)


@settings(max_examples=200, deadline=None)
@given(instances())
def test_reactive_equals_brute_force_optimum(
    instance: tuple[np.ndarray, np.ndarray, float],
) -> None:
    costs, prio, weight = instance
    rho = profit_matrix(costs, prio, weight)
    result = solve_assignment(costs, prio, weight)
    value, _ = brute_force(np.where(np.isnan(rho), -INF, rho))
    assert result.objective == pytest.approx(value, abs=1e-7)
    rows = [i for i, _ in result.pairs]
    cols = [j for _, j in result.pairs]
    assert len(set(rows)) == len(rows) and len(set(cols)) == len(cols)
    assert all(math.isfinite(costs[i, j]) for i, j in result.pairs)
    # Maximal: no idle agent and untaken task could still be paired (every profit is >= 1).
    free_rows = set(range(costs.shape[0])) - set(rows)
    free_cols = set(range(costs.shape[1])) - set(cols)
    assert not any(math.isfinite(costs[i, j]) for i in free_rows for j in free_cols)


@settings(max_examples=150, deadline=None)
@given(instances())
def test_sparse_solver_matches_dense(instance: tuple[np.ndarray, np.ndarray, float]) -> None:
    costs, prio, weight = instance
    dense = solve_assignment(costs, prio, weight)
    sparse = solve_sparse_assignment(costs, prio, weight)
    assert sparse.objective == pytest.approx(dense.objective, abs=1e-7)
    assert len({j for _, j in sparse.pairs}) == len(sparse.pairs)


@settings(max_examples=100, deadline=None)
@given(instances())
def test_cardinality_first_assigns_a_maximum_matching(
    instance: tuple[np.ndarray, np.ndarray, float],
) -> None:
    costs, _, _ = instance
    # With a profit of 1 per allowed pair, the brute-force optimum is the maximum matching size.
    most, _ = brute_force(np.where(np.isfinite(costs), 1.0, -INF))
    assert len(solve_assignment(costs, cardinality_first=True).pairs) == most


@settings(max_examples=50, deadline=None)
@given(instances())
def test_deterministic(instance: tuple[np.ndarray, np.ndarray, float]) -> None:
    costs, prio, weight = instance
    assert solve_assignment(costs, prio, weight) == solve_assignment(costs.copy(), prio, weight)


@pytest.mark.parametrize("shape", [(1, 1), (3, 5), (6, 2)])
def test_all_forbidden_gives_no_awards(shape: tuple[int, int]) -> None:
    result = solve_assignment(np.full(shape, INF))
    assert result.pairs == () and result.objective == 0.0
    assert solve_sparse_assignment(np.full(shape, INF)).pairs == ()


def test_empty_matrices() -> None:
    assert solve_assignment(np.zeros((0, 3))).pairs == ()
    assert solve_assignment(np.zeros((2, 0))).pairs == ()


def test_zero_cost_is_a_bid() -> None:
    assert solve_assignment([[0.0]]).pairs == ((0, 0),)
    assert solve_assignment([[0.0, 0.0], [0.0, INF]]).pairs == ((0, 1), (1, 0))


def test_profit_reverses_costs_and_adds_priority() -> None:
    rho = profit_matrix([[2.0, 10.0], [INF, 4.0]], [0.0, 2.0], 1.5)
    assert rho[0, 0] == 9.0 and rho[0, 1] == 1.0 + 3.0 and rho[1, 1] == 7.0 + 3.0
    assert np.isnan(rho[1, 0])


def test_reference_profit_can_leave_a_pairable_agent_idle() -> None:
    # Documented in docs/allocation.md: 5 (agent 0 takes task 0) beats 1 + 3 (both assigned).
    costs = [[0.0, 4.0], [2.0, INF]]
    assert solve_assignment(costs).pairs == ((0, 0),)
    assert solve_assignment(costs, cardinality_first=True).pairs == ((0, 1), (1, 0))


def test_priority_wins_a_contested_agent() -> None:
    # One agent, two tasks: the nearer wins without weight, the urgent one with it.
    costs = [[1.0, 3.0]]
    assert solve_assignment(costs, [0.0, 1.0], 0.0).pairs == ((0, 0),)
    assert solve_assignment(costs, [0.0, 1.0], 5.0).pairs == ((0, 1),)


def test_bad_matrices_raise_allocation_error() -> None:
    with pytest.raises(AllocationError, match="must be 2-D"):
        solve_assignment([1.0, 2.0])
    with pytest.raises(AllocationError, match="negative bid"):
        solve_assignment([[-1.0]])
    with pytest.raises(AllocationError, match="must be 2-D"):
        solve_profit([1.0])
