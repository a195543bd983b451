"""What the coordinator knows of the fleet and the task pool, and the snapshots it hands out.

:class:`TaskRecord` and :class:`AgentView` are the coordinator's live (mutable) state;
:class:`AgentSnapshot` and :class:`MissionSnapshot` are frozen copies for an operator API.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from missionctl.protocol import AgentCommand, Award, Cancel, Command, VehicleFlags
from missionctl.spec.model import Task, Vec3

__all__ = [
    "CLOSED",
    "AgentSnapshot",
    "AgentView",
    "MissionSnapshot",
    "MissionState",
    "TaskRecord",
    "TaskSnapshot",
]

#: The statuses of a task that is done with: never announced again.
CLOSED = frozenset({"finished", "cancelled", "assumed_done"})
#: The attributes of a task record whose changes its pool index follows.
_INDEXED = frozenset({"task", "status", "agent", "reassign_at_s"})


class MissionState(StrEnum):
    """Where a mission is in its life."""

    PAUSED = "paused"
    """Not started yet, or paused by the operator: no rounds, every agent holds."""
    RUNNING = "running"
    FINISHED = "finished"
    """Every task closed and every agent at rest at home (or failed)."""
    ABORTED = "aborted"
    """The operator aborted: no rounds, every agent goes home and lands."""


@dataclass
class TaskRecord:
    """The coordinator's view of one task (mutable: it is the live pool)."""

    task: Task
    added_s: float
    status: str = "open"  # open | queued | executing | finished | cancelled | assumed_done
    agent: str | None = None
    assigned_s: float | None = None
    finished_s: float | None = None
    reassign_at_s: float | None = None
    #: The coordinator's :class:`~missionctl.mission.pool.PoolIndex`, told of every change.
    _index: Any = field(default=None, init=False, repr=False, compare=False)

    def __setattr__(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)
        if name in _INDEXED:
            index = self.__dict__.get("_index")
            if index is not None:
                index.changed(self, name)

    @property
    def closed(self) -> bool:
        return self.status in CLOSED


@dataclass
class AgentView:
    """The coordinator's view of one agent, from the messages it heard."""

    position_m: Vec3
    last_heard_s: float = 0.0
    executing: str | None = None
    queue: tuple[str, ...] = ()
    lost: bool = False
    state: str = "unknown"
    battery: float | None = None
    tree_type: str = ""
    tree: str = ""
    command: AgentCommand | None = None
    """What the operator commanded (None: the agent takes part in the auction)."""
    seq: int = 0
    """The last sequence number sent to the agent (awards, cancels, commands)."""
    inspecting_since_s: float | None = None
    """When the agent's heartbeats began to say it dwells at its task in execution."""
    flags: VehicleFlags = VehicleFlags.NONE
    """The vehicle's flags, as last heard."""
    distance_m: float | None = None
    """The distance flown, as the agent's last heartbeat said (None if it does not say)."""
    # -- an agent on its own machine (an asynchronous transport, :mod:`missionctl.mission.links`)
    joined: bool = False
    """Whether the agent process joined this coordinator (always true in process)."""
    incarnation: int | None = None
    """The joined agent process's incarnation."""
    acked_seq: int = 0
    """The last sequence number the agent said it applied."""
    outbox: list[Award | Cancel | Command] = field(default_factory=list)
    """Awards, cancels and commands sent and not yet acknowledged by a heartbeat."""
    resent_s: float = -math.inf
    """When the outbox was last sent again [s]."""


@dataclass(frozen=True)
class TaskSnapshot:
    """One task, as an operator sees it."""

    id: str
    location_m: Vec3
    type: str
    dwell_s: float
    priority: float
    requires: str | None
    status: str
    agent: str | None
    added_s: float
    assigned_s: float | None
    finished_s: float | None

    @classmethod
    def of(cls, rec: TaskRecord) -> TaskSnapshot:
        t = rec.task
        return cls(
            id=t.id,
            location_m=t.location_m,
            type=t.type,
            dwell_s=t.dwell_s,
            priority=t.priority,
            requires=t.requires,
            status=rec.status,
            agent=rec.agent,
            added_s=rec.added_s,
            assigned_s=rec.assigned_s,
            finished_s=rec.finished_s,
        )


@dataclass(frozen=True)
class AgentSnapshot:
    """One agent as the coordinator last heard it.

    ``tree`` pairs every node of the agent's root tree with its status letter (``S``, ``F``,
    ``R``, ``-``), in pre-order; ``link`` is whether its transport can reach it now.
    """

    name: str
    position_m: Vec3
    state: str
    executing: str | None
    queue: tuple[str, ...]
    battery: float | None
    last_heard_s: float
    lost: bool
    link: bool
    command: AgentCommand | None
    tree: tuple[tuple[str, str], ...] = field(default=())
    joined: bool = True
    """Whether the agent joined (an agent process on its own machine; always true in process)."""


@dataclass(frozen=True)
class MissionSnapshot:
    """The mission at one instant: clock, state, rounds, tasks and agents."""

    t_s: float
    state: MissionState
    rounds: int
    tasks: tuple[TaskSnapshot, ...]
    agents: tuple[AgentSnapshot, ...]
