"""``validate`` checks every start and task point against the mission's map."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from missionctl.maps import FREE, OCCUPIED, VoxelMap, loading
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, CliRun
from tests.maps.test_diagnosis import ROOM

LIB = REFERENCE_LIBRARY.as_posix()


def field_demo(tmp_path: Path, *edits: tuple[str, str], name: str = "mission.yaml") -> Path:
    """The field demo, with its library path made absolute and ``edits`` applied."""
    text = FIELD_DEMO.read_text().replace("../../capability_libraries/px4_quadrotor.yaml", LIB)
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_task_in_rock_is_an_error_with_its_line_and_the_nearest_free_point(
    cli: CliRun, tmp_path: Path
) -> None:
    path = field_demo(
        tmp_path,
        ("location_m: [30.0, 30.0, 2.0]", "location_m: [100.0, 5.0, 2.0]"),
        ("start_m: [4.0, 28.0, 1.0]", "start_m: [4.0, 28.0, -1.0]"),
    )
    code, out, err = cli("validate", str(path))
    assert (code, err) == (1, "2 problems in 1 file checked\n")
    assert out.splitlines() == [
        f"{path}:25:14: agents[2].start_m: (4.00, 28.00, -1.00) is outside the map (bounds "
        "(-0.25, -0.25, -0.25) to (119.75, 59.75, 7.75)), 2.0 m from free space; "
        "nearest free point (4.00, 28.00, 1.00)",
        f"{path}:29:26: tasks[0].location_m: (100.00, 5.00, 2.00) is inside rock, 18.6 m from "
        "free space; nearest free point (82.00, 9.50, 2.00)",
    ]
    assert cli("validate", "--no-map", str(path)) == (0, "", "1 file valid\n")


def room_mission(tmp_path: Path, start_m: str, *locations: str) -> Path:
    """A mission on ROOM (written as room.npz): agent ``a`` at ``start_m``, tasks T1, T2 ... at
    ``locations`` (as written in YAML: ``[2.0, 2.0, 4.0]``); agents[0].start_m is at line 5,
    column 24, and tasks[i].location_m at line 7 + i, column 26."""
    ROOM.save(tmp_path / "room.npz")
    tasks = "".join(f"  - {{id: T{i}, location_m: {loc}}}\n" for i, loc in enumerate(locations, 1))
    path = tmp_path / "m.yaml"
    path.write_text(
        "kind: Mission\nname: room\nmap: {file: room.npz}\nagents:\n"
        f"  - {{name: a, start_m: {start_m}, library: {LIB}, speed_mps: 1}}\n"
        f"tasks:\n{tasks}"
    )
    return path


def test_npz_map_rock_behind_a_surface_and_unknown_space(cli: CliRun, tmp_path: Path) -> None:
    path = room_mission(tmp_path, "[5.0, 4.5, 1.5]", "[2.0, 2.0, 4.0]", "[2.0, 2.0, 2.0]")
    code, out, _ = cli("validate", "--json", str(path))
    assert code == 1
    assert [(p["line"], p["column"], p["path"], p["message"]) for p in json.loads(out)] == [
        (
            5,
            24,
            "agents[0].start_m",
            "agents[0].start_m: (5.00, 4.50, 1.50) is inside rock, 1.0 m from free space; "
            "nearest free point (5.00, 3.50, 1.50)",
        ),
        (
            7,
            26,
            "tasks[0].location_m",
            "tasks[0].location_m: (2.00, 2.00, 4.00) is in unknown space, 1.0 m from free "
            "space; nearest free point (2.00, 2.00, 3.00)",
        ),
    ]


def test_a_map_that_cannot_be_read_is_located_at_map_file(cli: CliRun, tmp_path: Path) -> None:
    (tmp_path / "bad.npz").write_text("not a zip")
    path = field_demo(
        tmp_path,
        (
            "generator: {type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}",
            "file: bad.npz",
        ),
    )
    code, out, _ = cli("validate", str(path))
    assert code == 1
    assert out == (
        f"{path}:9:9: map.file: {tmp_path / 'bad.npz'}: cannot read voxel map: not an .npz "
        "(zip) archive\n"
    )


def test_a_mesh_map_is_noted_as_not_checked(cli: CliRun, tmp_path: Path) -> None:
    (tmp_path / "mine.stl").write_text("solid x\nendsolid x\n")
    path = field_demo(
        tmp_path,
        (
            "generator: {type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}",
            "file: mine.stl\n  resolution_m: 0.5",
        ),
    )
    assert cli("validate", str(path)) == (
        0,
        "",
        f"note: {path}:9:9: points not checked against the map: 'mine.stl' has not been "
        "imported with these starts yet (validate does not voxelize scans; `missionctl plan` "
        "or `run` imports it once, into the map cache)\n1 file valid\n",
    )


def test_a_scan_in_the_map_cache_is_checked(cli: CliRun, tmp_path: Path) -> None:
    from missionctl.maps.cache import MapCache
    from missionctl.maps.loading import load_mission_map
    from missionctl.spec import load_mission

    # A closed 6 x 4 x 3 m box, as a mesh.
    verts = [(x, y, z) for x in (0, 6) for y in (0, 4) for z in (0, 3)]
    faces = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    (tmp_path / "box.obj").write_text(
        "\n".join(
            [f"v {x} {y} {z}" for x, y, z in verts] + [f"f {a} {b} {c} {d}" for a, b, c, d in faces]
        )
    )
    path = tmp_path / "m.yaml"
    path.write_text(
        f"""kind: Mission
name: box
map: {{file: box.obj, resolution_m: 0.5}}
agents:
  - {{name: a, start_m: [3, 2, 1.5], library: {LIB}, speed_mps: 1}}
tasks:
  - {{id: T1, location_m: [3, 2, 2.5]}}
  - {{id: T2, location_m: [3, 2, 9]}}
"""
    )
    code, _, err = cli("validate", str(path))
    assert code == 0 and "has not been imported with these starts yet" in err
    # What plan and run do on their first use of the map.
    load_mission_map(load_mission(path), cache=MapCache.default())
    code, out, err = cli("validate", str(path))
    assert (code, err) == (1, "1 problem in 1 file checked\n")
    assert out.startswith(
        f"{path}:8:26: tasks[1].location_m: (3.00, 2.00, 9.00) is outside the map"
    )
    # Without the cache the scan is not checked again.
    code, _, err = cli("validate", "--no-cache", str(path))
    assert code == 0 and "has not been imported" in err


def test_missions_that_share_a_map_load_it_once(
    cli: CliRun, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[object] = []
    real = loading.load_map

    def counting(spec, *args, **kwargs):  # type: ignore[no-untyped-def]
        calls.append(spec)
        return real(spec, *args, **kwargs)

    monkeypatch.setattr(loading, "load_map", counting)
    for name in ("a.yaml", "b.yaml", "c.yaml"):
        field_demo(tmp_path, name=name)
    assert cli("validate", str(tmp_path)) == (0, "", "3 files valid\n")
    assert len(calls) == 1


def test_a_task_above_the_ceiling_of_every_agent_that_can_do_it(
    cli: CliRun, tmp_path: Path
) -> None:
    # A 1 m ceiling over the drifts' floor (rock top at 0.75 m); uav1 may fly to 3 m, so only
    # T4, which needs uav2's gas sensor, is too high. uav2 and uav3 take off to 0.5 m, under
    # the ceiling, so that only the task is at fault.
    path = field_demo(
        tmp_path,
        ("  risk: {", "  ceiling_m: 1.0\n  risk: {"),
        (
            "    link: udpin:127.0.0.1:14540\n",
            "    link: udpin:127.0.0.1:14540\n    ceiling_m: 3.0\n",
        ),
        *(
            (
                f"    link: udpin:127.0.0.1:{port}\n",
                f"    link: udpin:127.0.0.1:{port}\n    takeoff_height_m: 0.5\n",
            )
            for port in (14541, 14542)
        ),
    )
    code, out, _ = cli("validate", str(path))
    assert (code, out) == (
        1,
        f"{path}:36:26: tasks[3].location_m: (30.00, 10.00, 2.00) is above the flight ceiling "
        "(1 m above the floor; 1.25 m here), 0.5 m from free space; nearest free point "
        "(30.00, 10.00, 1.50)\n",
    )


def test_json_and_github_formats_contradict(cli: CliRun) -> None:
    code, out, err = cli("validate", "--json", "--format", "github", str(FIELD_DEMO))
    assert (code, out) == (2, "")
    assert "--json is --format json; give one of them" in err


def test_a_task_walled_off_from_every_agent_that_can_do_it(cli: CliRun, tmp_path: Path) -> None:
    # Two rooms of free space, 20 x 10 x 4 m in all, and 2 m of rock between them: T2 is free
    # but in the other room. run refuses it before anything flies; validate does too.
    state = np.full((40, 20, 8), OCCUPIED, dtype=np.uint8)
    state[1:-1, 1:-1, 1:-1] = FREE
    state[18:22] = OCCUPIED
    VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5).save(tmp_path / "rooms.npz")
    path = tmp_path / "m.yaml"
    path.write_text(
        "kind: Mission\nname: rooms\nmap: {file: rooms.npz}\nagents:\n"
        f"  - {{name: a, start_m: [3.0, 5.0, 1.5], library: {LIB}, speed_mps: 1}}\n"
        f"  - {{name: b, start_m: [4.0, 5.0, 1.5], library: {LIB}, speed_mps: 1,"
        " capabilities: [gas_sensor]}\n"
        "tasks:\n"
        "  - {id: T1, location_m: [6.0, 5.0, 1.5]}\n"
        "  - {id: T2, location_m: [15.0, 5.0, 1.5]}\n"
        "  - {id: T3, location_m: [16.0, 5.0, 1.5], requires: gas_sensor}\n"
    )
    code, out, err = cli("validate", str(path))
    assert (code, err) == (1, "2 problems in 1 file checked\n")
    assert out.splitlines() == [
        f"{path}:9:26: tasks[1].location_m: task 'T2' at (15.00, 5.00, 1.50) cannot be reached "
        "from the start of any agent that can do it (a, b): its free space is walled off from "
        "theirs",
        f"{path}:10:26: tasks[2].location_m: task 'T3' at (16.00, 5.00, 1.50) cannot be reached "
        "from the start of any agent that can do it (b): its free space is walled off from "
        "theirs",
    ]
    code, _, err = cli("run", str(path))
    assert code == 1 and "task 'T2'" in err and "cannot be reached" in err
    # With a door in the wall, every task is reachable.
    state[18:22, 9:11, 1:5] = FREE
    VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5).save(tmp_path / "rooms.npz")
    assert cli("validate", str(path)) == (0, "", "1 file valid\n")
