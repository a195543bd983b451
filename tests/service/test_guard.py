"""The API's door: token, host names, cross-origin writes, body size, and when serve refuses."""

from __future__ import annotations

from typing import Any

import pytest

from missionctl.errors import MissionctlError
from missionctl.service.server import check_bind
from tests.service.conftest import MakeServed, api_client

TOKEN = "s3cret-token-0123456789"


@pytest.fixture
def served(make_served: MakeServed) -> Any:
    return make_served()


def test_a_token_is_required_and_checked(served: Any) -> None:
    with api_client(served, token=TOKEN, allowed_hosts=None) as client:
        r = client.get("/api/mission")
        assert r.status_code == 401
        assert r.json() == {"detail": "a bearer token is required (Authorization: Bearer TOKEN)"}
        wrong = client.get("/api/mission", headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 401
        right = client.get("/api/mission", headers={"Authorization": f"Bearer {TOKEN}"})
        assert right.status_code == 200
        # EventSource cannot send headers: the token may come as a query parameter.
        assert client.get(f"/api/mission?access_token={TOKEN}").status_code == 200
        assert client.get(f"/api/mission?access_token={TOKEN}x").status_code == 401
        assert client.get("/openapi.json").status_code == 200  # no secret in the schema


def test_other_host_names_are_refused_on_loopback(served: Any) -> None:
    with api_client(served) as client:
        assert client.get("/api/mission").status_code == 200
        r = client.get("/api/mission", headers={"Host": "evil.example:8765"})
        assert r.status_code == 400
        assert r.json() == {"detail": "host 'evil.example:8765' is not served here"}
        assert client.get("/api/mission", headers={"Host": "localhost:8765"}).status_code == 200
        assert client.get("/api/mission", headers={"Host": "[::1]:8765"}).status_code == 200


def test_cross_origin_writes_are_refused(served: Any) -> None:
    with api_client(served) as client:
        body = {"id": "T9", "location_m": [30, 30, 2]}
        r = client.post("/api/tasks", json=body, headers={"Origin": "http://evil.example"})
        assert r.status_code == 403
        assert r.json() == {"detail": "cross-origin writes are refused"}
        same = client.post("/api/tasks", json=body, headers={"Origin": "http://127.0.0.1:8765"})
        assert same.status_code == 201
        # CORS is off: no Access-Control-Allow-Origin for anyone.
        pre = client.options("/api/tasks", headers={"Origin": "http://evil.example"})
        assert "access-control-allow-origin" not in pre.headers


def test_large_bodies_get_413_declared_or_streamed(served: Any) -> None:
    with api_client(served, max_body_bytes=1024) as client:
        big = b'{"id": "T9", "location_m": [1, 2, 3], "pad": "' + b"x" * 5000 + b'"}'
        r = client.post("/api/tasks", content=big, headers={"content-type": "application/json"})
        assert r.status_code == 413
        assert r.json() == {"detail": "request body over 1024 bytes"}

        def chunks() -> Any:
            yield big[:600]
            yield big[600:]

        streamed = client.post(
            "/api/tasks", content=chunks(), headers={"content-type": "application/json"}
        )
        assert streamed.status_code == 413
        assert streamed.json() == {"detail": "request body over 1024 bytes"}


def test_serve_refuses_a_network_bind_without_a_token(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(MissionctlError) as info:
        check_bind("0.0.0.0", None)
    assert str(info.value) == (
        "serve: binding 0.0.0.0 exposes the mission to the network, so it needs a bearer token: "
        "put one in an environment variable and name it with --token-env VAR (without one, "
        "serve binds only 127.0.0.1)"
    )
    monkeypatch.delenv("MC_TOKEN", raising=False)
    with pytest.raises(MissionctlError) as info:
        check_bind("0.0.0.0", "MC_TOKEN")
    assert "MC_TOKEN: the variable is unset or holds fewer than 16 characters" in str(info.value)
    monkeypatch.setenv("MC_TOKEN", TOKEN)
    assert check_bind("0.0.0.0", "MC_TOKEN") == TOKEN
    assert check_bind("127.0.0.1", None) is None
    assert check_bind("::1", None) is None
