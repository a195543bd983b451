"""Cost-to-go fields against a networkx Dijkstra on an independently built graph."""

from __future__ import annotations

import itertools
import math
import resource
import threading

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import distance_transform_edt

from missionctl.maps import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.planning import Planner
from missionctl.spec.model import RiskParams

from .conftest import random_map

risks = st.builds(
    RiskParams,
    radius_m=st.floats(0.0, 3.0),
    unknown_cost=st.floats(0.0, 20.0),
    distance_cost=st.floats(0.1, 3.0),
)


def reference_graph(vm: VoxelMap, risk: RiskParams) -> nx.Graph:
    """The graph of docs/planning.md, written voxel by voxel (slow, obviously right)."""
    state = vm.state
    d = distance_transform_edt(state != OCCUPIED, sampling=vm.resolution_m)
    if not (state == OCCUPIED).any():
        d = np.full(state.shape, np.inf)

    def k(v: tuple[int, int, int]) -> float:
        c_r = risk.unknown_cost / (d[v] + 1) if d[v] < risk.radius_m else 0.0
        return c_r + (risk.unknown_cost if state[v] == UNKNOWN else 0.0)

    g = nx.Graph()
    cells = [v for v in itertools.product(*map(range, state.shape)) if state[v] != OCCUPIED]
    g.add_nodes_from(cells)
    for v in cells:
        for o in itertools.product((-1, 0, 1), repeat=3):
            w = tuple(a + b for a, b in zip(v, o, strict=True))
            if o == (0, 0, 0) or not all(0 <= c < s for c, s in zip(w, state.shape, strict=True)):
                continue
            # No corner cutting: every voxel of the box the step spans must be open.
            box = itertools.product(*[(a, b) for a, b in zip(v, w, strict=True)])
            if any(state[u] == OCCUPIED for u in box):
                continue
            step = vm.resolution_m * math.sqrt(sum(abs(c) for c in o))
            g.add_edge(v, w, weight=step * (risk.distance_cost + (k(v) + k(w)) / 2))
    return g


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), risk=risks)
def test_field_equals_networkx_dijkstra(seed: int, risk: RiskParams) -> None:
    vm = random_map(seed)
    planner = Planner(vm, risk, unknown_reach_m=math.inf)
    free = np.argwhere(vm.state != OCCUPIED)
    goal = tuple(int(c) for c in free[seed % len(free)])
    field = planner.field(vm.index_to_world(goal))
    reference = nx.single_source_dijkstra_path_length(reference_graph(vm, risk), goal)
    got = {}
    for node, ijk in enumerate(planner.graph.coords):
        got[tuple(int(c) for c in ijk)] = float(field.cost[node])
    assert set(got) == {tuple(int(c) for c in v) for v in free}
    for v, cost in got.items():
        if v in reference:
            assert math.isclose(cost, reference[v], rel_tol=1e-5, abs_tol=1e-5), v
        else:
            assert math.isinf(cost), v


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), risk=risks)
def test_lengths_follow_the_least_cost_tree(seed: int, risk: RiskParams) -> None:
    vm = random_map(seed, (8, 7, 3))
    planner = Planner(vm, risk, unknown_reach_m=math.inf)
    graph = planner.graph
    goal = int(seed % graph.n_nodes)
    field = planner.field(vm.index_to_world(graph.coords[goal]))
    for v in range(graph.n_nodes):
        if not math.isfinite(field.cost[v]):
            assert math.isinf(field.length_m[v])
            continue
        walked = 0.0
        u = v
        while u != goal:  # the naive walk the vectorized pointer jumping replaces
            nxt = int(field.next_node[u])
            walked += vm.resolution_m * float(np.linalg.norm(graph.coords[nxt] - graph.coords[u]))
            u = nxt
        assert math.isclose(field.length_m[v], walked, rel_tol=1e-5, abs_tol=1e-5)
        straight = vm.resolution_m * float(np.linalg.norm(graph.coords[v] - graph.coords[goal]))
        assert field.length_m[v] >= straight - 1e-4


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), risk=risks)
def test_costs_are_symmetric(seed: int, risk: RiskParams) -> None:
    vm = random_map(seed)
    planner = Planner(vm, risk, unknown_reach_m=math.inf)
    coords = vm.index_to_world(planner.graph.coords)
    a, b = coords[seed % len(coords)], coords[(seed * 7 + 3) % len(coords)]
    ab = planner.costs(a[None, :], b)[0]
    ba = planner.costs(b[None, :], a)[0]
    assert (math.isinf(ab) and math.isinf(ba)) or math.isclose(ab, ba, rel_tol=1e-5)


def test_many_fields_from_a_process_pool_equal_those_computed_here() -> None:
    from missionctl.maps import generate_tunnels
    from missionctl.planning.field import POOL_MIN_FIELDS, compute_field, compute_fields

    graph = Planner(generate_tunnels(seed=7), RiskParams()).graph
    goals = list(range(0, graph.n_nodes, graph.n_nodes // POOL_MIN_FIELDS))[:POOL_MIN_FIELDS]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    pooled = compute_fields(graph, goals, workers=2)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if threading.active_count() == 1:  # the pool forks only a process without other threads
        assert after.ru_utime + after.ru_stime > before.ru_utime + before.ru_stime
    for goal, field in zip(goals, pooled, strict=True):
        here = compute_field(graph, goal)
        assert field.goal_node == goal
        assert np.array_equal(field.length_m, here.length_m, equal_nan=True)
        assert np.array_equal(field.step, here.step)


def test_a_planner_reaches_exactly_its_connected_region() -> None:
    # Two open boxes with rock between: a start in one reaches goals in it only.
    state = np.full((9, 4, 3), OCCUPIED, dtype=np.uint8)
    state[0:4], state[5:9] = FREE, FREE  # open on both sides of the wall at x = 4
    vm = VoxelMap(state=state, origin_m=(0.0, 0.0, 0.0), resolution_m=1.0)
    planner = Planner(vm, RiskParams())
    starts = np.array([[1.0, 1.0, 1.0], [7.0, 1.0, 1.0], [4.0, 1.0, 1.0]])
    assert planner.reachable(starts, (2.0, 2.0, 1.0)).tolist() == [True, False, False]
    assert np.isfinite(planner.lengths_m(starts[:2], (2.0, 2.0, 1.0))).tolist() == [True, False]
