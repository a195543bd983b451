"""The API through a real uvicorn on loopback: SSE resumed from Last-Event-ID, the static folder,
and the client commands (``missionctl task``, ``agent command``, ``status``) against it."""

from __future__ import annotations

import json
import socket
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import httpx
import pytest

from missionctl.mission.safestop import StopControl
from tests.conftest import FIELD_DEMO, CliRun
from tests.service.procs import wait_for


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    """``missionctl serve`` of the field demo at 20x, in this process (a thread), on a free port."""
    from missionctl.service import server as server_module
    from missionctl.service.server import ServeOptions, serve

    root = tmp_path_factory.mktemp("web")
    static = root / "static"
    static.mkdir()
    (static / "index.html").write_text("<html>console</html>")
    (root / "secret.txt").write_text("outside the static folder")
    urls: list[str] = []
    control = StopControl()
    result: dict[str, Any] = {}

    def run() -> None:
        options = ServeOptions(mission=FIELD_DEMO, time_scale=20.0, port=0)
        with mock.patch.object(server_module, "console_dir", lambda: static):
            result["result"] = serve(options, on_ready=urls.append, control=control)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    url = wait_for(lambda: urls and urls[0], 60, "the server to start")
    yield {"url": url, "result": result}
    control.request("test over")
    thread.join(60)
    assert not thread.is_alive()


def _read_events(response: httpx.Response, count: int) -> list[dict[str, Any]]:
    events: list[dict[str, Any]] = []
    seq: int | None = None
    for line in response.iter_lines():
        if line.startswith("id: "):
            seq = int(line[4:])
        elif line.startswith("data: "):
            payload = json.loads(line[6:])
            assert payload["seq"] == seq
            events.append(payload)
            if len(events) == count:
                break
    return events


def test_sse_resumes_from_last_event_id_with_nothing_missing(server: dict[str, Any]) -> None:
    url = server["url"]
    with httpx.stream("GET", f"{url}/api/events/stream", timeout=30) as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        first = _read_events(r, 15)
    last = first[-1]["seq"]
    with httpx.stream(
        "GET", f"{url}/api/events/stream", headers={"Last-Event-ID": str(last)}, timeout=30
    ) as r:
        second = _read_events(r, 10)
    seqs = [e["seq"] for e in first + second]
    assert seqs == list(range(1, len(seqs) + 1))
    history = httpx.get(f"{url}/api/events", params={"since": 0, "limit": len(seqs)}).json()
    assert first + second == history


def test_a_live_stream_adds_state_frames_and_keeps_every_event(server: dict[str, Any]) -> None:
    url = server["url"]
    events: list[dict[str, Any]] = []
    states: list[dict[str, Any]] = []
    with httpx.stream("GET", f"{url}/api/events/stream", params={"live": "true"}, timeout=30) as r:
        kind, seq = "message", None
        for line in r.iter_lines():
            if line.startswith("event: "):
                kind = line[7:]
            elif line.startswith("id: "):
                seq = int(line[4:])
            elif line.startswith("data: "):
                payload = json.loads(line[6:])
                if kind == "state":
                    states.append(payload)
                else:
                    assert payload["seq"] == seq
                    events.append(payload)
            elif not line:
                kind = "message"
            if states and len(events) >= 15:
                break
    assert [e["seq"] for e in events] == list(range(1, len(events) + 1))
    first = states[0]
    assert first["reset"] is True
    assert [a["name"] for a in first["agents"]] == ["uav1", "uav2", "uav3"]
    assert {"T1", "T2", "T3", "T4", "T5", "T6"} <= {t["id"] for t in first["tasks"]}
    assert first["mission"]["name"] == "field_demo"
    report = httpx.get(f"{url}/api/report", params={"events": "false"}).json()
    assert "events" not in report and report["agents"]


def _raw_get(url: str, path: str) -> tuple[int, bytes]:
    """A request with the path exactly as written (an HTTP client would normalize ``..``)."""
    host, port = url.removeprefix("http://").split(":")
    with socket.create_connection((host, int(port)), timeout=10) as s:
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return status, data.split(b"\r\n\r\n", 1)[1]


def test_the_static_folder_is_served_and_nothing_outside_it(server: dict[str, Any]) -> None:
    url = server["url"]
    assert httpx.get(f"{url}/").text == "<html>console</html>"
    for path in (
        "/../secret.txt",
        "/%2e%2e/secret.txt",
        "/..%2fsecret.txt",
        "/static/../../secret.txt",
    ):
        status, body = _raw_get(url, path)
        assert status in (400, 404), path
        assert b"outside the static folder" not in body


def test_task_commands_talk_to_the_server(server: dict[str, Any], cli: CliRun) -> None:
    url = server["url"]
    # Paused, no round is held: T20 stays open, so it can be edited.
    assert httpx.post(f"{url}/api/mission/pause").json()["mission"]["state"] == "paused"
    code, out, err = cli("task", "add", "T20", "--at", "30,30,2.5", "--dwell", "2", "--url", url)
    assert code == 0, err
    assert err == "added task T20 at (30, 30, 2.5): open\n"
    code, out, err = cli("task", "add", "T21", "--at", "30,20,0", "--url", url)
    assert code == 1
    assert err == (
        f"error: {url} refused POST /api/tasks (422): task 'T21': location_m: (30.00, 20.00, "
        "0.00) is inside rock, 1.0 m from free space; nearest free point (30.00, 20.00, 1.00)\n"
    )
    code, out, _ = cli("task", "list", "--json", "--url", url)
    assert code == 0
    assert "T20" in {t["id"] for t in json.loads(out)}
    code, out, err = cli(
        "task", "edit", "T20", "--dwell", "3", "--at", "31,30,2.5", "--url", url, "--json"
    )
    assert code == 0, err
    assert json.loads(out)["dwell_s"] == 3.0 and json.loads(out)["location_m"] == [31, 30, 2.5]
    code, out, err = cli("task", "cancel", "T20", "--url", url, "--json")
    assert code == 0 and json.loads(out)["status"] == "cancelled"
    code, _, err = cli("task", "cancel", "T20", "--url", url)
    assert code == 1 and err.endswith("(409): task 'T20' is already cancelled\n")
    code, out, err = cli("agent", "command", "uav2", "hold", "--url", url)
    assert code == 0 and err == "hold sent to uav2\n"
    cli("agent", "command", "uav2", "resume", "--url", url)
    assert httpx.post(f"{url}/api/mission/resume").json()["mission"]["state"] == "running"
    code, out, _ = cli("status", "--json", "--url", url)
    status = json.loads(out)
    assert status["mission"]["name"] == "field_demo"
    assert [a["name"] for a in status["agents"]] == ["uav1", "uav2", "uav3"]
    code, out, _ = cli("status", "--url", url)
    assert code == 0 and out.startswith("field_demo: running at ")


def test_client_commands_say_when_nothing_answers(
    cli: CliRun, monkeypatch: pytest.MonkeyPatch
) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free, and nobody listens once closed
    monkeypatch.setenv("MISSIONCTL_URL", f"http://127.0.0.1:{port}")
    code, out, err = cli("status")
    assert code == 1 and out == ""
    assert err.startswith(f"error: no answer from http://127.0.0.1:{port} (")
    assert err.endswith(
        "); is 'missionctl serve' running there? (--url or $MISSIONCTL_URL names the server)\n"
    )
    code, _, err = cli("task", "add", "T1", "--at", "1,2", "--url", f"http://127.0.0.1:{port}")
    assert code == 2 and "expected X,Y,Z in metres, got '1,2'" in err


def test_serve_says_when_its_port_is_taken(cli: CliRun, tmp_path: Path) -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        code, _, err = cli("serve", str(FIELD_DEMO), "--port", str(port))
    assert code == 1
    assert err == f"error: serve: cannot listen on 127.0.0.1:{port}: Address already in use\n"
