"""The emulated PX4's MAVLink microservices: parameters, the (empty) mission, time sync.

- Parameters: PARAM_REQUEST_LIST sends every parameter of :data:`PARAMETERS` as PARAM_VALUE
  (with its index and the count); PARAM_REQUEST_READ sends one, by name or index; PARAM_SET
  changes it and answers with the value now in force. A value of the wrong type, NaN or out of
  PX4's documented range is refused: the answer carries the old value.
- Mission: a download gets MISSION_COUNT 0 (the emulator keeps no mission, and underground
  PX4's missions cannot fly anyway: they need a global position); clearing is ACCEPTED; an upload
  of items is refused with MAV_MISSION_UNSUPPORTED.
- TIMESYNC: a request (tc1 = 0) is answered with this side's time, as PX4 does.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from missionctl.emulator.params import (
    PARAMETERS,
    Parameter,
    Px4Params,
    decode_value,
    encode_value,
    read,
    write,
)
from missionctl.mavlink import MavMissionResult, MavMissionType

__all__ = ["Services"]

_NAMES = list(PARAMETERS)


class Services:
    """Answers one vehicle's microservice messages through ``send``."""

    def __init__(
        self,
        mav: Any,
        send: Callable[[Any], None],
        get_params: Callable[[], Px4Params],
        set_params: Callable[[Px4Params], None],
    ) -> None:
        self.mav = mav
        self.send = send
        self.get_params = get_params
        self.set_params = set_params

    def handle(self, msg: Any, system_id: int) -> bool:
        """Answer ``msg`` if it is one of these services' messages for us; True if it was."""
        kind = msg.get_type()
        handler = {
            "PARAM_REQUEST_LIST": self._param_list,
            "PARAM_REQUEST_READ": self._param_read,
            "PARAM_SET": self._param_set,
            "MISSION_REQUEST_LIST": self._mission_list,
            "MISSION_COUNT": self._mission_upload,
            "MISSION_CLEAR_ALL": self._mission_clear,
        }.get(kind)
        if handler is not None:
            if getattr(msg, "target_system", system_id) == system_id:
                handler(msg)
            return True
        if kind == "TIMESYNC":
            if msg.tc1 == 0:
                self.send(self.mav.timesync_encode(time.monotonic_ns(), msg.ts1))
            return True
        return False

    # -- parameters -----------------------------------------------------------------------------
    def _value(self, name: str) -> Any:
        p = PARAMETERS[name]
        value = encode_value(p, read(self.get_params(), name))
        return self.mav.param_value_encode(
            name.encode(), value, p.type, len(_NAMES), _NAMES.index(name)
        )

    def _param_list(self, msg: Any) -> None:
        for name in _NAMES:
            self.send(self._value(name))

    def _param_read(self, msg: Any) -> None:
        name = _param_name(msg.param_id)
        if msg.param_index >= 0:
            name = _NAMES[msg.param_index] if msg.param_index < len(_NAMES) else ""
        if name in PARAMETERS:
            self.send(self._value(name))
        # PX4 stays silent about a parameter it does not have.

    def _param_set(self, msg: Any) -> None:
        name = _param_name(msg.param_id)
        param: Parameter | None = PARAMETERS.get(name)
        if param is None:
            return
        value = decode_value(param, float(msg.param_value), int(msg.param_type))
        if value is not None:
            self.set_params(write(self.get_params(), name, value))
        self.send(self._value(name))

    # -- mission --------------------------------------------------------------------------------
    def _ack(self, msg: Any, result: MavMissionResult) -> None:
        self.send(
            self.mav.mission_ack_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), result, _mission_type(msg)
            )
        )

    def _mission_list(self, msg: Any) -> None:
        self.send(
            self.mav.mission_count_encode(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, _mission_type(msg)
            )
        )

    def _mission_upload(self, msg: Any) -> None:
        self._ack(
            msg, MavMissionResult.ACCEPTED if msg.count == 0 else MavMissionResult.UNSUPPORTED
        )

    def _mission_clear(self, msg: Any) -> None:
        self._ack(msg, MavMissionResult.ACCEPTED)


def _param_name(raw: object) -> str:
    text = raw.decode(errors="replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


def _mission_type(msg: Any) -> int:
    value = int(getattr(msg, "mission_type", MavMissionType.MISSION))
    return value if value in tuple(MavMissionType) else MavMissionType.MISSION
