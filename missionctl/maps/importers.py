"""Import a user's map file (mesh, point cloud, OctoMap, SDF world) as a :class:`VoxelMap`."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from missionctl.errors import MapError
from missionctl.maps.voxelmap import VoxelMap
from missionctl.spec.model import Vec3

__all__ = ["import_map"]


def import_map(
    path: Path,
    *,
    resolution_m: float | None = None,
    free_seeds_m: Sequence[Vec3] = (),
) -> VoxelMap:
    """Voxelize a map file (importers land in a later commit; only ``.npz`` today)."""
    if Path(path).suffix.lower() == ".npz":
        return VoxelMap.load(path)
    raise MapError(f"{path}: cannot import '{Path(path).suffix}' files yet")
