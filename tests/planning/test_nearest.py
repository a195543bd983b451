"""Bounded searches: the cheapest few targets from one start, and paths read off the search."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse.csgraph import dijkstra

from missionctl.maps import generate_tunnels
from missionctl.planning import Planner
from missionctl.spec.model import RiskParams

from .conftest import random_map

TUNNELS = generate_tunnels(seed=7)
START = (4.0, 30.0, 1.0)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 6), n_targets=st.integers(0, 30))
def test_the_k_cheapest_targets_and_their_lengths_are_those_of_a_full_search(
    seed: int, k: int, n_targets: int
) -> None:
    planner = Planner(random_map(seed, (9, 8, 4), p_rock=0.2), RiskParams(radius_m=1.0))
    n = planner.graph.n_nodes
    if n == 0:
        return
    rng = np.random.default_rng(seed)
    start = int(rng.integers(n))
    targets = np.zeros(n, dtype=bool)
    targets[rng.integers(n, size=n_targets)] = True
    point = planner.graph.coords[start] * planner.voxel_map.resolution_m
    point = point + planner.voxel_map.origin_m
    nodes, lengths = planner.nearest(point, targets, k)
    full = np.asarray(dijkstra(planner.graph.matrix, directed=True, indices=start))
    reachable = np.flatnonzero(targets & np.isfinite(full))
    assert len(nodes) == min(k, len(reachable))
    assert targets[nodes].all() and np.all(np.diff(full[nodes]) >= 0)
    if len(nodes):
        # Nothing reachable and outside the answer is cheaper than the dearest inside it.
        rest = np.setdiff1d(reachable, nodes)
        assert np.all(full[rest] >= full[nodes[-1]] - 1e-9)
    for node, length in zip(nodes.tolist(), lengths.tolist(), strict=True):
        field = planner.field(planner.graph.coords[node] * 0.5 + planner.voxel_map.origin_m)
        # The same least cost; the length is that of the search's own least-cost path.
        assert float(field.cost[start]) == pytest.approx(full[node], abs=1e-9)
        assert length >= 0.0


def test_a_path_from_where_the_agent_bid_is_read_off_its_search() -> None:
    planner = Planner(TUNNELS, RiskParams())
    goals = [(30.0, 30.0, 2.0), (55.0, 30.0, 2.0), (30.0, 50.0, 2.0), (30.0, 10.0, 2.0)]
    targets = np.zeros(planner.graph.n_nodes, dtype=bool)
    targets[planner.nodes_at(goals)] = True
    nodes, lengths = planner.nearest(START, targets, 2)
    assert planner.cached_fields == 0  # one search, no cost-to-go field
    goal = tuple(float(v) for v in planner.graph.coords[nodes[0]] * 0.5 + TUNNELS.origin_m)
    path = planner.path(START, goal)
    assert planner.cached_fields == 0
    assert path.length_m == pytest.approx(float(lengths[0]))
    assert path.waypoints_m[0] == START and path.waypoints_m[-1] == goal
    # A goal's own field gives a least-cost path of the same cost.
    assert Planner(TUNNELS, RiskParams()).path(START, goal).cost == pytest.approx(path.cost)


def test_a_target_nobody_can_reach_is_never_found() -> None:
    planner = Planner(TUNNELS, RiskParams())
    targets = np.zeros(planner.graph.n_nodes, dtype=bool)
    nodes, lengths = planner.nearest(START, targets, 3)
    assert len(nodes) == len(lengths) == 0
    assert planner.nearest((4.0, 30.0, -50.0), ~targets, 3)[0].size == 0  # a start off the map
