"""Build the map a mission names: a voxel-map file, an importable file, or a seeded generator.

Imports and generated maps go through the map cache (:mod:`missionctl.maps.cache`) when one is
given: the key is the file's bytes (for an SDF world, every mesh it places, too), the settings
that change the result (resolution, free-space rule, seeds) and the importer's source code.
``.npz`` and OctoMap files are read as they are.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from missionctl.errors import MapError
from missionctl.maps.cache import MapCache, cache_key, code_fingerprint, file_digest
from missionctl.maps.generators import generate_cave, generate_tunnels
from missionctl.maps.progress import Report, noop
from missionctl.maps.voxelmap import Labelling, VoxelMap
from missionctl.spec.model import MapSpec, Mission, Vec3

__all__ = ["cached_map_for", "load_map", "load_mission_map", "mission_seeds", "voxels_key"]

#: The modules whose code decides what an imported or generated map holds.
_MAP_CODE = (
    "missionctl.maps.budget",
    "missionctl.maps.freespace",
    "missionctl.maps.generators",
    "missionctl.maps.headers",
    "missionctl.maps.importers",
    "missionctl.maps.labelling",
    "missionctl.maps.objfile",
    "missionctl.maps.octomap",
    "missionctl.maps.sampling",
    "missionctl.maps.sdf",
    "missionctl.maps.surface",
    "missionctl.maps.voxelmap",
)
#: Suffixes read as they are: nothing to cache.
_DIRECT = {".npz", ".bt", ".ot"}


def mission_seeds(mission: Mission) -> tuple[list[Vec3], list[str]]:
    """The free-space seeds of a mission (its agents' starts) and how errors name them."""
    return (
        [a.start_m for a in mission.agents],
        [f"agent '{a.name}' start_m" for a in mission.agents],
    )


def _path(spec: MapSpec, base_dir: Path | None) -> Path:
    assert spec.file is not None
    path = Path(spec.file)
    if not path.is_absolute() and base_dir is not None:
        path = Path(base_dir) / path
    return path


def _inputs(path: Path) -> list[Path]:
    """The files an import reads: the file, and for an SDF world every mesh it places."""
    if path.suffix.lower() in {".sdf", ".world"}:
        from missionctl.maps.sdf import read_world

        return [path, *sorted({p.mesh for p in read_world(path)})]
    return [path]


def voxels_key(spec: MapSpec, base_dir: Path | None, free_seeds_m: Sequence[Vec3]) -> str | None:
    """The cache key of the map a spec gives, or None if it is read directly (no caching).

    Raises
    ------
    MapError
        If the map file (or a mesh an SDF world places) cannot be read.
    """
    code = code_fingerprint(_MAP_CODE)
    if spec.generator is not None:
        return cache_key("generator", code, spec.generator)
    path = _path(spec, base_dir)
    if path.suffix.lower() in _DIRECT:
        return None
    try:
        digests = [file_digest(p) for p in _inputs(path)]
    except OSError as exc:
        raise MapError(f"{path}: cannot read map file: {exc.strerror or exc}") from exc
    seeds = [[float(c) for c in s] for s in free_seeds_m]
    return cache_key(
        "import", code, *digests, path.suffix.lower(), spec.resolution_m, spec.free_space, seeds
    )


def _to_arrays(vm: VoxelMap) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {
        "state": np.asarray(vm.state),
        "origin": np.asarray(vm.origin_m),
        "resolution": np.asarray(vm.resolution_m, dtype=np.float64),
    }
    if vm.labelling is not None:
        arrays["labelling"] = np.array(json.dumps(vm.labelling.to_json()))
    return arrays


def _from_arrays(arrays: dict[str, np.ndarray]) -> VoxelMap | None:
    try:
        labelling = (
            Labelling.from_json(json.loads(str(arrays["labelling"])))
            if "labelling" in arrays
            else None
        )
        return VoxelMap(
            arrays["state"],
            origin_m=arrays["origin"],
            resolution_m=float(arrays["resolution"]),
            labelling=labelling,
        )
    except (KeyError, ValueError, TypeError, MapError):
        return None  # an entry of the right format but nonsense content: rebuild it


def cached_map_for(
    spec: MapSpec, free_seeds_m: Sequence[Vec3] = (), *, cache: MapCache | None = None
) -> VoxelMap | None:
    """The map of a spec when it can be had without importing a scan, else None.

    A ``.npz`` or OctoMap file is read; a generator runs (and is cached); a mesh, point cloud or
    SDF world is returned only if the cache (the user's, by default) already holds its import
    with these seeds. ``spec.file`` must be absolute (the mission loader resolves it).

    Raises
    ------
    MapError
        If a file that is read directly is missing or malformed.
    """
    store = cache if cache is not None else MapCache.default()
    if spec.generator is not None:
        return load_map(spec, cache=store)
    if spec.file is None:
        raise MapError("map: give either 'file' or 'generator'")
    key = voxels_key(spec, None, free_seeds_m)
    if key is None:
        return load_map(spec)
    arrays = store.load("voxels", key)
    return None if arrays is None else _from_arrays(arrays)


def load_map(
    spec: MapSpec,
    base_dir: Path | None = None,
    *,
    free_seeds_m: Sequence[Vec3] = (),
    seed_names: Sequence[str] = (),
    cache: MapCache | None = None,
    report: Report | None = None,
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
    seed_names : sequence of str
        How errors name the seeds (``agent 'a1' start_m``, see :func:`mission_seeds`).
    cache : MapCache, optional
        Where imports and generated maps are kept and found again; none by default.
    report : callable(stage, fraction), optional
        Progress of an import.

    Raises
    ------
    MapError
        If the file cannot be read or imported, or the spec names neither a file nor a generator.
    """
    note = report or noop
    if spec.generator is None and spec.file is None:
        raise MapError("map: give either 'file' or 'generator'")
    key = voxels_key(spec, base_dir, free_seeds_m) if cache is not None else None
    if cache is not None and key is not None:
        arrays = cache.load("voxels", key)
        found = None if arrays is None else _from_arrays(arrays)
        if found is not None:
            return found
    if spec.generator is not None:
        gen = spec.generator
        make = generate_tunnels if gen.type == "tunnels" else generate_cave
        note(f"generating the {gen.type} map", 0.0)
        vm = make(seed=gen.seed, size_m=gen.size_m, resolution_m=gen.resolution_m)
        note(f"generating the {gen.type} map", 1.0)
    else:
        from missionctl.maps.importers import import_map  # reads .npz files as they are, too

        vm = import_map(
            _path(spec, base_dir),
            resolution_m=spec.resolution_m,
            free_seeds_m=free_seeds_m,
            seed_names=seed_names,
            free_space=spec.free_space,
            report=note,
        )
    if cache is not None and key is not None:
        cache.store("voxels", key, _to_arrays(vm), compress=True)
    return vm


def load_mission_map(
    mission: Mission, *, cache: MapCache | None = None, report: Report | None = None
) -> VoxelMap:
    """The mission's voxel map, loaded the same way by ``plan``, ``run`` and ``validate``.

    Relative files are read from the mission's folder, and an imported mesh or point cloud is
    flood-filled from the agents' start positions (named after the agents in errors), so every
    command sees the same free space.
    """
    base = mission.source.parent if mission.source is not None else None
    seeds, names = mission_seeds(mission)
    return load_map(
        mission.map, base, free_seeds_m=seeds, seed_names=names, cache=cache, report=report
    )
