"""The queue search: every move prices what it does, and the search finds small optima.

The objective of a plan is recomputed here from its queues with plain Python loops, independently
of the numpy layouts the moves price on.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.allocation import search
from missionctl.allocation.fleet import PENALTY, Fleet, Layout, Plan
from missionctl.allocation.insertion import regret_insert


def make_fleet(seed: int, n_agents: int, n: int, *, home: bool, capped: bool) -> Fleet:
    """Random agents and tasks in the plane (lengths with asymmetric noise), some heads fixed."""
    rng = np.random.default_rng(seed)
    p = rng.uniform(0, 100, (n, 2))
    s = rng.uniform(0, 100, (n_agents, 2))
    h = rng.uniform(0, 100, (n_agents, 2))
    D = np.linalg.norm(p[:, None] - p[None], axis=2) * rng.uniform(1.0, 1.2, (n, n))
    np.fill_diagonal(D, 0.0)
    allowed = rng.uniform(size=(n_agents, n)) > 0.25
    allowed[0] = True
    fixed = (rng.uniform(size=n_agents) < 0.4).astype(int)
    return Fleet.make(
        np.linalg.norm(s[:, None] - p[None], axis=2),
        D,
        allowed=allowed,
        home=np.linalg.norm(p[None] - h[:, None], axis=2) if home else None,
        home_now=np.linalg.norm(s - h, axis=1) if home else None,
        speed=rng.uniform(1.0, 2.0, n_agents),
        scale=rng.uniform(0.5, 1.5, n_agents),
        dwell=rng.uniform(0.0, 10.0, n),
        fixed=fixed,
        ready=np.where(fixed == 1, rng.uniform(-5.0, 5.0, n_agents), 0.0),
        weight=0.0 if capped else 100.0,
        cap_s=90.0 if capped else math.inf,
    )


def objective(fl: Fleet, plan: Plan) -> float:
    """The plan objective, leg by leg."""
    finish, cost = [], 0.0
    for a, q in enumerate(plan):
        if not q:
            length = fl.home_now[a]
        else:
            length = fl.starts[a, q[0]] + fl.home[a, q[-1]]
            length += sum(fl.D[x, y] for x, y in itertools.pairwise(q))
        finish.append(fl.ready[a] + length / fl.speed[a] + sum(fl.dwell[t] for t in q))
        cost += length * fl.scale[a]
    over = sum(max(0.0, f - fl.cap_s) for f in finish)
    return fl.weight * max(finish) + cost + PENALTY * over


def first_plan(fl: Fleet) -> tuple[Fleet, Plan]:
    """Heads for the fixed agents (a task each may take, its own alone), then regret insertion.

    Returns the fleet with those heads (an agent left without a head is not fixed) and the plan.
    """
    plan: Plan = [[] for _ in range(fl.n_agents)]
    rest = list(range(fl.starts.shape[1]))
    allowed, fixed = fl.allowed.copy(), fl.fixed.copy()
    for a in range(fl.n_agents):
        head = next((t for t in rest if fl.allowed[a, t]), None) if fixed[a] else None
        if head is None:
            fixed[a] = 0
            continue
        plan[a].append(head)
        rest.remove(head)
        allowed[:, head] = False
        allowed[a, head] = True
    fl = Fleet.make(
        fl.starts, fl.D, allowed=allowed, home=fl.home, home_now=fl.home_now, speed=fl.speed,
        scale=fl.scale, dwell=fl.dwell, fixed=fixed, ready=np.where(fixed == 1, fl.ready, 0.0),
        weight=fl.weight, cap_s=fl.cap_s,
    )  # fmt: skip
    built, skipped = regret_insert(fl, plan, rest)
    assert not skipped
    return fl, built


def check_valid(fl: Fleet, before: Plan, after: Plan) -> None:
    assert sorted(t for q in after for t in q) == sorted(t for q in before for t in q)
    for a, q in enumerate(after):
        assert q[: fl.fixed[a]] == before[a][: fl.fixed[a]]
        assert all(fl.allowed[a, t] for t in q)


fleets = st.builds(
    make_fleet,
    seed=st.integers(0, 10_000),
    n_agents=st.integers(2, 5),
    n=st.integers(5, 14),
    home=st.booleans(),
    capped=st.booleans(),
)


@settings(max_examples=60, deadline=None)
@given(fleets)
def test_the_layout_and_the_objective_agree_with_a_leg_by_leg_sum(fl: Fleet) -> None:
    fl, plan = first_plan(fl)
    assert fl.objective(plan) == pytest.approx(objective(fl, plan), rel=1e-9)
    lay = Layout.of(fl, plan)
    assert lay.finish == pytest.approx(fl.finishes(plan))


@settings(max_examples=80, deadline=None)
@given(fleets, st.integers(0, 30))
def test_every_move_changes_the_objective_by_its_price(fl: Fleet, steps: int) -> None:
    fl, plan = first_plan(fl)
    # Walk a few steps down, checking every family's best move on the way.
    for _ in range(steps):
        lay = Layout.of(fl, plan)
        routes = search._Routes.of(fl, plan)
        found = [
            search._relocate(lay),
            search._relocate(lay, range(2, search.MAX_SEGMENT + 1)),
            search._swap(lay),
            search._two_opt_star(lay, routes),
            search._two_opt(lay, routes),
        ]
        moves = [m for m in found if m is not None]
        if not moves:
            break
        for move in moves:
            after = search._apply(lay, move)
            check_valid(fl, plan, after)
            change = objective(fl, after) - objective(fl, plan)
            assert move.gain < 0
            assert change == pytest.approx(move.gain, rel=1e-7, abs=1e-6), move
        plan = search._apply(lay, min(moves, key=lambda m: m.gain))


@settings(max_examples=40, deadline=None)
@given(fleets)
def test_descend_and_improve_never_worsen_a_plan(fl: Fleet) -> None:
    fl, plan = first_plan(fl)
    down = search.descend(fl, plan)
    check_valid(fl, plan, down)
    better, stats = search.improve(fl, plan, iterations=5)
    check_valid(fl, plan, better)
    assert objective(fl, better) <= objective(fl, down) + 1e-9 <= objective(fl, plan) + 2e-9
    assert stats.stopped in ("iterations", "converged")


def optimum(fl: Fleet) -> float:
    """Brute force: every assignment of the tasks, every order of each queue."""
    n = fl.starts.shape[1]
    best = math.inf
    for owner in itertools.product(range(fl.n_agents), repeat=n):
        if not all(fl.allowed[a, t] for t, a in enumerate(owner)):
            continue
        plan = []
        for a in range(fl.n_agents):
            mine = [t for t in range(n) if owner[t] == a]
            # A shorter route is an earlier finish and a lower cost: each queue's own best
            # order is the plan's.
            plan.append(
                list(min(itertools.permutations(mine), key=lambda q: fl.route_length(a, q)))
            )
        best = min(best, objective(fl, plan))
    return best


def small_fleet(seed: int, *, home: bool) -> Fleet:
    """3 agents and 6 tasks, nothing fixed and no time left to count: small enough to solve."""
    base = make_fleet(seed, 3, 6, home=home, capped=False)
    return Fleet.make(
        base.starts, base.D, allowed=base.allowed, home=base.home, home_now=base.home_now,
        speed=base.speed, scale=base.scale, dwell=base.dwell,
    )  # fmt: skip


@pytest.mark.parametrize("seed", range(10))
def test_improve_finds_the_optimum_of_small_fleets(seed: int) -> None:
    fl = small_fleet(seed, home=seed % 2 == 0)
    plan, _ = regret_insert(fl, [[], [], []], range(6))
    found, _ = search.improve(fl, plan, iterations=60)
    assert objective(fl, found) == pytest.approx(optimum(fl), rel=1e-9)


def test_regret_insertion_places_a_task_with_one_option_first() -> None:
    # Only agent 0 may take task 0; task 1 is cheaper for agent 0 (1 m) than for agent 1 (3 m);
    # nobody may take task 2. Cheapest first would give agent 0 both (done at 11 s); regret
    # places task 0 first, and task 1 then goes to agent 1 (done at 10 s).
    starts = np.array([[10.0, 1.0, 1.0], [np.inf, 3.0, 1.0]])
    D = np.array([[0.0, 10.0, 1.0], [10.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    allowed = np.isfinite(starts) & np.array([[True, True, False]] * 2)
    fl = Fleet.make(starts, D, allowed=allowed)
    plan, skipped = regret_insert(fl, [[], []], [1, 0, 2])
    assert (plan, skipped) == ([[0], [1]], [2])
    assert fl.makespan(plan) == 10.0
    greedy, _ = regret_insert(fl, [[], []], [1, 0], in_order=True)
    assert greedy == [[1, 0], []] and fl.makespan(greedy) == 11.0
