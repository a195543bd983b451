"""The operator API's request and response bodies (pydantic): the OpenAPI document comes from them.

Every number a request carries must be a JSON number (not a boolean or a string) and finite
(NaN and infinities are refused with 422), every string is bounded, and unknown fields are
refused, so that a typo is an error and not a silent default.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, StringConstraints

__all__ = [
    "AgentCommand",
    "AgentView",
    "CommandResult",
    "ErrorBody",
    "EventView",
    "MapSlice",
    "MapView",
    "MissionView",
    "NewTask",
    "TaskEdit",
    "TaskView",
]


def _not_dots(value: str) -> str:
    if set(value) == {"."}:
        raise ValueError("'.' and '..' are not names")
    return value


#: Task ids and names as the mission schema allows them (no longer than 64 characters, and not
#: '.' or '..', which could name a folder).
Name = Annotated[
    str,
    StringConstraints(pattern=r"^[A-Za-z0-9_.-]+$", min_length=1, max_length=64),
    AfterValidator(_not_dots),
]
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-1e6, le=1e6)]
#: A point [m], ENU. A list of three (a tuple would need OpenAPI's prefixItems, which not every
#: OpenAPI 3.1 tool reads).
Point = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]

MissionState = Literal["paused", "running", "finished", "aborted"]
TaskStatus = Literal["open", "queued", "executing", "finished", "cancelled", "assumed_done"]


class _Request(BaseModel):
    # Strict: a JSON true is no number and "1.5" no coordinate (lax pydantic took both, so a
    # boolean passed for a number here while the mission files refuse it).
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, strict=True)


class ErrorBody(BaseModel):
    """Every error the API answers: a one-line message, and for a bad location the nearest
    free point."""

    detail: str
    nearest_free_m: Point | None = None


class NewTask(_Request):
    """A task for ``POST /api/tasks``: the only required fields are its id and location."""

    id: Name
    location_m: Point = Field(description="ENU world frame [m], z up")
    type: Name = "inspect"
    dwell_s: Annotated[float, Field(ge=0.0, le=86400.0, allow_inf_nan=False)] = 5.0
    priority: Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)] = 0.0
    requires: Name | None = Field(default=None, description="capability the agent must have")


class TaskEdit(_Request):
    """``PATCH /api/tasks/{id}``: any of these, only while the task has not started."""

    location_m: Point | None = None
    dwell_s: Annotated[float, Field(ge=0.0, le=86400.0, allow_inf_nan=False)] | None = None
    priority: Annotated[float, Field(ge=-1e6, le=1e6, allow_inf_nan=False)] | None = None


class AgentCommand(_Request):
    """``POST /api/agents/{name}/commands``."""

    command: Literal["return_home", "hold", "land", "resume", "exclude"]


class TaskView(BaseModel):
    id: str
    type: str
    location_m: Point
    dwell_s: float
    priority: float
    requires: str | None
    status: TaskStatus
    agent: str | None
    added_s: float
    assigned_s: float | None
    finished_s: float | None


class TreeNode(BaseModel):
    """One node of an agent's behaviour tree, in pre-order, with its depth (the root's is 0) and
    its status after the agent's last tick (py_trees' words; INVALID: not ticked)."""

    name: str
    type: Literal["Fallback", "Sequence", "Action", "Condition"]
    depth: int
    status: Literal["SUCCESS", "FAILURE", "RUNNING", "INVALID"]


class AgentView(BaseModel):
    name: str
    position_m: Point
    state: str
    executing: str | None
    queue: list[str]
    link: bool
    lost: bool
    command: str | None = Field(description="the operator's standing command, if any")
    battery: float | None = Field(description="state of charge 0..1; null when not reported")
    last_heard_s: float
    distance_m: float
    home_m: Point | None
    heading_deg: float | None = Field(
        default=None,
        description="direction of travel, ENU: degrees counter-clockwise from east (x), in "
        "(-180, 180]; null before the agent has moved",
    )
    capabilities: list[str] = Field(default=[], description="what the agent carries, sorted")
    tree_type: str = Field(description="the task type whose root tree runs")
    tree: list[TreeNode] = Field(description="the root tree, pre-order, as last heard")
    joined: bool = Field(
        default=True,
        description="the agent process joined (agents on their own machines); always true for "
        "agents flown by the server itself",
    )


class MissionView(BaseModel):
    name: str
    state: MissionState
    t_s: float = Field(description="mission clock [s]")
    policy: str
    rounds: int
    tasks: dict[str, int] = Field(description="number of tasks in each status")
    agents: int
    started: bool = Field(description="false until the first step (a --start paused mission)")
    last_event: int = Field(description="sequence number of the last event")
    dropped: dict[str, int] = Field(
        default_factory=dict,
        description="messages that reached the coordinator and were dropped, by reason: "
        "rejected (did not decode), unauthenticated (a stranger's), replayed, misaddressed",
    )
    waiting_for: list[str] = Field(
        default_factory=list,
        description="agents the mission waits for before it starts (agents on their own "
        "machines that have not joined yet)",
    )
    stop_action: str | None = Field(
        default=None, description="after an abort or a stop: return_home, land or hold_then_land"
    )
    settled: bool = Field(description="aborted and every agent down and disarmed")
    journal: str | None = None


class EventView(BaseModel):
    seq: int
    t_s: float
    type: str
    agent: str | None = None
    task: str | None = None
    data: dict[str, Any] = {}


class CommandResult(BaseModel):
    """The answer to a mission or agent command: what it did and the state after it."""

    ok: bool = True
    detail: str
    mission: MissionView


class MapView(BaseModel):
    """What a page needs to draw the mine from above.

    ``height_m`` is a row-major ``ny`` × ``nx`` grid (row 0 at ``bounds_min_m[1]``): per column,
    the highest free voxel centre's z, or null where the column has no free voxel.
    ``top`` is the same grid of codes, 0 free, 1 rock, 2 unknown, from the column's most open
    voxel (free over unknown over rock). ``floor_m`` is the lowest free voxel's z.
    """

    resolution_m: float
    bounds_min_m: Point
    bounds_max_m: Point
    shape: Annotated[list[int], Field(min_length=3, max_length=3)]
    top: list[list[int]]
    floor_m: list[list[float | None]]
    height_m: list[list[float | None]]
    agents_home_m: dict[str, Point]


class MapSlice(BaseModel):
    """The mine cut at one height (a mine with several levels is read level by level).

    ``top`` is the row-major ``ny`` × ``nx`` grid of codes (0 free, 1 rock, 2 unknown) of the
    voxel layer at ``z_m``; where that layer is free, ``floor_m`` and ``ceiling_m`` are the
    lowest and highest free voxel centres' z of the free space through it, straight down and up
    (this level's floor and roof), else null.
    """

    z_m: float = Field(description="the centre height of the voxel layer cut [m]")
    layer: int
    top: list[list[int]]
    floor_m: list[list[float | None]]
    ceiling_m: list[list[float | None]]
