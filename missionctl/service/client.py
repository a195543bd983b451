"""The client of a running ``missionctl serve``: what ``missionctl task``, ``agent command`` and
``status`` call (httpx).

A refusal raises :class:`~missionctl.errors.ServerError` with the server's own message; no
answer at all raises it with the address and what to check.
"""

from __future__ import annotations

import os
from typing import Any
from urllib.parse import quote

from missionctl.errors import ServerError
from missionctl.spec.model import Vec3

__all__ = ["DEFAULT_URL", "TOKEN_ENV", "URL_ENV", "Client"]

DEFAULT_URL = "http://127.0.0.1:8765"
#: The server's address when ``--url`` is not given.
URL_ENV = "MISSIONCTL_URL"
#: The variable the bearer token is read from when ``--token-env`` is not given.
TOKEN_ENV = "MISSIONCTL_TOKEN"


class Client:
    """Requests to the operator API at ``url`` (default ``$MISSIONCTL_URL``, else
    :data:`DEFAULT_URL`), with the bearer token in ``$token_env`` when it is set."""

    def __init__(
        self, url: str | None = None, *, token_env: str = TOKEN_ENV, timeout_s: float = 15.0
    ) -> None:
        self.url = (url or os.environ.get(URL_ENV) or DEFAULT_URL).rstrip("/")
        self.token = os.environ.get(token_env) or None
        self.timeout_s = timeout_s

    def request(self, method: str, path: str, body: dict[str, Any] | None = None) -> Any:
        import httpx

        headers = {"Authorization": f"Bearer {self.token}"} if self.token else {}
        try:
            response = httpx.request(
                method, self.url + path, json=body, headers=headers, timeout=self.timeout_s
            )
        except httpx.InvalidURL as exc:
            raise ServerError(f"--url {self.url}: {exc}") from None
        except httpx.TransportError as exc:
            reason = str(exc) or type(exc).__name__
            raise ServerError(
                f"no answer from {self.url} ({reason}); is 'missionctl serve' running there? "
                f"(--url or ${URL_ENV} names the server)"
            ) from None
        try:
            data = response.json()
        except ValueError:
            data = None
        if response.status_code >= 400:
            detail = data.get("detail") if isinstance(data, dict) else None
            text = detail if isinstance(detail, str) else response.text[:200] or "no message"
            raise ServerError(
                f"{self.url} refused {method} {path} ({response.status_code}): {text}"
            )
        if data is None:
            raise ServerError(f"{self.url}: {method} {path} answered something that is not JSON")
        return data

    # -- what the commands call -------------------------------------------------------------
    def status(self) -> dict[str, Any]:
        return {"mission": self.request("GET", "/api/mission"), "agents": self.agents()}

    def agents(self) -> list[dict[str, Any]]:
        return list(self.request("GET", "/api/agents"))

    def tasks(self) -> list[dict[str, Any]]:
        return list(self.request("GET", "/api/tasks"))

    def add_task(
        self,
        task_id: str,
        location_m: Vec3,
        *,
        dwell_s: float | None = None,
        priority: float | None = None,
        requires: str | None = None,
        task_type: str | None = None,
    ) -> dict[str, Any]:
        body: dict[str, Any] = {"id": task_id, "location_m": list(location_m)}
        extra = {"dwell_s": dwell_s, "priority": priority, "requires": requires, "type": task_type}
        body.update({k: v for k, v in extra.items() if v is not None})
        return dict(self.request("POST", "/api/tasks", body))

    def edit_task(
        self,
        task_id: str,
        *,
        location_m: Vec3 | None = None,
        dwell_s: float | None = None,
        priority: float | None = None,
    ) -> dict[str, Any]:
        body = {
            k: v
            for k, v in (
                ("location_m", None if location_m is None else list(location_m)),
                ("dwell_s", dwell_s),
                ("priority", priority),
            )
            if v is not None
        }
        if not body:
            raise ServerError("task edit: give at least one of --at, --dwell, --priority")
        return dict(self.request("PATCH", f"/api/tasks/{quote(task_id, safe='')}", body))

    def cancel_task(self, task_id: str) -> dict[str, Any]:
        return dict(self.request("DELETE", f"/api/tasks/{quote(task_id, safe='')}"))

    def agent_command(self, name: str, command: str) -> dict[str, Any]:
        return dict(
            self.request(
                "POST", f"/api/agents/{quote(name, safe='')}/commands", {"command": command}
            )
        )

    def mission_command(self, action: str) -> dict[str, Any]:
        return dict(self.request("POST", f"/api/mission/{action}"))
