"""Deterministic point placement for examples and experiments."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from missionctl.errors import MapError
from missionctl.maps import FREE, OCCUPIED, VoxelMap
from missionctl.maps.placement import largest_free_component, pick_starts, pick_task_points


def _two_rooms() -> VoxelMap:
    """A 12 x 6 x 4 m room with a rock floor, and a sealed 1-voxel pocket beside it."""
    state = np.full((30, 14, 10), OCCUPIED, dtype=np.uint8)
    state[1:25, 1:13, 1:9] = FREE
    state[27, 7, 5] = FREE
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


def test_largest_component_excludes_the_pocket() -> None:
    mask = largest_free_component(_two_rooms().state)
    assert mask.sum() == 24 * 12 * 8 and not mask[27, 7, 5]


def test_task_points_are_free_spread_and_reproducible() -> None:
    grid = _two_rooms()
    points = pick_task_points(grid, 6, seed=3, clearance_m=1.0)
    assert points == pick_task_points(grid, 6, seed=3, clearance_m=1.0)
    assert all(grid.is_free(p) for p in points)
    assert min(math.dist(a, b) for a, b in itertools.combinations(points, 2)) > 1.0


def test_starts_sit_on_the_floor_apart() -> None:
    grid = _two_rooms()
    starts = pick_starts(grid, 3, near_m=(6.0, 3.0, 0.5), spacing_m=2.0, headroom_m=2.0)
    assert all(s[2] == 0.5 and grid.is_free(s) for s in starts)
    assert min(math.dist(a, b) for a, b in itertools.combinations(starts, 2)) >= 2.0


def test_too_many_points_is_a_map_error() -> None:
    with pytest.raises(MapError, match="need 5000"):
        pick_task_points(_two_rooms(), 5000, seed=0, clearance_m=1.0)


def test_spread_from_taken_points_starts_at_the_farthest_and_keeps_away() -> None:
    from missionctl.maps.placement import spread

    line = np.array([[float(x), 0.0, 0.0] for x in range(11)])
    taken = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    # The middle is farthest from both ends; then the first of the points 2 m from everything
    # (2, 3, 7, 8), then the first of those still 2 m away (7).
    assert spread(line, 3, None, taken).tolist() == [5, 2, 7]
    assert 0 not in spread(line, 5, None, taken) and 10 not in spread(line, 5, None, taken)
