"""The typed model of missionctl documents: frozen dataclasses with units in their field names.

These are what the rest of the library consumes. They are built from validated YAML by
:mod:`missionctl.spec.loader`, and can also be constructed directly in code and tests.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

__all__ = [
    "ENCLOSURES",
    "Action",
    "Agent",
    "AuctionSettings",
    "CapabilityLibrary",
    "CommsNode",
    "ConditionDecl",
    "DefaultBehaviour",
    "Enclosure",
    "Fault",
    "FreeSpaceSpec",
    "GeneratorSpec",
    "MapSpec",
    "Mission",
    "RiskParams",
    "StopSettings",
    "Task",
    "Vec3",
    "ZenohEndpoints",
    "ZenohSettings",
    "primitive_name",
]

Vec3 = tuple[float, float, float]

DEFAULT_TASK_GOAL: tuple[str, ...] = ("At goal point",)
DEFAULT_IDLE_GOAL: tuple[str, ...] = ("At home", "Is landed")


def primitive_name(name: str) -> str:
    """The default vehicle-primitive key of an action or condition: its name in snake_case.

    >>> primitive_name("Set flight mode OFFBOARD")
    'set_flight_mode_offboard'
    """
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


@dataclass(frozen=True)
class Action:
    """An action of a capability library: it needs ``pre`` and makes ``post`` true."""

    name: str
    pre: tuple[str, ...] = ()
    post: tuple[str, ...] = ()
    cost: float = 1.0
    primitive: str = ""

    def __post_init__(self) -> None:
        if not self.primitive:
            object.__setattr__(self, "primitive", primitive_name(self.name))


@dataclass(frozen=True)
class ConditionDecl:
    """A declared (sensed) condition and the vehicle primitive that senses it."""

    name: str
    primitive: str = ""

    def __post_init__(self) -> None:
        if not self.primitive:
            object.__setattr__(self, "primitive", primitive_name(self.name))


@dataclass(frozen=True)
class CapabilityLibrary:
    """A platform's actions, declared conditions and mission goals."""

    name: str
    actions: tuple[Action, ...]
    conditions: tuple[ConditionDecl, ...] = ()
    task_goals: dict[str, tuple[str, ...]] = field(default_factory=dict, hash=False)
    default_goal: tuple[str, ...] = DEFAULT_IDLE_GOAL
    source: Path | None = None

    def goal_for_task_type(self, task_type: str) -> tuple[str, ...]:
        """The goal of the task tree for a task type ("At goal point" unless the library says)."""
        return self.task_goals.get(task_type, DEFAULT_TASK_GOAL)

    def condition_primitive(self, condition: str) -> str:
        for decl in self.conditions:
            if decl.name == condition:
                return decl.primitive
        return primitive_name(condition)

    @property
    def produced_conditions(self) -> frozenset[str]:
        return frozenset(c for a in self.actions for c in a.post)


@dataclass(frozen=True)
class RiskParams:
    """Risk-aware cost parameters: risk radius r [m], unknown cost c_u, distance cost c_d [1/m]."""

    radius_m: float = 2.0
    unknown_cost: float = 10.0
    distance_cost: float = 1.0


@dataclass(frozen=True)
class GeneratorSpec:
    """A seeded map generator: ``tunnels`` or ``cave``."""

    type: Literal["tunnels", "cave"]
    seed: int
    size_m: Vec3 | None = None
    resolution_m: float = 0.5


#: The free-space rules of an imported scan (docs/planning.md, "Free space"), the one list that
#: the schema's enum, the CLI's choices and :data:`Enclosure` are checked against.
ENCLOSURES: tuple[str, ...] = ("auto", "closed", "open-top")
Enclosure = Literal["auto", "closed", "open-top"]


@dataclass(frozen=True)
class FreeSpaceSpec:
    """How free space is labelled in a scan that gives only surfaces (mesh, cloud, SDF world).

    ``closed``: free voxels see rock along all six axis directions (scans with a roof).
    ``open-top``: free voxels have rock below within ``open_top_height_m`` and walls on both
    sides along x or y (scans without a roof, drifts open at their ends). ``auto`` tries
    ``closed`` and falls back to ``open-top`` when a seed is not enclosed or too little is free.
    """

    enclosure: Enclosure = "auto"
    open_top_height_m: float = 3.0
    gap_voxels: int = 1


@dataclass(frozen=True)
class MapSpec:
    """Where the map comes from (exactly one of ``file`` and ``generator``) and its risk terms.

    ``ceiling_m`` is the flight ceiling: the highest an agent may fly above the floor below it
    [m]. None means the map's own default: the open-top height when its free space was labelled
    by the open-top rule, and no ceiling otherwise.
    """

    file: Path | None = None
    generator: GeneratorSpec | None = None
    resolution_m: float | None = None
    risk: RiskParams = field(default_factory=RiskParams)
    free_space: FreeSpaceSpec = field(default_factory=FreeSpaceSpec)
    ceiling_m: float | None = None


@dataclass(frozen=True)
class Agent:
    """One vehicle of the fleet."""

    name: str
    library: CapabilityLibrary
    start_m: Vec3
    speed_mps: float
    vertical_speed_mps: float = 1.0
    takeoff_height_m: float = 1.5
    capabilities: frozenset[str] = frozenset()
    cost_scale: float = 1.0
    link: str | None = None
    system_id: int | None = None
    #: This agent's flight ceiling above the floor [m]; None: the map's (``MapSpec.ceiling_m``).
    ceiling_m: float | None = None


@dataclass(frozen=True)
class Task:
    """An inspection task. ``added_at_s`` > 0 means the operator adds it during the mission."""

    id: str
    location_m: Vec3
    type: str = "inspect"
    dwell_s: float = 5.0
    requires: str | None = None
    priority: float = 0.0
    added_at_s: float = 0.0
    cancel_at_s: float | None = None


@dataclass(frozen=True)
class AuctionSettings:
    """Allocation settings. See docs/formats.md for the meaning of every field."""

    rate_hz: float = 0.2
    #: A name in the allocation policy registry (``missionctl.allocation.policy_names()``); the
    #: schema's enum lists the built-in ones, and a test keeps the two equal.
    policy: str = "reactive"
    bid: Literal["distance", "time"] = "distance"
    objective: Literal["distance", "makespan"] = "makespan"
    radius_m: float | None = None
    k_nearest: int | None = None
    priority_weight: float = 0.0
    plan_budget_ms: float = 200.0
    preempt: bool = False
    reallocation: Literal["assume_done", "reassign"] = "assume_done"
    reallocation_timeout_s: float = 30.0
    heartbeat_timeout_s: float = 5.0


@dataclass(frozen=True)
class DefaultBehaviour:
    """What an agent does with no task: return home and land after ``idle_timeout_s``."""

    idle_timeout_s: float = 30.0


@dataclass(frozen=True)
class StopSettings:
    """The safe stop (see :mod:`missionctl.mission.safestop`): how agents come down on a stop."""

    action: Literal["return_home", "land", "hold_then_land"] = "return_home"
    hold_s: float = 5.0
    settle_timeout_s: float = 120.0


@dataclass(frozen=True)
class CommsNode:
    """A Wi-Fi mesh node: agents within ``range_m`` of any node can talk to the coordinator."""

    position_m: Vec3
    range_m: float
    name: str = ""


@dataclass(frozen=True)
class ZenohEndpoints:
    """Where one side of the Zenoh transport listens and what it connects to (Zenoh locators,
    ``tcp/HOST:PORT``, ``udp/...``, ``quic/...``, ``tls/...``)."""

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()


@dataclass(frozen=True)
class ZenohSettings:
    """``comms.zenoh``: the transport between the coordinator and agent processes.

    ``reply_timeout_s`` is in wall seconds (the network's time, not the mission's).
    """

    mode: Literal["peer", "client"] = "peer"
    coordinator: ZenohEndpoints = ZenohEndpoints(listen=("tcp/127.0.0.1:7447",))
    agents: ZenohEndpoints = ZenohEndpoints(connect=("tcp/127.0.0.1:7447",))
    multicast_scouting: bool = False
    config_file: Path | None = None
    security: Literal["hmac", "tls", "none"] = "hmac"
    key_env: str = "MISSIONCTL_MISSION_KEY"
    prefix: str | None = None
    reply_timeout_s: float = 1.0


@dataclass(frozen=True)
class Fault:
    """A scripted fault: failure at ``fail_at_s`` or radio loss over ``comm_loss_s``."""

    agent: str
    fail_at_s: float | None = None
    comm_loss_s: tuple[float, float] | None = None


@dataclass(frozen=True)
class Mission:
    """A whole mission document."""

    name: str
    map: MapSpec
    agents: tuple[Agent, ...]
    tasks: tuple[Task, ...]
    auction: AuctionSettings = field(default_factory=AuctionSettings)
    default_behaviour: DefaultBehaviour = field(default_factory=DefaultBehaviour)
    stop: StopSettings = field(default_factory=StopSettings)
    comms_nodes: tuple[CommsNode, ...] = ()
    zenoh: ZenohSettings = field(default_factory=ZenohSettings)
    faults: tuple[Fault, ...] = ()
    #: Environment variable that holds the MAVLink 2 signing key of PX4 missions, if the mission
    #: names one (then it must be set); None: ``$MISSIONCTL_MAVLINK_KEY``, if set.
    signing_key_env: str | None = None
    #: Refuse to fly unsigned (``mavlink.require_signing``).
    require_signing: bool = False
    source: Path | None = None

    def input_files(self) -> dict[str, Path]:
        """The files this mission was read from, by what they are: ``"the mission"``, each
        library (``"the library of agent 'uav1'"``, once per file) and ``"the map"``. What an
        output must never overwrite."""
        files: dict[str, Path] = {}
        if self.source is not None:
            files["the mission"] = self.source
        seen: set[Path] = set()
        for agent in self.agents:
            source = agent.library.source
            if source is not None and source not in seen:
                seen.add(source)
                files[f"the library of agent '{agent.name}'"] = source
        if self.map.file is not None:
            files["the map"] = self.map.file
        return files

    def agent(self, name: str) -> Agent:
        for agent in self.agents:
            if agent.name == name:
                return agent
        raise KeyError(name)

    def task(self, task_id: str) -> Task:
        for task in self.tasks:
            if task.id == task_id:
                return task
        raise KeyError(task_id)
