"""Planner behaviour: paths avoid rock, lengths bound the straight line, bids, caching, errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.errors import NoPath
from missionctl.maps import FREE, OCCUPIED, UNKNOWN, VoxelMap, generate_cave, generate_tunnels
from missionctl.planning import Planner, segment_voxels
from missionctl.spec.model import RiskParams

from .conftest import random_map

TUNNELS = generate_tunnels(seed=7)
PLANNER = Planner(TUNNELS, RiskParams())
START = (4.0, 30.0, 1.0)


def dense_samples(waypoints: tuple[tuple[float, float, float], ...], step_m: float) -> np.ndarray:
    pts = np.asarray(waypoints)
    out = [pts[:1]]
    for a, b in itertools.pairwise(pts):
        n = max(2, int(np.linalg.norm(b - a) / step_m) + 2)
        out.append(a + np.linspace(0, 1, n)[:, None] * (b - a))
    return np.concatenate(out)


def touched_voxels(vm: VoxelMap, samples: np.ndarray) -> np.ndarray:
    """Voxels whose closed cube contains a sample (a point on a face counts for both sides)."""
    c = (samples - vm.origin_m) / vm.resolution_m + 0.5
    lo, hi = np.floor(c - 1e-9), np.floor(c + 1e-9)
    picks = itertools.product((0, 1), repeat=3)
    return np.concatenate([np.where(np.array(p, bool), hi, lo) for p in picks]).astype(int)


def assert_clear(vm: VoxelMap, planner: Planner, waypoints: tuple) -> None:
    samples = dense_samples(waypoints, vm.resolution_m / 20)
    cells = touched_voxels(vm, samples)
    assert np.all(vm.index_in_bounds(cells)), "path leaves the map"
    states = vm.state[tuple(cells.T)]
    assert not np.any(states == OCCUPIED), "path touches rock"
    assert np.all(planner.graph.node_of_index(cells) >= 0), "path enters untraversable space"


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000))
def test_paths_never_enter_occupied_voxels_on_random_maps(seed: int) -> None:
    vm = random_map(seed, (12, 10, 5), p_rock=0.3, p_unknown=0.1)
    planner = Planner(vm, RiskParams(radius_m=1.0), unknown_reach_m=math.inf)
    rng = np.random.default_rng(seed)
    nodes = rng.choice(planner.graph.n_nodes, 2)
    # Exact points anywhere inside the start and goal voxels, not only their centres.
    jitter = rng.uniform(-0.49, 0.49, (2, 3)) * vm.resolution_m
    a, b = vm.index_to_world(planner.graph.coords[nodes]) + jitter
    try:
        path = planner.path(a, b)
    except NoPath:
        assert math.isinf(planner.lengths_m(a[None, :], b)[0])
        return
    assert path.waypoints_m[0] == tuple(a) and path.waypoints_m[-1] == tuple(b)
    assert_clear(vm, planner, path.waypoints_m)
    assert path.flown_length_m >= float(np.linalg.norm(b - a)) - 1e-9


@pytest.mark.parametrize(
    "goal", [(30.0, 10.0, 2.0), (55.0, 50.0, 2.0), (80.0, 30.0, 2.0), (55.0, 10.0, 2.0)]
)
def test_tunnel_paths_are_clear_short_and_simplified(goal: tuple[float, float, float]) -> None:
    path = PLANNER.path(START, goal)
    assert_clear(TUNNELS, PLANNER, path.waypoints_m)
    straight = math.dist(START, goal)
    assert path.length_m >= straight
    assert path.flown_length_m >= straight
    # Drifts are straight: a handful of waypoints, not one per voxel.
    assert len(path.waypoints_m) <= 8
    assert path.length_m == pytest.approx(PLANNER.length_m(START, goal))
    assert path.cost == pytest.approx(PLANNER.cost(START, goal))


def test_shortcuts_keep_the_clearance_of_the_voxel_path() -> None:
    path = PLANNER.path(START, (55.0, 50.0, 2.0))
    graph = PLANNER.graph
    field = PLANNER.field((55.0, 50.0, 2.0))
    nodes = field.node_path(int(PLANNER.nodes_at(START)[0]))
    worst = float(graph.rate[nodes].max())
    pts = (np.asarray(path.waypoints_m) - TUNNELS.origin_m) / TUNNELS.resolution_m
    for a, b in itertools.pairwise(pts):
        cells = graph.node_of_index(segment_voxels(a, b))
        assert np.all(cells >= 0)
        assert graph.rate[cells].max() <= worst * (1 + 1e-6) + 1e-9


def test_costs_and_lengths_are_symmetric_in_the_tunnels() -> None:
    a, b = START, (80.0, 50.0, 2.0)
    assert PLANNER.cost(a, b) == pytest.approx(PLANNER.cost(b, a), rel=1e-5)
    assert PLANNER.length_m(a, b) == pytest.approx(PLANNER.length_m(b, a), rel=1e-3)


def test_lengths_m_is_one_lookup_per_start_and_inf_where_unreachable() -> None:
    starts = np.array([START, (4.0, 32.0, 1.0), (0.0, 0.0, 0.0), (-50.0, 0.0, 0.0)])
    lengths = PLANNER.lengths_m(starts, (30.0, 30.0, 2.0))
    assert np.all(np.isfinite(lengths[:2]))
    assert np.all(np.isinf(lengths[2:]))
    assert lengths[0] == pytest.approx(PLANNER.length_m(START, (30.0, 30.0, 2.0)))
    matrix = PLANNER.length_matrix_m(starts[:2], [(30.0, 30.0, 2.0), (55.0, 30.0, 2.0)])
    assert matrix.shape == (2, 2)
    assert matrix[0, 0] == pytest.approx(lengths[0])


def test_fields_are_cached_per_goal_voxel() -> None:
    planner = Planner(TUNNELS, RiskParams(), max_cached_fields=2)
    first = planner.field((30.0, 30.0, 2.0))
    assert planner.field((30.1, 29.9, 2.1)) is first  # same voxel
    planner.field((55.0, 30.0, 2.0))
    planner.field((80.0, 30.0, 2.0))
    assert planner.cached_fields == 2
    assert planner.field((30.0, 30.0, 2.0)) is not first  # evicted, recomputed
    assert first.nbytes == 5 * planner.graph.n_nodes  # float32 length + a one-byte step


def test_cave_paths_are_clear() -> None:
    cave = generate_cave(seed=3, size_m=(60, 60, 16))
    planner = Planner(cave, RiskParams())
    free = planner.graph.coords
    a, b = cave.index_to_world(free[0]), cave.index_to_world(free[-1])
    path = planner.path(a, b)
    assert_clear(cave, planner, path.waypoints_m)
    assert path.length_m >= math.dist(a, b)


# -- errors --------------------------------------------------------------------------------


def small_map() -> VoxelMap:
    state = np.full((10, 6, 4), OCCUPIED, np.uint8)
    state[1:4, 1:5, 1:3] = FREE  # room A
    state[6:9, 1:5, 1:3] = FREE  # room B, sealed off from A
    state[8, 5, 3] = UNKNOWN  # deep unknown, far from free space
    state[4, 2, 1] = UNKNOWN  # unknown next to room A
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=1.0)


def test_start_in_rock_names_the_point_and_the_nearest_free_voxel() -> None:
    planner = Planner(small_map(), RiskParams())
    with pytest.raises(NoPath) as err:
        planner.length_m((0.0, 2.0, 1.0), (2.0, 2.0, 1.0))
    assert str(err.value) == (
        "start (0.00, 2.00, 1.00) is inside rock, 1.0 m from free space; "
        "nearest free point (1.00, 2.00, 1.00)"
    )


def test_goal_outside_the_map_names_the_point_and_the_bounds() -> None:
    planner = Planner(small_map(), RiskParams())
    with pytest.raises(NoPath) as err:
        planner.path((2.0, 2.0, 1.0), (2.0, 2.0, -3.0))
    assert str(err.value) == (
        "goal (2.00, 2.00, -3.00) is outside the map (bounds (-0.50, -0.50, -0.50) to "
        "(9.50, 5.50, 3.50)), 4.0 m from free space; nearest free point (2.00, 2.00, 1.00)"
    )


def test_point_deep_in_unknown_space_is_an_error() -> None:
    planner = Planner(small_map(), RiskParams())
    with pytest.raises(NoPath) as err:
        planner.field((8.0, 5.0, 3.0))
    assert str(err.value) == (
        "goal (8.00, 5.00, 3.00) is in unknown space, 1.4 m from free space; "
        "nearest free point (8.00, 4.00, 2.00)"
    )
    # Unknown space next to free space is traversable, at the extra cost c_u.
    assert planner.length_m((4.0, 2.0, 1.0), (1.0, 2.0, 1.0)) == pytest.approx(3.0)


def test_unreachable_goal_is_no_path_not_an_infinite_bid() -> None:
    planner = Planner(small_map(), RiskParams())
    with pytest.raises(NoPath) as err:
        planner.length_m((2.0, 2.0, 1.0), (7.0, 2.0, 1.0))
    assert str(err.value) == (
        "no path from start (2.00, 2.00, 1.00) to goal (7.00, 2.00, 1.00): "
        "they lie in separate open regions of the map"
    )
    with pytest.raises(NoPath):
        planner.path((2.0, 2.0, 1.0), (7.0, 2.0, 1.0))
    assert math.isinf(planner.lengths_m(np.array([[2.0, 2.0, 1.0]]), (7.0, 2.0, 1.0))[0])


def test_non_finite_point_is_an_error() -> None:
    with pytest.raises(NoPath, match=r"^start \(nan, 2.00, 1.00\) is not a finite point$"):
        Planner(small_map()).length_m((math.nan, 2.0, 1.0), (2.0, 2.0, 1.0))


def test_start_and_goal_in_one_voxel() -> None:
    path = PLANNER.path(START, (4.1, 30.1, 1.1))
    assert path.waypoints_m == (START, (4.1, 30.1, 1.1))
    assert path.length_m == 0.0 and path.cost == 0.0
    assert path.flown_length_m == pytest.approx(math.sqrt(3) * 0.1)
    one_step = PLANNER.path(START, (4.5, 30.0, 1.0))
    assert one_step.length_m == pytest.approx(0.5)
