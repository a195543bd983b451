"""The mission loop: coordinator (task pool, auction rounds, reallocation, event log) and agents.

The same coordinator and agent code runs a dry run on a :class:`VirtualClock` with ``SimVehicle``
backends and a real mission on a :class:`WallClock` with PX4 backends (see ``docs/mission.md``).
"""

from missionctl.mission.clock import Clock, VirtualClock, WallClock
from missionctl.mission.comms import Comms
from missionctl.mission.events import AddTask, CancelTask, Event, EventLog, OperatorEvent
from missionctl.mission.runner import (
    AgentProgress,
    MissionProgress,
    MissionRun,
    load_mission_map,
    run_mission,
)

__all__ = [
    "AddTask",
    "AgentProgress",
    "CancelTask",
    "Clock",
    "Comms",
    "Event",
    "EventLog",
    "MissionProgress",
    "MissionRun",
    "OperatorEvent",
    "VirtualClock",
    "WallClock",
    "load_mission_map",
    "run_mission",
]
