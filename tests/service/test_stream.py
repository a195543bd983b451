"""The live stream's state frames: the mission, the fleet and only the tasks that changed."""

from __future__ import annotations

import json
from typing import Any

from missionctl.service.models import NewTask, TaskEdit
from missionctl.service.stream import StateFrames
from tests.service.conftest import MakeServed, steps


def _data(frame: str | None) -> dict[str, Any]:
    assert frame is not None
    head, data = frame.rstrip("\n").split("\n")
    assert head == "event: state"  # no id: the frame does not move Last-Event-ID
    return dict(json.loads(data.removeprefix("data: ")))


def test_state_frames_carry_the_fleet_and_the_tasks_that_changed(make_served: MakeServed) -> None:
    served = make_served()
    frames = StateFrames(served)
    first = _data(frames.frame())
    assert first["reset"] is True
    assert first["mission"] == json.loads(served.mission_view().model_dump_json())
    assert first["agents"] == json.loads(served.agents_json())
    assert sorted(t["id"] for t in first["tasks"]) == ["T1", "T2", "T3", "T4", "T5", "T6"]
    assert frames.frame() is None  # nothing moved
    steps(served, 1)  # the first round: three tasks awarded and started
    second = _data(frames.frame())
    assert second["reset"] is False and second["task_rev"] > first["task_rev"]
    assert sorted((t["id"], t["status"]) for t in second["tasks"]) == sorted(
        (t.id, t.status) for t in served.tasks_view() if t.status != "open"
    )
    assert second["mission"]["t_s"] > first["mission"]["t_s"]
    served.add_task(NewTask(id="T9", location_m=[30.0, 30.0, 2.5]))
    served.edit_task("T6", TaskEdit(priority=2.0))
    third = _data(frames.frame())
    assert {t["id"]: t["priority"] for t in third["tasks"]} == {"T9": 0.0, "T6": 2.0}
    # A new subscriber (a page reloaded, a stream reconnected) starts from every task.
    again = _data(StateFrames(served).frame())
    assert again["reset"] is True and len(again["tasks"]) == 7
