"""load_map: generators, voxel-map files, importable files relative to a base folder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from missionctl.errors import MapError
from missionctl.maps import generate_cave, generate_tunnels, load_map
from missionctl.spec.model import GeneratorSpec, MapSpec


def test_generator_specs() -> None:
    spec = MapSpec(generator=GeneratorSpec(type="tunnels", seed=7, size_m=(120, 60, 8)))
    assert np.array_equal(load_map(spec).state, generate_tunnels(seed=7).state)
    cave = MapSpec(generator=GeneratorSpec(type="cave", seed=2, size_m=(40, 40, 12)))
    assert np.array_equal(load_map(cave).state, generate_cave(seed=2, size_m=(40, 40, 12)).state)


def test_file_relative_to_base_dir(tmp_path: Path) -> None:
    generate_tunnels(seed=1, size_m=(70, 40, 6)).save(tmp_path / "m.npz")
    vm = load_map(MapSpec(file=Path("m.npz")), tmp_path)
    assert vm.shape == (140, 80, 12)


def test_importable_file_uses_the_seeds(tmp_path: Path) -> None:
    obj = tmp_path / "box.obj"
    v = [(x, y, z) for x in (0, 6) for y in (0, 4) for z in (0, 3)]
    faces = ["1 2 4 3", "5 7 8 6", "1 5 6 2", "3 4 8 7", "1 3 7 5", "2 6 8 4"]
    obj.write_text("\n".join([f"v {x} {y} {z}" for x, y, z in v] + [f"f {f}" for f in faces]))
    vm = load_map(MapSpec(file=obj, resolution_m=0.5), free_seeds_m=[(3.0, 2.0, 1.5)])
    assert vm.counts()["free"] == 11 * 7 * 5


def test_spec_with_neither_file_nor_generator() -> None:
    with pytest.raises(MapError, match=r"^map: give either 'file' or 'generator'$"):
        load_map(MapSpec())
