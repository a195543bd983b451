"""The safe stop of ``missionctl run`` under real signals: the dry run paced with --realtime, and
PX4 over MAVLink against the emulator. Every agent lands and disarms, and the report is written,
marked interrupted."""

from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any

import pytest

from tests.service.conftest import field_demo_copy
from tests.service.procs import ServeProcess, wait_for


def _land_on_stop(doc: dict[str, Any]) -> None:
    doc["stop"] = {"action": "land"}


def _flying(proc: ServeProcess) -> bool:
    """A progress line (one every 5 s of mission time when stderr is not a terminal) with every
    agent on its way."""
    return any(line.startswith("t=") and line.count("to task") == 3 for line in proc.lines)


def _check_stopped(report: dict[str, Any], reason: str) -> None:
    marker = report["interrupted"]
    assert marker["reason"] == reason and marker["action"] == "land"
    assert marker["settled"] is True  # every vehicle on the ground and disarmed, as it says
    landed = {
        e["agent"] for e in report["events"] if e["type"] == "landed" and e["t_s"] >= marker["at_s"]
    }
    assert landed == {"uav1", "uav2", "uav3"}


def test_sigint_stops_a_realtime_run_with_a_partial_report(tmp_path: Path) -> None:
    mission = field_demo_copy(tmp_path, _land_on_stop)
    report = tmp_path / "r.json"
    proc = ServeProcess("run", str(mission), "--realtime", "--report", str(report))
    try:
        wait_for(lambda: _flying(proc), 90, "the agents in flight")
        proc.proc.send_signal(signal.SIGINT)
        code, _ = proc.wait(60)
    finally:
        proc.kill()
    assert code == 130, proc.stderr
    assert "interrupted by SIGINT: the report is marked interrupted" in proc.stderr
    result = json.loads(report.read_text())
    _check_stopped(result, "SIGINT")
    assert any(t["finished_s"] is None for t in result["tasks"])  # partial: the mission was cut


@pytest.mark.parametrize(
    ("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"]
)
def test_a_signal_lands_and_disarms_every_px4(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    mission = field_demo_copy(tmp_path, _land_on_stop)
    report = tmp_path / "r.json"
    proc = ServeProcess(
        "run", str(mission), "--px4", "--emulate", "--time-scale", "10", "--report", str(report)
    )
    try:
        wait_for(lambda: _flying(proc), 120, "the vehicles in flight")
        proc.proc.send_signal(sig)
        exit_code, _ = proc.wait(90)
    finally:
        proc.kill()
    assert exit_code == code, proc.stderr
    _check_stopped(json.loads(report.read_text()), sig.name)
