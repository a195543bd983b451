"""End to end: the field demo served at --time-scale 20 by a real ``missionctl serve`` process,
with T7 added by the operator through ``missionctl task add`` instead of the mission file."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import httpx

from tests.conftest import CliRun
from tests.service.conftest import field_demo_without
from tests.service.procs import ServeProcess, wait_for


def test_t7_added_through_the_cli_is_awarded_within_one_round(tmp_path: Path, cli: CliRun) -> None:
    mission = field_demo_without(tmp_path, "T7")
    report_path = tmp_path / "report.json"
    server = ServeProcess(
        "serve",
        str(mission),
        "--time-scale",
        "20",
        "--port",
        "0",
        "--exit-when-done",
        "--report",
        str(report_path),
    )
    try:
        url = server.wait_ready()
        wait_for(
            lambda: httpx.get(f"{url}/api/mission").json()["t_s"] >= 116.0, 60, "116 s of mission"
        )
        code, _, err = cli("task", "add", "T7", "--at", "55,10,2", "--dwell", "10", "--url", url)
        assert code == 0, err
        code, _ = server.wait(120)
    finally:
        server.kill()
    assert code == 0, server.stderr
    report = json.loads(report_path.read_text())
    events = report["events"]
    added = next(e for e in events if e["type"] == "task_added" and e["task"] == "T7")
    awarded = next(e for e in events if e["type"] == "awarded" and e["task"] == "T7")
    assert added["t_s"] >= 116.0
    period_s = 1 / 0.2  # auction.rate_hz of the field demo
    assert awarded["t_s"] - added["t_s"] <= period_s
    finished = Counter(e["task"] for e in events if e["type"] == "finished")
    assert finished == dict.fromkeys(["T1", "T2", "T3", "T4", "T5", "T6", "T7"], 1)
    assert all(a["tasks"] for a in report["agents"])
    assert "interrupted" not in report
