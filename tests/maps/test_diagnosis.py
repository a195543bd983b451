"""Why a point cannot be used: every cause in its exact words, and properties on random maps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from missionctl.maps import FREE, OCCUPIED, UNKNOWN, VoxelMap, diagnose, diagnose_points


def scanned_room() -> VoxelMap:
    """A 10 x 10 m room as a scan sees it: surfaces one voxel thick, no roof, and a pillar.

    Free space reaches z = 3 m; above it the scan saw nothing (unknown). The pillar's shell is
    rock and its inside unknown; the shell stops below the top of the map, so the inside joins
    the unknown space above, as it would in an open-top scan.
    """
    state = np.full((20, 20, 10), UNKNOWN, dtype=np.uint8)
    state[1:19, 1:19, 1:7] = FREE
    state[:, :, 0] = OCCUPIED
    state[[0, 19], :, :] = OCCUPIED
    state[:, [0, 19], :] = OCCUPIED
    state[8:13, 8:12, 1:9] = OCCUPIED  # the pillar, 5 x 4 voxels
    state[9:12, 9:11, 1:10] = UNKNOWN  # its unseen inside, open at the top
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


ROOM = scanned_room()


@pytest.mark.parametrize(
    ("point", "message"),
    [
        (
            (0.0, 2.0, 1.0),
            "(0.00, 2.00, 1.00) is inside rock, 0.5 m from free space; "
            "nearest free point (0.50, 2.00, 1.00)",
        ),
        (
            (5.0, 4.5, 1.5),  # inside the pillar: unknown in the map, rock in the mine
            "(5.00, 4.50, 1.50) is inside rock, 1.0 m from free space; "
            "nearest free point (5.00, 3.50, 1.50)",
        ),
        (
            (2.0, 2.0, 4.0),  # above the scanned volume, in plain view of free space
            "(2.00, 2.00, 4.00) is in unknown space, 1.0 m from free space; "
            "nearest free point (2.00, 2.00, 3.00)",
        ),
        (
            (2.0, 2.0, -3.0),
            "(2.00, 2.00, -3.00) is outside the map (bounds (-0.25, -0.25, -0.25) to "
            "(9.75, 9.75, 4.75)), 3.5 m from free space; nearest free point (2.00, 2.00, 0.50)",
        ),
        ((math.nan, 2.0, 1.0), "(nan, 2.00, 1.00) is not a finite point"),
    ],
)
def test_each_cause_in_its_words(point: tuple[float, float, float], message: str) -> None:
    problem = diagnose(ROOM, point)
    assert problem is not None and problem.message() == message == str(problem)


def test_a_free_point_has_no_problem() -> None:
    assert diagnose(ROOM, (2.0, 2.0, 1.5)) is None


def test_a_map_without_free_space() -> None:
    rock = VoxelMap(np.ones((4, 4, 4), np.uint8), origin_m=(0, 0, 0), resolution_m=1.0)
    problem = diagnose(rock, (1.0, 1.0, 1.0))
    assert problem is not None
    assert problem.message() == "(1.00, 1.00, 1.00) is inside rock; the map has no free space"


states = arrays(np.uint8, st.tuples(*[st.integers(2, 7)] * 3), elements=st.integers(0, 2))


@settings(max_examples=60, deadline=None)
@given(state=states, data=st.data())
def test_diagnosis_agrees_with_the_voxel_and_a_brute_force_nearest(
    state: np.ndarray, data: st.DataObject
) -> None:
    vm = VoxelMap(state, origin_m=(1.0, -2.0, 0.5), resolution_m=0.5)
    lo, hi = vm.bounds_min_m - 1.0, vm.bounds_max_m + 1.0
    points = np.array(
        [[data.draw(st.floats(float(lo[a]), float(hi[a]))) for a in range(3)] for _ in range(6)]
    )
    problems = diagnose_points(vm, points)
    free_centres = vm.index_to_world(np.argwhere(state == FREE))
    for p, problem in zip(points, problems, strict=True):
        ijk = np.floor((p - vm.origin_m) / 0.5 + 0.5).astype(int)
        inside = bool(np.all((ijk >= 0) & (ijk < state.shape)))
        free = inside and state[tuple(ijk)] == FREE
        assert (problem is None) == free
        if problem is None:
            continue
        if not inside:
            assert problem.cause == "outside"
        elif state[tuple(ijk)] == OCCUPIED:
            assert problem.cause == "rock"
        else:
            assert problem.cause in ("rock", "unknown")
        if len(free_centres) == 0:
            assert problem.nearest_free_m is None
            continue
        best = float(np.min(np.linalg.norm(free_centres - p, axis=1)))
        assert problem.distance_m == pytest.approx(best)
        assert vm.is_free(problem.nearest_free_m)


def test_above_the_ceiling_and_one_ceiling_per_point() -> None:
    # Free at z = 2 m, 1.75 m above the floor's top at 0.25 m: above a 1 m ceiling, not a 2 m one.
    point = (2.0, 2.0, 2.0)
    problem = diagnose(ROOM, point, ceiling_m=1.0)
    assert problem is not None and problem.cause == "ceiling"
    assert problem.message() == (
        "(2.00, 2.00, 2.00) is above the flight ceiling (1 m above the floor; 1.75 m here), "
        "1.0 m from free space; nearest free point (2.00, 2.00, 1.00)"
    )
    assert diagnose(ROOM, point, ceiling_m=2.0) is None
    assert [p is None for p in diagnose_points(ROOM, [point, point], ceiling_m=[1.0, None])] == [
        False,
        True,
    ]
    # Rock comes first: a point in the wall is in rock, whatever the ceiling.
    wall = diagnose(ROOM, (0.0, 2.0, 4.0), ceiling_m=1.0)
    assert wall is not None and wall.cause == "rock"
