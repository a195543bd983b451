"""Surfaces to occupied voxels: triangle meshes and point clouds, read through open3d.

Triangles are voxelized by sampling each one along rows parallel to its longest edge, every
quarter voxel, and binning the samples; points are binned directly. Both are vectorized over
triangles and points, and triangles are binned in chunks so that memory does not grow with the
mesh. The number of samples follows a triangle's area (not the square of its longest edge, as a
barycentric grid would): a 100 m strip 10 cm wide gets about 800 x 2 samples, not 320,000.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError

__all__ = [
    "MESH_SUFFIXES",
    "POINT_SUFFIXES",
    "grid_for_bounds",
    "mark_points",
    "occupied_from_points",
    "read_mesh",
    "read_obj",
    "read_points",
    "segment_voxels",
    "triangle_segments",
    "voxelize_triangles",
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


#: Samples per chunk of :func:`voxelize_triangles` (about 50 B each while a chunk is binned;
#: small enough that a chunk's arrays stay in the processor's cache).
CHUNK_POINTS = 250_000


def triangle_segments(
    vertices: FloatArray, triangles: npt.NDArray[np.int64], spacing_m: float
) -> tuple[FloatArray, FloatArray, npt.NDArray[np.int64]]:
    """Segments that cover every triangle: rows parallel to its longest edge, and its edges.

    A triangle of longest edge ``L`` and height ``h`` over it gets ``ceil(h / spacing_m) + 1``
    rows (the first is the longest edge itself, the last the opposite corner) and its two other
    edges. Each segment is later sampled every ``spacing_m`` or closer, so the samples number
    about ``area / spacing_m**2`` plus the perimeter's share: a long, thin strip gets a few rows
    of many points, not the square grid of its longest edge.

    Returns
    -------
    starts, ends : ndarray (S, 3)
        Segment end points [m].
    steps : ndarray of int64 (S,)
        How many pieces each segment is cut into (its samples are ``steps + 1`` points).
    """
    a, b, c = (vertices[triangles[:, i]] for i in range(3))
    edges = np.stack(
        [
            np.linalg.norm(b - a, axis=1),
            np.linalg.norm(c - b, axis=1),
            np.linalg.norm(a - c, axis=1),
        ],
        axis=1,
    )
    # Rotate each triangle's corners so that (a, b) is its longest edge.
    longest = np.argmax(edges, axis=1)
    corners = np.stack([a, b, c], axis=1)
    order = (longest[:, None] + np.arange(3)[None, :]) % 3
    corners = np.take_along_axis(corners, order[:, :, None], axis=1)
    a, b, c = corners[:, 0], corners[:, 1], corners[:, 2]
    base = np.linalg.norm(b - a, axis=1)
    twice_area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    height = np.divide(twice_area, base, out=np.zeros_like(base), where=base > 0)
    rows = np.maximum(1, np.ceil(height / spacing_m)).astype(np.int64)
    tri = np.repeat(np.arange(len(a)), rows + 1)
    first = np.repeat(np.cumsum(rows + 1) - (rows + 1), rows + 1)
    t = ((np.arange(len(tri)) - first) / rows[tri])[:, None]
    row_start = a[tri] + t * (c[tri] - a[tri])
    row_end = b[tri] + t * (c[tri] - b[tri])
    starts = np.concatenate([row_start, b, c])
    ends = np.concatenate([row_end, c, a])
    lengths = np.linalg.norm(ends - starts, axis=1)
    steps = np.ceil(lengths / spacing_m).astype(np.int64)
    return starts, ends, steps


def segment_voxels(
    starts: FloatArray,
    deltas: FloatArray,
    steps: npt.NDArray[np.int64],
    shape: tuple[int, int, int],
) -> npt.NDArray[np.int64]:
    """Flat (C-order) indices of the voxels of ``steps + 1`` evenly spaced samples per segment.

    ``starts`` and ``deltas`` (end minus start) are in voxel coordinates, where coordinate ``c``
    lies in voxel ``round(c)``. One axis at a time, so no (N, 3) array of samples is ever made;
    samples outside the grid are dropped.
    """
    counts = steps + 1
    seg = np.repeat(np.arange(len(steps), dtype=np.int64), counts)
    u = np.arange(len(seg), dtype=np.float64)
    u -= np.repeat((np.cumsum(counts) - counts).astype(np.float64), counts)
    u /= np.repeat(np.maximum(steps, 1).astype(np.float64), counts)
    flat = np.zeros(len(seg), dtype=np.int64)
    inside = np.ones(len(seg), dtype=bool)
    strides = (shape[1] * shape[2], shape[2], 1)
    for axis in range(3):
        c = starts[seg, axis]
        c += u * deltas[seg, axis]
        c += 0.5
        np.floor(c, out=c)
        inside &= (c >= 0) & (c < shape[axis])
        flat += c.astype(np.int64) * strides[axis]
    return flat[inside]


def voxelize_triangles(
    vertices: FloatArray,
    triangles: npt.NDArray[np.int64],
    origin_m: FloatArray,
    shape: tuple[int, int, int],
    resolution_m: float,
    report: Callable[[str, float], None] | None = None,
) -> npt.NDArray[np.bool_]:
    """The voxels the triangles pass through, sampled every quarter voxel, chunk by chunk.

    Samples are binned a chunk of about :data:`CHUNK_POINTS` at a time, so memory stays flat
    however large the mesh, and ``report`` gets the real fraction of samples done.
    """
    occupied = np.zeros(shape, dtype=bool)
    if len(triangles) == 0:
        return occupied
    starts, ends, steps = triangle_segments(vertices, triangles, resolution_m / 4)
    # In voxel coordinates from here on: the centre of voxel (i, j, k) is at (i, j, k).
    starts = (starts - origin_m) / resolution_m
    deltas = (ends - origin_m) / resolution_m - starts
    del ends
    counts = steps + 1
    total = int(counts.sum())
    cumulative = np.cumsum(counts)
    stage = f"voxelizing {len(triangles):,} triangles"
    flat_grid = occupied.reshape(-1)
    done = 0
    lo = 0
    while lo < len(steps):
        # The segments up to the next multiple of CHUNK_POINTS samples (at least one segment).
        hi = max(lo + 1, int(np.searchsorted(cumulative, done + CHUNK_POINTS, side="right")))
        flat_grid[segment_voxels(starts[lo:hi], deltas[lo:hi], steps[lo:hi], shape)] = True
        done = int(cumulative[hi - 1])
        lo = hi
        if report is not None:
            report(stage, done / total)
    return occupied


def grid_for_bounds(
    lo: FloatArray, hi: FloatArray, resolution_m: float, pad_voxels: int
) -> tuple[FloatArray, tuple[int, int, int]]:
    """Origin (a multiple of the resolution) and shape of a grid covering [lo, hi] plus padding."""
    first = np.floor(lo / resolution_m + 0.5) - pad_voxels
    last = np.floor(hi / resolution_m + 0.5) + pad_voxels
    shape = tuple(int(v) for v in (last - first + 1))
    return first * resolution_m, (shape[0], shape[1], shape[2])


def mark_points(
    occupied: npt.NDArray[np.bool_], points: FloatArray, origin_m: FloatArray, resolution_m: float
) -> None:
    """Set every voxel of ``occupied`` that contains a point (points outside are dropped)."""
    ijk = np.floor((points - origin_m) / resolution_m + 0.5).astype(np.int64)
    inside = np.all((ijk >= 0) & (ijk < np.array(occupied.shape)), axis=1)
    ijk = ijk[inside]
    occupied[ijk[:, 0], ijk[:, 1], ijk[:, 2]] = True


def occupied_from_points(
    points: FloatArray, origin_m: FloatArray, shape: tuple[int, int, int], resolution_m: float
) -> npt.NDArray[np.bool_]:
    """The boolean grid of voxels that contain at least one point (points outside are dropped)."""
    occupied = np.zeros(shape, dtype=bool)
    mark_points(occupied, points, origin_m, resolution_m)
    return occupied
