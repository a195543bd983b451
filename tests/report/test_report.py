"""The report contract: exact keys, execution time, rounding, determinism, tables and plot."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from rich.console import Console

from missionctl.maps import FREE, OCCUPIED, VoxelMap
from missionctl.mission.events import Event
from missionctl.report import (
    AgentReport,
    MissionReport,
    TaskReport,
    agent_table,
    mission_table,
    report_json,
    task_table,
)
from missionctl.report.plot import plot_paths


def _report(t: float = 12.3456789) -> MissionReport:
    return MissionReport(
        duration_s=100.0 + t,
        total_distance_m=250.12349,
        distance_to_tasks_m=140.0,
        rounds=7,
        bytes_exchanged=1234,
        agents=(
            AgentReport("uav1", 150.0, ("T1",), False),
            AgentReport("uav2", 100.12349, (), True),
        ),
        tasks=(
            TaskReport("T1", 0.0, 1.5, 40.25, "uav1", (5.0, 5.0, 2.0)),
            TaskReport("T2", 116.0, None, None, None, (8.0, 5.0, 2.0), status="assumed_done"),
        ),
        events=(Event(0.0, "task_added", task="T1", data={"location_m": [5.0, 5.0, 2.0]}),),
        paths_m={"uav1": ((1.0, 1.0, 1.0), (5.0, 5.0, 2.0)), "uav2": ((1.0, 2.0, 1.0),)},
        homes_m={"uav1": (1.0, 1.0, 1.0), "uav2": (1.0, 2.0, 1.0)},
    )


def test_exact_keys_and_execution_time() -> None:
    doc = json.loads(report_json(_report()))
    assert list(doc) == sorted(
        [
            "agents",
            "bytes_exchanged",
            "distance_to_tasks_m",
            "duration_s",
            "events",
            "rounds",
            "tasks",
            "total_distance_m",
        ]
    )
    t1, t2 = doc["tasks"]
    assert t1["execution_s"] == 38.75  # finished - first assigned
    assert t2["finished_s"] is None and t2["execution_s"] is None and t2["assigned_s"] is None
    assert doc["agents"][1] == {"name": "uav2", "distance_m": 100.123, "tasks": [], "failed": True}
    assert doc["events"] == [
        {"t_s": 0.0, "type": "task_added", "task": "T1", "data": {"location_m": [5.0, 5.0, 2.0]}}
    ]


@given(st.floats(0, 1e4, allow_nan=False))
def test_floats_are_rounded_to_milli(t: float) -> None:
    doc = json.loads(report_json(_report(t)))
    assert doc["duration_s"] == round(100.0 + t, 3)
    assert report_json(_report(t)) == report_json(_report(t))


def test_tables_show_the_paper_columns() -> None:
    console = Console(record=True, width=200)
    for table in (mission_table(_report()), task_table(_report()), agent_table(_report())):
        console.print(table)
    text = console.export_text()
    for heading in ("Duration [s]", "Distance to tasks [m]", "Total distance [m]", "Execution [s]"):
        assert heading in text
    assert "112.3" in text and "250.1" in text and "1/2" in text and "assumed_done" in text


def test_plot_writes_a_png(tmp_path: Path) -> None:
    state = np.full((20, 20, 6), OCCUPIED, dtype=np.uint8)
    state[1:19, 1:19, 1:5] = FREE
    grid = VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)
    out = tmp_path / "paths.png"
    plot_paths(_report(), grid, out, title="t")
    assert out.read_bytes()[:4] == b"\x89PNG"
