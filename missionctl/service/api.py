"""The operator HTTP API (FastAPI): :func:`create_app` over a :class:`LiveMission`.

Every answer is JSON; every error is ``{"detail": "one-line message"}`` (plus ``nearest_free_m``
for a location that cannot be used), never a traceback. The OpenAPI document is at
``/openapi.json``. ``/docs`` is off: Swagger UI would load its scripts from a CDN, and the
service uses no network at run time.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated, Any

from fastapi import FastAPI, Header, Query, Request
from fastapi import Path as PathParam
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response, StreamingResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from missionctl.errors import BadLocation, Conflict, OperatorError, UnknownEntity
from missionctl.service.guard import Guard
from missionctl.service.live import JournalUnavailable, LiveMission
from missionctl.service.mapview import MapSlicer
from missionctl.service.models import (
    AgentCommand,
    AgentView,
    CommandResult,
    ErrorBody,
    EventView,
    MapSlice,
    MapView,
    MissionView,
    NewTask,
    TaskEdit,
    TaskView,
)
from missionctl.service.stream import StateFrames, event_dicts, event_stream

__all__ = ["create_app"]

log = logging.getLogger("missionctl.service")

#: The HTTP status of each refusal of the mission's operator API.
_STATUS: tuple[tuple[type[OperatorError], int], ...] = (
    (UnknownEntity, 404),
    (BadLocation, 422),
    (JournalUnavailable, 503),
    (Conflict, 409),
)
_ERRORS: dict[int | str, dict[str, Any]] = {
    code: {"model": ErrorBody, "description": text}
    for code, text in (
        (400, "a body that cannot be parsed, or a Host this server does not serve"),
        (401, "missing or wrong bearer token"),
        (403, "a write from another origin (a web page elsewhere)"),
        (404, "no such task or agent"),
        (409, "refused in the mission's current state"),
        (413, "request body too large"),
        (422, "invalid request (a location in rock comes with nearest_free_m)"),
    )
}
TaskId = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_.-]+$", max_length=64)]
AgentName = Annotated[str, PathParam(pattern=r"^[A-Za-z0-9_.-]+$", max_length=64)]
#: The most events one ``GET /api/events`` returns; page on with ``since``.
MAX_EVENTS = 10_000


def create_app(
    live: LiveMission,
    *,
    map_view: MapView | None = None,
    map_slicer: MapSlicer | None = None,
    token: str | None = None,
    allowed_hosts: tuple[str, ...] | None = ("127.0.0.1", "localhost", "::1"),
    static_dir: Path | None = None,
    max_body_bytes: int = 64 * 1024,
) -> FastAPI:
    """The API of ``live``.

    Parameters
    ----------
    map_view:
        The payload of ``GET /api/map`` (computed once: the map does not change).
    map_slicer:
        The cuts of ``GET /api/map/slice``.
    token:
        When given, every ``/api`` request needs ``Authorization: Bearer TOKEN`` (or
        ``?access_token=TOKEN``, for an ``EventSource`` that cannot set headers).
    allowed_hosts:
        Accepted ``Host`` header names (a page on another site resolving to 127.0.0.1 must not
        reach the API); None accepts any (with a token).
    static_dir:
        A folder served at ``/`` (the operator console); files outside it are never served.
    max_body_bytes:
        Larger request bodies get 413 before they are read.
    """
    app = FastAPI(
        title="missionctl operator API",
        version="1",
        description="Watch and command a mission served by `missionctl serve`.",
        docs_url=None,
        redoc_url=None,
    )
    app.state.closing = False
    guard = Guard(token=token, allowed_hosts=allowed_hosts, max_body_bytes=max_body_bytes)
    app.add_middleware(Guard.Middleware, guard=guard)
    _handlers(app)
    api: list[Any] = []  # the guard checks the token of every /api request

    @app.get("/api/mission", response_model=MissionView, dependencies=api, responses=_ERRORS)
    def get_mission() -> MissionView:
        """Name, state (paused, running, stopping, finished, aborted), clock, policy, counts."""
        return live.mission_view()

    for action, doc in (
        ("start", "Start a mission served with --start paused."),
        ("pause", "Pause: no more rounds, every agent holds where it is."),
        ("resume", "Resume a paused mission."),
        ("abort", "Abort: end the auction, every agent flies home and lands."),
    ):
        _control_route(app, live, action, doc, api)

    @app.get("/api/agents", response_model=list[AgentView], dependencies=api, responses=_ERRORS)
    async def get_agents() -> Response:
        """Every agent: position, state, task and queue, link, battery, last heard, its tree."""
        # In the event loop, not the thread pool: the answer is the fleet as of the last step
        # (cached), so a poll never queues behind commands waiting for a long step.
        return Response(live.agents_json(), media_type="application/json")

    @app.post(
        "/api/agents/{name}/commands",
        response_model=CommandResult,
        dependencies=api,
        responses=_ERRORS,
    )
    def command_agent(name: AgentName, body: AgentCommand) -> CommandResult:
        """return_home, hold, land, resume, or exclude (leave the auction)."""
        return live.command_agent(name, body.command)

    @app.get("/api/tasks", response_model=list[TaskView], dependencies=api, responses=_ERRORS)
    def get_tasks() -> list[TaskView]:
        return live.tasks_view()

    @app.post(
        "/api/tasks",
        response_model=TaskView,
        status_code=201,
        dependencies=api,
        responses=_ERRORS,
    )
    def post_task(body: NewTask) -> TaskView:
        """Add a task; it goes to the next round. Answered once journaled."""
        return live.add_task(body)

    @app.get("/api/tasks/{task_id}", response_model=TaskView, dependencies=api, responses=_ERRORS)
    def get_task(task_id: TaskId) -> TaskView:
        return live.task_view(task_id)

    @app.patch("/api/tasks/{task_id}", response_model=TaskView, dependencies=api, responses=_ERRORS)
    def patch_task(task_id: TaskId, body: TaskEdit) -> TaskView:
        """Move a task or change its priority or dwell, before it starts (409 after)."""
        return live.edit_task(task_id, body)

    @app.delete(
        "/api/tasks/{task_id}", response_model=TaskView, dependencies=api, responses=_ERRORS
    )
    def delete_task(task_id: TaskId) -> TaskView:
        """Cancel a task (409 if it is already closed)."""
        return live.cancel_task(task_id)

    @app.get("/api/events", response_model=list[EventView], dependencies=api, responses=_ERRORS)
    def get_events(
        since: Annotated[int, Query(ge=0, le=2**53)] = 0,
        limit: Annotated[int, Query(ge=1, le=MAX_EVENTS)] = MAX_EVENTS,
    ) -> JSONResponse:
        """Events with a sequence number above ``since``, oldest first."""
        return JSONResponse(event_dicts(live.events_since(since, limit)))

    @app.get(
        "/api/events/stream",
        dependencies=api,
        responses={200: {"content": {"text/event-stream": {}}}, **_ERRORS},
        response_class=StreamingResponse,
    )
    async def stream_events(
        request: Request,
        since: Annotated[int, Query(ge=0, le=2**53)] = 0,
        last_event_id: Annotated[str | None, Header(max_length=20)] = None,
        live_state: Annotated[bool, Query(alias="live")] = False,
    ) -> StreamingResponse:
        """Server-Sent Events, ``id:`` the sequence number; resumes after ``Last-Event-ID``.

        With ``live=true`` the stream also carries ``event: state`` frames (no ``id``), at most
        five a second: ``{"mission", "agents", "tasks", "task_rev", "reset"}``, the bodies of
        ``GET /api/mission`` and ``GET /api/agents`` and the tasks changed since the last frame
        (every task in the first, which has ``reset``: true).
        """
        start = since
        if last_event_id is not None and last_event_id.strip().isdigit():
            start = int(last_event_id.strip())
        return StreamingResponse(
            event_stream(live, request, start, StateFrames(live) if live_state else None),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
        )

    @app.get("/api/report", dependencies=api, responses=_ERRORS)
    def get_report(events: bool = True) -> dict[str, Any]:
        """The report so far, in the contract of ``missionctl run --report``; ``events=false``
        leaves out the event list (a page that has the stream already)."""
        report = live.report()
        if not events:
            report.pop("events", None)
        return report

    @app.get("/api/trails", dependencies=api, responses=_ERRORS)
    def get_trails(
        step_m: Annotated[float, Query(ge=0.05, le=1000.0, allow_inf_nan=False)] = 0.5,
    ) -> dict[str, list[list[float]]]:
        """Each agent's path flown so far, ``[[x, y, z], ...]``, about one point per ``step_m``."""
        return live.trails(step_m)

    @app.get("/api/map", response_model=MapView, dependencies=api, responses=_ERRORS)
    def get_map() -> MapView:
        """The mine from above: bounds, resolution, a code per column, floor and height maps."""
        if map_view is None:
            raise OperatorError("unknown", "this mission serves no map")
        return map_view

    @app.get("/api/map/slice", response_model=MapSlice, dependencies=api, responses=_ERRORS)
    def get_map_slice(
        z_m: Annotated[float, Query(ge=-1e6, le=1e6, allow_inf_nan=False)],
    ) -> MapSlice:
        """The mine cut at height ``z_m``: codes of that voxel layer and the floor under it."""
        if map_slicer is None:
            raise OperatorError("unknown", "this mission serves no map")
        layer = map_slicer.layer_of(z_m)
        if layer is None:
            low, high = map_slicer.grid.bounds_min_m[2], map_slicer.grid.bounds_max_m[2]
            raise StarletteHTTPException(
                422, f"z_m: {z_m:g} is outside the map's heights ({low:g} to {high:g} m)"
            )
        return map_slicer(layer)

    if static_dir is not None and static_dir.is_dir():
        from fastapi.staticfiles import StaticFiles

        # Starlette's StaticFiles resolves every path and refuses any outside the folder (and
        # symlinks out of it), so "/../" tricks get 404.
        app.mount("/", StaticFiles(directory=static_dir, html=True), name="console")
    return app


def _control_route(app: FastAPI, live: LiveMission, action: str, doc: str, api: list[Any]) -> None:
    def control() -> CommandResult:
        return live.control(action)

    control.__doc__ = doc
    app.post(
        f"/api/mission/{action}",
        response_model=CommandResult,
        dependencies=api,
        responses=_ERRORS,
        name=f"mission_{action}",
        operation_id=f"mission_{action}",
    )(control)


def _handlers(app: FastAPI) -> None:
    @app.exception_handler(OperatorError)
    async def operator_error(request: Request, exc: OperatorError) -> JSONResponse:
        body: dict[str, Any] = {"detail": str(exc)}
        if isinstance(exc, BadLocation):
            near = exc.nearest_free_m
            body["nearest_free_m"] = None if near is None else [round(c, 3) for c in near]
        status = next((code for kind, code in _STATUS if isinstance(exc, kind)), 409)
        return JSONResponse(body, status_code=status)

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse({"detail": _validation_message(exc)}, status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        return JSONResponse(
            {"detail": str(exc.detail)}, status_code=exc.status_code, headers=exc.headers
        )

    @app.exception_handler(Exception)
    async def internal(request: Request, exc: Exception) -> JSONResponse:
        log.exception("internal error on %s %s", request.method, request.url.path)
        return JSONResponse(
            {"detail": f"internal error ({type(exc).__name__}); see the server's log"},
            status_code=500,
        )


def _validation_message(exc: RequestValidationError) -> str:
    """pydantic's errors as one line: ``body.location_m.2: Input should be a finite number``."""
    parts = []
    for err in exc.errors()[:5]:
        where = ".".join(str(p) for p in err.get("loc", ()))
        parts.append(f"{where}: {err.get('msg', 'invalid')}")
    text = "; ".join(parts) or "invalid request"
    return "".join(ch if ch.isprintable() else "?" for ch in text)[:500]
