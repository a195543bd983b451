"""VoxelMap: coordinates, counts, npz round trip, the real maps in tests/data, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from missionctl.errors import MapError
from missionctl.maps import FREE, OCCUPIED, UNKNOWN, VoxelMap

states = arrays(np.uint8, st.tuples(*[st.integers(1, 6)] * 3), elements=st.integers(0, 2))
origins = st.tuples(*[st.floats(-100, 100)] * 3)
resolutions = st.sampled_from([0.1, 0.25, 0.5, 1.0])


@settings(max_examples=30, deadline=None)
@given(state=states, origin=origins, res=resolutions)
def test_npz_round_trip(
    tmp_path_factory: pytest.TempPathFactory,
    state: np.ndarray,
    origin: tuple[float, float, float],
    res: float,
) -> None:
    vm = VoxelMap(state, origin_m=origin, resolution_m=res)
    path = tmp_path_factory.mktemp("m") / "map.npz"
    vm.save(path)
    back = VoxelMap.load(path)
    assert np.array_equal(back.state, vm.state)
    assert np.array_equal(back.origin_m, vm.origin_m)
    assert back.resolution_m == vm.resolution_m
    assert back.counts() == vm.counts()


@settings(max_examples=50, deadline=None)
@given(state=states, origin=origins, res=resolutions, data=st.data())
def test_index_world_round_trip(
    state: np.ndarray, origin: tuple[float, float, float], res: float, data: st.DataObject
) -> None:
    vm = VoxelMap(state, origin_m=origin, resolution_m=res)
    ijk = np.array([data.draw(st.integers(0, n - 1)) for n in vm.shape])
    centre = vm.index_to_world(ijk)
    assert vm.world_to_index(centre).tolist() == ijk.tolist()
    # Anywhere inside the voxel's cube maps to the voxel.
    offset = np.array([data.draw(st.floats(-0.49, 0.49)) for _ in range(3)]) * res
    assert vm.world_to_index(centre + offset).tolist() == ijk.tolist()
    assert vm.contains(centre + offset)
    assert vm.is_free(centre) == (state[tuple(ijk)] == FREE)
    assert np.all(vm.bounds_min_m <= centre) and np.all(centre <= vm.bounds_max_m)


def test_bounds_contains_and_clamp() -> None:
    vm = VoxelMap(np.zeros((4, 3, 2), np.uint8), origin_m=(1.0, 2.0, 3.0), resolution_m=0.5)
    assert vm.bounds_min_m.tolist() == [0.75, 1.75, 2.75]
    assert vm.bounds_max_m.tolist() == [2.75, 3.25, 3.75]
    assert vm.contains((0.8, 1.8, 2.8)) and not vm.contains((0.7, 2.0, 3.0))
    assert vm.clamp_index([[-3, 1, 9]]).tolist() == [[0, 1, 1]]
    assert vm.state_at((0.0, 0.0, 0.0)) == -1


def test_nearest_free() -> None:
    state = np.full((5, 5, 1), OCCUPIED, np.uint8)
    state[4, 4, 0] = FREE
    vm = VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=1.0)
    centre, dist = vm.nearest_free((0.0, 0.0, 0.0))
    assert centre.tolist() == [4.0, 4.0, 0.0] and dist == pytest.approx(np.sqrt(32))


def test_nearest_free_of_a_point_too_far_for_a_squared_distance() -> None:
    # 1.3e154 squared overflows: the k-d tree then answers no index (it was an IndexError).
    state = np.full((4, 4, 4), OCCUPIED, dtype=np.uint8)
    state[1, 2, 1] = FREE
    grid = VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=1.0)
    centre, dist = grid.nearest_free((1.34e154, 2.0, 1.0))
    assert centre.tolist() == [1.0, 2.0, 1.0]
    assert dist == pytest.approx(1.34e154)


@pytest.mark.parametrize(
    ("name", "shape", "free", "occupied"),
    [
        ("cave_ltu/cave_world1_0p5m.npz", (168, 203, 68), 75_666, 57_177),
        ("mine_gm_kum/GM-KUM_0p5m.npz", (221, 73, 18), 8_251, 11_120),
    ],
)
def test_reads_the_reference_npz_maps(
    data_dir: Path, name: str, shape: tuple, free: int, occupied: int
) -> None:
    vm = VoxelMap.load(data_dir / name)
    assert vm.shape == shape
    assert vm.resolution_m == 0.5
    c = vm.counts()
    assert (c["free"], c["occupied"]) == (free, occupied)
    assert c["unknown"] == np.prod(shape) - free - occupied


def test_load_errors(tmp_path: Path) -> None:
    ones_2d = np.ones((2, 2), bool)
    with pytest.raises(MapError, match=r"^.*nowhere\.npz: map file not found$"):
        VoxelMap.load(tmp_path / "nowhere.npz")
    bad = tmp_path / "bad.npz"
    np.savez(bad, occupied=np.zeros((2, 2, 2), bool), origin=np.zeros(3))
    with pytest.raises(MapError) as err:
        VoxelMap.load(bad)
    assert str(err.value) == f"{bad}: not a voxel map; missing key(s) free, resolution"
    junk = tmp_path / "junk.npz"
    junk.write_text("not a zip")
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    cut = tmp_path / "cut.npz"
    VoxelMap(np.zeros((4, 4, 4)), origin_m=(0, 0, 0), resolution_m=1.0).save(cut)
    whole = cut.read_bytes()
    cut.write_bytes(whole[: len(whole) // 2])
    for path in (junk, empty, cut):
        with pytest.raises(MapError) as err:
            VoxelMap.load(path)
        assert str(err.value) == f"{path}: cannot read voxel map: not an .npz (zip) archive"
    flat = tmp_path / "flat.npz"
    np.savez(flat, occupied=ones_2d, free=~ones_2d, origin=np.zeros(3), resolution=0.5)
    with pytest.raises(MapError) as err:
        VoxelMap.load(flat)
    assert str(err.value) == f"{flat}: voxel map state must be 3-D, got shape (2, 2)"
    both = tmp_path / "both.npz"
    ones = np.ones((2, 2, 2), bool)
    np.savez(both, occupied=ones, free=ones, origin=np.zeros(3), resolution=0.5)
    with pytest.raises(MapError, match=r"8 voxels are both free and occupied$"):
        VoxelMap.load(both)


def test_save_error_names_the_file(tmp_path: Path) -> None:
    vm = VoxelMap(np.zeros((1, 1, 1)), origin_m=(0, 0, 0), resolution_m=1.0)
    out = tmp_path / "no" / "such" / "dir.npz"
    with pytest.raises(MapError) as err:
        vm.save(out)
    assert str(err.value) == f"{out}: cannot write voxel map: No such file or directory"
    other = tmp_path / "map.bin"
    with pytest.raises(MapError) as err:
        vm.save(other)
    assert str(err.value) == f"{other}: a voxel map is saved as .npz; name the file *.npz"
    assert not list(tmp_path.iterdir())


def test_constructor_errors() -> None:
    with pytest.raises(MapError, match=r"^voxel map state must be 3-D, got shape \(2, 2\)$"):
        VoxelMap(np.zeros((2, 2)), origin_m=(0, 0, 0), resolution_m=1.0)
    with pytest.raises(MapError, match=r"^voxel map state has value 7; allowed: 0, 1, 2$"):
        VoxelMap(np.full((1, 1, 1), 7), origin_m=(0, 0, 0), resolution_m=1.0)
    with pytest.raises(MapError, match=r"^voxel map origin_m must have 3 values, got \[0.0\]$"):
        VoxelMap(np.zeros((1, 1, 1)), origin_m=(0,), resolution_m=1.0)
    with pytest.raises(MapError, match=r"^voxel map resolution_m must be > 0, got 0$"):
        VoxelMap(np.zeros((1, 1, 1)), origin_m=(0, 0, 0), resolution_m=0)
    with pytest.raises(MapError) as err:
        VoxelMap(np.zeros((1, 1, 1)), origin_m=(0, 0, 0), resolution_m=float("inf"))
    assert str(err.value) == (
        "voxel map resolution_m and origin_m must be finite, got inf and [0.0, 0.0, 0.0]"
    )
    with pytest.raises(MapError, match=r"must be finite, got 1\.0 and \[0\.0, nan, 0\.0\]$"):
        VoxelMap(np.zeros((1, 1, 1)), origin_m=(0, float("nan"), 0), resolution_m=1.0)


def test_state_is_read_only() -> None:
    vm = VoxelMap(np.zeros((2, 2, 2), np.uint8), origin_m=(0, 0, 0), resolution_m=1.0)
    with pytest.raises(ValueError):
        vm.state[0, 0, 0] = UNKNOWN
