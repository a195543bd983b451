"""The MAVLink vocabulary that the PX4 dispatcher and the emulator share.

``missionctl.vehicles.px4`` (the dispatcher) and ``missionctl.emulator`` (a PX4-like vehicle)
both speak MAVLink to PX4 and never import each other: what they share lives here. The MAVLink
numbers as IntEnums (:mod:`.enums`), PX4's modes and their custom-mode encoding (:mod:`.modes`),
ENU/NED frames (:mod:`.frames`), link URLs (:mod:`.links`), the clock both sides keep PX4's
timers on (:mod:`.clock`), and the lazy pymavlink imports with signing keys (:mod:`.codec`).
Importing this package does not import pymavlink.
"""

from __future__ import annotations

from missionctl.mavlink.clock import REHEARSAL_MAX_STEP_S, ScaledClock
from missionctl.mavlink.codec import SIGNING_KEY_ENV, signing_key_from_env, signing_key_from_text
from missionctl.mavlink.enums import (
    FORCE_DISARM_MAGIC,
    LandedState,
    MavAutopilot,
    MavBatteryFunction,
    MavBatteryType,
    MavCmd,
    MavComponent,
    MavFrame,
    MavMissionResult,
    MavMissionType,
    MavModeFlag,
    MavParamType,
    MavProtocolCapability,
    MavResult,
    MavSeverity,
    MavState,
    MavSysStatusSensor,
    MavType,
    MsgId,
    PositionTargetMask,
)
from missionctl.mavlink.frames import LocalFrame, Ned
from missionctl.mavlink.links import LINK_URL_PATTERN, LinkUrl, parse_link
from missionctl.mavlink.modes import Px4Mode, custom_mode_word, mode_from_word, mode_name

__all__ = [
    "FORCE_DISARM_MAGIC",
    "LINK_URL_PATTERN",
    "REHEARSAL_MAX_STEP_S",
    "SIGNING_KEY_ENV",
    "LandedState",
    "LinkUrl",
    "LocalFrame",
    "MavAutopilot",
    "MavBatteryFunction",
    "MavBatteryType",
    "MavCmd",
    "MavComponent",
    "MavFrame",
    "MavMissionResult",
    "MavMissionType",
    "MavModeFlag",
    "MavParamType",
    "MavProtocolCapability",
    "MavResult",
    "MavSeverity",
    "MavState",
    "MavSysStatusSensor",
    "MavType",
    "MsgId",
    "Ned",
    "PositionTargetMask",
    "Px4Mode",
    "ScaledClock",
    "custom_mode_word",
    "mode_from_word",
    "mode_name",
    "parse_link",
    "signing_key_from_env",
    "signing_key_from_text",
]
