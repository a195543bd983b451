"""The API's door: host names, bearer token, same-origin writes and body size, before any route.

- ``Host`` must be one of ``allowed_hosts`` (a loopback server accepts only loopback names, so
  a web page elsewhere whose name resolves to 127.0.0.1 cannot reach it: DNS rebinding).
- With a token, every ``/api`` request carries ``Authorization: Bearer TOKEN`` or
  ``?access_token=TOKEN`` (for ``EventSource``, which sends no headers); compared in constant
  time (:func:`hmac.compare_digest`).
- A write (POST, PATCH, PUT, DELETE) that a browser sends from another origin is refused: CORS
  is off, and this also stops a cross-site form post, which CORS does not.
- A body over ``max_body_bytes`` gets 413, declared or streamed, before a handler reads it.

Every refusal is JSON ``{"detail": ...}``.
"""

from __future__ import annotations

import hmac
import json
from urllib.parse import parse_qs, urlsplit

from fastapi import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send

__all__ = ["Guard"]

_WRITES = frozenset({"POST", "PATCH", "PUT", "DELETE"})


class Guard:
    """The checks; :class:`Guard.Middleware` applies them to every HTTP request."""

    def __init__(
        self, *, token: str | None, allowed_hosts: tuple[str, ...] | None, max_body_bytes: int
    ) -> None:
        self.token = None if token is None else token.encode()
        self.allowed_hosts = allowed_hosts
        self.max_body_bytes = max_body_bytes

    def refusal(self, scope: Scope) -> tuple[int, str] | None:
        """Why a request is refused (status and message), or None."""
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        host = headers.get("host", "")
        if self.allowed_hosts is not None and _host_name(host) not in self.allowed_hosts:
            return 400, f"host '{host[:100]}' is not served here"
        method = scope.get("method", "GET")
        origin = headers.get("origin")
        if method in _WRITES and origin is not None and urlsplit(origin).netloc != host:
            return 403, "cross-origin writes are refused"
        length = headers.get("content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body_bytes):
            return 413, f"request body over {self.max_body_bytes} bytes"
        if self.token is not None and scope["path"].startswith("/api"):
            given = _bearer(headers.get("authorization", ""))
            if given is None:
                query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
                given = (query.get("access_token") or [None])[0]
            if given is None or not hmac.compare_digest(given.encode(), self.token):
                return 401, "a bearer token is required (Authorization: Bearer TOKEN)"
        return None

    class Middleware:
        def __init__(self, app: ASGIApp, guard: Guard) -> None:
            self.app = app
            self.guard = guard

        async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
            if scope["type"] != "http":
                await self.app(scope, receive, send)
                return
            refused = self.guard.refusal(scope)
            if refused is not None:
                await _send_json(send, *refused)
                return
            limit = self.guard.max_body_bytes
            seen = 0

            async def bounded_receive() -> Message:
                # A chunked body declares no length: count it as it arrives.
                nonlocal seen
                message = await receive()
                if message["type"] == "http.request":
                    seen += len(message.get("body", b""))
                    if seen > limit:
                        raise HTTPException(413, f"request body over {limit} bytes")
                return message

            await self.app(scope, bounded_receive, send)


def _host_name(host: str) -> str:
    if host.startswith("["):
        return host[1:].split("]", 1)[0]
    return host.rsplit(":", 1)[0] if host.count(":") == 1 else host


def _bearer(value: str) -> str | None:
    scheme, _, credentials = value.partition(" ")
    return credentials.strip() if scheme.lower() == "bearer" and credentials.strip() else None


async def _send_json(send: Send, status: int, message: str) -> None:
    body = json.dumps({"detail": message}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
