"""The typed messages of a mission, version :data:`PROTOCOL_VERSION`.

From the coordinator to the agents: :class:`Announce` and :class:`Beacon` (broadcast),
:class:`Award`, :class:`Cancel`, :class:`Command` and :class:`Welcome` (each to one agent). From
an agent to the coordinator: :class:`Join`, :class:`Bid`, :class:`Started`, :class:`Finished` and
:class:`Heartbeat`. Every field is documented in ``docs/protocol.md``; positions are ENU world
metres, times mission seconds.

Awards, cancels and commands carry ``seq``, a number that grows by one with every such message to
the same agent, so that an agent can apply each once and ignore a repeated or late one; the
agent's heartbeats and ``Started`` reports carry the last ``seq`` it applied, so that the
coordinator knows what the agent has seen when it reads what the agent holds.

``Join``, ``Welcome`` and ``Beacon`` exist for agents on their own machines (a network
transport): an agent process joins the coordinator, learns the mission clock from it, and hears
its beacon as the sign that the coordinator is in reach.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntFlag, StrEnum

from missionctl.spec.model import Task, Vec3

__all__ = [
    "COORDINATOR",
    "PROTOCOL_VERSION",
    "AgentCommand",
    "Announce",
    "Award",
    "Beacon",
    "Bid",
    "Cancel",
    "Command",
    "Finished",
    "Heartbeat",
    "Join",
    "Message",
    "Started",
    "TaskInfo",
    "VehicleFlags",
    "Welcome",
]

#: The version every encoded message carries; a receiver refuses any other. Version 2 added
#: ``Join``, ``Welcome`` and ``Beacon``, the applied ``seq`` (with the distance flown, the
#: vehicle's flags and the agent's last finished tasks) to heartbeats and ``Started``, and
#: announces of what changed since the last round (``since``, ``withdrawn``, ``best``, ``keep``).
PROTOCOL_VERSION = 2
#: The address of the coordinator on a transport (agents are addressed by their names).
COORDINATOR = "coordinator"


class AgentCommand(StrEnum):
    """What the operator can tell one agent to do."""

    RETURN_HOME = "return_home"
    """Drop the task and queue (they go back to the auction), fly home and land."""
    HOLD = "hold"
    """Hover in place and keep the task and queue; no new awards until ``resume``."""
    LAND = "land"
    """Drop the task and queue and land where it is."""
    RESUME = "resume"
    """Undo ``return_home``, ``hold``, ``land`` or ``exclude``: back in the auction."""
    EXCLUDE = "exclude"
    """Leave the auction: the queue goes back to the pool, the task in execution is finished."""


class VehicleFlags(IntFlag):
    """What a heartbeat says of the vehicle, one bit each: what the coordinator of agents on
    other machines needs to tell a fleet that has come home and landed."""

    NONE = 0
    FLYING = 1
    LANDED = 2
    """On the ground, armed or not."""
    ARMED = 4
    OFFBOARD = 8
    AT_HOME = 16
    """Within the vehicle's arrival tolerance of its home."""


@dataclass(frozen=True)
class TaskInfo:
    """A task as it travels: where, what, how long, who may do it, how urgent."""

    id: str
    location_m: Vec3
    type: str = "inspect"
    dwell_s: float = 0.0
    requires: str | None = None
    priority: float = 0.0

    @classmethod
    def of(cls, task: Task) -> TaskInfo:
        return cls(
            id=task.id,
            location_m=task.location_m,
            type=task.type,
            dwell_s=task.dwell_s,
            requires=task.requires,
            priority=task.priority,
        )


@dataclass(frozen=True)
class Announce:
    """Round ``round`` is open: bid on the tasks of the pool.

    With ``since`` 0, ``tasks`` is the whole pool. Otherwise the pool is that of announce
    ``since``, less the ``withdrawn`` ids, with ``tasks`` added (or replacing a task of the same
    id, edited): a round announces what changed, not the whole pool again. An agent that did not
    apply announce ``since`` ignores it; the coordinator sends the whole pool to every agent that
    did not bid in round ``since``.

    ``best`` 0 asks for a bid on every task of the pool; ``best`` k > 0 on the k tasks the agent
    reaches at least cost (a one-step policy over a large pool needs no more). The agents named
    in ``keep`` keep their task in execution this round and answer with an empty bid.
    """

    round: int
    tasks: tuple[TaskInfo, ...]
    since: int = 0
    withdrawn: tuple[str, ...] = ()
    best: int = 0
    keep: tuple[str, ...] = ()


@dataclass(frozen=True)
class Bid:
    """An agent's answer to an announce: path lengths [m] to the tasks it can reach and do.

    An agent answers every announce it hears, with no lengths if it can do none of the tasks, so
    that the coordinator knows it took part. The coordinator scales lengths into bids.
    """

    round: int
    agent: str
    lengths_m: dict[str, float] = field(hash=False)


@dataclass(frozen=True)
class Award:
    """The agent's whole new queue, head first (its task in execution, if kept, at the head)."""

    agent: str
    seq: int
    round: int
    queue: tuple[TaskInfo, ...]


@dataclass(frozen=True)
class Cancel:
    """Drop this task: the operator cancelled or edited it, or another agent finished it."""

    agent: str
    seq: int
    task: str
    reason: str


@dataclass(frozen=True)
class Command:
    """An operator command to one agent."""

    agent: str
    seq: int
    command: AgentCommand


@dataclass(frozen=True)
class Started:
    """The agent took the head of its queue and began flying to it at ``t_s``, having applied the
    coordinator's messages up to ``seq``."""

    agent: str
    task: str
    t_s: float
    seq: int = 0


@dataclass(frozen=True)
class Finished:
    """The agent finished its dwell at the task at ``t_s`` (reported late if out of contact)."""

    agent: str
    task: str
    t_s: float


@dataclass(frozen=True)
class Heartbeat:
    """The agent's whole state, sent every step while in contact.

    ``tree`` is the root tree of the task type ``tree_type`` as one status letter per node in
    pre-order (``S`` success, ``F`` failure, ``R`` running, ``-`` not ticked); the node names
    follow from the agent's capability library, which both sides hold
    (:func:`missionctl.bt.mission_trees.root_node_names`), so they never cross the radio.
    ``battery`` is the remaining charge in [0, 1], or None when the vehicle does not say.
    ``seq`` is the last award, cancel or command the agent applied; ``distance_m`` the distance
    its vehicle has flown since the agent process started [m] (None if it does not measure it);
    ``flags`` its :class:`VehicleFlags`. ``finished`` repeats the agent's last finished tasks,
    ``(task id, mission time of the finish)``, oldest first: on a network that loses messages a
    lost :class:`Finished` report is then learnt from the next heartbeat that gets through (an
    agent in one process, whose reports cannot be lost, repeats none).
    """

    agent: str
    t_s: float
    position_m: Vec3
    state: str
    executing: str | None
    queue: tuple[str, ...]
    battery: float | None
    tree_type: str
    tree: str
    command: AgentCommand | None = None
    seq: int = 0
    distance_m: float | None = None
    flags: VehicleFlags = VehicleFlags.NONE
    finished: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Join:
    """An agent process asks to take part: when it starts, and again when it hears a coordinator
    it has not joined (a restarted one).

    ``incarnation`` is a number the process drew when it started, so that the coordinator tells a
    restarted agent process (which lost its task and queue) from one that only lost contact;
    ``seq`` is the last award, cancel or command it applied (0 for a new process).
    """

    agent: str
    incarnation: int
    seq: int


@dataclass(frozen=True)
class Welcome:
    """The coordinator's answer to a :class:`Join`.

    ``incarnation`` echoes the join's; ``coordinator`` is the coordinator process's own
    incarnation (its beacons carry it). ``t_s`` is the mission clock now, None before the mission
    starts; ``time_scale`` the mission seconds per wall second the coordinator runs at. ``seq``
    is the last sequence number the coordinator used for this agent: the agent ignores anything
    not newer. ``position_m`` and ``flags`` are where the coordinator last heard the agent's
    vehicle (None and 0 if never): a simulated vehicle, which died with a restarted agent
    process, starts again there.
    """

    agent: str
    incarnation: int
    coordinator: int
    t_s: float | None
    time_scale: float
    seq: int
    position_m: Vec3 | None = None
    flags: VehicleFlags = VehicleFlags.NONE


@dataclass(frozen=True)
class Beacon:
    """The coordinator is alive at mission time ``t_s`` (broadcast about once a second), and the
    mission is in ``state`` (``running``, ``paused``, ``finished``, ``aborted``).

    An agent on its own machine is in contact while it hears beacons, follows the mission clock
    from them, joins again when the ``coordinator`` incarnation changes (a restarted one), and
    ends once the mission is over and it is on the ground.
    """

    coordinator: int
    t_s: float
    state: str = "running"


Message = (
    Announce
    | Bid
    | Award
    | Cancel
    | Command
    | Started
    | Finished
    | Heartbeat
    | Join
    | Welcome
    | Beacon
)
