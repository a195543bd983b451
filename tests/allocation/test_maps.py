"""On generated maps, with the real planner: bids from cost-to-go fields, and bundle vs reactive."""

from __future__ import annotations

import math

import numpy as np
import pytest

from missionctl.allocation import (
    AgentState,
    EuclideanCostOracle,
    PlannerCostOracle,
    TaskState,
    make_policy,
    playout,
    run_round,
)
from missionctl.allocation.plan import planned_routes
from missionctl.maps import FREE, VoxelMap, generate_cave, generate_tunnels
from missionctl.planning import Planner
from missionctl.spec.model import AuctionSettings, RiskParams

CASES = [
    ("tunnels", 3, None, 3, 10),
    ("tunnels", 11, None, 3, 12),
    ("cave", 1, (60.0, 60.0, 12.0), 5, 15),
]


def free_points(vm: VoxelMap, rng: np.random.Generator, n: int) -> list[tuple[float, float, float]]:
    idx = np.argwhere(vm.state == FREE)
    pick = vm.index_to_world(idx[rng.choice(len(idx), n, replace=False)])
    return [(float(x), float(y), float(z)) for x, y, z in pick]


@pytest.fixture(scope="module", params=CASES, ids=lambda c: f"{c[0]}-{c[1]}")
def instance(
    request: pytest.FixtureRequest,
) -> tuple[list[AgentState], list[TaskState], PlannerCostOracle]:
    kind, seed, size, n_agents, n_tasks = request.param
    make = generate_tunnels if kind == "tunnels" else generate_cave
    vm = make(seed=seed, size_m=size)
    oracle = PlannerCostOracle(Planner(vm, RiskParams()))
    pts = free_points(vm, np.random.default_rng(seed), n_agents + n_tasks)
    agents = [AgentState(f"a{i}", pts[i]) for i in range(n_agents)]
    tasks = [TaskState(f"t{j}", pts[n_agents + j], dwell_s=5.0) for j in range(n_tasks)]
    return agents, tasks, oracle


def test_bundle_plans_less_distance_than_reactive_rounds(
    instance: tuple[list[AgentState], list[TaskState], PlannerCostOracle],
) -> None:
    agents, tasks, oracle = instance
    reactive = playout(agents, tasks, make_policy(AuctionSettings(policy="reactive")), oracle)
    assert reactive.unfinished == ()
    bundle = run_round(agents, tasks, make_policy(AuctionSettings(policy="bundle")), oracle)
    _, planned_m, _, _ = planned_routes(bundle, agents, tasks, oracle)
    assert bundle.unassigned == ()
    assert planned_m < reactive.distance_m
    # The bundle's own plan, played out with re-optimization each round, beats reactive on both
    # distance and makespan (the reference experiments' goal, here on planned values).
    replay = playout(agents, tasks, make_policy(AuctionSettings(policy="bundle")), oracle)
    assert replay.unfinished == ()
    assert replay.distance_m < reactive.distance_m and replay.makespan_s < reactive.makespan_s


def test_planner_bids_are_path_lengths_at_least_the_straight_line(
    instance: tuple[list[AgentState], list[TaskState], PlannerCostOracle],
) -> None:
    agents, tasks, oracle = instance
    result = run_round(agents, tasks, make_policy(AuctionSettings()), oracle)
    straight = np.array([[math.dist(a.position_m, t.location_m) for t in tasks] for a in agents])
    assert np.all(np.isfinite(result.lengths_m))
    assert np.all(result.lengths_m >= straight - 1e-6)
    assert oracle.agent_to_task(agents[0], tasks[0]) == pytest.approx(result.lengths_m[0, 0])


def test_points_in_rock_get_no_bid() -> None:
    vm = generate_tunnels(seed=7)
    oracle = PlannerCostOracle(Planner(vm, RiskParams()))
    inside = AgentState("a", (4.0, 30.0, 1.0))
    rock = TaskState("rock", (4.0, 1.0, 1.0))
    assert vm.state_at(rock.location_m) != FREE
    assert oracle.agent_to_task(inside, rock) == math.inf
    buried = AgentState("buried", rock.location_m)
    assert oracle.agent_to_task(buried, TaskState("ok", (30.0, 30.0, 2.0))) == math.inf


def test_playout_of_reactive_on_a_line() -> None:
    # One agent at 0, tasks at 10 and 4: reactive goes to the nearer (4) first, then 10.
    agents = [AgentState("a", (0.0, 0.0, 0.0), speed_mps=2.0)]
    tasks = [TaskState("far", (10.0, 0.0, 0.0), dwell_s=1.0), TaskState("near", (4.0, 0.0, 0.0))]
    result = playout(agents, tasks, make_policy(AuctionSettings()), EuclideanCostOracle())
    assert result.done == {"a": ("near", "far")}
    assert result.distance_m == 10.0
    assert result.makespan_s == 10.0 / 2.0 + 1.0
    assert result.rounds == 2  # at t = 0 and when "near" is done


def test_planner_oracle_follows_the_planner_cache_bound() -> None:
    vm = generate_tunnels(seed=7)
    planner = Planner(vm, RiskParams(), max_cached_fields=2)
    oracle = PlannerCostOracle(planner)
    agent = AgentState("a", (4.0, 30.0, 1.0))
    goals = [TaskState(f"g{x}", (x, 30.0, 2.0)) for x in (10.0, 20.0, 30.0)]
    first = [oracle.agent_to_task(agent, g) for g in goals]
    assert len(oracle._fields) == 2
    assert [oracle.agent_to_task(agent, g) for g in goals] == first
    oracle.clear_cache()
    assert len(oracle._fields) == 0
