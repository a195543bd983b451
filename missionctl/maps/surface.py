"""Surfaces to occupied voxels: triangle meshes and point clouds, read through open3d.

Triangles are voxelized by sampling each one on a barycentric grid finer than half a voxel, and
binning the samples; points are binned directly. Both are vectorized over triangles and points.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError

__all__ = [
    "MESH_SUFFIXES",
    "POINT_SUFFIXES",
    "grid_for_bounds",
    "occupied_from_points",
    "read_mesh",
    "read_obj",
    "read_points",
    "sample_triangles",
    "y_up_to_z_up",
]

MESH_SUFFIXES = {".stl", ".obj", ".ply", ".off", ".gltf", ".glb"}
POINT_SUFFIXES = {".pcd", ".ply", ".xyz", ".xyzn", ".xyzrgb", ".pts"}

FloatArray = npt.NDArray[np.float64]


def y_up_to_z_up(points: FloatArray) -> FloatArray:
    """Rotate Y-up coordinates (glTF, Gazebo meshes) into the ENU z-up frame: (x, -z, y)."""
    return np.column_stack([points[:, 0], -points[:, 2], points[:, 1]])


def read_obj(path: Path) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Vertices and triangles of a Wavefront OBJ, with polygons split into triangle fans.

    open3d's OBJ reader drops faces of more than three vertices, which low-poly tiles (the
    Gazebo cave) are full of, so OBJ is read here. The loop runs over file lines, not voxels.
    """
    vertices: list[list[float]] = []
    faces: list[list[int]] = []
    try:
        text = path.read_text(errors="replace")
    except OSError as exc:
        raise MapError(f"{path}: cannot read mesh: {exc}") from exc
    for number, line in enumerate(text.splitlines(), start=1):
        try:
            if line.startswith("v "):
                xyz = [float(v) for v in line.split()[1:4]]
                if len(xyz) != 3:
                    raise ValueError("a vertex needs x, y and z")
                vertices.append(xyz)
            elif line.startswith("f "):
                idx = [int(tok.split("/")[0]) for tok in line.split()[1:]]
                # OBJ indices are 1-based; negative ones count back from the latest vertex.
                idx = [i - 1 if i > 0 else len(vertices) + i for i in idx]
                faces += [[idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1)]
        except ValueError as exc:
            raise MapError(f"{path}:{number}: cannot parse {line.strip()!r}: {exc}") from exc
    v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(t) and (t.max() >= len(v) or t.min() < 0):
        raise MapError(f"{path}: a face refers to a vertex that does not exist")
    return v, t


def read_mesh(path: Path) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Vertices (V, 3) and triangles (T, 3) of a mesh file; empty triangles if it has none."""
    if path.suffix.lower() == ".obj":
        return read_obj(path)
    from missionctl.deps import require_open3d

    o3d = require_open3d()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    mesh = o3d.io.read_triangle_mesh(str(path))
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    triangles = np.asarray(mesh.triangles, dtype=np.int64)
    return vertices, triangles


def read_points(path: Path) -> FloatArray:
    """The points (N, 3) of a point-cloud file."""
    from missionctl.deps import require_open3d

    o3d = require_open3d()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    cloud = o3d.io.read_point_cloud(str(path))
    return np.asarray(cloud.points, dtype=np.float64)


def sample_triangles(
    vertices: FloatArray, triangles: npt.NDArray[np.int64], spacing_m: float
) -> FloatArray:
    """Points on every triangle, no farther than ``spacing_m`` apart along its edges.

    Triangles are grouped by how finely they must be divided, so each group is one vectorized
    barycentric grid.
    """
    if len(triangles) == 0:
        return np.zeros((0, 3))
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    longest = np.max(
        np.stack(
            [
                np.linalg.norm(b - a, axis=1),
                np.linalg.norm(c - b, axis=1),
                np.linalg.norm(a - c, axis=1),
            ]
        ),
        axis=0,
    )
    divisions = np.maximum(1, np.ceil(longest / spacing_m)).astype(np.int64)
    out = []
    for n in np.unique(divisions):
        pick = divisions == n
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        u = (i[keep] / n)[None, :, None]
        v = (j[keep] / n)[None, :, None]
        pa, pb, pc = a[pick][:, None, :], b[pick][:, None, :], c[pick][:, None, :]
        out.append((pa + u * (pb - pa) + v * (pc - pa)).reshape(-1, 3))
    return np.concatenate(out)


def grid_for_bounds(
    lo: FloatArray, hi: FloatArray, resolution_m: float, pad_voxels: int
) -> tuple[FloatArray, tuple[int, int, int]]:
    """Origin (a multiple of the resolution) and shape of a grid covering [lo, hi] plus padding."""
    first = np.floor(lo / resolution_m + 0.5) - pad_voxels
    last = np.floor(hi / resolution_m + 0.5) + pad_voxels
    shape = tuple(int(v) for v in (last - first + 1))
    return first * resolution_m, (shape[0], shape[1], shape[2])


def occupied_from_points(
    points: FloatArray, origin_m: FloatArray, shape: tuple[int, int, int], resolution_m: float
) -> npt.NDArray[np.bool_]:
    """The boolean grid of voxels that contain at least one point (points outside are dropped)."""
    occupied = np.zeros(shape, dtype=bool)
    ijk = np.floor((points - origin_m) / resolution_m + 0.5).astype(np.int64)
    inside = np.all((ijk >= 0) & (ijk < np.array(shape)), axis=1)
    ijk = ijk[inside]
    occupied[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True
    return occupied
