"""An added task never waits for a step: it is checked, journaled and answered while a step
holds the mission, and the next step takes it into the pool."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest

from missionctl.service.journal import Journal, JournalBatch
from tests.service.conftest import MakeServed, api_client, steps


@pytest.fixture
def held(make_served: MakeServed, tmp_path: Any) -> Iterator[tuple[Any, threading.Event]]:
    """A journaled served field demo, and a thread holding its lock (a long step) until the
    event is set."""
    served = make_served(journal=Journal.create(tmp_path / "j.db", {"mission": "field_demo"}))
    steps(served, 3)
    taken, release = threading.Event(), threading.Event()

    def step() -> None:
        with served.lock:
            taken.set()
            release.wait(60)

    thread = threading.Thread(target=step, daemon=True)
    thread.start()
    taken.wait(30)
    yield served, release
    release.set()
    thread.join(30)


def _in_thread(call: Any) -> Any:
    """``call()`` in another thread, given 30 s: a call that waits for the held lock fails the
    test instead of hanging it."""
    out: list[Any] = []
    worker = threading.Thread(target=lambda: out.append(call()), daemon=True)
    worker.start()
    worker.join(30)
    assert out, "the request waited for the step"
    return out[0]


def test_a_task_is_added_and_read_back_while_a_step_holds_the_mission(
    held: tuple[Any, threading.Event],
) -> None:
    served, release = held
    with api_client(served) as client:
        body = {"id": "OP1", "location_m": [30.0, 30.0, 2.5], "dwell_s": 2}
        r = _in_thread(lambda: client.post("/api/tasks", json=body))
        assert r.status_code == 201
        assert (r.json()["id"], r.json()["status"], r.json()["agent"]) == ("OP1", "open", None)
        assert _in_thread(lambda: client.get("/api/tasks/OP1")).json() == r.json()
        listed = _in_thread(lambda: client.get("/api/tasks")).json()
        assert [t["id"] for t in listed].count("OP1") == 1
        mission = _in_thread(lambda: client.get("/api/mission")).json()
        assert sum(mission["tasks"].values()) == 7
        assert len(_in_thread(lambda: client.get("/api/agents")).json()) == 3
        # Its id is taken at once, and a bad one is refused as before, all without the lock.
        again = _in_thread(lambda: client.post("/api/tasks", json=body))
        assert again.status_code == 409
        assert again.json()["detail"] == "task id 'OP1' is already taken"
        rock = {"id": "OP2", "location_m": [30.0, 20.0, 0.0]}
        refused = _in_thread(lambda: client.post("/api/tasks", json=rock))
        assert refused.status_code == 422 and refused.json()["nearest_free_m"] == [30.0, 20.0, 1.0]
        assert not served.run.may_finish()  # not with a task on its way in
        release.set()
        steps(served, 1)
        served._writer.submit(JournalBatch(), 0).wait(30)  # the step's batch is on disk
        rec = served.run.coordinator.tasks["OP1"]
        assert rec.added_s == r.json()["added_s"]
        events = client.get("/api/events").json()
        assert [e["task"] for e in events if e["type"] == "task_added"][-1] == "OP1"
        assert "OP2" not in served.run.coordinator.tasks
        assert client.get("/api/tasks/OP1").json()["status"] in ("open", "queued", "executing")


def test_a_command_on_a_task_not_yet_in_the_pool_finds_it(
    held: tuple[Any, threading.Event],
) -> None:
    served, release = held
    with api_client(served) as client:
        body = {"id": "OP1", "location_m": [30.0, 30.0, 2.5]}
        assert _in_thread(lambda: client.post("/api/tasks", json=body)).status_code == 201
        release.set()
        # The command waits for the lock, then takes the inbox before it looks.
        r = client.patch("/api/tasks/OP1", json={"priority": 2})
        assert r.status_code == 200 and r.json()["priority"] == 2.0
        assert client.delete("/api/tasks/OP1").json()["status"] == "cancelled"
