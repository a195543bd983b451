"""Crash and resume: a real uvicorn process killed with SIGKILL mid-mission, then resumed from its
journal. Every task the API acknowledged is finished exactly once."""

from __future__ import annotations

import json
import sqlite3
from collections import Counter
from pathlib import Path

import httpx

from tests.conftest import FIELD_DEMO
from tests.service.procs import ServeProcess, wait_for


def test_sigkill_mid_mission_then_resume_finishes_every_acknowledged_task_once(
    tmp_path: Path,
) -> None:
    journal = tmp_path / "mission.journal"
    first = ServeProcess(
        "serve", str(FIELD_DEMO), "--journal", str(journal), "--time-scale", "20", "--port", "0"
    )
    try:
        url = first.wait_ready()
        acknowledged = []
        for task_id, xyz in (
            ("T8", [30.0, 30.0, 2.5]),
            ("T9", [55.0, 30.0, 2.5]),
            ("T10", [30.0, 50.0, 2.5]),
        ):
            r = httpx.post(
                f"{url}/api/tasks", json={"id": task_id, "location_m": xyz, "dwell_s": 5}
            )
            assert r.status_code == 201, r.text
            acknowledged.append(task_id)

        def executing() -> bool:
            tasks = httpx.get(f"{url}/api/tasks").json()
            busy = {t["id"] for t in tasks if t["status"] == "executing"}
            done = {t["id"] for t in tasks if t["status"] == "finished"}
            # Mid-mission: some work done, an operator's task in flight.
            return bool(done) and bool(busy & set(acknowledged))

        wait_for(executing, 60, "an acknowledged task in execution")
    finally:
        first.kill()  # SIGKILL: no handler runs, nothing is flushed
    assert first.proc.returncode == -9
    db = sqlite3.connect(journal)
    in_flight = {i for (i,) in db.execute("SELECT id FROM tasks WHERE status = 'executing'")}
    db.close()
    assert in_flight, "the journal holds the tasks in execution at the kill"

    second = ServeProcess(
        "serve", "--resume", str(journal), "--time-scale", "50", "--port", "0", "--exit-when-done"
    )
    code, _ = second.wait(180)
    assert code == 0, second.stderr
    assert "mission finished" in second.stderr

    report = ServeProcess("report", "--journal", str(journal), "--json")
    code, out = report.wait(60)
    assert code == 0, report.stderr
    result = json.loads(out)
    finished = Counter(e["task"] for e in result["events"] if e["type"] == "finished")
    statuses = {t["id"]: t for t in result["tasks"]}
    for task_id in [*acknowledged, "T1", "T2", "T3", "T4", "T5", "T6", "T7"]:
        assert finished[task_id] == 1, (task_id, finished)
        assert statuses[task_id]["finished_s"] is not None
    resumed = [i for i, e in enumerate(result["events"]) if e["type"] == "resumed"]
    assert len(resumed) == 1
    # Each task in flight went back to the pool at its agent's first heartbeat after the resume
    # (the agent restarted without it), and was finished once, by whoever won it again.
    after = result["events"][resumed[0] :]
    back = {e["task"] for e in after if e["type"] == "unassigned"}
    assert in_flight <= back
