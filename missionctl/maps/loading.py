"""Build the map a mission names: a voxel-map file, an importable file, or a seeded generator."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from missionctl.errors import MapError
from missionctl.maps.generators import generate_cave, generate_tunnels
from missionctl.maps.voxelmap import VoxelMap
from missionctl.spec.model import MapSpec, Vec3

__all__ = ["load_map"]


def load_map(
    spec: MapSpec,
    base_dir: Path | None = None,
    *,
    free_seeds_m: Sequence[Vec3] = (),
) -> VoxelMap:
    """The :class:`VoxelMap` of a mission's ``map:`` section.

    Parameters
    ----------
    spec : MapSpec
        The map section; exactly one of ``file`` and ``generator`` is set.
    base_dir : Path, optional
        Folder that a relative ``spec.file`` is relative to (the mission's folder). The loader
        already resolves paths, so this matters only for specs built in code.
    free_seeds_m : sequence of (x, y, z)
        Points in open space (the agents' start positions) from which free space is flood-filled
        when ``spec.file`` is a mesh, point cloud or SDF world (see :func:`import_map`).

    Raises
    ------
    MapError
        If the file cannot be read or imported, or the spec names neither a file nor a generator.
    """
    if spec.generator is not None:
        gen = spec.generator
        make = generate_tunnels if gen.type == "tunnels" else generate_cave
        return make(seed=gen.seed, size_m=gen.size_m, resolution_m=gen.resolution_m)
    if spec.file is None:
        raise MapError("map: give either 'file' or 'generator'")
    path = Path(spec.file)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    from missionctl.maps.importers import import_map  # reads .npz files as they are, too

    return import_map(path, resolution_m=spec.resolution_m, free_seeds_m=free_seeds_m)
