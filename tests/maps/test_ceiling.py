"""The flight ceiling: height above the floor, the voxels under a ceiling, and which one applies."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.maps import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    Labelling,
    VoxelMap,
    above_ceiling,
    default_ceiling_m,
    effective_ceiling_m,
    height_above_floor_m,
    under_ceiling,
)
from missionctl.maps.ceiling import ceiling_words
from missionctl.spec.model import Agent, CapabilityLibrary, MapSpec


def stepped_floor() -> VoxelMap:
    """10 x 4 x 12 voxels at 0.5 m: floor voxel k = 0 for x < 2.5 m, k = 4 (a 2 m step) beyond,
    a 1 m wide hole in the floor at x = 4.5-5 m (nothing below), unknown everywhere else."""
    state = np.full((10, 4, 12), UNKNOWN, dtype=np.uint8)
    state[:5, :, 0] = OCCUPIED
    state[5:, :, 4] = OCCUPIED
    state[9, :, 4] = UNKNOWN  # the hole
    state[:9, :, 5:9] = FREE
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


def test_height_above_floor_follows_the_floor_of_each_column() -> None:
    vm = stepped_floor()
    # Floor voxel centres at z = 0 and z = 2, their tops at 0.25 and 2.25 m.
    heights = height_above_floor_m(vm, [(1.0, 1.0, 3.0), (3.0, 1.0, 3.0), (3.0, 1.0, 2.6)])
    assert heights.tolist() == pytest.approx([2.75, 0.75, 0.35])
    assert math.isinf(height_above_floor_m(vm, [(4.5, 1.0, 3.0)])[0])  # over the hole
    # Inside the step's rock, the height counts from the rock below that voxel: none here.
    assert math.isinf(height_above_floor_m(vm, [(3.0, 1.0, 2.1)])[0])
    assert math.isnan(height_above_floor_m(vm, [(40.0, 1.0, 3.0)])[0])  # outside the map


def test_under_ceiling_counts_whole_voxels_above_the_floor_voxel() -> None:
    vm = stepped_floor()
    under = under_ceiling(vm, 1.0)  # two voxels above the floor voxel
    assert under[0, 0].nonzero()[0].tolist() == [1, 2]
    assert under[6, 0].nonzero()[0].tolist() == [5, 6]
    assert not under[9].any()  # the hole: no floor below within the ceiling
    # 1.2 m is applied as 1.0 m: a voxel is under it only if all of it is.
    assert np.array_equal(under_ceiling(vm, 1.2), under)
    assert under_ceiling(vm, None).all()
    assert not under.flags.writeable
    assert ceiling_words(vm, (1.0, 1.0, 3.0), 1.2) == (
        "above the flight ceiling (1.2 m above the floor, 1 m in whole voxels; 2.75 m here)"
    )
    assert ceiling_words(vm, (4.5, 1.0, 3.0), 1.0) == (
        "above the flight ceiling (1 m above the floor; no floor below it)"
    )


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(0.0, 4.2),
    z=st.floats(0.3, 5.7),
    ceiling=st.floats(0.5, 4.0),
)
def test_a_point_is_above_the_ceiling_iff_its_voxel_top_is(
    x: float, z: float, ceiling: float
) -> None:
    # Independent of the implementation: the floor is known, so the voxel top's height is too.
    vm = stepped_floor()
    floor_top = 0.25 if x < 2.25 else 2.25
    k = math.floor(z / 0.5 + 0.5)
    voxel_top = (k + 0.5) * 0.5
    expected = voxel_top - floor_top > math.floor(ceiling / 0.5 + 1e-9) * 0.5 + 1e-9
    if voxel_top <= floor_top:  # in or below the floor voxel: the rock below is elsewhere
        return
    assert bool(above_ceiling(vm, [(x, 1.0, z)], ceiling)[0]) == expected


def test_which_ceiling_applies() -> None:
    state = np.zeros((4, 4, 4), np.uint8)
    closed = VoxelMap(state, origin_m=(0, 0, 0), resolution_m=0.5)
    open_top = VoxelMap(
        state,
        origin_m=(0, 0, 0),
        resolution_m=0.5,
        labelling=Labelling("open-top", "", open_top_height_m=3.5),
    )
    library = CapabilityLibrary(name="lib", actions=())
    agent = Agent(name="a", library=library, start_m=(0, 0, 0), speed_mps=1.0)
    low = Agent(name="b", library=library, start_m=(0, 0, 0), speed_mps=1.0, ceiling_m=1.5)
    assert default_ceiling_m(closed) is None and default_ceiling_m(open_top) == 3.5
    assert effective_ceiling_m(closed, MapSpec(), agent) is None
    assert effective_ceiling_m(open_top, MapSpec(), agent) == 3.5
    assert effective_ceiling_m(open_top, MapSpec(ceiling_m=2.5), agent) == 2.5
    assert effective_ceiling_m(open_top, MapSpec(ceiling_m=2.5), low) == 1.5
    assert effective_ceiling_m(closed, None, low) == 1.5
