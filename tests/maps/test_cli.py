"""``missionctl map import | info | render``: output contracts, exit codes, help texts."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from typer.main import get_command
from typer.testing import CliRunner

from missionctl.cli import app
from missionctl.maps import generate_tunnels

runner = CliRunner()
INFO_KEYS = [
    "shape",
    "resolution_m",
    "origin_m",
    "bounds_min_m",
    "bounds_max_m",
    "free",
    "occupied",
    "unknown",
]


@pytest.fixture
def tunnels_npz(tmp_path: Path) -> Path:
    path = tmp_path / "tunnels.npz"
    generate_tunnels(seed=7).save(path)
    return path


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    """Through ``main()``, which maps library errors to exit code 1."""
    return subprocess.run(
        [sys.executable, "-m", "missionctl", *args], capture_output=True, text=True, check=False
    )


def test_info_json_has_exactly_the_documented_keys(tunnels_npz: Path) -> None:
    result = runner.invoke(app, ["map", "info", str(tunnels_npz), "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert list(doc) == INFO_KEYS
    assert doc["shape"] == [240, 120, 16]
    assert doc["resolution_m"] == 0.5
    assert doc["origin_m"] == [0.0, 0.0, 0.0]
    assert doc["bounds_min_m"] == [-0.25, -0.25, -0.25]
    assert doc["bounds_max_m"] == [119.75, 59.75, 7.75]
    assert doc["free"] + doc["occupied"] + doc["unknown"] == 240 * 120 * 16


def test_info_text(tunnels_npz: Path) -> None:
    result = runner.invoke(app, ["map", "info", str(tunnels_npz)])
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    assert [ln.split(":")[0] for ln in lines] == INFO_KEYS
    assert lines[0] == "shape: 240 x 120 x 16"


@pytest.mark.parametrize("extra", [[], ["--z", "2.0"]])
def test_render_writes_a_png(tunnels_npz: Path, tmp_path: Path, extra: list[str]) -> None:
    out = tmp_path / "top.png"
    result = runner.invoke(app, ["map", "render", str(tunnels_npz), "-o", str(out), *extra])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_import_writes_a_map_and_prints_its_info(tmp_path: Path) -> None:
    src = tmp_path / "box.obj"
    verts = [(x, y, z) for x in (0, 6) for y in (0, 4) for z in (0, 3)]
    faces = [(1, 2, 4, 3), (5, 7, 8, 6), (1, 5, 6, 2), (3, 4, 8, 7), (1, 3, 7, 5), (2, 6, 8, 4)]
    src.write_text(
        "\n".join(
            [f"v {x} {y} {z}" for x, y, z in verts] + [f"f {a} {b} {c} {d}" for a, b, c, d in faces]
        )
    )
    out = tmp_path / "box.npz"
    result = runner.invoke(
        app,
        [
            "map",
            "import",
            str(src),
            "-o",
            str(out),
            "--resolution",
            "0.5",
            "--free-seed",
            "3,2,1.5",
            "--json",
        ],
    )
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["output"] == str(out) and doc["free"] == 11 * 7 * 5
    again = runner.invoke(app, ["map", "info", str(out), "--json"])
    assert json.loads(again.stdout)["free"] == 11 * 7 * 5


def test_an_open_top_scan_imports_with_the_default_settings(cli, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from tests.maps.scans import drift_network, write_stl

    scan = drift_network()
    src = write_stl(tmp_path / "drifts.stl", scan.triangles)
    out = tmp_path / "drifts.npz"
    code, stdout, stderr = cli("map", "import", str(src), "-o", str(out), "-r", "0.5", "--json")
    assert code == 0, stderr
    doc = json.loads(stdout)
    true_voxels = scan.open_area_m2() * 3.0 / 0.5**3
    assert abs(doc["free"] - true_voxels) <= 0.15 * true_voxels
    assert doc["labelling"] == {
        "rule": "open-top",
        "note": "open-top rule, free space up to 3 m above the floor (auto: the closed rule "
        "labels only 0 voxels free)",
        "open_top_height_m": 3.0,
        "warnings": [],
    }
    assert f"free space: {doc['labelling']['note']}\n" in stderr
    # The closed rule, asked for by name, finds nothing, and says so loudly.
    code, stdout, stderr = cli(
        "map", "import", str(src), "-o", str(out), "-r", "0.5", "--enclosure", "closed"
    )
    assert code == 0
    assert "free: 0\n" in stdout
    assert "warning: only 0 voxels are free (0 % of the scan's" in stderr
    assert "try the open-top rule (enclosure open-top)" in stderr


def test_the_enclosure_choices_are_the_models() -> None:
    from missionctl.commands.map import EnclosureChoice
    from missionctl.spec.model import ENCLOSURES
    from missionctl.spec.schema import schema_for

    assert tuple(e.value for e in EnclosureChoice) == ENCLOSURES
    schema = schema_for("Mission")
    assert tuple(schema["$defs"]["free_space"]["properties"]["enclosure"]["enum"]) == ENCLOSURES


def test_errors_exit_1_with_the_message(cli, tmp_path: Path) -> None:
    missing = tmp_path / "missing.npz"
    result = run_cli("map", "info", str(missing))  # once through the real entry point
    assert result.returncode == 1
    assert result.stderr == f"error: {missing}: map file not found\n"
    assert result.stdout == ""
    src = tmp_path / "box.stl"
    src.write_text("solid x\nendsolid x\n")
    assert cli("map", "import", str(src), "-o", str(tmp_path / "o.npz")) == (
        1,
        "",
        f"error: {src}: a resolution is needed to voxelize '.stl' files\n",
    )


def test_render_errors_name_the_height_or_file(cli, tunnels_npz: Path, tmp_path: Path) -> None:
    png = tmp_path / "top.png"
    for z, shown in (("8", "8"), ("-1", "-1"), ("nan", "nan")):
        assert cli("map", "render", str(tunnels_npz), "-o", str(png), "--z", z) == (
            1,
            "",
            f"error: slice height z = {shown} m is outside the map (z from -0.25 to 7.75 m)\n",
        )
    text = tmp_path / "top.txt"
    _, _, err = cli("map", "render", str(tunnels_npz), "-o", str(text))
    assert err == (
        f"error: {text}: a render is written as PNG, SVG or PDF; name the output *.png, *.svg "
        "or *.pdf\n"
    )
    nowhere = tmp_path / "no" / "top.png"
    code, _, err = cli("map", "render", str(tunnels_npz), "-o", str(nowhere))
    assert code == 1
    assert err == f"error: {nowhere}: cannot write the render: No such file or directory\n"
    assert not png.exists()


def test_usage_errors_exit_2(tunnels_npz: Path, tmp_path: Path) -> None:
    result = runner.invoke(
        app,
        ["map", "import", str(tunnels_npz), "-o", str(tmp_path / "x.npz"), "--free-seed", "1,2"],
    )
    assert result.exit_code == 2
    assert "Invalid value for --free-seed: '1,2' is not a point x,y,z" in result.output
    result = runner.invoke(app, ["map", "import", str(tunnels_npz), "-o", str(tmp_path / "x.map")])
    assert result.exit_code == 2
    assert "must be named *.npz" in result.output and not (tmp_path / "x.map.npz").exists()
    assert runner.invoke(app, ["map", "render", str(tunnels_npz)]).exit_code == 2


def test_every_map_command_and_option_has_help() -> None:
    group = get_command(app)
    map_group = group.commands["map"]  # type: ignore[attr-defined]
    assert map_group.help
    for name in ("import", "info", "render"):
        command = map_group.commands[name]
        assert command.help, name
        for param in command.params:
            assert getattr(param, "help", None), f"{name} {param.name}"
