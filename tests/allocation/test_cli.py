"""``missionctl plan``: every policy on the field demo, the JSON contract, and bad inputs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from missionctl.allocation import policy_names, registered_policies
from tests.conftest import FIELD_DEMO, REFERENCE_LIBRARY, CliRun

POLICIES = policy_names()
QUEUE_POLICIES = tuple(n for n, c in registered_policies().items() if c.plans_queues)


@pytest.mark.parametrize("policy", POLICIES)
def test_plan_json_on_the_field_demo(cli: CliRun, policy: str) -> None:
    code, out, err = cli("plan", str(FIELD_DEMO), "--policy", policy, "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert {"agents", "tasks", "costs", "awards", "objective"} <= set(doc)
    assert doc["agents"] == ["uav1", "uav2", "uav3"]
    # T7 is added by the operator at 116 s: not in the start-state plan, and said so.
    assert doc["tasks"] == ["T1", "T2", "T3", "T4", "T5", "T6"]
    assert doc["deferred"] == ["T7"]
    assert "not planned, added later by the operator: T7" in err
    costs = doc["costs"]
    assert len(costs) == 3 and all(len(row) == 6 for row in costs)
    # T4 requires gas_sensor, which only uav2 carries.
    assert costs[0][3] is None and costs[2][3] is None and costs[1][3] > 0
    awarded = [(a["agent"], a["task"]) for a in doc["awards"]]
    assert len({t for _, t in awarded}) == len(awarded)
    assert ("uav2", "T4") in awarded or doc["policy"] == "local"
    for award in doc["awards"]:
        assert set(award) == {"agent", "task", "cost", "length_m"}
        assert award["cost"] >= 0
    if policy in QUEUE_POLICIES:
        assert set(doc["queues"]) == {"uav1", "uav2", "uav3"}
        assert sorted(t for q in doc["queues"].values() for t in q) == doc["tasks"]
        legs = sum(a["length_m"] for a in doc["awards"])
        assert doc["planned_distance_m"] == pytest.approx(legs, abs=1e-4)
        assert doc["planned_makespan_s"] > 0
    else:
        assert "queues" not in doc and "planned_distance_m" not in doc
        assert len(doc["awards"]) == 3
        for award in doc["awards"]:
            row = doc["agents"].index(award["agent"])
            assert award["cost"] == costs[row][doc["tasks"].index(award["task"])]


def test_bundle_plans_an_earlier_finish_than_the_single_drone_tour(cli: CliRun) -> None:
    plans = {}
    for policy in ("bundle", "tour"):
        code, out, _ = cli("plan", str(FIELD_DEMO), "--policy", policy, "--json")
        assert code == 0
        plans[policy] = json.loads(out)
    # The three agents start 2 m apart, so the tour is the shortest plan; bundle's distance
    # objective keeps within 5 % of the MiniMax makespan, so it spreads the tasks instead.
    bundle, tour = plans["bundle"], plans["tour"]
    assert bundle["planned_makespan_s"] < tour["planned_makespan_s"]
    assert bundle["planned_distance_m"] >= tour["planned_distance_m"] - 1e-6
    assert sum(len(q) > 0 for q in plans["tour"]["queues"].values()) == 1


def test_plan_text_prints_tables(cli: CliRun) -> None:
    code, out, _ = cli("plan", str(FIELD_DEMO), "--policy", "bundle")
    assert code == 0
    assert "bids (distance, m x cost_scale)" in out
    assert "policy bundle: queues" in out
    assert "planned distance" in out


def test_plan_local_radius_override(cli: CliRun) -> None:
    code, out, _ = cli("plan", str(FIELD_DEMO), "-p", "local", "--radius-m", "30", "--json")
    assert code == 0
    doc = json.loads(out)
    columns = list(zip(*doc["costs"], strict=True))
    # T1 is within 30 m of everyone; every other task is out of everyone's radius and keeps
    # only its nearest capable agent as a bidder.
    assert all(c is not None and c <= 30 for c in columns[0])
    for column in columns[1:]:
        bids = [c for c in column if c is not None]
        assert len(bids) == 1 and bids[0] > 30


def _mission(tmp_path: Path, agents: str, tasks: str) -> Path:
    path = tmp_path / "mission.yaml"
    path.write_text(
        f"""kind: Mission
name: broken
map:
  generator: {{type: tunnels, seed: 7, size_m: [120, 60, 8], resolution_m: 0.5}}
agents:
{agents}
tasks:
{tasks}
""",
        encoding="utf-8",
    )
    return path


def test_unreachable_points_give_null_bids_and_warnings(cli: CliRun, tmp_path: Path) -> None:
    lib = REFERENCE_LIBRARY.as_posix()
    path = _mission(
        tmp_path,
        f"""  - {{name: ok, start_m: [4, 30, 1], library: {lib}, speed_mps: 1}}
  - {{name: buried, start_m: [4, 1, 1], library: {lib}, speed_mps: 1}}""",
        """  - {id: rock, location_m: [60, 1, 1]}
  - {id: fine, location_m: [30, 30, 2]}""",
    )
    code, out, err = cli("plan", str(path), "--json")
    assert code == 0, err
    doc = json.loads(out)
    assert doc["costs"][0][0] is None and doc["costs"][1] == [None, None]
    assert doc["awards"] == [
        {"agent": "ok", "task": "fine", "cost": doc["costs"][0][1], "length_m": doc["costs"][0][1]}
    ]
    # The lines validate prints for the same points; the bad points explain the missing bids.
    warnings = [
        f"{path}:7:29: agents[1].start_m: (4.00, 1.00, 1.00) is inside rock, 25.0 m from free "
        "space; nearest free point (27.50, 9.50, 1.00)",
        f"{path}:9:28: tasks[0].location_m: (60.00, 1.00, 1.00) is inside rock, 8.1 m from free "
        "space; nearest free point (56.00, 8.00, 1.00)",
    ]
    assert err == "".join(f"warning: {w}\n" for w in warnings)
    assert doc["warnings"] == warnings
    assert "Infinity" not in out and "NaN" not in out
    code, _, err = cli("plan", str(path), "--json", "--strict")
    assert code == 1
    assert err == "".join(f"error: {w}\n" for w in warnings)
    _, validated, _ = cli("validate", str(path))
    assert validated == "".join(f"{w}\n" for w in warnings)


def test_plan_prints_its_warnings_after_the_tables(tmp_path: Path) -> None:
    lib = REFERENCE_LIBRARY.as_posix()
    path = _mission(
        tmp_path,
        f"  - {{name: ok, start_m: [4, 30, 1], library: {lib}, speed_mps: 1}}",
        "  - {id: rock, location_m: [60, 1, 1]}\n  - {id: fine, location_m: [30, 30, 2]}",
    )
    # One stream, as a terminal shows them: the warning must come last, not above the tables.
    result = subprocess.run(
        [sys.executable, "-m", "missionctl", "plan", str(path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        check=False,
    )
    assert result.returncode == 0
    lines = result.stdout.splitlines()
    assert lines[-1].startswith(f"warning: {path}:8:28: tasks[0].location_m: (60.00, 1.00, 1.00)")
    assert any("bids (distance, m x cost_scale)" in line for line in lines[:-1])


def test_plan_of_a_missing_file_is_exit_1(cli: CliRun, tmp_path: Path) -> None:
    code, out, err = cli("plan", str(tmp_path / "nope.yaml"))
    assert code == 1 and out == ""
    assert err.startswith("error: ") and "nope.yaml" in err


def test_plan_unknown_policy_is_a_usage_error(cli: CliRun) -> None:
    code, _, err = cli("plan", str(FIELD_DEMO), "--policy", "auction")
    assert code == 2 and "auction" in err


def test_plan_help_names_every_option(cli: CliRun) -> None:
    code, out, _ = cli("plan", "--help")
    assert code == 0
    for option in ("--policy", "--radius-m", "--k-nearest", "--json"):
        assert option in out
    assert "tasks available at t = 0" in " ".join(out.split())


def test_tables_to_a_pipe_are_whole(cli: CliRun) -> None:
    # 25 task columns are far wider than 80 columns; written to a file or a pipe (as here, not
    # a terminal), the table keeps every column on one line instead of wrapping or eliding it.
    code, out, _ = cli("plan", str(FIELD_DEMO.parents[1] / "cave" / "scenario_1.yaml"))
    assert code == 0
    header = next(line for line in out.splitlines() if "┃ agent" in line)
    assert all(f" T{i} " in header for i in range(1, 26)) and len(header) > 150
    assert "…" not in out
