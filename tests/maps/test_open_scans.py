"""Open-top scans (floors and walls, no roof, drifts open at their ends) against their true volume.

The scans are built by ``tests/maps/scans.py``: the true free volume is the open plan area times
the height limit, and every free voxel is checked against the plan and the height, independently
of the importer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.errors import MapError
from missionctl.maps import FREE, VoxelMap
from missionctl.maps.importers import import_map
from missionctl.maps.labelling import MIN_FREE_VOXELS
from missionctl.spec.model import FreeSpaceSpec
from tests.maps.scans import Scan, drift_network, room_and_pillar, write_stl

RES = 0.5
SCANS = {"room-and-pillar panel": room_and_pillar(), "drift network": drift_network()}


def check_against_plan(vm: VoxelMap, scan: Scan, height_m: float) -> None:
    """Free count within 15 % of the true volume; nothing above the height or beyond a wall."""
    true_voxels = scan.open_area_m2() * height_m / RES**3
    free = vm.index_to_world(np.argwhere(vm.state == FREE))
    assert abs(len(free) - true_voxels) <= 0.15 * true_voxels, (len(free), true_voxels)
    # The floor is at z = 0; its voxels reach up to RES / 2, and the height is counted from there.
    assert free[:, 2].max() + RES / 2 <= RES / 2 + height_m + 1e-9
    assert free[:, 2].min() > 0
    # A voxel centre beyond a wall lies at least one voxel outside the plan; within half a voxel
    # are only the voxels at an open end of the floor.
    assert scan.inside(free[:, :2], margin_m=-RES / 2 + 1e-6).all()


@pytest.fixture(scope="module")
def stl_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("scans")
    return {
        name: write_stl(folder / f"{name.replace(' ', '_')}.stl", scan.triangles)
        for name, scan in SCANS.items()
    }


@pytest.mark.parametrize("name", list(SCANS))
def test_default_import_finds_the_true_volume(stl_files: dict[str, Path], name: str) -> None:
    vm = import_map(stl_files[name], resolution_m=RES)
    assert vm.labelling is not None
    assert vm.labelling.rule == "open-top"
    assert vm.labelling.note == (
        "open-top rule, free space up to 3 m above the floor (auto: the closed rule labels only "
        "0 voxels free)"
    )
    assert vm.labelling.warnings == ()
    check_against_plan(vm, SCANS[name], 3.0)


def test_a_seed_in_each_drift_gives_the_same_network(stl_files: dict[str, Path]) -> None:
    path = stl_files["drift network"]
    unseeded = import_map(path, resolution_m=RES)
    seeds = [(2.0, 20.0, 1.0), (30.0, 2.0, 1.0), (47.0, 38.0, 1.0)]  # at three open ends
    seeded = import_map(path, resolution_m=RES, free_seeds_m=seeds)
    assert np.array_equal(seeded.state, unseeded.state)
    assert seeded.labelling is not None
    assert seeded.labelling.note == (
        "open-top rule, free space up to 3 m above the floor (auto: free-space seed "
        "(2.00, 20.00, 1.00) is not enclosed under the closed rule)"
    )


@pytest.mark.parametrize("height_m", [1.5, 2.0, 4.5])
def test_the_height_limit_bounds_the_free_space(
    stl_files: dict[str, Path], height_m: float
) -> None:
    # 4.5 m is within the panel's 5 m walls; the fill never rises past the limit.
    spec = FreeSpaceSpec(enclosure="open-top", open_top_height_m=height_m)
    vm = import_map(stl_files["room-and-pillar panel"], resolution_m=RES, free_space=spec)
    assert vm.labelling is not None and vm.labelling.open_top_height_m == height_m
    assert vm.labelling.note == (
        f"open-top rule, free space up to {height_m:g} m above the floor (open-top)"
    )
    check_against_plan(vm, SCANS["room-and-pillar panel"], height_m)


def test_a_limit_above_the_walls_does_not_leak_over_them(stl_files: dict[str, Path]) -> None:
    # Above the 5 m walls there is nothing on either side: the free space stops at their top.
    spec = FreeSpaceSpec(enclosure="open-top", open_top_height_m=8.0)
    vm = import_map(stl_files["room-and-pillar panel"], resolution_m=RES, free_space=spec)
    scan = SCANS["room-and-pillar panel"]
    free = vm.index_to_world(np.argwhere(vm.state == FREE))
    assert scan.inside(free[:, :2], margin_m=-RES / 2 + 1e-6).all()
    assert free[:, 2].max() <= scan.wall_height_m + RES / 2


def test_a_seed_outside_the_walls_says_which_condition_fails(stl_files: dict[str, Path]) -> None:
    path = stl_files["drift network"]
    with pytest.raises(MapError) as err:
        import_map(path, resolution_m=RES, free_seeds_m=[(10.0, 10.0, 1.0)], seed_names=["x"])
    assert str(err.value) == (
        f"{path}: x (10.00, 10.00, 1.00) is not in open space under the closed or the open-top "
        "rule (no floor within 3 m below it): it is outside the mine, or in a gap narrower than "
        "the gap closing"
    )
    with pytest.raises(MapError) as err:
        import_map(
            path,
            resolution_m=RES,
            free_seeds_m=[(2.0, 20.0, 4.6)],
            free_space=FreeSpaceSpec(enclosure="open-top"),
        )
    assert str(err.value) == (
        f"{path}: free-space seed (2.00, 20.00, 4.60) is not in open space under the open-top "
        "rule (no floor within 3 m below it): it is outside the mine, or in a gap narrower than "
        "the gap closing"
    )


def test_a_tiny_result_warns_and_says_what_to_try(tmp_path: Path) -> None:
    # A closet 3 x 2 x 2 m: enclosed, so the closed rule labels it, but it is far too small.
    scan = room_and_pillar(size_m=(3.0, 2.0), spacing_m=100.0, wall_height_m=2.0)
    roof = scan.triangles[:2] + np.array([0.0, 0.0, 2.0])
    tris = np.concatenate([scan.triangles, roof])
    vm = import_map(write_stl(tmp_path / "closet.stl", tris), resolution_m=RES)
    assert vm.labelling is not None
    assert 0 < vm.counts()["free"] < MIN_FREE_VOXELS
    assert vm.labelling.warnings == (
        f"only {vm.counts()['free']:,} voxels are free (2.86 % of the scan's 1,573-voxel grid; "
        "closed rule, the largest region holds no more): the scan may be open or the fill may "
        "have started outside the mine; try the open-top rule (enclosure open-top) with a height "
        "above the floor that the drifts have, a free-space seed inside a drift, or more gap "
        "voxels",
    )


def test_the_labelling_survives_a_save(tmp_path: Path, stl_files: dict[str, Path]) -> None:
    vm = import_map(stl_files["drift network"], resolution_m=RES)
    vm.save(tmp_path / "m.npz")
    back = VoxelMap.load(tmp_path / "m.npz")
    assert back.labelling == vm.labelling


@settings(max_examples=12, deadline=None)
@given(
    lx=st.floats(14.0, 30.0),
    ly=st.floats(12.0, 24.0),
    pillar=st.floats(2.0, 5.0),
    gap=st.floats(4.5, 9.0),  # rooms as wide as a mine's: a voxel of each wall is rock
    height=st.sampled_from([2.0, 2.5, 3.0]),
)
def test_random_panels_match_their_plan(
    tmp_path_factory: pytest.TempPathFactory,
    lx: float,
    ly: float,
    pillar: float,
    gap: float,
    height: float,
) -> None:
    scan = room_and_pillar(size_m=(lx, ly), pillar_m=pillar, spacing_m=pillar + gap)
    path = write_stl(tmp_path_factory.mktemp("panel") / "p.stl", scan.triangles)
    spec = FreeSpaceSpec(open_top_height_m=height)
    vm = import_map(path, resolution_m=RES, free_space=spec)
    assert vm.labelling is not None and vm.labelling.rule == "open-top"
    check_against_plan(vm, scan, height)


def test_a_tiny_result_from_a_seed_warns_too(tmp_path: Path) -> None:
    scan = room_and_pillar(size_m=(3.0, 2.0), spacing_m=100.0, wall_height_m=2.0)
    vm = import_map(
        write_stl(tmp_path / "closet.stl", scan.triangles),
        resolution_m=RES,
        free_seeds_m=[(1.5, 1.0, 0.5)],
    )
    assert vm.labelling is not None and vm.labelling.rule == "open-top"
    (warning,) = vm.labelling.warnings
    assert warning.startswith(f"only {vm.counts()['free']:,} voxels are free (")
    assert "open-top rule, the seeds' regions hold no more): the scan may be open" in warning
