"""Import a user's map file as a :class:`VoxelMap`: meshes, point clouds, OctoMaps, SDF worlds.

Meshes and point clouds give the occupied (surface) voxels; free space is then labelled by a
flood fill from seed points (:mod:`missionctl.maps.freespace`). OctoMaps carry their own free
and occupied leaves. ``.npz`` files are read as they are.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from missionctl.errors import MapError
from missionctl.files import require_input
from missionctl.maps.budget import MAX_SAMPLES, check_count, check_voxels, grid_shape
from missionctl.maps.labelling import label_free_space
from missionctl.maps.octomap import octomap_to_map, read_octomap
from missionctl.maps.progress import Report, noop
from missionctl.maps.sampling import (
    grid_for_bounds,
    occupied_from_points,
    triangle_rows,
    voxelize_triangles,
)
from missionctl.maps.surface import (
    MESH_SUFFIXES,
    POINT_SUFFIXES,
    read_mesh,
    read_points,
    y_up_to_z_up,
)
from missionctl.maps.voxelmap import VoxelMap
from missionctl.spec.model import FreeSpaceSpec, Vec3

__all__ = ["SUPPORTED_SUFFIXES", "Report", "import_map"]

WORLD_SUFFIXES = {".sdf", ".world"}
OCTOMAP_SUFFIXES = {".bt", ".ot"}
SUPPORTED_SUFFIXES = sorted(
    {".npz"} | MESH_SUFFIXES | POINT_SUFFIXES | WORLD_SUFFIXES | OCTOMAP_SUFFIXES
)


def _bounds(vertices: np.ndarray, triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The corners of the box around the vertices the triangles use (every vertex of a cloud)."""
    if len(triangles) == 0:
        return vertices.min(axis=0), vertices.max(axis=0)
    used = np.zeros(len(vertices), dtype=bool)
    used[triangles.reshape(-1)] = True
    if used.all():  # an STL: no copy of its vertices
        return vertices.min(axis=0), vertices.max(axis=0)
    return vertices[used].min(axis=0), vertices[used].max(axis=0)


def import_map(
    path: str | Path,
    *,
    resolution_m: float | None = None,
    up: Literal["z", "y"] = "z",
    free_seeds_m: Sequence[Vec3] = (),
    seed_names: Sequence[str] = (),
    free_space: FreeSpaceSpec | None = None,
    report: Report | None = None,
) -> VoxelMap:
    """Read or voxelize a map file.

    Parameters
    ----------
    path : path
        ``.npz``, a mesh (STL, OBJ, PLY, OFF, glTF/GLB), a point cloud (PCD, PLY, XYZ), an
        OctoMap (``.bt``, ``.ot``) or a Gazebo world (``.sdf``, ``.world``).
    resolution_m : float, optional
        Voxel size [m]; required for meshes, point clouds and worlds. OctoMaps default to their
        own resolution; ``.npz`` files keep theirs.
    up : "z" or "y"
        The mesh's or cloud's up axis; ``"y"`` rotates Y-up data into the z-up ENU frame. Worlds
        are placed by their SDF poses and ignore it.
    free_seeds_m : sequence of (x, y, z)
        Points in open space (a mission's agent starts) to flood-fill free space from; with none,
        the largest open region the free-space rule allows is free.
    seed_names : sequence of str
        How errors name each seed (``agent 'a1' start_m``); default "free-space seed".
    free_space : FreeSpaceSpec, optional
        The free-space rule (``enclosure``: ``auto``, ``closed`` or ``open-top``), the open-top
        height above the floor and the gap closing; see :mod:`missionctl.maps.labelling`.
    report : callable(stage, fraction), optional
        Progress callback.

    Raises
    ------
    MapError
        Unknown format, unreadable file, missing resolution, or a bad seed; the message starts
        with the file's path.
    """
    path = Path(path)
    note = report or noop
    suffix = path.suffix.lower()
    require_input(path, error=MapError, missing="map file not found")
    if suffix not in SUPPORTED_SUFFIXES:
        raise MapError(
            f"{path}: unsupported map format '{path.suffix}'; "
            f"supported: {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if suffix == ".npz":
        return VoxelMap.load(path)
    if resolution_m is not None and not 0 < resolution_m < math.inf:
        raise MapError(f"{path}: resolution must be > 0 and finite, got {resolution_m:g}")
    if suffix in OCTOMAP_SUFFIXES:
        note(f"reading {path.name}", 0.0)
        leaves = read_octomap(path)
        note(f"voxelizing {len(leaves.size):,} octree leaves", 0.5)
        vm = octomap_to_map(leaves, resolution_m, source=str(path))
        note(f"voxelizing {len(leaves.size):,} octree leaves", 1.0)
        return vm
    if resolution_m is None:
        raise MapError(f"{path}: a resolution is needed to voxelize '{path.suffix}' files")
    note(f"reading {path.name}", 0.0)
    vertices = np.zeros((0, 3))
    triangles = np.zeros((0, 3), dtype=np.int64)
    if suffix in WORLD_SUFFIXES:
        from missionctl.maps.sdf import world_triangles

        vertices, triangles = world_triangles(path, note)
    elif suffix in MESH_SUFFIXES:
        vertices, triangles = read_mesh(path)
        if up == "y":
            vertices = y_up_to_z_up(vertices)
    if len(triangles) == 0 and suffix in POINT_SUFFIXES:
        vertices = read_points(path)
        if up == "y":
            vertices = y_up_to_z_up(vertices)
    if len(vertices) == 0:
        raise MapError(f"{path}: no triangles or points found in the file")
    note(f"reading {path.name}", 1.0)
    lo, hi = _bounds(vertices, triangles)
    spec = free_space or FreeSpaceSpec()
    pad = spec.gap_voxels + 2
    # The padding does not shrink at a coarser resolution: its own size is a separate fix.
    check_voxels(
        float(2 * pad + 1) ** 3,
        subject=f"{path}: with gap_voxels {spec.gap_voxels} the grid's padding alone ({pad:,} "
        "voxels a side) has",
        fix="use fewer gap voxels (--gap-voxels, map.free_space.gap_voxels)",
    )
    # Checked before sampling: a tiny resolution would otherwise spend minutes on samples.
    shape = grid_shape(lambda r: grid_for_bounds(lo, hi, r, pad)[1], resolution_m, what=str(path))
    origin, _ = grid_for_bounds(lo, hi, resolution_m, pad)
    if len(triangles):
        plan = triangle_rows(vertices, triangles, resolution_m / 4)
        check_count(
            plan.bound,
            MAX_SAMPLES,
            subject=f"{path}: at {resolution_m:g} m its {len(triangles):,} triangles would take",
            unit="samples",
            fix="use a coarser resolution, or remove the triangles that lie on top of others",
        )
        occupied = voxelize_triangles(
            vertices, triangles, origin, shape, resolution_m, note, plan=plan
        )
    else:
        note(f"voxelizing {len(vertices):,} points", 0.0)
        occupied = occupied_from_points(vertices, origin, shape, resolution_m)
        note(f"voxelizing {len(vertices):,} points", 1.0)
    try:
        return label_free_space(
            occupied,
            origin_m=origin,
            resolution_m=resolution_m,
            seeds_m=free_seeds_m,
            seed_names=seed_names,
            free_space=spec,
            report=note,
        )
    except MapError as exc:
        raise MapError(f"{path}: {exc}") from exc
