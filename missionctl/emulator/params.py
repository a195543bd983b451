"""The PX4 parameters the emulator honours: PX4's names, types and defaults (v1.14).

:class:`Px4Params` holds them as typed fields with units; :data:`PARAMETERS` maps each PX4 name to
its field, MAVLink type and the values PX4 allows, so that the parameter protocol
(PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET) reads and writes the same object the vehicle's
rules read. Integers go on the wire encoded bytewise in the float, as PX4 does (it announces
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE).
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, fields, replace
from enum import IntEnum

from missionctl.mavlink import MavParamType
from missionctl.mavlink.modes import Profile

__all__ = [
    "MINE_PARAMS",
    "PARAMETERS",
    "DataLinkLossAction",
    "OffboardLossAction",
    "Parameter",
    "Profile",
    "Px4Params",
    "RcInMode",
    "decode_value",
    "encode_value",
]


class OffboardLossAction(IntEnum):
    """COM_OBL_RC_ACT: what PX4 does when the offboard setpoints stop."""

    POSITION = 0
    ALTITUDE = 1
    STABILIZED = 2
    RETURN = 3
    LAND = 4
    HOLD = 5
    TERMINATE = 6
    DISARM = 7


class DataLinkLossAction(IntEnum):
    """NAV_DLL_ACT: what PX4 does when the GCS heartbeat stops for COM_DL_LOSS_T."""

    DISABLED = 0
    HOLD = 1
    RETURN = 2
    LAND = 3
    TERMINATE = 5
    DISARM = 6


class RcInMode(IntEnum):
    """COM_RC_IN_MODE: where manual control may come from."""

    RC_ONLY = 0
    JOYSTICK_ONLY = 1
    RC_AND_JOYSTICK_FALLBACK = 2
    RC_OR_JOYSTICK_KEEP_FIRST = 3
    DISABLED = 4


@dataclass(frozen=True)
class Px4Params:
    """The parameters the emulator honours (seconds, metres, m/s), with PX4's defaults."""

    com_of_loss_t_s: float = 1.0
    """COM_OF_LOSS_T: offboard setpoints older than this are lost."""
    com_obl_rc_act: OffboardLossAction = OffboardLossAction.POSITION
    """COM_OBL_RC_ACT: action on offboard loss. Without RC, Position falls back to Return, and
    without a global position Return falls back to Land."""
    com_fail_act_t_s: float = 5.0
    """COM_FAIL_ACT_T: hold this long before the failsafe action (only where Hold can run)."""
    com_disarm_prflt_s: float = 10.0
    """COM_DISARM_PRFLT: disarm when no takeoff follows arming within this time (< 0: never)."""
    com_disarm_land_s: float = 2.0
    """COM_DISARM_LAND: disarm this long after landing (< 0: never)."""
    com_rc_in_mode: RcInMode = RcInMode.RC_OR_JOYSTICK_KEEP_FIRST
    """COM_RC_IN_MODE: joystick MANUAL_CONTROL counts as manual control unless RC-only or off."""
    com_rc_loss_t_s: float = 0.5
    """COM_RC_LOSS_T: manual control older than this is lost."""
    nav_dll_act: DataLinkLossAction = DataLinkLossAction.DISABLED
    """NAV_DLL_ACT: action when the GCS heartbeat stops."""
    com_dl_loss_t_s: float = 10.0
    """COM_DL_LOSS_T: GCS heartbeat silence that counts as data-link loss."""
    mis_takeoff_alt_m: float = 2.5
    """MIS_TAKEOFF_ALT: the height NAV_TAKEOFF and TAKEOFF mode climb to, above home."""
    rtl_return_alt_m: float = 60.0
    """RTL_RETURN_ALT: Return climbs to this height above home before flying back."""
    xy_vel_max_mps: float = 12.0
    """MPC_XY_VEL_MAX: horizontal speed limit."""
    xy_cruise_mps: float = 5.0
    """MPC_XY_CRUISE: horizontal speed of the auto modes (Return)."""
    z_vel_max_up_mps: float = 3.0
    """MPC_Z_VEL_MAX_UP: climb rate limit (also the takeoff climb)."""
    z_vel_max_dn_mps: float = 1.5
    """MPC_Z_VEL_MAX_DN: descent rate limit."""
    acc_max_mps2: float = 3.0
    """MPC_ACC_HOR: acceleration limit (used on all axes)."""
    land_speed_mps: float = 0.7
    """MPC_LAND_SPEED."""
    bat_capacity_mah: float = 5000.0
    """BAT1_CAPACITY: the battery that drains with flight time."""
    # Not PX4 parameters: the emulator's own model.
    ekf_init_s: float = 2.0
    """Time after boot until the estimator gives a local position."""
    pos_gain: float = 1.0
    """MPC_XY_P / MPC_Z_P: position error to velocity [1/s]."""
    yaw_rate_max_rps: float = math.radians(90.0)
    noise_m: float = 0.01
    """Standard deviation of the reported position [m] (centimetre noise)."""
    hover_current_a: float = 15.0
    """Battery current while armed [A] (a 5 Ah pack lasts 20 minutes)."""
    dt_s: float = 0.02
    """Physics step."""


#: A PX4 set up for offboard flight underground, as docs/px4.md recommends: offboard loss lands
#: (the default, Position, falls back to Return without RC, which climbs and needs GPS).
MINE_PARAMS = Px4Params(com_obl_rc_act=OffboardLossAction.LAND)


@dataclass(frozen=True)
class Parameter:
    """One PX4 parameter: its field in :class:`Px4Params`, type, and allowed range."""

    name: str
    field: str
    type: MavParamType
    minimum: float
    maximum: float
    values: tuple[int, ...] = ()
    """For an enum parameter, the values PX4 accepts."""


_F, _I = MavParamType.REAL32, MavParamType.INT32
#: PX4 name -> parameter, in PX4's (alphabetical) order; PARAM_VALUE indexes follow it.
PARAMETERS: dict[str, Parameter] = {
    p.name: p
    for p in sorted(
        [
            Parameter("BAT1_CAPACITY", "bat_capacity_mah", _F, -1.0, 100000.0),
            Parameter("COM_DISARM_LAND", "com_disarm_land_s", _F, -1.0, 20.0),
            Parameter("COM_DISARM_PRFLT", "com_disarm_prflt_s", _F, -1.0, 30.0),
            Parameter("COM_DL_LOSS_T", "com_dl_loss_t_s", _I, 5.0, 300.0),
            Parameter("COM_FAIL_ACT_T", "com_fail_act_t_s", _F, 0.0, 25.0),
            Parameter("COM_OBL_RC_ACT", "com_obl_rc_act", _I, 0, 7, tuple(OffboardLossAction)),
            Parameter("COM_OF_LOSS_T", "com_of_loss_t_s", _F, 0.0, 60.0),
            Parameter("COM_RC_IN_MODE", "com_rc_in_mode", _I, 0, 4, tuple(RcInMode)),
            Parameter("COM_RC_LOSS_T", "com_rc_loss_t_s", _F, 0.0, 35.0),
            Parameter("MIS_TAKEOFF_ALT", "mis_takeoff_alt_m", _F, 0.0, 1000.0),
            Parameter("MPC_ACC_HOR", "acc_max_mps2", _F, 2.0, 15.0),
            Parameter("MPC_LAND_SPEED", "land_speed_mps", _F, 0.6, 10.0),
            Parameter("MPC_XY_CRUISE", "xy_cruise_mps", _F, 3.0, 20.0),
            Parameter("MPC_XY_VEL_MAX", "xy_vel_max_mps", _F, 0.0, 20.0),
            Parameter("MPC_Z_VEL_MAX_DN", "z_vel_max_dn_mps", _F, 0.5, 4.0),
            Parameter("MPC_Z_VEL_MAX_UP", "z_vel_max_up_mps", _F, 0.5, 8.0),
            Parameter("NAV_DLL_ACT", "nav_dll_act", _I, 0, 6, tuple(DataLinkLossAction)),
            Parameter("RTL_RETURN_ALT", "rtl_return_alt_m", _F, 0.0, 150.0),
        ],
        key=lambda p: p.name,
    )
}
_FIELDS = {f.name for f in fields(Px4Params)}
assert all(p.field in _FIELDS for p in PARAMETERS.values())


def encode_value(param: Parameter, value: float) -> float:
    """The float PARAM_VALUE carries: the number itself, or an int32's bytes (bytewise)."""
    if param.type is MavParamType.INT32:
        return float(struct.unpack("<f", struct.pack("<i", int(value)))[0])
    return float(value)


def decode_value(param: Parameter, wire: float, wire_type: int) -> float | None:
    """The value a PARAM_SET asks for, or None when PX4 would refuse it (type, range, NaN)."""
    if wire_type != param.type:
        return None
    if param.type is MavParamType.INT32:
        value = float(struct.unpack("<i", struct.pack("<f", wire))[0])
        if param.values and int(value) not in param.values:
            return None
    else:
        value = float(wire)
    if not math.isfinite(value) or not param.minimum <= value <= param.maximum:
        return None
    return value


def read(params: Px4Params, name: str) -> float:
    """The value of PX4 parameter ``name``."""
    return float(getattr(params, PARAMETERS[name].field))


def write(params: Px4Params, name: str, value: float) -> Px4Params:
    """``params`` with PX4 parameter ``name`` set (to an enum member for enum parameters)."""
    p = PARAMETERS[name]
    current = getattr(params, p.field)
    new: object = type(current)(int(value)) if isinstance(current, IntEnum) else float(value)
    return replace(params, **{p.field: new})  # type: ignore[arg-type]
