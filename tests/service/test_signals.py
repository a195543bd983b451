"""The safe stop of ``missionctl serve`` under real signals: a clean stop closes a journal that
rebuilds the same report; a second signal ends at once and leaves a journal that resumes."""

from __future__ import annotations

import json
import signal
from collections import Counter
from pathlib import Path

import httpx

from tests.conftest import FIELD_DEMO
from tests.service.procs import ServeProcess, wait_for


def _serve(journal: Path, report: Path, time_scale: float = 20) -> tuple[ServeProcess, str]:
    proc = ServeProcess(
        "serve",
        str(FIELD_DEMO),
        "--journal",
        str(journal),
        "--report",
        str(report),
        "--time-scale",
        str(time_scale),
        "--port",
        "0",
    )
    url = proc.wait_ready()

    def flying() -> bool:
        agents = httpx.get(f"{url}/api/agents").json()
        return sum(a["state"] == "to task" for a in agents) >= 2

    wait_for(flying, 60, "agents on their way to their tasks")
    return proc, url


def test_sigterm_brings_the_fleet_home_and_closes_the_journal(tmp_path: Path) -> None:
    journal, report = tmp_path / "m.journal", tmp_path / "r.json"
    proc, _ = _serve(journal, report)
    try:
        proc.proc.send_signal(signal.SIGTERM)
        code, _ = proc.wait(90)
    finally:
        proc.kill()
    assert code == 0, proc.stderr
    assert "mission aborted" in proc.stderr
    result = json.loads(report.read_text())
    marker = result["interrupted"]
    assert (marker["reason"], marker["action"], marker["settled"]) == (
        "SIGTERM",
        "return_home",
        True,
    )
    homes = {
        e["agent"]
        for e in result["events"]
        if e["type"] == "returned_home" and e["t_s"] >= marker["at_s"]
    }
    assert homes == {"uav1", "uav2", "uav3"}
    assert not Path(f"{journal}-wal").exists() or Path(f"{journal}-wal").stat().st_size == 0
    rebuilt = ServeProcess("report", "--journal", str(journal), "--json")
    code, out = rebuilt.wait(60)
    assert code == 0, rebuilt.stderr
    assert json.loads(out) == result


def test_a_second_signal_ends_at_once_and_the_journal_resumes(tmp_path: Path) -> None:
    journal, report = tmp_path / "m.journal", tmp_path / "r.json"
    # In real time: the fleet, just off the ground, must still be on its way home when the
    # second signal comes (at 20x it can be home first on a loaded machine, and the loop ends).
    proc, url = _serve(journal, report, time_scale=1)
    try:
        proc.proc.send_signal(signal.SIGINT)
        # Signals of one kind do not queue: the second must come after the first was taken.
        wait_for(
            lambda: httpx.get(f"{url}/api/mission").json()["state"] == "aborted", 30, "the stop"
        )
        proc.proc.send_signal(signal.SIGINT)
        code, _ = proc.wait(30)
    finally:
        proc.kill()
    assert code == 0, proc.stderr
    marker = json.loads(report.read_text())["interrupted"]
    assert (marker["reason"], marker["action"], marker["settled"]) == ("SIGINT", "land", False)
    again = ServeProcess(
        "serve", "--resume", str(journal), "--time-scale", "50", "--port", "0", "--exit-when-done"
    )
    code, _ = again.wait(180)
    assert code == 0, again.stderr
    rebuilt = ServeProcess("report", "--journal", str(journal), "--json")
    code, out = rebuilt.wait(60)
    result = json.loads(out)
    finished = Counter(e["task"] for e in result["events"] if e["type"] == "finished")
    assert finished == dict.fromkeys(["T1", "T2", "T3", "T4", "T5", "T6", "T7"], 1)
    assert "interrupted" not in result  # the resumed mission ran to its end
