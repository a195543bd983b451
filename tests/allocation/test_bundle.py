"""The queue policies from round to round: the incumbent, homes, and OR-Tools' model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from missionctl.allocation import (
    AgentState,
    EuclideanCostOracle,
    TaskState,
    make_policy,
    run_round,
    search,
)
from missionctl.allocation.fleet import Fleet
from missionctl.allocation.insertion import regret_insert
from missionctl.allocation.ortools_model import solve_routing
from missionctl.spec.model import AuctionSettings

from .helpers import line_agents, line_tasks
from .test_search import objective, optimum, small_fleet

EUCLID = EuclideanCostOracle()


def bundle(**kw: object) -> object:
    return make_policy(AuctionSettings(policy="bundle", **kw))  # type: ignore[arg-type]


def grid_tasks(n: int) -> list[TaskState]:
    rng = np.random.default_rng(3)
    return [
        TaskState(f"t{j}", (float(x), float(y), 0.0), dwell_s=5.0)
        for j, (x, y) in enumerate(rng.uniform(0, 60, (n, 2)))
    ]


def with_queues(agents: list[AgentState], awards: dict[str, tuple[str, ...]]) -> list[AgentState]:
    return [replace(a, queue=awards[a.name]) for a in agents]


def test_a_round_keeps_its_own_plan() -> None:
    agents = line_agents(0.0, 30.0, 60.0)
    tasks = grid_tasks(12)
    first = run_round(agents, tasks, bundle(), EUCLID)
    again = run_round(with_queues(agents, first.awards), tasks, bundle(), EUCLID)
    assert again.awards == first.awards


def test_a_clearly_worse_incumbent_is_replaced() -> None:
    agents = line_agents(0.0, 30.0, 60.0)
    tasks = grid_tasks(12)
    good = run_round(agents, tasks, bundle(), EUCLID)
    # Everything on one agent: the mission would end far later than the plan's.
    chained = {"a0": tuple(t.id for t in tasks), "a1": (), "a2": ()}
    fixed = run_round(with_queues(agents, chained), tasks, bundle(), EUCLID)
    assert fixed.awards != chained
    assert fixed.value == pytest.approx(good.value, rel=0.05)


@pytest.mark.parametrize(("far_m", "replaced"), [(10.5, False), (20.0, True)])
def test_an_incumbent_is_replaced_only_by_a_plan_better_by_the_threshold(
    far_m: float, replaced: bool
) -> None:
    # a0 holds both tasks in the wrong order: 0 -> far -> 10 instead of 0 -> 10 -> far. At
    # 10.5 m that costs 0.5 s, less than the threshold (3 s): the incumbent stays. At 20 m it
    # costs 10 s: it is replaced.
    agents = [AgentState("a0", (0.0, 0.0, 0.0), queue=("t1", "t0")), AgentState("a1", (99.0, 0, 0))]
    tasks = line_tasks(10.0, far_m)
    result = run_round(agents, tasks, bundle(), EUCLID)
    assert result.awards["a0"] == (("t0", "t1") if replaced else ("t1", "t0"))


def test_a_new_task_joins_the_incumbent_and_a_finished_one_leaves_it() -> None:
    agents = line_agents(0.0, 30.0, 60.0)
    tasks = grid_tasks(10)
    first = run_round(agents, tasks, bundle(), EUCLID)
    held = with_queues(agents, first.awards)
    done = first.awards["a1"][0] if first.awards["a1"] else first.awards["a0"][0]
    new = TaskState("new", (59.0, 1.0, 0.0), dwell_s=5.0)
    later = [t for t in tasks if t.id != done] + [new]
    result = run_round(held, later, bundle(), EUCLID)
    placed = {t: n for n, q in result.awards.items() for t in q}
    assert "new" in placed and done not in placed
    before = {t: n for n, q in first.awards.items() for t in q if t != done}
    # Nothing else moved between agents: the new task was inserted into the incumbent.
    assert {t: placed[t] for t in before} == before


def test_the_way_home_is_planned() -> None:
    # Both agents at x = 50, homes at 0 (a0) and 100 (a1), tasks at 40 and 60. Each takes the
    # task on its way home: both are home at 50 s, the makespan.
    agents = [
        AgentState("a0", (50.0, 0.0, 0.0), home_m=(0.0, 0.0, 0.0)),
        AgentState("a1", (50.0, 0.0, 0.0), home_m=(100.0, 0.0, 0.0)),
    ]
    tasks = line_tasks(60.0, 40.0)
    result = run_round(agents, tasks, bundle(), EUCLID)
    assert result.awards == {"a0": ("t1",), "a1": ("t0",)}
    assert result.value == pytest.approx(50.0)
    # Open routes end at the tasks: 10 s.
    open_routes = [replace(a, home_m=None) for a in agents]
    assert run_round(open_routes, tasks, bundle(), EUCLID).value == pytest.approx(10.0)


def test_the_time_left_of_a_task_in_execution_counts_instead_of_its_whole_dwell() -> None:
    # a0 dwells at t0 with 1 s left of a 50 s dwell; t1 is 3 m further. Counting the whole
    # dwell, a0 would be busy for 50 s and t1 would go to a1, 10 m away.
    agents = [
        AgentState("a0", (0.0, 0.0, 0.0), executing="t0", queue=("t0",), busy_s=1.0),
        AgentState("a1", (13.0, 0.0, 0.0)),
    ]
    tasks = [TaskState("t0", (0.0, 0.0, 0.0), dwell_s=50.0), TaskState("t1", (3.0, 0.0, 0.0))]
    assert run_round(agents, tasks, bundle(), EUCLID).awards == {"a0": ("t0", "t1"), "a1": ()}
    agents[0] = replace(agents[0], busy_s=None)
    assert run_round(agents, tasks, bundle(), EUCLID).awards == {"a0": ("t0",), "a1": ("t1",)}


@pytest.mark.parametrize("seed", range(3))
def test_or_tools_plans_within_the_capabilities_and_keeps_an_optimal_start(seed: int) -> None:
    fl = small_fleet(seed, home=seed % 2 == 1)
    # From its own first solution (OR-Tools may need seconds for the optimum of a makespan).
    own = solve_routing(fl, list(range(6)), initial=None, time_limit_s=0.3)
    assert own.solved
    assert sorted(t for q in own.plan for t in q) == list(range(6))
    assert all(fl.allowed[a, t] for a, q in enumerate(own.plan) for t in q)
    # From the optimum it stays there: the two models agree (up to OR-Tools' thousandths).
    best, _ = search.improve(fl, regret_insert(fl, [[], [], []], range(6))[0], iterations=60)
    assert objective(fl, best) == pytest.approx(optimum(fl), rel=1e-9)
    kept = solve_routing(fl, list(range(6)), initial=best, time_limit_s=0.3)
    assert objective(fl, kept.plan) == pytest.approx(objective(fl, best), rel=1e-5)


def test_or_tools_keeps_a_task_in_execution_first() -> None:
    fl = Fleet.make(
        np.array([[0.0, 1.0, 2.0], [9.0, 1.0, 2.0]]),
        np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 1.0], [2.0, 1.0, 0.0]]),
        allowed=np.array([[True, True, True], [False, True, True]]),
        fixed=[1, 0],
    )
    got = solve_routing(fl, [0, 1, 2], initial=None, time_limit_s=0.3, heads=[0, None])
    assert got.plan[0][0] == 0 and sorted(t for q in got.plan for t in q) == [0, 1, 2]


def test_routing_is_never_worse_than_bundle_in_a_round() -> None:
    agents = line_agents(0.0, 30.0, 60.0)
    tasks = grid_tasks(12)
    settings = AuctionSettings(policy="routing", plan_budget_ms=300.0)
    routed = run_round(agents, tasks, make_policy(settings), EUCLID)
    planned = run_round(agents, tasks, bundle(), EUCLID)
    assert routed.value <= planned.value + 1e-9
    assert sorted(t for q in routed.awards.values() for t in q) == sorted(t.id for t in tasks)
