"""Routes, insertion and Held-Karp: exact against brute force on small cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.allocation.baselines import tour_path
from missionctl.allocation.bundle import best_insertion
from missionctl.allocation.routes import (
    held_karp_path,
    improve_route,
    insertion_deltas,
    or_opt,
    route_length,
    two_opt,
)


@st.composite
def points(draw: st.DrawFn, lo: int = 1, hi: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """A start row and a task matrix from random points in the plane (asymmetric noise added)."""
    n = draw(st.integers(lo, hi))
    seed = draw(st.integers(0, 10_000))
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 50, (n + 1, 2))
    D = np.linalg.norm(p[:, None] - p[None], axis=2) * rng.uniform(1.0, 1.2, (n + 1, n + 1))
    np.fill_diagonal(D, 0.0)
    return D[0, 1:], D[1:, 1:]


def brute_path(start: np.ndarray, D: np.ndarray) -> float:
    return min(route_length(start, D, p) for p in itertools.permutations(range(len(start))))


@settings(max_examples=80, deadline=None)
@given(points())
def test_held_karp_equals_brute_force(instance: tuple[np.ndarray, np.ndarray]) -> None:
    start, D = instance
    order, cost = held_karp_path(start, D)
    assert sorted(order) == list(range(len(start)))
    assert cost == pytest.approx(route_length(start, D, order))
    assert cost == pytest.approx(brute_path(start, D))


@settings(max_examples=10, deadline=None)
@given(points(lo=13, hi=30))
def test_heuristic_tour_visits_every_task_once(instance: tuple[np.ndarray, np.ndarray]) -> None:
    start, D = instance
    order, cost = tour_path(start, D)
    assert sorted(order) == list(range(len(start)))
    assert cost == pytest.approx(route_length(start, D, order))
    # The heuristic starts from the nearest-neighbour tour among others and only improves.
    left, here, nn = set(range(len(start))), None, []
    while left:
        row = start if here is None else D[here]
        here = min(left, key=lambda j: row[j])
        nn.append(here)
        left.remove(here)
    assert cost <= route_length(start, D, nn) + 1e-9


@settings(max_examples=60, deadline=None)
@given(points(lo=2, hi=7), st.integers(0, 1))
def test_insertion_delta_is_the_best_place(
    instance: tuple[np.ndarray, np.ndarray], first: int
) -> None:
    start, D = instance
    order, new = list(range(len(start) - 1)), len(start) - 1
    delta, pos = insertion_deltas(start, D, order, np.array([new]), first=first)
    base = route_length(start, D, order)
    tries = [
        route_length(start, D, [*order[:p], new, *order[p:]]) - base
        for p in range(first, len(order) + 1)
    ]
    assert delta[0] == pytest.approx(min(tries))
    assert int(pos[0]) == first + int(np.argmin(tries))


@settings(max_examples=40, deadline=None)
@given(points(lo=3, hi=8))
def test_or_opt_and_improve_never_lengthen_and_keep_the_head(
    instance: tuple[np.ndarray, np.ndarray],
) -> None:
    start, D = instance
    order = list(range(len(start)))[::-1]
    for better in (or_opt(start, D, order, first=1), improve_route(start, D, order, first=1)):
        assert better[0] == order[0] and sorted(better) == sorted(order)
        assert route_length(start, D, better) <= route_length(start, D, order) + 1e-9


@settings(max_examples=40, deadline=None)
@given(points(lo=3, hi=8))
def test_two_opt_never_lengthens_and_keeps_the_head(
    instance: tuple[np.ndarray, np.ndarray],
) -> None:
    start, D = instance
    order = list(range(len(start)))[::-1]
    better = two_opt(start, D, order, first=1)
    assert better[0] == order[0] and sorted(better) == sorted(order)
    assert route_length(start, D, better) <= route_length(start, D, order) + 1e-9


def test_best_insertion_among_agents() -> None:
    # Two agents on a line; task 2 at x=12 fits between 10 and 20 in agent 1's queue... or after 10.
    xs = np.array([10.0, 20.0, 12.0])
    agents = np.array([0.0, 30.0])
    starts = np.abs(agents[:, None] - xs[None, :])
    D = np.abs(xs[:, None] - xs[None, :])
    got = best_insertion(starts, D, [[0], [1]], 2, np.ones(2))
    assert got is not None and (got.agent, got.position, got.delta_m) == (0, 1, 2.0)
    assert best_insertion(starts, D, [[0], [1]], 2, np.array([1.0, 1.0]), fixed=[1, 1]) == got


@settings(max_examples=80, deadline=None)
@given(st.integers(0, 10_000), st.integers(1, 5), st.integers(0, 12))
def test_best_insertion_equals_brute_force(seed: int, n_agents: int, n_held: int) -> None:
    rng = np.random.default_rng(seed)
    n = n_held + 1
    p = rng.uniform(0, 50, (n + n_agents, 2))
    dist = np.linalg.norm(p[:, None] - p[None], axis=2)
    starts, D = dist[n:, :n], dist[:n, :n]
    owner = rng.integers(0, n_agents, n_held)
    queues = [
        [int(t) for t in rng.permutation(np.flatnonzero(owner == a))] for a in range(n_agents)
    ]
    fixed = [int(rng.integers(0, 2)) if q else 0 for q in queues]
    scale = rng.uniform(0.5, 2.0, n_agents)
    got = best_insertion(starts, D, queues, n_held, scale, fixed=fixed)
    tries = [
        (
            (route_length(starts[a], D, [*q[:k], n_held, *q[k:]]) - route_length(starts[a], D, q))
            * scale[a],
            a,
            k,
        )
        for a, q in enumerate(queues)
        for k in range(fixed[a], len(q) + 1)
    ]
    bid, a, k = min(tries)
    assert got is not None
    assert got.delta_m * scale[got.agent] == pytest.approx(bid)
    assert (got.agent, got.position) == (a, k) or got.delta_m * scale[got.agent] == pytest.approx(
        tries[[t[1:] for t in tries].index((got.agent, got.position))][0]
    )
