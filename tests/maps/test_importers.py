"""Importers on the real maps in tests/data, and on small synthetic meshes and clouds with known answers."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from missionctl.errors import MapError
from missionctl.maps import FREE, OCCUPIED, VoxelMap, importers
from missionctl.maps.importers import import_map
from missionctl.maps.labelling import label_free_space
from missionctl.maps.octomap import octomap_to_map, read_octomap
from missionctl.maps.sdf import read_world
from missionctl.spec.model import FreeSpaceSpec


def free_iou(a: VoxelMap, b: VoxelMap) -> float:
    """Overlap of two maps' free space in world coordinates (same resolution)."""
    offset = np.round((b.origin_m - a.origin_m) / a.resolution_m).astype(int)
    cells = np.argwhere(b.state == FREE) + offset
    inside = a.index_in_bounds(cells)
    both = int(np.sum(a.state[tuple(cells[inside].T)] == FREE))
    return both / (a.counts()["free"] + len(cells) - both)


def test_stl_mine_matches_the_reference_voxelization(data_dir: Path) -> None:
    vm = import_map(data_dir / "mine_gm_kum" / "GM-KUM.stl", resolution_m=0.5)
    ref = VoxelMap.load(data_dir / "mine_gm_kum" / "GM-KUM_0p5m.npz")
    c = vm.counts()
    assert abs(c["free"] - 8_251) < 0.1 * 8_251
    assert abs(c["occupied"] - 11_120) < 0.1 * 11_120
    assert free_iou(vm, ref) > 0.8
    # 110 x 36 x 8 m mine.
    extent = vm.bounds_max_m - vm.bounds_min_m
    assert np.all(np.abs(extent - [113.5, 39.5, 12.0]) < 1.0)


def test_sdf_cave_matches_the_reference_voxelization(data_dir: Path) -> None:
    world = data_dir / "cave_ltu" / "cave_world1.sdf"
    placements = read_world(world)
    tiles = [p for p in placements if p.model != "tunnel_entrance"]
    assert len(tiles) == 33  # 33 tiles and the entrance
    ref = VoxelMap.load(data_dir / "cave_ltu" / "cave_world1_0p5m.npz")
    seed = (-30.0, 20.0, 2.0)  # a junction of the cave
    assert ref.is_free(seed)
    vm = import_map(world, resolution_m=0.5, free_seeds_m=[seed])
    c = vm.counts()
    assert abs(c["free"] - 75_666) < 0.1 * 75_666
    assert free_iou(vm, ref) > 0.85
    # Surfaces agree: nearly every occupied voxel of the reference is occupied here too.
    offset = np.round((ref.origin_m - vm.origin_m) / 0.5).astype(int)
    cells = np.argwhere(ref.state == OCCUPIED) + offset
    assert np.mean(vm.state[tuple(cells.T)] == OCCUPIED) > 0.95


@pytest.mark.parametrize("name", ["geb079.bt", "geb079_converted.ot"])
def test_octomap_reader_counts(data_dir: Path, name: str) -> None:
    leaves = read_octomap(data_dir / "octomap" / name)
    assert leaves.n_nodes == 532_566
    assert len(leaves.size) == 428_144
    assert int(leaves.occupied.sum()) == 143_729
    assert leaves.resolution_m == 0.08
    # At the tree's resolution every leaf becomes size^3 voxels, and leaves do not overlap.
    vm = octomap_to_map(leaves)
    c = vm.counts()
    assert c["occupied"] == int((leaves.size[leaves.occupied] ** 3).sum())
    assert c["free"] == int((leaves.size[~leaves.occupied] ** 3).sum())


def test_bt_and_ot_give_the_same_map(data_dir: Path) -> None:
    a = import_map(data_dir / "octomap" / "geb079.bt", resolution_m=0.4)
    b = import_map(data_dir / "octomap" / "geb079_converted.ot", resolution_m=0.4)
    assert np.array_equal(a.state, b.state)
    # An indoor corridor of about 39 x 15 x 3 m.
    extent = a.bounds_max_m - a.bounds_min_m
    assert np.all(np.abs(extent - [39.0, 15.0, 3.1]) < 0.5)


def test_octomap_errors(tmp_path: Path, data_dir: Path) -> None:
    tree = data_dir / "octomap" / "geb079.bt"
    with pytest.raises(MapError) as err:
        import_map(tree, resolution_m=0.0)  # not taken for "the tree's own resolution"
    assert str(err.value) == f"{tree}: resolution must be > 0 and finite, got 0"
    with pytest.raises(MapError) as err:
        import_map(tree, resolution_m=0.001)
    assert str(err.value) == (
        f"{tree}: at 0.001 m the OctoMap's grid (38,960 x 14,960 x 3,120) would have "
        "1,818,465,792,000 voxels (limit 100,000,000); use a coarser resolution (at least 0.027 m)"
    )
    bad = tmp_path / "bad.bt"
    bad.write_bytes(b"hello")
    with pytest.raises(MapError) as err:
        read_octomap(bad)
    assert str(err.value) == (
        f"{bad}: not an OctoMap file (first line must start '# Octomap OcTree')"
    )
    header = b"# Octomap OcTree binary file\nid OcTree\nsize 532566\nres 0.08\ndata\n"
    for old, new, why in (
        (b"res 0.08", b"res 0", "lacks a valid 'res' line (a resolution > 0)"),
        (b"res 0.08", b"res nan", "lacks a valid 'res' line (a resolution > 0)"),
        (b"res 0.08\n", b"", "lacks a valid 'res' line (a resolution > 0)"),
        (b"size 532566", b"size many", "'size many' is not a count"),
    ):
        bad.write_bytes(header.replace(old, new))
        with pytest.raises(MapError) as err:
            read_octomap(bad)
        assert str(err.value) == f"{bad}: OctoMap header {why}"
    cut = tmp_path / "cut.bt"
    cut.write_bytes((data_dir / "octomap" / "geb079.bt").read_bytes()[:5000])
    with pytest.raises(
        MapError, match=r"cut\.bt: OctoMap tree data is corrupt: tree data ends early$"
    ):
        read_octomap(cut)


# -- synthetic surfaces --------------------------------------------------------------------


def box_obj(
    path: Path,
    lo: tuple[float, ...],
    hi: tuple[float, ...],
    *,
    open_face: str = "",
    hole: bool = False,
) -> Path:
    """An axis-aligned box as OBJ quads; ``open_face`` ('+x') is left out, ``hole`` cuts one."""
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    v = [(x, y, z) for x in (x0, x1) for y in (y0, y1) for z in (z0, z1)]
    faces = {
        "-x": (1, 2, 4, 3),
        "+x": (5, 7, 8, 6),
        "-y": (1, 5, 6, 2),
        "+y": (3, 4, 8, 7),
        "-z": (1, 3, 7, 5),
        "+z": (2, 6, 8, 4),
    }
    lines = [f"v {x} {y} {z}" for x, y, z in v]
    lines += ["f " + " ".join(map(str, f)) for k, f in faces.items() if k != open_face]
    if hole:  # a +z roof split in two with a 0.6 m slot between them
        lines = [ln for ln in lines if ln != "f " + " ".join(map(str, faces["+z"]))]
        xm = (x0 + x1) / 2
        n = len(v)
        lines += [f"v {x} {y} {z1}" for x in (xm - 0.3, xm + 0.3) for y in (y0, y1)]
        lines += [f"f 2 {n + 1} {n + 2} 4", f"f {n + 3} 6 8 {n + 4}"]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_closed_box_fills_its_inside(tmp_path: Path) -> None:
    vm = import_map(
        box_obj(tmp_path / "box.obj", (0, 0, 0), (6, 4, 3)),
        resolution_m=0.5,
        free_seeds_m=[(3.0, 2.0, 1.5)],
    )
    # Interior voxel centres strictly inside the walls' voxels: 11 x 7 x 5.
    assert vm.counts()["free"] == 11 * 7 * 5
    assert vm.is_free((3.0, 2.0, 1.5)) and not vm.is_free((-0.5, 2.0, 1.5))


def test_a_small_hole_does_not_leak(tmp_path: Path) -> None:
    vm = import_map(
        box_obj(tmp_path / "holed.obj", (0, 0, 0), (6, 4, 3), hole=True),
        resolution_m=0.5,
        free_seeds_m=[(3.0, 2.0, 1.5)],
    )
    free = vm.counts()["free"]
    # At most the 0.6 m slot's plug (one row of voxels) joins the inside.
    assert 0.8 * 11 * 7 * 5 <= free <= 11 * 7 * 5 + 2 * 7


def test_an_open_entrance_does_not_leak(tmp_path: Path) -> None:
    # A drift 20 m long, open at its +x end (the portal).
    path = box_obj(tmp_path / "drift.obj", (0, 0, 0), (20, 4, 3), open_face="+x")
    closed = import_map(path, resolution_m=0.5, free_space=FreeSpaceSpec(enclosure="closed"))
    # Six-direction enclosure: the straight drift sees out of its portal, nothing is filled.
    assert closed.counts()["free"] == 0
    assert closed.labelling is not None and closed.labelling.rule == "closed"
    assert "only 0 voxels are free" in closed.labelling.warnings[0]
    occupied = closed.state == OCCUPIED
    five = label_free_space(
        occupied,
        origin_m=closed.origin_m,
        resolution_m=0.5,
        seeds_m=[(5.0, 2.0, 1.5)],
        free_space=FreeSpaceSpec(enclosure="closed"),
        enclosed_directions=5,
    )
    # auto falls back to the open-top rule: the floor ends at the portal, and so does the fill.
    auto = import_map(path, resolution_m=0.5, free_seeds_m=[(5.0, 2.0, 1.5)])
    assert auto.labelling is not None and auto.labelling.rule == "open-top"
    assert auto.labelling.note == (
        "open-top rule, free space up to 3 m above the floor (auto: free-space seed "
        "(5.00, 2.00, 1.50) is not enclosed under the closed rule)"
    )
    for vm in (five, auto):
        world = vm.index_to_world(np.argwhere(vm.state == FREE))
        assert world[:, 0].max() <= 20.0 and world[:, 1].min() > 0 and world[:, 2].max() < 3.0
        assert len(world) >= 0.8 * 39 * 7 * 5


def test_y_up_mesh_is_rotated(tmp_path: Path) -> None:
    path = box_obj(tmp_path / "yup.obj", (0, 0, 0), (6, 3, 4))  # 3 m tall along y
    vm = import_map(path, resolution_m=0.5, up="y")
    extent = vm.bounds_max_m - vm.bounds_min_m
    # x stays, y = -z (4 m deep), z = y (3 m tall), plus the grid's padding of 3 voxels a side.
    assert np.allclose(extent, np.array([6.0, 4.0, 3.0]) + 0.5 + 3.0)


def test_point_clouds(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    # Points on the walls of a 6 x 4 x 3 m room, dense enough to close it.
    pts = []
    for axis in range(3):
        for side in (0.0, (6.0, 4.0, 3.0)[axis]):
            p = rng.uniform(0, 1, (20_000, 3)) * [6.0, 4.0, 3.0]
            p[:, axis] = side
            pts.append(p)
    cloud = np.concatenate(pts)
    xyz = tmp_path / "room.xyz"
    np.savetxt(xyz, cloud)
    vm = import_map(xyz, resolution_m=0.5, free_seeds_m=[(3.0, 2.0, 1.5)])
    assert vm.counts()["free"] == 11 * 7 * 5
    import open3d as o3d

    ply = tmp_path / "room.ply"
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(cloud))
    o3d.io.write_point_cloud(str(ply), pcd)
    assert import_map(ply, resolution_m=0.5).counts()["free"] == 11 * 7 * 5


def test_stl_and_ply_meshes_through_open3d(tmp_path: Path) -> None:
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh.create_box(6.0, 4.0, 3.0)
    for name in ("box.stl", "box.ply", "box.off"):
        path = tmp_path / name
        mesh.compute_triangle_normals()
        o3d.io.write_triangle_mesh(str(path), mesh)
        assert import_map(path, resolution_m=0.5).counts()["free"] == 11 * 7 * 5, name


# -- errors --------------------------------------------------------------------------------


def test_seed_errors_name_the_file_and_the_point(tmp_path: Path) -> None:
    path = box_obj(tmp_path / "box.obj", (0, 0, 0), (6, 4, 3))
    with pytest.raises(MapError) as err:
        import_map(path, resolution_m=0.5, free_seeds_m=[(0.0, 2.0, 1.5)])
    assert str(err.value) == (
        f"{path}: free-space seed (0.00, 2.00, 1.50) is inside rock (occupied voxel [3, 7, 6])"
    )
    with pytest.raises(MapError) as err:
        import_map(path, resolution_m=0.5, free_seeds_m=[(30.0, 2.0, 1.5)])
    assert str(err.value) == (
        f"{path}: free-space seed (30.00, 2.00, 1.50) is outside the map (bounds "
        "(-1.75, -1.75, -1.75) to (7.75, 5.75, 4.75))"
    )
    with pytest.raises(MapError) as err:
        import_map(path, resolution_m=0.5, free_seeds_m=[(-1.5, 2.0, 1.5)])
    assert str(err.value) == (
        f"{path}: free-space seed (-1.50, 2.00, 1.50) is not in open space under the closed or "
        "the open-top rule (no floor within 3 m below it): it is outside the mine, or in a gap "
        "narrower than the gap closing"
    )
    closed = FreeSpaceSpec(enclosure="closed")
    with pytest.raises(MapError) as err:
        import_map(path, resolution_m=0.5, free_seeds_m=[(-1.5, 2.0, 1.5)], free_space=closed)
    assert str(err.value) == (
        f"{path}: free-space seed (-1.50, 2.00, 1.50) is not enclosed by the map's surfaces under "
        "the closed rule (it is outside the mine, in a gap narrower than the gap closing, or the "
        "scan has no roof: try enclosure open-top)"
    )
    # A mission names its seeds after the agents whose starts they are.
    with pytest.raises(MapError) as err:
        import_map(
            path,
            resolution_m=0.5,
            free_seeds_m=[(3.0, 2.0, 1.5), (3.0, 2.0, 9.0)],
            seed_names=["agent 'a1' start_m", "agent 'a2' start_m"],
        )
    assert str(err.value) == (
        f"{path}: agent 'a2' start_m (3.00, 2.00, 9.00) is outside the map (bounds "
        "(-1.75, -1.75, -1.75) to (7.75, 5.75, 4.75))"
    )


def test_sdf_errors_name_the_model(tmp_path: Path) -> None:
    box_obj(tmp_path / "box.obj", (0, 0, 0), (6, 4, 3))

    def world(pose: str, scale: str) -> Path:
        path = tmp_path / "world.sdf"
        mesh = f"<mesh><uri>box.obj</uri><scale>{scale}</scale></mesh>"
        path.write_text(
            '<sdf version="1.6"><world name="w"><model name="drift">'
            f'<pose>{pose}</pose><link name="l"><collision name="c"><geometry>{mesh}'
            "</geometry></collision></link></model></world></sdf>"
        )
        return path

    assert len(read_world(world("1 2 3 0 0 0", "1 1 1"))) == 1
    path = world("0 0 zero 0 0 0", "1 1 1")
    with pytest.raises(MapError) as err:
        read_world(path)
    assert str(err.value) == (
        f"{path}: model 'drift': SDF pose x y z roll pitch yaw '0 0 zero 0 0 0' must be 6 finite "
        "numbers"
    )
    with pytest.raises(MapError) as err:
        read_world(world("0 0 0 0 0 0", "2 2"))
    assert str(err.value) == f"{path}: model 'drift': mesh scale '2 2' must be 3 finite numbers"
    with pytest.raises(MapError) as err:
        read_world(world("0 0 nan 0 0 0", "1 1 1"))
    assert str(err.value) == (
        f"{path}: model 'drift': SDF pose x y z roll pitch yaw '0 0 nan 0 0 0' must be 6 finite "
        "numbers"
    )


def test_format_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(MapError, match=r"nothing\.stl: map file not found$"):
        import_map(tmp_path / "nothing.stl", resolution_m=0.5)
    doc = tmp_path / "map.docx"
    doc.write_text("x")
    with pytest.raises(MapError, match=r"map\.docx: unsupported map format '\.docx'; supported: "):
        import_map(doc)
    obj = box_obj(tmp_path / "box.obj", (0, 0, 0), (1, 1, 1))
    with pytest.raises(MapError) as err:
        import_map(obj)
    assert str(err.value) == f"{obj}: a resolution is needed to voxelize '.obj' files"
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    with pytest.raises(MapError, match=r"empty\.obj: no triangles or points found in the file$"):
        import_map(empty, resolution_m=0.5)
    # Refused from the bounds alone: sampling 12 triangles at 0.25 mm first took 34 s and GBs.
    with monkeypatch.context() as patch:
        patch.setattr(importers, "voxelize_triangles", lambda *a: pytest.fail("sampled first"))
        with pytest.raises(MapError) as err:
            import_map(obj, resolution_m=0.001)
    assert str(err.value) == (
        f"{obj}: at 0.001 m the grid (1,007 x 1,007 x 1,007) would have 1,021,147,343 voxels "
        "(limit 100,000,000); use a coarser resolution (at least 0.0022 m)"
    )
    for bad in (0.0, -0.5, math.inf, math.nan):
        with pytest.raises(MapError) as err:
            import_map(obj, resolution_m=bad)
        assert str(err.value) == f"{obj}: resolution must be > 0 and finite, got {bad:g}"
    broken = tmp_path / "broken.obj"
    broken.write_text("v 0 0 0\nv 1 0 zero\n")
    with pytest.raises(MapError) as err:
        import_map(broken, resolution_m=0.5)
    assert str(err.value) == (
        f"{broken}:2: cannot parse 'v 1 0 zero': could not convert string to float: 'zero'"
    )
    broken.write_text("v 0 0 0\nv 1 0\n")
    with pytest.raises(MapError, match=r"broken\.obj:2: cannot parse 'v 1 0': a vertex needs x"):
        import_map(broken, resolution_m=0.5)


def test_progress_fills_with_a_real_fraction_in_every_stage(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from missionctl.maps import sampling
    from tests.maps.scans import drift_network, write_stl

    monkeypatch.setattr(sampling, "CHUNK_POINTS", 5_000)  # many chunks from a small mesh
    seen: list[tuple[str, float]] = []
    path = write_stl(tmp_path / "d.stl", drift_network(strips=4).triangles)
    import_map(path, resolution_m=0.5, report=lambda stage, f: seen.append((stage, f)))
    stages: dict[str, list[float]] = {}
    for stage, fraction in seen:
        stages.setdefault(stage.split(":")[0], []).append(fraction)
    assert list(stages) == ["reading d.stl", "voxelizing 96 triangles", "labelling free space"]
    for name, fractions in stages.items():
        assert fractions == sorted(fractions) and fractions[-1] == 1.0, name
        assert all(0.0 <= f <= 1.0 for f in fractions), name
    voxelizing = stages["voxelizing 96 triangles"]
    assert len(voxelizing) > 10 and len(set(voxelizing)) == len(voxelizing)


def test_a_long_thin_strip_is_sampled_by_its_area() -> None:
    from missionctl.maps.sampling import triangle_segments

    # A strip 120 m long and 10 cm wide, at a spacing of 12.5 cm.
    v = np.array([[0.0, 0.0, 0.0], [120.0, 0.0, 0.0], [120.0, 0.1, 0.0]])
    starts, ends, steps = triangle_segments(v, np.array([[0, 1, 2]]), 0.125)
    samples = int((steps + 1).sum())
    # One row along the strip (its longest edge), the opposite corner and the two other edges,
    # one of them 120 m long too: about 2 x 960 samples, where a barycentric grid has 460,000.
    assert 1_900 < samples < 2_000
    # Every sample is on the triangle, and consecutive samples of a segment are <= 12.5 cm apart.
    lengths = np.linalg.norm(ends - starts, axis=1)
    assert np.all(lengths / np.maximum(steps, 1) <= 0.125 + 1e-12)
