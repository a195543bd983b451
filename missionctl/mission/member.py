"""What the mission session, its report and its journal read of each agent of the fleet.

Two kinds of object have it: :class:`~missionctl.mission.agent.MissionAgent`, the agent itself,
running in this process (a dry run, PX4 flown from one machine); and
:class:`~missionctl.mission.remote.RemoteAgent`, the coordinator's picture of an agent running on
its own machine, drawn from the messages it sends.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from missionctl.mission.vehicle import VehicleBackend
from missionctl.protocol import AgentCommand, TaskInfo
from missionctl.spec.model import Agent, Vec3

__all__ = ["FleetMember"]


class FleetMember(Protocol):
    """One agent of the fleet, as :class:`~missionctl.mission.session.MissionRun` sees it."""

    name: str
    spec: Agent
    failed: bool
    finished: list[tuple[str, float]]
    """The tasks it finished and when [s], in order."""

    @property
    def vehicle(self) -> VehicleBackend: ...

    @property
    def task(self) -> TaskInfo | None:
        """The task it executes."""
        ...

    @property
    def command(self) -> AgentCommand | None:
        """The operator command in force."""
        ...

    @property
    def in_contact(self) -> bool: ...

    def position_m(self) -> Vec3: ...

    def home_m(self) -> Vec3: ...

    def state(self) -> str: ...

    def step(self, now_s: float) -> None: ...

    def at_rest_home(self) -> bool: ...

    def bid_lengths_m(self, goals_m: Sequence[Vec3]) -> np.ndarray: ...

    def fail(self, now_s: float, reason: str) -> None: ...

    def restore_clock(self, now_s: float, *, flying: bool) -> None: ...
