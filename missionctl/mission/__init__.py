"""The mission: coordinator (task pool, auction rounds, reallocation, event log), agents, session.

Coordinator and agents speak only in :mod:`missionctl.protocol` messages over a
:mod:`missionctl.transport`; a :class:`MissionRun` steps them on one clock. The same code runs a
dry run on a :class:`VirtualClock` with ``SimVehicle`` backends (:mod:`missionctl.dry_run`) and
a real mission on a :class:`WallClock` with PX4 backends (see ``docs/mission.md``).
"""

from missionctl.mission.clock import Clock, MissionClock, PacedClock, VirtualClock, WallClock
from missionctl.mission.events import AddTask, CancelTask, Event, EventLog, OperatorEvent
from missionctl.mission.progress import AgentProgress, MissionProgress
from missionctl.mission.session import MissionRun, load_mission_map
from missionctl.mission.views import AgentSnapshot, MissionSnapshot, MissionState, TaskSnapshot

__all__ = [
    "AddTask",
    "AgentProgress",
    "AgentSnapshot",
    "CancelTask",
    "Clock",
    "Event",
    "EventLog",
    "MissionClock",
    "MissionProgress",
    "MissionRun",
    "MissionSnapshot",
    "MissionState",
    "OperatorEvent",
    "PacedClock",
    "TaskSnapshot",
    "VirtualClock",
    "WallClock",
    "load_mission_map",
]
