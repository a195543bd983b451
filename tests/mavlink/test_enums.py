"""The leaf's MAVLink numbers are pymavlink's: every member against the ``common`` dialect."""

from __future__ import annotations

from enum import IntEnum, IntFlag

import pytest

from missionctl.mavlink import enums
from missionctl.mavlink.codec import common
from missionctl.mavlink.modes import Px4Mode, custom_mode_word, mode_from_word, mode_name

#: Leaf enum -> the prefix of its members' names in pymavlink (and renames where they differ).
PREFIXES: dict[type, tuple[str, dict[str, str]]] = {
    enums.MavCmd: ("MAV_CMD_", {}),
    enums.MavResult: ("MAV_RESULT_", {}),
    enums.MavFrame: ("MAV_FRAME_", {}),
    enums.LandedState: ("MAV_LANDED_STATE_", {}),
    enums.MavState: ("MAV_STATE_", {}),
    enums.MavType: ("MAV_TYPE_", {}),
    enums.MavAutopilot: ("MAV_AUTOPILOT_", {}),
    enums.MavComponent: ("MAV_COMP_ID_", {}),
    enums.MavModeFlag: ("MAV_MODE_FLAG_", {}),
    enums.MavSeverity: ("MAV_SEVERITY_", {}),
    enums.MavParamType: ("MAV_PARAM_TYPE_", {}),
    enums.MavProtocolCapability: ("MAV_PROTOCOL_CAPABILITY_", {}),
    enums.MavSysStatusSensor: (
        "MAV_SYS_STATUS_",
        {"GYRO_3D": "SENSOR_3D_GYRO", "ACCEL_3D": "SENSOR_3D_ACCEL", "MAG_3D": "SENSOR_3D_MAG"},
    ),
    enums.MavMissionType: ("MAV_MISSION_TYPE_", {}),
    enums.MavMissionResult: ("MAV_MISSION_", {}),
    enums.MavBatteryFunction: ("MAV_BATTERY_FUNCTION_", {}),
    enums.MavBatteryType: ("MAV_BATTERY_TYPE_", {}),
    enums.MsgId: ("MAVLINK_MSG_ID_", {}),
    enums.PositionTargetMask: ("POSITION_TARGET_TYPEMASK_", {}),
}
_NOT_IN_PYMAVLINK = {
    # pymavlink 2.4.50's common dialect lacks PROTOCOL_VERSION (id 300 in MAVLink's common.xml).
    (enums.MsgId, "PROTOCOL_VERSION"),
    # Nor MAV_RESULT_CANCELLED (6), which MAVLink added to common.xml later.
    (enums.MavResult, "CANCELLED"),
    # Combinations of the leaf, not MAVLink names.
    *((enums.PositionTargetMask, n) for n in ("POSITION", "VELOCITY", "ACCELERATION")),
    (enums.PositionTargetMask, "POSITION_YAW_ONLY"),
}


def _pymavlink_name(enum: type, member: str) -> str:
    prefix, renames = PREFIXES[enum]
    name = renames.get(member, member)
    if (
        enum is enums.MavSysStatusSensor
        and member not in renames
        and member
        not in (
            "AHRS",
            "LOGGING",
            "PREARM_CHECK",
        )
    ):
        name = "SENSOR_" + name
    return prefix + name


@pytest.mark.parametrize("enum", list(PREFIXES), ids=lambda e: e.__name__)
def test_every_member_is_pymavlinks_number(enum: type[IntEnum] | type[IntFlag]) -> None:
    dialect = common()
    checked = 0
    for member in enum.__members__.values():
        if (enum, member.name) in _NOT_IN_PYMAVLINK:
            continue
        name = _pymavlink_name(enum, str(member.name))
        assert getattr(dialect, name) == int(member), name
        checked += 1
    assert checked > 0


def test_every_enum_of_the_module_is_checked() -> None:
    defined = {
        v for v in vars(enums).values() if isinstance(v, type) and issubclass(v, IntEnum | IntFlag)
    }
    assert defined - {IntEnum, IntFlag} == set(PREFIXES)


def test_the_position_yaw_mask_is_what_px4_examples_send() -> None:
    assert enums.PositionTargetMask.POSITION_YAW_ONLY == 2552


def test_mode_words_round_trip_and_match_px4() -> None:
    assert custom_mode_word(Px4Mode.OFFBOARD) == 6 << 16
    assert Px4Mode.AUTO_LOITER.word == (3 << 24) | (4 << 16)
    for mode in Px4Mode:
        assert mode_from_word(mode.word) is mode
        assert Px4Mode.from_pair(mode.main, mode.sub) is mode
    assert mode_name(0x12345678) == "custom mode 0x12345678"
    # PX4 reads DO_SET_MODE's sub mode only for AUTO.
    assert Px4Mode.from_pair(6, 9) is Px4Mode.OFFBOARD
    assert Px4Mode.from_pair(4, 9) is None
    assert Px4Mode.from_pair(0, 0) is None
