"""Map files that once took gigabytes, minutes or a traceback (issue 17, findings 5, 6 and 9):
each is refused at once with one exact message naming the file and what is wrong."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from missionctl.errors import MapError
from missionctl.maps import OCCUPIED, VoxelMap, sampling
from missionctl.maps.importers import import_map
from missionctl.spec.model import FreeSpaceSpec
from tests.maps.hostile_maps import HOSTILE_MAPS, PCD_HEADER, make, stl_of


@pytest.mark.parametrize("name", sorted(HOSTILE_MAPS))
def test_a_hostile_map_is_refused_with_its_message(name: str, tmp_path: Path) -> None:
    path, message, resolution_m = make(name, tmp_path)
    with pytest.raises(MapError) as refused:
        import_map(path, resolution_m=resolution_m)
    assert str(refused.value) == message


def test_a_2_km_triangle_is_sampled_a_bounded_chunk_at_a_time(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A 2 km strip 1 m wide: the old sampler gave it (2000 / 0.125)^2 / 2 = 128 M samples at
    # once. Now no call bins more than a chunk, and the voxels are those of one big chunk.
    path = stl_of(tmp_path / "strip.stl", [[[0, 0, 0], [2000, 0, 0], [2000, 1, 0]]])
    whole = import_map(path, resolution_m=0.5).state == OCCUPIED
    binned: list[int] = []
    real = sampling.segment_voxels

    def counting(starts, deltas, steps, shape):  # type: ignore[no-untyped-def]
        binned.append(int((steps + 1).sum()))
        return real(starts, deltas, steps, shape)

    monkeypatch.setattr(sampling, "CHUNK_POINTS", 2_000)
    monkeypatch.setattr(sampling, "segment_voxels", counting)
    chunked = import_map(path, resolution_m=0.5).state == OCCUPIED
    assert np.array_equal(chunked, whole)
    assert len(binned) > 10 and max(binned) <= 2_001
    assert whole.sum() >= 4_000  # the strip's whole length is there


def test_a_pcd_drops_its_nan_points_as_missing_returns(tmp_path: Path) -> None:
    path = tmp_path / "organized.pcd"
    path.write_text(PCD_HEADER.format(n=3) + "0 0 0\nnan nan nan\n2 2 2\n")
    vm = import_map(path, resolution_m=0.5)
    assert int((vm.state == OCCUPIED).sum()) == 2


def _npz(path: Path, **members: np.ndarray) -> Path:
    with zipfile.ZipFile(path, "w") as archive:
        for name, value in members.items():
            buffer = io.BytesIO()
            np.save(buffer, value)
            archive.writestr(f"{name}.npy", buffer.getvalue())
    return path


def test_an_npz_is_measured_from_its_headers(tmp_path: Path) -> None:
    small = {"origin": np.zeros(3), "resolution": np.float64(0.5)}
    # 13 M int64 voxels: within the voxel budget, but 8 bytes a voxel.
    wide = tmp_path / "wide.npz"
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<i8", "fortran_order": False, "shape": (500, 500, 52)}
    )
    with zipfile.ZipFile(wide, "w") as archive:
        archive.writestr("occupied.npy", header.getvalue())
    with pytest.raises(MapError) as refused:
        VoxelMap.load(wide)
    assert str(refused.value) == (
        f"{wide}: 'occupied' (500 x 500 x 52) holds int64 values, 8 bytes a voxel "
        "(104,000,000 bytes; limit 100,000,000); save it as bool"
    )
    label = _npz(
        tmp_path / "label.npz",
        occupied=np.zeros((2, 2, 2), bool),
        free=np.zeros((2, 2, 2), bool),
        labelling=np.zeros(300_000, dtype="<U1"),
        **small,
    )
    with pytest.raises(MapError) as refused:
        VoxelMap.load(label)
    assert str(refused.value) == (
        f"{label}: 'labelling' (300,000, <U1) holds 1,200,000 bytes, more than such a value "
        "can (limit 1,048,576): it is corrupt"
    )
    objects = _npz(tmp_path / "objects.npz", occupied=np.zeros((2, 2, 2), bool), **small)
    with zipfile.ZipFile(objects, "a") as archive:
        header = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            header, {"descr": "|O", "fortran_order": False, "shape": (2, 2, 2)}
        )
        archive.writestr("free.npy", header.getvalue())
    with pytest.raises(MapError) as refused:
        VoxelMap.load(objects)
    assert str(refused.value) == f"{objects}: 'free' holds object values, not numbers"
    # A map at the limit's side of the line still loads, int8 grids included.
    ok = _npz(
        tmp_path / "ok.npz",
        occupied=np.zeros((4, 4, 4), np.int8),
        free=np.ones((4, 4, 4), np.int8),
        **small,
    )
    assert VoxelMap.load(ok).counts()["free"] == 64


def test_an_allocation_open3d_cannot_make_is_reported_as_such(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # What pybind11 raises for a C++ std::bad_alloc; a header that passes the checks can still
    # hold more than the machine has.
    from missionctl.deps import require_open3d

    o3d = require_open3d()

    def bad_alloc(*args: object, **kwargs: object) -> None:
        raise MemoryError("std::bad_alloc")

    path = tmp_path / "big.pcd"
    path.write_text(PCD_HEADER.format(n=3) + "0 0 0\n1 1 1\n2 2 2\n")
    monkeypatch.setattr(o3d.io, "read_point_cloud", bad_alloc)
    with pytest.raises(MapError) as refused:
        import_map(path, resolution_m=0.5)
    assert str(refused.value) == (
        f"{path}: open3d ran out of memory reading the point cloud (std::bad_alloc): the file is "
        "corrupt, or more than this machine's memory holds"
    )


def test_a_padding_no_resolution_can_fit_names_the_gap_voxels(tmp_path: Path) -> None:
    path = tmp_path / "t.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(MapError) as refused:
        import_map(path, resolution_m=0.5, free_space=FreeSpaceSpec(gap_voxels=100_000))
    assert str(refused.value) == (
        f"{path}: with gap_voxels 100000 the grid's padding alone (100,002 voxels a side) has "
        "8e+15 voxels (limit 100,000,000); use fewer gap voxels (--gap-voxels, "
        "map.free_space.gap_voxels)"
    )
