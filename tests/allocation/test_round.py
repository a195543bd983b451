"""Round semantics: what is announced, who bids and how, and what a changed award means."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.allocation import (
    AgentState,
    EuclideanCostOracle,
    TaskState,
    make_policy,
    policy_names,
    run_round,
)
from missionctl.errors import AllocationError
from missionctl.spec.model import AuctionSettings

from .helpers import line_agents, line_tasks, matrix_oracle

EUCLID = EuclideanCostOracle()
#: Every registered policy (the registry is the one list; tests/allocation/test_registry.py).
POLICIES = policy_names()


def policy(name: str = "reactive", **kw: object) -> object:
    return make_policy(AuctionSettings(policy=name, **kw))  # type: ignore[arg-type]


def test_unknown_policy_is_named() -> None:
    with pytest.raises(AllocationError, match=r"unknown policy 'auction'; expected one of bundle"):
        make_policy(replace(AuctionSettings(), policy="auction"))


def test_task_in_execution_stays_and_is_not_announced() -> None:
    agents = line_agents(0.0, 9.0)
    agents[0] = replace(agents[0], executing="t0", queue=("t0",))
    tasks = line_tasks(10.0, 1.0)
    result = run_round(agents, tasks, policy(), EUCLID)
    assert result.announced == ("t1",)
    assert result.kept == {"a0": "t0"}
    # a0 keeps t0 although a1 is next to it; a0 does not bid, so t1 goes to a1.
    assert result.awards == {"a0": ("t0",), "a1": ("t1",)}
    assert math.isinf(result.bid("a0", "t1"))


def test_queued_but_not_started_task_is_taken_over_by_a_better_agent() -> None:
    agents = [
        AgentState("far", (0.0, 0.0, 0.0), queue=("t0",)),
        AgentState("near", (9.0, 0.0, 0.0)),
    ]
    result = run_round(agents, line_tasks(10.0), policy(), EUCLID)
    assert result.announced == ("t0",)
    assert result.awards == {"far": (), "near": ("t0",)}


def test_preempt_announces_tasks_in_execution_and_reports_halts() -> None:
    agents = [
        AgentState("slow", (0.0, 0.0, 0.0), executing="t0", queue=("t0",)),
        AgentState("close", (9.5, 0.0, 0.0)),
    ]
    result = run_round(agents, line_tasks(10.0), policy(), EUCLID, preempt=True)
    assert result.announced == ("t0",) and result.kept == {}
    assert result.awards == {"slow": (), "close": ("t0",)}
    assert result.preempted == {"slow": "t0"}


def test_executing_a_task_that_is_no_longer_open_is_ignored() -> None:
    agents = [AgentState("a", (0.0, 0.0, 0.0), executing="gone")]
    result = run_round(agents, line_tasks(3.0), policy(), EUCLID)
    assert result.awards == {"a": ("t0",)} and result.kept == {}


def test_capability_filters_bidders() -> None:
    agents = [
        AgentState("plain", (0.0, 0.0, 0.0)),
        AgentState("sniffer", (50.0, 0.0, 0.0), capabilities=frozenset({"gas_sensor"})),
    ]
    tasks = [TaskState("gas", (1.0, 0.0, 0.0), requires="gas_sensor")]
    for name in POLICIES:
        result = run_round(agents, tasks, policy(name), EUCLID)
        assert math.isinf(result.bid("plain", "gas")), name
        assert result.awards["sniffer"] == ("gas",), name


def test_time_bids_divide_by_speed_and_cost_scale_multiplies() -> None:
    agents = [
        AgentState("walker", (0.0, 0.0, 0.0), speed_mps=1.0),
        AgentState("racer", (-20.0, 0.0, 0.0), speed_mps=4.0),
        AgentState("dear", (5.0, 0.0, 0.0), cost_scale=10.0),
    ]
    tasks = line_tasks(10.0)
    by_time = run_round(agents, tasks, policy(bid="time"), EUCLID)
    assert by_time.bid("walker", "t0") == 10.0
    assert by_time.bid("racer", "t0") == 7.5
    assert by_time.bid("dear", "t0") == 50.0
    assert by_time.awards["racer"] == ("t0",)
    by_distance = run_round(agents, tasks, policy(bid="distance"), EUCLID)
    assert by_distance.awards["walker"] == ("t0",)


def test_unreachable_pairs_get_no_bid_and_no_crash() -> None:
    costs = np.full((3, 4), np.inf)
    agents, tasks, oracle = matrix_oracle(costs)
    for name in POLICIES:
        result = run_round(agents, tasks, policy(name), oracle)
        assert all(q == () for q in result.awards.values()), name
        assert result.unassigned == tuple(t.id for t in tasks)


def test_duplicates_and_double_execution_are_errors() -> None:
    agents = line_agents(0.0, 1.0)
    with pytest.raises(AllocationError, match="agent 'a0' appears twice in one round"):
        run_round([agents[0], agents[0]], line_tasks(1.0), policy(), EUCLID)
    with pytest.raises(AllocationError, match="task 't0' appears twice in one round"):
        run_round(agents, line_tasks(1.0, 2.0)[:1] * 2, policy(), EUCLID)
    both = [replace(a, executing="t0") for a in agents]
    with pytest.raises(AllocationError, match="task 't0' is executed by both 'a0' and 'a1'"):
        run_round(both, line_tasks(1.0), policy(), EUCLID)


@st.composite
def fleets(draw: st.DrawFn) -> tuple[list[AgentState], list[TaskState]]:
    coord = st.integers(-20, 20).map(float)
    n = draw(st.integers(1, 5))
    m = draw(st.integers(0, 9))
    caps = st.sampled_from([frozenset(), frozenset({"gas"})])
    agents = [
        AgentState(
            f"a{i}",
            (draw(coord), draw(coord), 0.0),
            capabilities=draw(caps),
            speed_mps=draw(st.sampled_from([1.0, 2.0])),
        )
        for i in range(n)
    ]
    tasks = [
        TaskState(
            f"t{j}", (draw(coord), draw(coord), 0.0), requires=draw(st.sampled_from([None, "gas"]))
        )
        for j in range(m)
    ]
    return agents, tasks


@settings(max_examples=60, deadline=None)
@given(fleets(), st.sampled_from(POLICIES), st.sampled_from(["distance", "time"]))
def test_no_task_twice_capabilities_respected_and_deterministic(
    fleet: tuple[list[AgentState], list[TaskState]], name: str, bid: str
) -> None:
    agents, tasks = fleet
    pol = policy(name, bid=bid)
    result = run_round(agents, tasks, pol, EUCLID)
    awarded = [t for q in result.awards.values() for t in q]
    assert len(awarded) == len(set(awarded))
    by_id = {t.id: t for t in tasks}
    for agent in agents:
        queue = result.awards[agent.name]
        if not pol.plans_queues:
            assert len(queue) <= 1
        for tid in queue:
            need = by_id[tid].requires
            assert need is None or need in agent.capabilities
    assert set(result.unassigned) == set(by_id) - set(awarded)
    if pol.deterministic:
        again = run_round(agents, tasks, policy(name, bid=bid), EUCLID)
        assert again.awards == result.awards and again.value == result.value


def test_local_bids_only_within_radius_but_never_orphans_a_task() -> None:
    agents = line_agents(0.0, 100.0)
    tasks = line_tasks(5.0, 60.0, 300.0)
    result = run_round(agents, tasks, policy("local", radius_m=10.0), EUCLID)
    assert result.bid("a0", "t0") == 5.0
    assert math.isinf(result.bid("a1", "t0"))
    # t1 and t2 are out of everyone's radius: each keeps its nearest agent as a bidder.
    assert result.bid("a1", "t1") == 40.0 and math.isinf(result.bid("a0", "t1"))
    assert result.bid("a1", "t2") == 200.0
    assert result.awards == {"a0": ("t0",), "a1": ("t1",)}


def test_local_k_nearest() -> None:
    agents = line_agents(0.0, 10.0)
    tasks = line_tasks(1.0, 2.0, 3.0, 9.5, 8.0)
    result = run_round(agents, tasks, policy("local", k_nearest=2), EUCLID)
    # t2 is nobody's 2-nearest, so its nearest agent a0 bids on it too.
    assert np.isfinite(result.bids).tolist() == [
        [True, True, True, False, False],
        [False, False, False, True, True],
    ]


def test_greedy_takes_the_nearest_pair_first() -> None:
    # Greedy gives a0 its nearest task t0 and leaves a1 with t1; the LIP does better overall.
    agents = line_agents(0.0, 4.0)
    tasks = line_tasks(1.5, -10.0)
    greedy = run_round(agents, tasks, policy("greedy"), EUCLID)
    assert greedy.awards == {"a0": ("t0",), "a1": ("t1",)}
    assert greedy.value == 1.5 + 14.0
    lip = run_round(agents, tasks, policy("reactive"), EUCLID)
    assert lip.awards == {"a0": ("t1",), "a1": ("t0",)}


def test_tour_gives_everything_to_one_agent_in_order() -> None:
    agents = line_agents(0.0, 100.0)
    tasks = line_tasks(30.0, 10.0, 20.0)
    result = run_round(agents, tasks, policy("tour"), EUCLID)
    assert result.awards == {"a0": ("t1", "t2", "t0"), "a1": ()}
    assert result.value == 30.0


def test_bundle_objectives_split_a_cluster_that_distance_alone_would_chain() -> None:
    # Two agents at the origin, four tasks in a cluster 10-13 m away, 5 s dwell each, open
    # routes. One agent chaining all four flies least (13 m) but finishes at 33 s; splitting
    # 2 + 2 ends at 23 s (the makespan plan) for 24 m.
    agents = line_agents(0.0, 0.0)
    tasks = line_tasks(10.0, 11.0, 12.0, 13.0, dwell_s=5.0)
    by_makespan = run_round(agents, tasks, policy("bundle", objective="makespan"), EUCLID)
    assert sorted(len(q) for q in by_makespan.awards.values()) == [2, 2]
    assert by_makespan.objective == "makespan" and by_makespan.value == 23.0
    # The distance objective may end 5 % after 23 s (24.15 s), so it cannot chain either: the
    # cheapest plan within it is the split {10, 11} + {12, 13}, 24 m.
    by_distance = run_round(agents, tasks, policy("bundle", objective="distance"), EUCLID)
    assert sorted(len(q) for q in by_distance.awards.values()) == [2, 2]
    assert by_distance.objective == "distance" and by_distance.value == 24.0


def test_bundle_keeps_the_task_in_execution_at_the_head() -> None:
    agents = [AgentState("a", (0.0, 0.0, 0.0), executing="t2", queue=("t2",))]
    tasks = line_tasks(1.0, 2.0, 50.0)
    result = run_round(agents, tasks, policy("bundle"), EUCLID)
    assert result.awards["a"][0] == "t2" and sorted(result.awards["a"]) == ["t0", "t1", "t2"]
    assert result.announced == ("t0", "t1")


def test_matrix_oracle_checks_its_labels() -> None:
    agents, tasks, oracle = matrix_oracle(np.array([[1.0, np.nan]]))
    assert oracle.agent_to_task(agents[0], tasks[0]) == 1.0
    assert math.isinf(oracle.agent_to_task(agents[0], tasks[1]))
    with pytest.raises(AllocationError, match="agent 'ghost' is not in the cost matrix"):
        oracle.agent_to_task(AgentState("ghost", (0.0, 0.0, 0.0)), tasks[0])
    with pytest.raises(AllocationError, match=r"agent_task matrix has shape \(1, 1\), expected"):
        type(oracle)(["a0"], ["t0", "t1"], np.zeros((1, 1)))
