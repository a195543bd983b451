"""What the emulated PX4 sends: its message streams at PX4's rates, and messages on request.

The streams are those of PX4's onboard MAVLink instance, at the rates it uses: HEARTBEAT 1 Hz,
SYS_STATUS 1 Hz (sensor health, the pre-arm check, the battery), LOCAL_POSITION_NED 30 Hz once
the estimator is up, ATTITUDE and ATTITUDE_QUATERNION 20 Hz, EXTENDED_SYS_STATE 5 Hz,
BATTERY_STATUS 1 Hz, SYSTEM_TIME 1 Hz, and with the ``gps`` profile GLOBAL_POSITION_INT 5 Hz and
HOME_POSITION 0.5 Hz. A GPS-denied PX4 never sends HOME_POSITION: its home has no global
position. SET_MESSAGE_INTERVAL changes a rate; REQUEST_MESSAGE sends one message now, and also
answers AUTOPILOT_VERSION and PROTOCOL_VERSION.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from missionctl.emulator import geo
from missionctl.emulator.vehicle import VehicleModel
from missionctl.mavlink import (
    LandedState,
    MavAutopilot,
    MavBatteryFunction,
    MavBatteryType,
    MavProtocolCapability,
    MavResult,
    MavState,
    MavSysStatusSensor,
    MavType,
    MsgId,
    custom_mode_word,
)
from missionctl.mavlink.codec import protocol_version_message

__all__ = ["DEFAULT_RATES_HZ", "Telemetry"]

#: Message id -> PX4's default rate [Hz] on its onboard link.
DEFAULT_RATES_HZ: dict[int, float] = {
    MsgId.HEARTBEAT: 1.0,
    MsgId.SYS_STATUS: 1.0,
    MsgId.SYSTEM_TIME: 1.0,
    MsgId.ATTITUDE: 20.0,
    MsgId.ATTITUDE_QUATERNION: 20.0,
    MsgId.LOCAL_POSITION_NED: 30.0,
    MsgId.GLOBAL_POSITION_INT: 5.0,
    MsgId.BATTERY_STATUS: 1.0,
    MsgId.HOME_POSITION: 0.5,
    MsgId.EXTENDED_SYS_STATE: 5.0,
}
#: PX4 v1.14.0 as AUTOPILOT_VERSION encodes it: major, minor, patch, type (255: official).
_FLIGHT_SW_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255
_CAPABILITIES = (
    MavProtocolCapability.MISSION_FLOAT
    | MavProtocolCapability.PARAM_FLOAT
    | MavProtocolCapability.MISSION_INT
    | MavProtocolCapability.COMMAND_INT
    | MavProtocolCapability.PARAM_ENCODE_BYTEWISE
    | MavProtocolCapability.SET_POSITION_TARGET_LOCAL_NED
    | MavProtocolCapability.MAVLINK2
)
_SENSORS = (
    MavSysStatusSensor.GYRO_3D
    | MavSysStatusSensor.ACCEL_3D
    | MavSysStatusSensor.MAG_3D
    | MavSysStatusSensor.ABSOLUTE_PRESSURE
    | MavSysStatusSensor.ANGULAR_RATE_CONTROL
    | MavSysStatusSensor.ATTITUDE_STABILIZATION
    | MavSysStatusSensor.YAW_POSITION
    | MavSysStatusSensor.Z_ALTITUDE_CONTROL
    | MavSysStatusSensor.XY_POSITION_CONTROL
    | MavSysStatusSensor.MOTOR_OUTPUTS
    | MavSysStatusSensor.AHRS
    | MavSysStatusSensor.BATTERY
    | MavSysStatusSensor.PREARM_CHECK
)
_CELLS, _FULL_CELL_V, _EMPTY_CELL_V = 4, 4.2, 3.5
_UINT16_MAX = 65535


class Telemetry:
    """The streams of one vehicle. ``send(msg)`` queues an encoded message for the GCS."""

    def __init__(self, mav: Any, send: Callable[[Any], None]) -> None:
        self.mav = mav
        self.send = send
        self.rates_hz = dict(DEFAULT_RATES_HZ)
        self._next: dict[int, float] = {}

    def restart(self) -> None:
        """After a reboot: every stream starts afresh."""
        self._next.clear()

    def set_interval(self, msg_id: int, interval_us: float) -> int:
        """SET_MESSAGE_INTERVAL: -1 stops, 0 restores the default, else microseconds."""
        if msg_id not in DEFAULT_RATES_HZ or not math.isfinite(interval_us):
            return MavResult.DENIED
        if interval_us < 0:
            rate = 0.0
        elif interval_us == 0:
            rate = DEFAULT_RATES_HZ[msg_id]
        else:
            rate = min(1e6 / interval_us, 200.0)
        self.rates_hz[msg_id] = rate
        self._next.pop(msg_id, None)
        return MavResult.ACCEPTED

    def request(self, m: VehicleModel, msg_id: int, now_s: float) -> int:
        """REQUEST_MESSAGE: send ``msg_id`` once now, if PX4 would have one to send."""
        if msg_id == MsgId.AUTOPILOT_VERSION:
            self.send(self._autopilot_version(m))
        elif msg_id == MsgId.PROTOCOL_VERSION:
            self.send(protocol_version_message(self.mav))
        elif msg_id in DEFAULT_RATES_HZ:
            msg = self._message(m, msg_id, now_s)
            if msg is None:
                return MavResult.FAILED  # nothing to say yet (no position, no global home)
            self.send(msg)
        else:
            return MavResult.DENIED
        return MavResult.ACCEPTED

    def periodic(self, m: VehicleModel, now_s: float, *, heartbeat: bool = True) -> None:
        for msg_id in DEFAULT_RATES_HZ:
            if msg_id == MsgId.HEARTBEAT and not heartbeat:
                continue
            if msg_id == MsgId.HOME_POSITION and m.wants_home_sent:
                self._next.pop(msg_id, None)  # a new home is announced at once
            if self._due(msg_id, now_s) and (msg := self._message(m, msg_id, now_s)) is not None:
                self.send(msg)
                if msg_id == MsgId.HOME_POSITION:
                    m.wants_home_sent = False

    def next_due_s(self) -> float:
        return min(self._next.values(), default=math.inf)

    def _due(self, msg_id: int, now_s: float) -> bool:
        rate = self.rates_hz.get(msg_id, 0.0)
        if rate <= 0:
            return False
        nxt = self._next.get(msg_id)
        if nxt is None or now_s >= nxt:
            # Keep the phase, but never burst to catch up after a stall.
            base = now_s if nxt is None or now_s - nxt > 1.0 / rate else nxt
            self._next[msg_id] = base + 1.0 / rate
            return True
        return False

    def _message(self, m: VehicleModel, msg_id: int, now_s: float) -> Any:
        mav, valid = self.mav, m.lpos_valid(now_s)
        boot_ms = m.time_boot_ms(now_s)
        if msg_id == MsgId.HEARTBEAT:
            status = MavState.ACTIVE if m.armed else MavState.STANDBY
            if m.failsafe is not None or m.data_link_lost:
                status = MavState.CRITICAL
            return mav.heartbeat_encode(
                MavType.QUADROTOR, MavAutopilot.PX4, m.base_mode(), custom_mode_word(m.mode), status
            )
        if msg_id == MsgId.SYS_STATUS:
            return self._sys_status(m, now_s)
        if msg_id == MsgId.SYSTEM_TIME:
            return mav.system_time_encode(int(time.time() * 1e6), boot_ms)
        if msg_id == MsgId.BATTERY_STATUS:
            return self._battery(m)
        if msg_id == MsgId.EXTENDED_SYS_STATE:
            landed = m.landed_state if valid else LandedState.UNDEFINED
            return mav.extended_sys_state_encode(0, landed)
        if msg_id in (MsgId.ATTITUDE, MsgId.ATTITUDE_QUATERNION):
            roll, pitch, yaw = m.attitude()
            if msg_id == MsgId.ATTITUDE:
                return mav.attitude_encode(boot_ms, roll, pitch, yaw, 0.0, 0.0, 0.0)
            return mav.attitude_quaternion_encode(boot_ms, *_quaternion(roll, pitch, yaw), 0, 0, 0)
        if not valid:
            return None
        if msg_id == MsgId.LOCAL_POSITION_NED:
            return mav.local_position_ned_encode(boot_ms, *m.reported_position())
        if not m.gpos_valid(now_s):
            return None
        if msg_id == MsgId.GLOBAL_POSITION_INT:
            lat, lon, alt = geo.to_global((m.pos[0], m.pos[1], m.pos[2]))
            relative = (m.home[2] if m.home else 0.0) - m.pos[2]
            vx, vy, vz = (int(v * 100) for v in m.vel)
            heading = int(math.degrees(m.yaw) % 360 * 100)
            return mav.global_position_int_encode(
                boot_ms, int(lat * 1e7), int(lon * 1e7), int(alt * 1000), int(relative * 1000),
                vx, vy, vz, heading,
            )  # fmt: skip
        if msg_id == MsgId.HOME_POSITION and m.home_valid():
            assert m.home is not None
            hx, hy, hz, hyaw = m.home
            lat, lon, alt = geo.to_global((hx, hy, hz))
            q = [math.cos(hyaw / 2), 0.0, 0.0, math.sin(hyaw / 2)]
            return mav.home_position_encode(
                int(lat * 1e7), int(lon * 1e7), int(alt * 1000), hx, hy, hz, q, 0.0, 0.0, 0.0,
                int(now_s * 1e6),
            )  # fmt: skip
        return None

    def _sys_status(self, m: VehicleModel, now_s: float) -> Any:
        present = _SENSORS
        # The position source: GNSS with the gps profile; vision or lidar odometry without.
        source = (
            MavSysStatusSensor.GPS if m.profile == "gps" else MavSysStatusSensor.VISION_POSITION
        )
        present |= source
        healthy = present & ~MavSysStatusSensor.PREARM_CHECK
        if not m.lpos_valid(now_s):
            healthy &= ~source
        if m.can_arm(now_s) or m.armed:
            healthy |= MavSysStatusSensor.PREARM_CHECK
        remaining = m.battery_remaining()
        voltage_mv = int(_CELLS * _cell_voltage(remaining) * 1000)
        current_ca = int(m.params.hover_current_a * 100) if m.armed else 30
        return self.mav.sys_status_encode(
            int(present), int(present), int(healthy), 250, voltage_mv, current_ca,
            int(remaining * 100), 0, 0, 0, 0, 0, 0,
        )  # fmt: skip

    def _battery(self, m: VehicleModel) -> Any:
        remaining = m.battery_remaining()
        cells = [int(_cell_voltage(remaining) * 1000)] * _CELLS + [_UINT16_MAX] * (10 - _CELLS)
        current_ca = int(m.params.hover_current_a * 100) if m.armed else 30
        return self.mav.battery_status_encode(
            0, MavBatteryFunction.ALL, MavBatteryType.LIPO, 32767, cells, current_ca,
            int(m.consumed_mah), -1, int(remaining * 100),
        )  # fmt: skip

    def _autopilot_version(self, m: VehicleModel) -> Any:
        return self.mav.autopilot_version_encode(
            int(_CAPABILITIES), _FLIGHT_SW_VERSION, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0,
            0x4D49_5353_0000_0000 + m.system_id,
        )  # fmt: skip


def _cell_voltage(remaining: float) -> float:
    return _EMPTY_CELL_V + (_FULL_CELL_V - _EMPTY_CELL_V) * remaining


def _quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
