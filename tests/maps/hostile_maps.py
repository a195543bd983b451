"""Hostile map files, crafted in a few bytes (issue 17): each once cost gigabytes, minutes or a
traceback. The map tests assert each one's exact error; ``tests/hostile`` runs the same files
through ``missionctl map import`` and ``map info`` under 2 GB of address space.

Every maker writes its file and returns the path and the message the file must give (``{path}``
stands for the file's path, ``{size}`` for its size in bytes).
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from tests.maps.scans import write_stl

BT_HEADER = "# Octomap OcTree binary file\nid OcTree\nsize {size}\nres {res}\ndata\n"
#: A ``.bt`` record: the 2-bit codes of a node's 8 children (3 inner, 2 occupied, 1 free leaf).
INNER_FIRST = b"\x03\x00"  # child 0 an inner node, the others empty
OCCUPIED_FIRST = b"\x02\x00"  # child 0 an occupied leaf
ALL_INNER = b"\xff\xff"
ALL_FREE_LEAVES = b"\x55\x55"


def bt_deep_leaf(path: Path) -> tuple[Path, str]:
    """A 74-byte ``.bt``: one occupied leaf at depth 7, a cube of 512 voxels a side at 0.1 m.
    (Expanded at the tree's resolution, it once took 6 GB of index arrays.)"""
    path.write_bytes(BT_HEADER.format(size=8, res=0.1).encode() + INNER_FIRST * 6 + OCCUPIED_FIRST)
    return path, (
        "{path}: at 0.1 m the OctoMap's grid (512 x 512 x 512) would have 134,217,728 voxels "
        "(limit 100,000,000); use a coarser resolution (at least 0.12 m)"
    )


def bt_open_slots(path: Path, inner: int = 2_000) -> tuple[Path, str]:
    """A ``.bt`` of ``inner`` records whose eight children are all inner nodes, then the
    records that close every slot they opened: a tree ``inner`` levels deep, whose open slots
    grow by 7 a record (the old parser made one pass over the tree per open slot: 320 KB took
    118 s)."""
    records = ALL_INNER * inner + ALL_FREE_LEAVES * (7 * inner + 1)
    path.write_bytes(BT_HEADER.format(size=8 * inner, res=0.1).encode() + records)
    return path, "{path}: OctoMap tree data is corrupt: the tree is deeper than 16 levels"


def _write_small_members(archive: zipfile.ZipFile) -> None:
    """The ``free``, ``origin`` and ``resolution`` of a 2 x 2 x 2 map."""
    small = {"free": np.zeros((2, 2, 2), bool), "origin": np.zeros(3), "resolution": 0.5}
    for name, value in small.items():
        buffer = io.BytesIO()
        np.save(buffer, np.asarray(value))
        archive.writestr(f"{name}.npy", buffer.getvalue())


def npz_lying_header(path: Path) -> tuple[Path, str]:
    """An ``.npz`` whose ``occupied`` header declares 20,000^3 booleans (8 TB) over a few bytes."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "|b1", "fortran_order": False, "shape": (20_000, 20_000, 20_000)}
    )
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("occupied.npy", b"\x93NUMPY\x01\x00" + header.getvalue()[8:] + bytes(64))
        _write_small_members(archive)
    return path, (
        "{path}: 'occupied' (20,000 x 20,000 x 20,000) has 8,000,000,000,000 voxels "
        "(limit 100,000,000); voxelize the map again at a coarser resolution, or crop it"
    )


def npz_zip_bomb(path: Path) -> tuple[Path, str]:
    """An ``.npz`` whose ``occupied`` is 110 M voxels of zeros: 110 KB of deflate that expand
    to 110 MB, and could as well to terabytes."""
    shape = (1_000, 1_000, 110)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "|b1", "fortran_order": False, "shape": shape}
    )
    block = bytes(1 << 20)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as archive:
        with archive.open("occupied.npy", "w", force_zip64=True) as member:
            member.write(b"\x93NUMPY\x01\x00" + header.getvalue()[8:])
            for _ in range(110):
                member.write(block)
        _write_small_members(archive)
    return path, (
        "{path}: 'occupied' (1,000 x 1,000 x 110) has 110,000,000 voxels (limit 100,000,000); "
        "voxelize the map again at a coarser resolution, or crop it"
    )


def stl_of(path: Path, triangles: np.ndarray) -> Path:
    return write_stl(path, np.asarray(triangles, dtype=np.float64))


def stl_not_finite(path: Path) -> tuple[Path, str]:
    """A binary STL whose second triangle has a NaN corner."""
    tris = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 0, 1], [np.nan, 0, 1], [0, 1, 1]]])
    return stl_of(path, tris), "{path}: triangle 2 has a corner that is not finite: (nan, 0, 1)"


def stl_huge_count(path: Path) -> tuple[Path, str]:
    """A binary STL of 10 M triangles, as a sparse file (500 MB that take no disk)."""
    n = 10_000_000
    with path.open("wb") as out:
        out.write(b"solid-less binary".ljust(80, b" ") + np.uint32(n).tobytes())
        out.truncate(84 + 50 * n)
    return path, (
        "{path}: the mesh has 10,000,000 triangles (limit 4,000,000); decimate the mesh (for "
        "example open3d's simplify_quadric_decimation or MeshLab's quadric edge collapse) or "
        "split it"
    )


def stl_piled_triangles(path: Path) -> tuple[Path, str]:
    """7,000 copies of one 100 m triangle: a small grid, but 2.2 billion surface samples."""
    one = np.array([[0.0, 0.0, 1.0], [100.0, 0.0, 1.0], [0.0, 100.0, 1.0]])
    stl_of(path, np.repeat(one[None], 7_000, axis=0))
    return path, (
        "{path}: at 0.5 m its 7,000 triangles would take 2,264,371,451 samples (limit "
        "2,000,000,000); use a coarser resolution, or remove the triangles that lie on top of "
        "others"
    )


def obj_not_finite(path: Path) -> tuple[Path, str]:
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n")
    return path, "{path}:3: vertex 3 is not finite: 'v 0 inf 0'"


def obj_huge_face(path: Path) -> tuple[Path, str]:
    """One face line of 4,000,003 corners (8 MB): 4 M triangles of one polygon."""
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf " + b"1 2 3 " * 1_333_335 + b"\n")
    return path, (
        "{path}:4: the mesh has at least 4,000,003 triangles (limit 4,000,000); decimate the "
        "mesh (for example open3d's simplify_quadric_decimation or MeshLab's quadric edge "
        "collapse) or split it"
    )


PCD_HEADER = (
    "VERSION .7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH {n}\nHEIGHT 1\n"
    "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n"
)


def pcd_not_finite(path: Path) -> tuple[Path, str]:
    path.write_text(PCD_HEADER.format(n=3) + "0 0 0\n1 1 1\n2 inf 2\n")
    return path, "{path}: point 3 is not finite: (2, inf, 2)"


def pcd_garbage_header(path: Path) -> tuple[Path, str]:
    """A 170-byte PCD that declares 10^16 points (open3d threw std::bad_alloc)."""
    path.write_text(PCD_HEADER.format(n=10**16) + "0 0 0\n")
    return path, (
        "{path}: the PCD header declares 10,000,000,000,000,000 points of 6 bytes or more "
        "(ascii data), more than the file's {size} bytes hold: it is corrupt"
    )


def xyz_not_finite(path: Path) -> tuple[Path, str]:
    path.write_text("0 0 0\n1 nan 1\n2 2 2\n")
    return path, "{path}: point 2 is not finite: (1, nan, 1)"


#: name -> (file name, maker, resolution [m] to import at: None for an OctoMap's own).
HOSTILE_MAPS: dict[str, tuple[str, Callable[[Path], tuple[Path, str]], float | None]] = {
    "bt_deep_leaf": ("deep_leaf.bt", bt_deep_leaf, None),
    "bt_open_slots": ("open_slots.bt", bt_open_slots, None),
    "npz_lying_header": ("lying.npz", npz_lying_header, None),
    "npz_zip_bomb": ("bomb.npz", npz_zip_bomb, None),
    "stl_not_finite": ("nan.stl", stl_not_finite, 0.5),
    "stl_huge_count": ("huge.stl", stl_huge_count, 0.5),
    "stl_piled_triangles": ("piled.stl", stl_piled_triangles, 0.5),
    "obj_not_finite": ("inf.obj", obj_not_finite, 0.5),
    "obj_huge_face": ("face.obj", obj_huge_face, 0.5),
    "pcd_not_finite": ("inf.pcd", pcd_not_finite, 0.5),
    "pcd_garbage_header": ("garbage.pcd", pcd_garbage_header, 0.5),
    "xyz_not_finite": ("nan.xyz", xyz_not_finite, 0.5),
}


def make(name: str, folder: Path) -> tuple[Path, str, float | None]:
    """Write hostile map ``name`` into ``folder``: its path, its exact message and the
    resolution to import it at."""
    file_name, maker, resolution_m = HOSTILE_MAPS[name]
    path, message = maker(folder / file_name)
    return path, message.format(path=path, size=path.stat().st_size), resolution_m
