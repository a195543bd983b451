"""The MAVLink numbers the emulator's state machine uses, and PX4's modes (re-exported).

They are written out here so that :mod:`missionctl.emulator.vehicle` does not import pymavlink;
only :mod:`missionctl.emulator.server` does.
"""

from __future__ import annotations

from missionctl.vehicles.px4.modes import Mode, custom_mode_word, mode_from_word

__all__ = [
    "MAV_CMD",
    "MAV_RESULT",
    "LandedState",
    "Mode",
    "custom_mode_word",
    "mode_from_word",
]


class LandedState:
    """MAV_LANDED_STATE, as EXTENDED_SYS_STATE reports it."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class MAV_RESULT:
    """MAV_RESULT codes carried by COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5


class MAV_CMD:
    """The MAV_CMD numbers the emulator understands."""

    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_SET_MODE = 176
    DO_SET_HOME = 179
    PREFLIGHT_REBOOT_SHUTDOWN = 246
    COMPONENT_ARM_DISARM = 400
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
