"""``query_point``: state, clearance, floor and nearest free point of one point."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from missionctl.maps import VoxelMap, clearance_m, generate_tunnels, query_point
from missionctl.maps.query import voxel_clearance_m
from tests.maps.test_diagnosis import ROOM


def test_a_free_point() -> None:
    q = query_point(ROOM, (2.0, 2.0, 1.9))
    assert q.to_json() == {
        "point_m": [2.0, 2.0, 1.9],
        "voxel": [4, 4, 4],
        "state": "free",
        "clearance_m": 2.0,  # voxel centres: the floor 4 voxels below, the walls 4 away
        "floor_z_m": 0.25,
        "height_above_floor_m": 1.65,
        "nearest_free_m": [2.0, 2.0, 2.0],
        "nearest_free_distance_m": 0.1,
        "ceiling_m": None,
        "usable": True,
        "problem": None,
    }


def test_a_point_in_the_pillar_and_one_outside() -> None:
    q = query_point(ROOM, (5.0, 4.5, 1.5)).to_json()
    assert (q["state"], q["usable"], q["clearance_m"], q["floor_z_m"]) == (
        "unknown",
        False,
        0.5,
        0.25,
    )
    assert q["problem"].startswith("(5.00, 4.50, 1.50) is inside rock, 1.0 m from free space")
    out = query_point(ROOM, (20.0, 2.0, 1.0)).to_json()
    assert (out["state"], out["voxel"], out["clearance_m"], out["floor_z_m"]) == (
        "outside",
        None,
        None,
        None,
    )
    assert out["nearest_free_m"] == [9.0, 2.0, 1.0]


def test_no_rock_anywhere_is_null_clearance_in_json() -> None:
    air = VoxelMap(np.zeros((5, 5, 5), np.uint8), origin_m=(0, 0, 0), resolution_m=1.0)
    q = query_point(air, (2.0, 2.0, 2.0))
    assert q.clearance_m == math.inf and q.to_json()["clearance_m"] is None
    assert q.floor_z_m is None and q.height_above_floor_m is None


@settings(max_examples=40, deadline=None)
@given(
    state=arrays(
        np.uint8, st.tuples(*[st.integers(1, 40)] * 3), elements=st.sampled_from([0, 0, 0, 1, 2])
    ),
    data=st.data(),
)
def test_clearance_of_one_voxel_is_the_maps_clearance(
    state: np.ndarray, data: st.DataObject
) -> None:
    vm = VoxelMap(state, origin_m=(0, 0, 0), resolution_m=0.5)
    ijk = [data.draw(st.integers(0, n - 1)) for n in state.shape]
    # clearance_m is scipy's exact Euclidean distance transform over the whole map.
    assert voxel_clearance_m(vm, ijk) == np.float32(clearance_m(vm)[tuple(ijk)]) or (
        math.isinf(voxel_clearance_m(vm, ijk)) and math.isinf(clearance_m(vm)[tuple(ijk)])
    )


def test_generated_tunnels_floor() -> None:
    vm = generate_tunnels(seed=7)
    q = query_point(vm, (30.0, 30.0, 2.0))
    assert q.state == "free" and q.floor_z_m == 0.75  # rock voxels centred at z = 0.5 m


def test_under_a_ceiling_the_nearest_free_point_is_under_it() -> None:
    q = query_point(ROOM, (2.0, 2.0, 2.0), ceiling_m=1.0).to_json()
    assert (q["state"], q["ceiling_m"], q["nearest_free_m"]) == ("free", 1.0, [2.0, 2.0, 1.0])
    assert q["problem"] == (
        "(2.00, 2.00, 2.00) is above the flight ceiling (1 m above the floor; 1.75 m here), "
        "1.0 m from free space; nearest free point (2.00, 2.00, 1.00)"
    )
