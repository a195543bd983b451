"""The operator API in-process (ASGI, no socket) over a served field demo stepped by the test."""

from __future__ import annotations

from typing import Any

import pytest

from tests.service.conftest import MakeServed, api_client, field_demo_copy, steps


@pytest.fixture
def served(make_served: MakeServed) -> Any:
    return make_served()


@pytest.fixture
def client(served: Any) -> Any:
    with api_client(served) as c:
        yield c


def test_mission_agents_and_tasks_describe_the_mission(served: Any, client: Any) -> None:
    steps(served, 5)
    mission = client.get("/api/mission").json()
    assert mission["name"] == "field_demo"
    assert mission["state"] == "running"
    assert mission["t_s"] == pytest.approx(1.0)
    assert mission["policy"] == "reactive"
    assert sum(mission["tasks"].values()) == 6  # T7 is added by the mission at 116 s
    agents = client.get("/api/agents").json()
    assert [a["name"] for a in agents] == ["uav1", "uav2", "uav3"]
    busy = [a for a in agents if a["executing"]]
    assert busy, "after the first round every agent holds a task"
    tree = busy[0]["tree"]
    assert tree[0]["type"] == "Fallback" and tree[0]["depth"] == 0
    assert tree[0]["status"] == "RUNNING"
    assert [n["depth"] for n in tree[:2]] == [0, 1]
    assert {"RUNNING", "SUCCESS"} <= {n["status"] for n in tree}
    assert {n["type"] for n in tree} == {"Fallback", "Sequence", "Action", "Condition"}
    tasks = {t["id"]: t for t in client.get("/api/tasks").json()}
    for a in busy:
        assert tasks[a["executing"]]["status"] == "executing"
        assert tasks[a["executing"]]["agent"] == a["name"]


def test_add_task_is_announced_in_the_next_step(served: Any, client: Any) -> None:
    steps(served, 3)
    r = client.post("/api/tasks", json={"id": "T9", "location_m": [30.0, 30.0, 2.5], "dwell_s": 2})
    assert r.status_code == 201
    assert r.json()["status"] == "open" and r.json()["dwell_s"] == 2.0
    added_s = r.json()["added_s"]
    steps(served, 1)
    events = client.get("/api/events?since=0").json()
    added = [e for e in events if e["type"] == "task_added" and e["task"] == "T9"]
    assert added and added[0]["t_s"] == added_s
    announced = [e for e in events if e["type"] == "announced" and "T9" in e["data"]["tasks"]]
    assert announced and announced[0]["t_s"] == added_s


def test_a_location_in_rock_gets_422_with_the_nearest_free_point(client: Any) -> None:
    r = client.post("/api/tasks", json={"id": "T9", "location_m": [30.0, 20.0, 0.0]})
    assert r.status_code == 422
    assert r.json() == {
        "detail": "task 'T9': location_m: (30.00, 20.00, 0.00) is inside rock, 1.0 m from free "
        "space; nearest free point (30.00, 20.00, 1.00)",
        "nearest_free_m": [30.0, 20.0, 1.0],
    }
    outside = client.post("/api/tasks", json={"id": "T9", "location_m": [500.0, 20.0, 2.0]})
    assert outside.status_code == 422
    assert "is outside the map" in outside.json()["detail"]
    assert len(outside.json()["nearest_free_m"]) == 3


def test_a_location_above_the_flight_ceiling_gets_422(
    make_served: MakeServed, tmp_path: Any
) -> None:
    from missionctl.spec import load_mission

    path = field_demo_copy(tmp_path, lambda doc: doc["map"].update(ceiling_m=2.5))
    served = make_served(mission_=load_mission(path))
    with api_client(served) as client:
        r = client.post("/api/tasks", json={"id": "T9", "location_m": [30.0, 30.0, 4.0]})
    assert r.status_code == 422
    assert r.json() == {
        "detail": "task 'T9': location_m: (30.00, 30.00, 4.00) is above the flight ceiling "
        "(2.5 m above the floor; 3.25 m here), 1.0 m from free space; nearest free point "
        "(30.00, 30.00, 3.00)",
        "nearest_free_m": [30.0, 30.0, 3.0],  # the highest voxel under the ceiling
    }


def test_duplicate_unknown_started_and_closed_tasks_are_refused(served: Any, client: Any) -> None:
    assert (
        client.post("/api/tasks", json={"id": "T1", "location_m": [30, 30, 2]}).status_code == 409
    )
    # T7 is the mission's own, added later: its id is taken already.
    r = client.post("/api/tasks", json={"id": "T7", "location_m": [30, 30, 2]})
    assert r.status_code == 409 and r.json()["detail"] == "task id 'T7' is already taken"
    assert client.get("/api/tasks/nope").status_code == 404
    assert client.patch("/api/tasks/nope", json={"dwell_s": 1}).json() == {
        "detail": "no task 'nope' in this mission"
    }
    steps(served, 2)
    executing = next(t for t in client.get("/api/tasks").json() if t["status"] == "executing")
    r = client.patch(f"/api/tasks/{executing['id']}", json={"dwell_s": 1})
    assert r.status_code == 409
    assert r.json()["detail"] == (
        f"task '{executing['id']}' is executing: only a task not yet started can change"
    )
    assert client.delete(f"/api/tasks/{executing['id']}").json()["status"] == "cancelled"
    again = client.delete(f"/api/tasks/{executing['id']}")
    assert again.status_code == 409
    assert again.json()["detail"] == f"task '{executing['id']}' is already cancelled"


def test_editing_a_queued_task_moves_it_and_reopens_it(served: Any, client: Any) -> None:
    steps(served, 1)
    queued = [t for t in client.get("/api/tasks").json() if t["status"] in ("open", "queued")]
    target = queued[0]
    r = client.patch(
        f"/api/tasks/{target['id']}", json={"location_m": [31.0, 30.0, 2.0], "priority": 3}
    )
    assert r.status_code == 200
    assert r.json()["location_m"] == [31.0, 30.0, 2.0] and r.json()["priority"] == 3.0
    assert r.json()["status"] == "open" and r.json()["agent"] is None
    rock = client.patch(f"/api/tasks/{target['id']}", json={"location_m": [30.0, 20.0, 0.0]})
    assert rock.status_code == 422 and rock.json()["nearest_free_m"] == [30.0, 20.0, 1.0]


def test_agent_commands(served: Any, client: Any) -> None:
    steps(served, 10)
    r = client.post("/api/agents/uav1/commands", json={"command": "hold"})
    assert r.status_code == 200 and r.json()["detail"] == "hold sent to uav1"
    steps(served, 2)  # the command reaches the agent, its next heartbeat the coordinator
    before = client.get("/api/agents").json()[0]["position_m"]
    steps(served, 10)
    uav1 = client.get("/api/agents").json()[0]
    assert uav1["state"] == "holding" and uav1["position_m"] == before
    client.post("/api/agents/uav1/commands", json={"command": "resume"})
    steps(served, 5)
    assert client.get("/api/agents").json()[0]["position_m"] != before
    r = client.post("/api/agents/uav2/commands", json={"command": "exclude"})
    assert r.status_code == 200
    assert client.get("/api/agents").json()[1]["command"] == "exclude"
    assert client.post("/api/agents/nobody/commands", json={"command": "hold"}).status_code == 404
    bad = client.post("/api/agents/uav1/commands", json={"command": "fly_away"})
    assert bad.status_code == 422 and isinstance(bad.json()["detail"], str)


def test_pause_resume_start_and_abort(make_served: MakeServed) -> None:
    served = make_served(started=False)
    with api_client(served) as client:
        assert client.get("/api/mission").json()["state"] == "paused"
        r = client.post("/api/mission/pause")
        assert r.status_code == 409
        assert r.json()["detail"] == "the mission has not started; start it first"
        assert client.post("/api/mission/start").json()["mission"]["state"] == "running"
        assert client.post("/api/mission/start").status_code == 409
        steps(served, 5)
        assert client.post("/api/mission/pause").json()["mission"]["state"] == "paused"
        rounds = client.get("/api/mission").json()["rounds"]
        steps(served, 60)  # 12 s: two round periods
        assert client.get("/api/mission").json()["rounds"] == rounds
        assert {a["state"] for a in client.get("/api/agents").json()} <= {"holding", "landed"}
        client.post("/api/mission/resume")
        r = client.post("/api/mission/abort")
        assert r.json()["mission"]["state"] == "aborted"
        assert r.json()["mission"]["settled"] is False
        assert (
            client.post("/api/tasks", json={"id": "T9", "location_m": [30, 30, 2]}).status_code
            == 409
        )
        steps(served, 2000)
        assert client.get("/api/mission").json()["settled"] is True
        agents = client.get("/api/agents").json()
        assert all(a["state"] == "landed" for a in agents)
        report = client.get("/api/report").json()
        assert report["interrupted"]["reason"] == "abort"
        assert report["interrupted"]["action"] == "return_home"
        assert report["interrupted"]["settled"] is True


def test_events_page_with_since_and_limit(served: Any, client: Any) -> None:
    steps(served, 30)
    events = client.get("/api/events").json()
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))
    page = client.get("/api/events?since=3&limit=2").json()
    assert page == events[3:5]
    assert client.get("/api/events?since=-1").status_code == 422


def test_map_gives_what_a_page_draws(client: Any) -> None:
    m = client.get("/api/map").json()
    assert m["resolution_m"] == 0.5
    nx, ny, _ = m["shape"]
    assert len(m["top"]) == ny and len(m["top"][0]) == nx
    # uav1 starts at (4, 30): its column is free, with a floor under it.
    ix = int((4.0 - m["bounds_min_m"][0]) / m["resolution_m"])
    iy = int((30.0 - m["bounds_min_m"][1]) / m["resolution_m"])
    assert m["top"][iy][ix] == 0
    assert m["floor_m"][iy][ix] is not None and m["floor_m"][iy][ix] <= 1.0
    assert {0, 1} <= {v for row in m["top"] for v in row}
    assert m["agents_home_m"]["uav1"] == [4.0, 30.0, 1.0]


def test_report_has_the_run_contract(served: Any, client: Any) -> None:
    steps(served, 10)
    report = client.get("/api/report").json()
    assert set(report) == {
        "duration_s",
        "total_distance_m",
        "distance_to_tasks_m",
        "rounds",
        "bytes_exchanged",
        "agents",
        "tasks",
        "events",
    }


def test_errors_are_json_one_line_messages(client: Any) -> None:
    r = client.post(
        "/api/tasks", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert r.status_code == 422 and isinstance(r.json()["detail"], str)
    r = client.post("/api/tasks", json={"id": "T9", "location_m": [1, 2]})
    assert r.status_code == 422 and "location_m" in r.json()["detail"]
    dots = client.post("/api/tasks", json={"id": "..", "location_m": [30, 30, 2]})
    assert dots.status_code == 422 and "'.' and '..' are not names" in dots.json()["detail"]
    r = client.post("/api/tasks", json={"id": "T9", "location_m": [1, 2, 3], "colour": "red"})
    assert r.status_code == 422 and "colour" in r.json()["detail"]
    nan = client.post(
        "/api/tasks",
        content=b'{"id": "T9", "location_m": [NaN, 2, 3]}',
        headers={"content-type": "application/json"},
    )
    assert nan.status_code == 422
    # A boolean or a string is no number, as in the mission files (lax pydantic took both).
    for body in (
        {"id": "T9", "location_m": [True, 2, 3]},
        {"id": "T9", "location_m": ["30", 30, 2]},
        {"id": "T9", "location_m": [30, 30, 2], "dwell_s": True},
    ):
        r = client.post("/api/tasks", json=body)
        assert r.status_code == 422 and "valid number" in r.json()["detail"], body
    assert client.patch("/api/tasks/T6", json={"priority": False}).status_code == 422
    assert client.get("/api/nothing").json() == {"detail": "Not Found"}
    assert client.get("/docs").status_code == 404  # Swagger UI would need a CDN


def test_openapi_describes_every_endpoint(client: Any) -> None:
    doc = client.get("/openapi.json").json()
    paths = doc["paths"]
    assert set(paths) == {
        "/api/mission",
        "/api/mission/start",
        "/api/mission/pause",
        "/api/mission/resume",
        "/api/mission/abort",
        "/api/agents",
        "/api/agents/{name}/commands",
        "/api/tasks",
        "/api/tasks/{task_id}",
        "/api/events",
        "/api/events/stream",
        "/api/report",
        "/api/map",
        "/api/map/slice",
        "/api/trails",
    }
    assert set(paths["/api/tasks/{task_id}"]) == {"get", "patch", "delete"}


def test_a_finished_mission_runs_again_for_a_new_task(
    make_served: MakeServed, tmp_path: Any
) -> None:
    """serve keeps serving after the last task so that the operator can add more: a task added
    to a finished mission is flown and inspected, and the mission finishes again."""
    from missionctl.spec import load_mission

    def one_task(doc: dict[str, Any]) -> None:
        doc["tasks"] = [{"id": "T1", "location_m": [10.0, 30.0, 2.0], "dwell_s": 2}]

    served = make_served(mission_=load_mission(field_demo_copy(tmp_path, one_task)))
    with api_client(served) as client:
        steps(served, 5000)
        assert client.get("/api/mission").json()["state"] == "finished"
        r = client.post("/api/agents/uav1/commands", json={"command": "hold"})
        assert r.status_code == 409
        assert r.json()["detail"] == "the mission is finished; only a new task runs it again"
        r = client.post("/api/tasks", json={"id": "P1", "location_m": [12.0, 30.0, 2.0]})
        assert r.status_code == 201, r.text
        assert client.get("/api/mission").json()["state"] == "running"
        steps(served, 5000)
        assert client.get("/api/mission").json()["state"] == "finished"
        p1 = client.get("/api/tasks/P1").json()
        assert p1["status"] == "finished" and p1["agent"] is not None
