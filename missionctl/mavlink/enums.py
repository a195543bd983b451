"""The MAVLink numbers missionctl uses, as IntEnums: written out once, for every module.

They are copied from the MAVLink ``common`` dialect so that the dispatcher and the emulator can
name them without importing pymavlink (which ``missionctl --help`` and dry runs never load);
``tests/mavlink/test_enums.py`` checks every member against pymavlink's own constants.
"""

from __future__ import annotations

from enum import IntEnum, IntFlag

__all__ = [
    "FORCE_DISARM_MAGIC",
    "LandedState",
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
    "PositionTargetMask",
]

#: COMPONENT_ARM_DISARM param2 that forces a disarm in the air (MAVLink's magic number).
FORCE_DISARM_MAGIC = 21196


class MavCmd(IntEnum):
    """MAV_CMD: the commands of COMMAND_LONG and COMMAND_INT that missionctl sends or answers."""

    NAV_LOITER_UNLIM = 17
    NAV_RETURN_TO_LAUNCH = 20
    NAV_LAND = 21
    NAV_TAKEOFF = 22
    DO_SET_MODE = 176
    DO_CHANGE_SPEED = 178
    DO_SET_HOME = 179
    DO_FLIGHTTERMINATION = 185
    DO_REPOSITION = 192
    PREFLIGHT_REBOOT_SHUTDOWN = 246
    MISSION_START = 300
    COMPONENT_ARM_DISARM = 400
    GET_HOME_POSITION = 410
    GET_MESSAGE_INTERVAL = 510
    SET_MESSAGE_INTERVAL = 511
    REQUEST_MESSAGE = 512
    REQUEST_PROTOCOL_VERSION = 519
    REQUEST_AUTOPILOT_CAPABILITIES = 520


class MavResult(IntEnum):
    """MAV_RESULT: the result of a COMMAND_ACK."""

    ACCEPTED = 0
    TEMPORARILY_REJECTED = 1
    """PX4's answer to a command it cannot do now (arming checks, mode not available)."""
    DENIED = 2
    UNSUPPORTED = 3
    FAILED = 4
    IN_PROGRESS = 5
    CANCELLED = 6


class MavFrame(IntEnum):
    """MAV_FRAME: coordinate frames of setpoints and mission items."""

    GLOBAL = 0
    LOCAL_NED = 1
    MISSION = 2
    GLOBAL_RELATIVE_ALT = 3
    LOCAL_ENU = 4
    GLOBAL_INT = 5
    GLOBAL_RELATIVE_ALT_INT = 6
    LOCAL_OFFSET_NED = 7
    BODY_NED = 8
    BODY_OFFSET_NED = 9
    BODY_FRD = 12
    LOCAL_FRD = 20


class LandedState(IntEnum):
    """MAV_LANDED_STATE, as EXTENDED_SYS_STATE reports it."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class MavState(IntEnum):
    """MAV_STATE: the heartbeat's ``system_status``."""

    UNINIT = 0
    BOOT = 1
    CALIBRATING = 2
    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5
    EMERGENCY = 6
    POWEROFF = 7
    FLIGHT_TERMINATION = 8


class MavType(IntEnum):
    """MAV_TYPE: the heartbeat's ``type``."""

    GENERIC = 0
    QUADROTOR = 2
    GCS = 6


class MavAutopilot(IntEnum):
    """MAV_AUTOPILOT: the heartbeat's ``autopilot``."""

    GENERIC = 0
    INVALID = 8
    """Not an autopilot: a GCS or a companion computer."""
    PX4 = 12


class MavComponent(IntEnum):
    """MAV_COMPONENT ids."""

    ALL = 0
    AUTOPILOT1 = 1
    MISSIONPLANNER = 190


class MavModeFlag(IntFlag):
    """MAV_MODE_FLAG: the heartbeat's ``base_mode`` bits."""

    CUSTOM_MODE_ENABLED = 1
    TEST_ENABLED = 2
    AUTO_ENABLED = 4
    GUIDED_ENABLED = 8
    STABILIZE_ENABLED = 16
    HIL_ENABLED = 32
    MANUAL_INPUT_ENABLED = 64
    SAFETY_ARMED = 128


class MavSeverity(IntEnum):
    """MAV_SEVERITY of a STATUSTEXT."""

    EMERGENCY = 0
    ALERT = 1
    CRITICAL = 2
    ERROR = 3
    WARNING = 4
    NOTICE = 5
    INFO = 6
    DEBUG = 7


class MavParamType(IntEnum):
    """MAV_PARAM_TYPE of PARAM_VALUE and PARAM_SET."""

    UINT8 = 1
    INT8 = 2
    UINT16 = 3
    INT16 = 4
    UINT32 = 5
    INT32 = 6
    UINT64 = 7
    INT64 = 8
    REAL32 = 9
    REAL64 = 10


class MavProtocolCapability(IntFlag):
    """MAV_PROTOCOL_CAPABILITY bits of AUTOPILOT_VERSION."""

    MISSION_FLOAT = 1
    PARAM_FLOAT = 2
    MISSION_INT = 4
    COMMAND_INT = 8
    PARAM_ENCODE_BYTEWISE = 16
    SET_POSITION_TARGET_LOCAL_NED = 128
    MAVLINK2 = 8192
    MISSION_FENCE = 16384
    MISSION_RALLY = 32768
    PARAM_ENCODE_C_CAST = 131072


class MavSysStatusSensor(IntFlag):
    """MAV_SYS_STATUS_SENSOR bits of SYS_STATUS (present, enabled, healthy)."""

    GYRO_3D = 1
    ACCEL_3D = 2
    MAG_3D = 4
    ABSOLUTE_PRESSURE = 8
    DIFFERENTIAL_PRESSURE = 16
    GPS = 32
    VISION_POSITION = 128
    LASER_POSITION = 256
    ANGULAR_RATE_CONTROL = 1024
    ATTITUDE_STABILIZATION = 2048
    YAW_POSITION = 4096
    Z_ALTITUDE_CONTROL = 8192
    XY_POSITION_CONTROL = 16384
    MOTOR_OUTPUTS = 32768
    RC_RECEIVER = 65536
    AHRS = 2097152
    LOGGING = 16777216
    BATTERY = 33554432
    PREARM_CHECK = 268435456


class MavMissionType(IntEnum):
    """MAV_MISSION_TYPE of the mission protocol."""

    MISSION = 0
    FENCE = 1
    RALLY = 2
    ALL = 255


class MavMissionResult(IntEnum):
    """MAV_MISSION_RESULT of MISSION_ACK."""

    ACCEPTED = 0
    ERROR = 1
    UNSUPPORTED_FRAME = 2
    UNSUPPORTED = 3
    NO_SPACE = 4
    INVALID = 5
    INVALID_SEQUENCE = 13
    DENIED = 14
    OPERATION_CANCELLED = 15


class MavBatteryFunction(IntEnum):
    """MAV_BATTERY_FUNCTION of BATTERY_STATUS."""

    UNKNOWN = 0
    ALL = 1


class MavBatteryType(IntEnum):
    """MAV_BATTERY_TYPE of BATTERY_STATUS."""

    UNKNOWN = 0
    LIPO = 1


class MsgId(IntEnum):
    """MAVLink message ids (for SET_MESSAGE_INTERVAL and REQUEST_MESSAGE)."""

    HEARTBEAT = 0
    SYS_STATUS = 1
    SYSTEM_TIME = 2
    PARAM_VALUE = 22
    ATTITUDE = 30
    ATTITUDE_QUATERNION = 31
    LOCAL_POSITION_NED = 32
    GLOBAL_POSITION_INT = 33
    COMMAND_ACK = 77
    TIMESYNC = 111
    BATTERY_STATUS = 147
    AUTOPILOT_VERSION = 148
    HOME_POSITION = 242
    EXTENDED_SYS_STATE = 245
    STATUSTEXT = 253
    PROTOCOL_VERSION = 300


class PositionTargetMask(IntFlag):
    """POSITION_TARGET_TYPEMASK of SET_POSITION_TARGET_LOCAL_NED: a set bit *ignores* a field."""

    X_IGNORE = 1
    Y_IGNORE = 2
    Z_IGNORE = 4
    VX_IGNORE = 8
    VY_IGNORE = 16
    VZ_IGNORE = 32
    AX_IGNORE = 64
    AY_IGNORE = 128
    AZ_IGNORE = 256
    FORCE_SET = 512
    YAW_IGNORE = 1024
    YAW_RATE_IGNORE = 2048

    # Combinations the dispatcher and the emulator use.
    POSITION = X_IGNORE | Y_IGNORE | Z_IGNORE
    VELOCITY = VX_IGNORE | VY_IGNORE | VZ_IGNORE
    ACCELERATION = AX_IGNORE | AY_IGNORE | AZ_IGNORE
    POSITION_YAW_ONLY = VELOCITY | ACCELERATION | YAW_RATE_IGNORE
    """2552: use x, y, z and yaw; ignore velocity, acceleration and yaw rate."""
