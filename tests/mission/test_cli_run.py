"""``missionctl run``: flags, exit codes, exact error text, the JSON contract on stdout."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from missionctl.cli import app
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, CliRun
from tests.maps.test_pointcheck import room_mission

REPORT_KEYS = {
    "duration_s",
    "total_distance_m",
    "distance_to_tasks_m",
    "rounds",
    "bytes_exchanged",
    "agents",
    "tasks",
    "events",
}


def _run(*args: str) -> tuple[int, str, str]:
    from missionctl.errors import MissionctlError

    # ``main()`` turns a MissionctlError into "error: ..." and exit 1; do the same here.
    runner = CliRunner()
    try:
        result = runner.invoke(app, ["run", str(FIELD_DEMO), *args], catch_exceptions=False)
    except MissionctlError as exc:
        return 1, "", f"error: {exc}"
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.parametrize(
    ("flag", "value", "message"),
    [
        ("--fail", "uav2", "--fail: expected AGENT@T (for example uav2@120), got 'uav2'"),
        ("--fail", "uav9@10", "--fail: unknown agent 'uav9' (agents: uav1, uav2, uav3)"),
        ("--comm-loss", "uav1@50", "--comm-loss: expected AGENT@T0-T1 (for example uav1@60-90)"),
        ("--comm-loss", "uav1@90-60", "--comm-loss: end 60 must be after start 90"),
        ("--add-task", "T9:1,2@5", "--add-task: expected ID:x,y,z@T"),
        ("--add-task", "T1:1,2,3@5", "--add-task: task id 'T1' already exists"),
        ("--cancel-task", "T42@5", "--cancel-task: unknown task 'T42' (tasks: T1, T2"),
        ("--fail", "uav1@-5", "--fail: expected AGENT@T (for example uav2@120), got 'uav1@-5'"),
        ("--comm-loss", "uav1@-5-10", "--comm-loss: expected AGENT@T0-T1"),
        ("--cancel-task", "T1@-3", "--cancel-task: expected ID@T (for example T3@60)"),
        ("--add-task", "T9:30,30,2@-1", "--add-task: expected ID:x,y,z@T"),
        # The rule of the documents' fields: finite, within the unit's bound.
        (
            "--fail",
            "uav1@" + "9" * 400,
            "--fail: fail_at_s must be a finite number, got .inf in 'uav1@999",
        ),
        (
            "--comm-loss",
            "uav1@10-2000000",
            "--comm-loss: comm_loss_s must be at most 1000000 in size, got 2000000",
        ),
        (
            "--add-task",
            "T9:30,3000000000,2@5",
            "--add-task: location_m must be at most 100000 in size, got 3000000000",
        ),
        ("--cancel-task", "T1@1e99", "--cancel-task: expected ID@T"),
        (
            "--cancel-task",
            "T7@50",
            "cancel: task 'T7' is cancelled at 50 s, before it is added at 116 s",
        ),
    ],
)
def test_bad_flags_exit_1_naming_the_value(flag: str, value: str, message: str) -> None:
    code, out, err = _run(flag, value)
    assert code == 1
    assert err.startswith("error: ") and message in err
    assert out == ""


def test_unknown_policy_is_named() -> None:
    # The registry is the one list of policies; an unknown name is a usage error (exit 2).
    code, _, err = _run("--policy", "magic")
    assert code == 2 and "'magic' is not one of bundle, greedy, local, reactive" in err


def test_json_report_plot(tmp_path: Path) -> None:
    report = tmp_path / "r.json"
    plot = tmp_path / "p.svg"
    code, out, err = _run(
        "--json",
        "--report",
        str(report),
        "--plot",
        str(plot),
        "--extent",
        "map",
        "--add-task",
        "T8:30,30,2@150",
    )
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == REPORT_KEYS
    assert report.read_text() == out
    assert plot.read_text().startswith("<?xml")  # the format follows the suffix
    assert {t["id"] for t in doc["tasks"]} == {f"T{i}" for i in range(1, 9)}
    assert set(doc["agents"][0]) == {"name", "distance_m", "tasks", "failed"}
    assert set(doc["tasks"][0]) == {
        "id",
        "added_s",
        "assigned_s",
        "finished_s",
        "execution_s",
        "agent",
        "status",
    }
    assert {t["status"] for t in doc["tasks"]} == {"finished"}
    assert "Duration" in err  # tables go to stderr with --json


def test_a_task_added_twice_is_refused() -> None:
    code, out, err = _run("--add-task", "T9:30,30,2@5", "--add-task", "T9:31,30,2@6")
    assert (code, out) == (1, "")
    assert err == "error: --add-task: task id 'T9' is added twice"


@pytest.mark.parametrize(
    ("flag", "name", "message"),
    [
        ("--report", "nowhere/r.json", "folder '{tmp}/nowhere' does not exist"),
        ("--plot", "nowhere/p.png", "folder '{tmp}/nowhere' does not exist"),
        ("--report", ".", "is a folder; name a file"),
        ("--plot", "p.xyz", "unknown format '.xyz' (use one of: avif, eps, gif"),
    ],
)
def test_unwritable_outputs_are_refused_before_the_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, flag: str, name: str, message: str
) -> None:
    def must_not_run(*args: object, **kwargs: object) -> None:
        raise AssertionError("the mission ran before its output paths were checked")

    monkeypatch.setattr("missionctl.flight.fly", must_not_run)
    target = tmp_path / name
    code, out, err = _run(flag, str(target))
    assert (code, out) == (1, "")
    assert err.startswith(f"error: {flag} {target}: ")
    assert message.format(tmp=tmp_path) in err


def test_bad_points_are_refused_in_validates_words(cli: CliRun, tmp_path: Path) -> None:
    # A scanned room (tests/maps/test_diagnosis.py): the inside of its pillar is unknown in the
    # map but rock in the mine, and it must be called rock, not "cannot be reached".
    path = room_mission(tmp_path, "[2.0, 2.0, 0.5]", "[5.0, 4.5, 1.5]")
    pillar = (
        f"{path}:7:26: tasks[0].location_m: (5.00, 4.50, 1.50) is inside rock, 1.0 m from free "
        "space; nearest free point (5.00, 3.50, 1.50)"
    )
    unknown = (
        "added task 'T9': (2.00, 2.00, 4.00) is in unknown space, 1.0 m from free space; "
        "nearest free point (2.00, 2.00, 3.00)"
    )
    assert cli("validate", str(path)) == (1, pillar + "\n", "1 problem in 1 file checked\n")
    assert cli("run", str(path), "--add-task", "T9:2,2,4@5") == (
        1,
        "",
        f"error: {pillar}\n{unknown}\n",
    )


def test_an_open_top_scan_names_a_pillar_rock_and_a_high_point_above_the_ceiling(
    cli: CliRun, tmp_path: Path
) -> None:
    # The mine: a scanned panel with no roof and a pillar, given as the mission's mesh.
    # The pillar's inside joins the unknown space over the scan, yet it is rock; a point above
    # the open-top height is above the flight ceiling that height sets.
    from tests.maps.scans import room_and_pillar, write_stl

    scan = room_and_pillar(size_m=(20.0, 20.0), pillar_m=4.0, spacing_m=10.0, wall_height_m=4.0)
    write_stl(tmp_path / "panel.stl", scan.triangles)
    path = tmp_path / "m.yaml"
    path.write_text(
        f"""kind: Mission
name: panel
map: {{file: panel.stl, resolution_m: 0.5}}
agents:
  - {{name: a, start_m: [3.0, 3.0, 0.5], library: {REFERENCE_LIBRARY.as_posix()}, speed_mps: 1}}
tasks:
  - {{id: T1, location_m: [10.0, 10.0, 1.5]}}
  - {{id: T2, location_m: [5.0, 5.0, 3.8]}}
  - {{id: T3, location_m: [5.0, 5.0, 1.5]}}
"""
    )
    code, out, err = cli("run", str(path))
    assert (code, out) == (1, "")
    assert err.splitlines()[-2:] == [
        f"error: {path}:7:26: tasks[0].location_m: (10.00, 10.00, 1.50) is inside rock, 2.5 m "
        "from free space; nearest free point (10.00, 12.50, 1.50)",
        f"{path}:8:26: tasks[1].location_m: (5.00, 5.00, 3.80) is above the flight ceiling (3 m "
        "above the floor; 3.55 m here), 0.8 m from free space; nearest free point (5.00, 5.00, "
        "3.00)",
    ]


def test_a_run_that_ends_in_an_error_still_writes_its_report(cli: CliRun, tmp_path: Path) -> None:
    """Issue 17: a run that ended in a MissionError wrote no report. Every agent fails at 5 s
    under ``reassign``: the mission cannot end, the fleet is brought down, and the report holds
    the error."""
    text = FIELD_DEMO.read_text().replace("policy: assume_done", "policy: reassign")
    text = text.replace("../../capability_libraries/px4_quadrotor.yaml", str(REFERENCE_LIBRARY))
    mission = tmp_path / "m.yaml"
    mission.write_text(text)
    report = tmp_path / "r.json"
    fails = [arg for name in ("uav1", "uav2", "uav3") for arg in ("--fail", f"{name}@5")]
    code, _, err = cli("run", str(mission), *fails, "--report", str(report))
    assert code == 1
    assert err.splitlines()[-1].startswith("error: every agent has failed (the last at 5 s)")
    marker = json.loads(report.read_text())["interrupted"]
    assert marker["reason"].startswith("error: every agent has failed (the last at 5 s)")
    assert marker["action"] == "land" and marker["settled"] is True
