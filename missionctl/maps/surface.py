"""Meshes and point clouds read from files: open3d for most formats, our own reader for OBJ.

Before open3d reads a file, its header's counts are checked (:mod:`missionctl.maps.headers`),
and whatever open3d still fails on, ``std::bad_alloc`` included, is a :class:`MapError` naming
the file. What comes back is checked too: every vertex and point finite (the error names the
triangle or point; a PCD's NaN points are PCL's missing returns and are dropped), every
triangle's corners existing vertices, and the counts within the budget. Voxelizing the
result is :mod:`missionctl.maps.sampling`'s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.headers import Declared, check_declared, declared_counts
from missionctl.maps.objfile import read_obj

__all__ = [
    "MESH_SUFFIXES",
    "POINT_SUFFIXES",
    "read_mesh",
    "read_obj",
    "read_points",
    "y_up_to_z_up",
]

MESH_SUFFIXES = {".stl", ".obj", ".ply", ".off", ".gltf", ".glb"}
POINT_SUFFIXES = {".pcd", ".ply", ".xyz", ".xyzn", ".xyzrgb", ".pts"}

FloatArray = npt.NDArray[np.float64]


def y_up_to_z_up(points: FloatArray) -> FloatArray:
    """Rotate Y-up coordinates (glTF, Gazebo meshes) into the ENU z-up frame: (x, -z, y)."""
    return np.column_stack([points[:, 0], -points[:, 2], points[:, 1]])


def _open3d(path: Path, what: str, size: int) -> Any:
    """open3d, quiet, after the file's header passed the budget (``what``: mesh or cloud)."""
    check_declared(path, declared_counts(path, size, as_points=what == "point cloud"))
    from missionctl.deps import require_open3d

    o3d = require_open3d()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    return o3d


def _failed(path: Path, what: str, exc: BaseException) -> MapError:
    """open3d's exception as what it is: an allocation it could not make, or a read error."""
    text = str(exc).strip() or type(exc).__name__
    if isinstance(exc, MemoryError) or "bad_alloc" in text:
        return MapError(
            f"{path}: open3d ran out of memory reading the {what} ({text}): the file is "
            "corrupt, or more than this machine's memory holds"
        )
    return MapError(f"{path}: open3d cannot read the {what}: {text.splitlines()[0]}")


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError as exc:
        raise MapError(f"{path}: cannot read: {exc.strerror or exc}") from exc


def _coords(point: FloatArray) -> str:
    return ", ".join(f"{v:g}" for v in point)


def _require_finite(
    path: Path, vertices: FloatArray, triangles: npt.NDArray[np.int64] | None = None
) -> None:
    """Refuse the first vertex that is NaN or infinite, by the first triangle that uses it
    (what every mesh format has; open3d merges an STL's corners, so its vertex numbers are
    not the file's), else as a vertex (``triangles`` given) or a point."""
    finite = np.asarray(np.isfinite(vertices).all(axis=1))
    if finite.all():
        return
    if triangles is not None and len(triangles):
        used = ~finite[triangles]
        if used.any():
            t = int(np.argmax(used.any(axis=1)))
            corner = vertices[triangles[t][used[t]][0]]
            raise MapError(
                f"{path}: triangle {t + 1} has a corner that is not finite: ({_coords(corner)})"
            )
    i = int(np.argmin(finite))
    name = "point" if triangles is None else "vertex"
    raise MapError(f"{path}: {name} {i + 1} is not finite: ({_coords(vertices[i])})")


def read_mesh(path: Path) -> tuple[FloatArray, npt.NDArray[np.int64]]:
    """Vertices (V, 3) and triangles (T, 3) of a mesh file; empty triangles if it has none.

    Raises
    ------
    MapError
        If the header is corrupt or over the budget, open3d cannot read the file, a vertex is
        not finite, or a triangle refers to a vertex that does not exist.
    """
    if path.suffix.lower() == ".obj":
        return read_obj(path)
    o3d = _open3d(path, "mesh", _size(path))
    try:
        mesh = o3d.io.read_triangle_mesh(str(path))
        vertices = np.asarray(mesh.vertices, dtype=np.float64)
        triangles = np.asarray(mesh.triangles, dtype=np.int64)
    except (MemoryError, RuntimeError) as exc:
        raise _failed(path, "mesh", exc) from None
    # Also after the read: a format whose header gave no count is held to the same budget.
    check_declared(path, Declared(triangles=len(triangles), vertices=len(vertices)))
    if len(triangles) and (triangles.max() >= len(vertices) or triangles.min() < 0):
        raise MapError(f"{path}: a triangle refers to a vertex that does not exist")
    _require_finite(path, vertices, triangles)
    return vertices, triangles


def read_points(path: Path) -> FloatArray:
    """The points (N, 3) of a point-cloud file.

    Raises
    ------
    MapError
        If the header is corrupt or over the budget, open3d cannot read the file, or a point
        is not finite.
    """
    o3d = _open3d(path, "point cloud", _size(path))
    try:
        cloud = o3d.io.read_point_cloud(str(path))
        points = np.asarray(cloud.points, dtype=np.float64)
    except (MemoryError, RuntimeError) as exc:
        raise _failed(path, "point cloud", exc) from None
    check_declared(path, Declared(points=len(points)))
    if path.suffix.lower() == ".pcd":
        # NaN is PCL's mark of a missing return (an organized cloud, "is_dense false"): not a
        # point, dropped. An infinity is refused by its place in the file.
        missing = np.isnan(points).any(axis=1)
        infinite = np.isinf(points).any(axis=1) & ~missing
        if infinite.any():
            i = int(np.argmax(infinite))
            raise MapError(f"{path}: point {i + 1} is not finite: ({_coords(points[i])})")
        return points[~missing]
    _require_finite(path, points)
    return points
