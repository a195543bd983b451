"""The messages between the coordinator, the agents and the operator, and their one encoding.

Coordinator and agents know each other only through these messages (``docs/protocol.md``); a
:mod:`missionctl.transport` carries them as the bytes of :func:`encode`.
"""

from missionctl.protocol.codec import decode, encode
from missionctl.protocol.messages import (
    COORDINATOR,
    PROTOCOL_VERSION,
    AgentCommand,
    Announce,
    Award,
    Beacon,
    Bid,
    Cancel,
    Command,
    Finished,
    Heartbeat,
    Join,
    Message,
    Started,
    TaskInfo,
    VehicleFlags,
    Welcome,
)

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
    "decode",
    "encode",
]
