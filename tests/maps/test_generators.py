"""Generators: deterministic by seed, the tunnel skeleton is always open, caves are connected."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from missionctl.errors import MapError
from missionctl.maps import FREE, OCCUPIED, generate_cave, generate_tunnels, tunnel_skeleton


def test_tunnels_are_deterministic_by_seed() -> None:
    a = generate_tunnels(seed=3)
    assert np.array_equal(a.state, generate_tunnels(seed=3).state)
    assert not np.array_equal(a.state, generate_tunnels(seed=4).state)


@settings(max_examples=10, deadline=None)
@given(
    seed=st.integers(0, 2**31), size=st.sampled_from([(120, 60, 8), (200, 140, 10), (70, 40, 6)])
)
def test_tunnel_skeleton_is_open_for_every_seed(seed: int, size: tuple[int, int, int]) -> None:
    vm = generate_tunnels(seed=seed, size_m=size)
    for (ax, ay), (bx, by) in tunnel_skeleton(size):
        t = np.linspace(0, 1, 50)[:, None]
        for z in (1.0, 2.0, 3.0):
            pts = np.column_stack([ax + t * (bx - ax), ay + t * (by - ay), np.full_like(t, z)])
            assert np.all(vm.states_at(pts) == FREE)
    _labels, n = ndimage.label(vm.state == FREE)
    assert n == 1  # every drift joins the network


def test_tunnels_look_like_drifts() -> None:
    vm = generate_tunnels(seed=7)
    assert vm.shape == (240, 120, 16)
    free = vm.state == FREE
    # 4-5 m wide: across the main drift at x = 20 m, 9 to 11 free voxels.
    across = free[40, :, 4]
    assert 9 <= across.sum() <= 11
    # 3-4 m high above a floor at 0.5 m.
    column = free[40, 60, :]
    assert 6 <= column.sum() <= 8 and not column[:2].any()
    # Rock all round the edge of the map.
    assert (vm.state[[0, -1], :, :] == OCCUPIED).all()
    assert (vm.state[:, :, [0, -1]] == OCCUPIED).all()


def test_cave_is_deterministic_connected_and_enclosed() -> None:
    vm = generate_cave(seed=5, size_m=(60, 50, 20))
    assert np.array_equal(vm.state, generate_cave(seed=5, size_m=(60, 50, 20)).state)
    free = vm.state == FREE
    assert 0.02 < free.mean() < 0.6
    _, n = ndimage.label(free)
    assert n == 1
    for axis in range(3):
        assert not np.take(free, [0, -1], axis=axis).any()


@pytest.mark.parametrize("make", [generate_tunnels, generate_cave])
def test_size_limits(make) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(
        MapError, match=r"^generator size_m\[0\] = 500 m is out of range \(0, 400\] m$"
    ):
        make(seed=1, size_m=(500, 10, 10))
    with pytest.raises(MapError, match=r"^generator size_m must have 3 values, got \[1.0, 2.0\]$"):
        make(seed=1, size_m=(1, 2))
    for bad in (-1, math.nan, math.inf):
        with pytest.raises(
            MapError, match=rf"^generator resolution_m must be > 0 and finite, got {bad:g}$"
        ):
            make(seed=1, size_m=(10, 10, 10), resolution_m=bad)


@pytest.mark.parametrize("make", [generate_tunnels, generate_cave])
def test_the_voxel_budget_is_checked_before_the_grid_is_made(make) -> None:  # type: ignore[no-untyped-def]
    # Schema-valid sizes and resolutions that once took 5+ GB (issue 17, finding 5): refused
    # at once, with the resolution that would fit.
    with pytest.raises(MapError) as refused:
        make(seed=1, size_m=(10, 10, 5), resolution_m=0.01)
    assert str(refused.value) == (
        "generator: at 0.01 m the grid of size_m 10 x 10 x 5 m (1,000 x 1,000 x 500) would "
        "have 500,000,000 voxels (limit 100,000,000); use a coarser resolution (at least "
        "0.018 m) or a smaller size_m"
    )
    with pytest.raises(MapError) as refused:
        make(seed=1, size_m=(400, 400, 30), resolution_m=0.1)
    assert str(refused.value) == (
        "generator: at 0.1 m the grid of size_m 400 x 400 x 30 m (4,000 x 4,000 x 300) would "
        "have 4,800,000,000 voxels (limit 100,000,000); use a coarser resolution (at least "
        "0.37 m) or a smaller size_m"
    )
    with pytest.raises(MapError) as refused:
        make(seed=1, size_m=(10, 10, 10), resolution_m=1e-300)
    assert str(refused.value).endswith(
        "would have infinitely many voxels (limit 100,000,000); use a coarser resolution or a "
        "smaller size_m"
    )
    # A resolution as coarse as the map (1e308 once built a list of 1e306 cross-cuts).
    with pytest.raises(MapError) as refused:
        make(seed=1, size_m=(10, 20, 30), resolution_m=1.0e308)
    assert str(refused.value) == (
        "generator resolution_m = 1e+308 m leaves size_m[0] = 10 m fewer than 4 voxels; use a "
        "finer resolution (at most 2.5 m)"
    )
