"""The report contract: exact keys, execution time, rounding, determinism, tables and plot."""

from __future__ import annotations

import dataclasses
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
    assert (t1["status"], t2["status"]) == ("finished", "assumed_done")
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


def _grid() -> VoxelMap:
    state = np.full((80, 40, 6), OCCUPIED, dtype=np.uint8)
    state[1:79, 1:39, 1:5] = FREE
    return VoxelMap(state, origin_m=(0.0, 0.0, 0.0), resolution_m=0.5)


def test_plot_legend_explains_every_mark(tmp_path: Path) -> None:
    report = dataclasses.replace(
        _report(),
        tasks=(
            *_report().tasks,
            TaskReport("T3", 0.0, None, None, None, (9.0, 6.0, 2.0), status="cancelled"),
        ),
    )
    out = tmp_path / "paths.png"
    drawn = plot_paths(report, _grid(), out, title="t")
    assert out.read_bytes()[:4] == b"\x89PNG"
    assert drawn["legend"] == [
        "uav1",
        "uav2 (failed)",
        "free",
        "rock",
        "start",
        "task done",
        "operator-added task not done",
        "cancelled task",
        "agent failed here",
    ]


def test_plot_extent_is_the_mission_or_the_map(tmp_path: Path) -> None:
    # The map is 40 x 20 m; the mission spans x 1..8 m, y 1..5 m, shown with a 5 m margin.
    mission = plot_paths(_report(), _grid(), tmp_path / "a.png")
    assert mission["view_m"] == [-0.25, 13.0, -0.25, 10.0]
    whole = plot_paths(_report(), _grid(), tmp_path / "b.png", extent="map")
    assert whole["view_m"] == [-0.25, 39.75, -0.25, 19.75]


def test_overlapping_paths_differ_in_colour_dash_and_offset(tmp_path: Path) -> None:
    # Eight agents flying the very same line: each must still be told apart.
    line = ((1.0, 1.0, 1.0), (30.0, 1.0, 1.0))
    names = [f"a{i}" for i in range(8)]
    report = dataclasses.replace(
        _report(),
        agents=tuple(AgentReport(n, 29.0, (), False) for n in names),
        paths_m={n: line for n in names},
        homes_m={n: line[0] for n in names},
    )
    paths = plot_paths(report, _grid(), tmp_path / "p.png")["paths"]
    styles = {(tuple(p["colour"]), p["dash"]) for p in paths}
    assert len(styles) == 8 and len({tuple(p["colour"]) for p in paths}) == 8
    assert len({p["offset_pt"] for p in paths}) == 8
    # No path is drawn in the red of the tasks and of the failure mark.
    assert all(not (c[0] > 0.7 and c[1] < 0.3 and c[2] < 0.3) for c, _ in styles)


def test_the_run_command_offers_exactly_the_plot_extents() -> None:
    from missionctl.commands.run import PlotExtent
    from missionctl.report.plot import EXTENTS

    assert [e.value for e in PlotExtent] == list(EXTENTS)


def test_execution_time_is_the_difference_of_the_times_as_written() -> None:
    # Rounded apart, 20.0006 - 10.0004 gives 10.0 while the report shows 20.001 and 10.0.
    task = TaskReport("T1", 0.0, 10.0004, 20.0006, "uav1")
    doc = json.loads(report_json(dataclasses.replace(_report(), tasks=(task,))))
    (t,) = doc["tasks"]
    assert (t["assigned_s"], t["finished_s"], t["execution_s"]) == (10.0, 20.001, 10.001)


def test_a_title_no_font_can_draw_is_spelled_out(tmp_path: Path) -> None:
    # A lone surrogate made matplotlib raise a TypeError after the report was written.
    out = tmp_path / "p.png"
    plot_paths(_report(), _grid(), out, title="mine \udc80\x1b[2J")
    assert out.read_bytes()[:4] == b"\x89PNG"
