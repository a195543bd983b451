"""Reading a PX4's failsafe parameters at connect, and what their values mean underground.

A mine has no GPS and a roof. PX4's defaults are made for open sky: when the offboard setpoints
stop, COM_OBL_RC_ACT 0 (Position) without RC falls back to Return, which climbs to
RTL_RETURN_ALT (60 m) and needs a global position. :func:`failsafe_findings` names every such
value; the dispatcher reports them (and, for those that climb or need GPS, refuses to fly unless
told to accept them).
"""

from __future__ import annotations

import struct
import threading
from dataclasses import dataclass
from typing import Any

from missionctl.mavlink import MavComponent, MavParamType
from missionctl.vehicles.px4.link import Px4Link

__all__ = ["WATCHED", "FailsafeFinding", "ParamReader", "failsafe_findings"]

#: The parameters read at connect.
WATCHED = ("COM_OF_LOSS_T", "COM_OBL_RC_ACT", "NAV_DLL_ACT")
_INTEGER_TYPES = {
    MavParamType.UINT8,
    MavParamType.INT8,
    MavParamType.UINT16,
    MavParamType.INT16,
    MavParamType.UINT32,
    MavParamType.INT32,
}
_RETURN = "Return, which climbs to RTL_RETURN_ALT and needs a global position (GPS)"
_CUT = "cuts the motors in the air"
#: COM_OBL_RC_ACT value -> (name, what it does underground, climbs or needs GPS).
_OFFBOARD_LOSS = {
    0: ("Position", f"needs RC; without it PX4 falls back to {_RETURN}", True),
    1: ("Altitude", f"needs RC; without it PX4 falls back to {_RETURN}", True),
    2: ("Stabilized", f"needs RC; without it PX4 falls back to {_RETURN}", True),
    3: ("Return", f"is {_RETURN}", True),
    5: (
        "Hold",
        "needs a global position (GPS); without it PX4 falls back to Return, then Land",
        True,
    ),
    6: ("Terminate", _CUT, False),
    7: ("Disarm", _CUT, False),
}
#: NAV_DLL_ACT value -> (name, what it does underground, climbs or needs GPS).
_DATA_LINK_LOSS = {
    1: ("Hold", "needs a global position (GPS)", True),
    2: ("Return", "climbs to RTL_RETURN_ALT and needs a global position (GPS)", True),
    3: ("Land", "lands at every radio loss longer than COM_DL_LOSS_T", False),
    5: ("Terminate", _CUT, False),
    6: ("Disarm", _CUT, False),
}


@dataclass(frozen=True)
class FailsafeFinding:
    """A parameter value that makes offboard flight unsafe in a mine."""

    param: str
    value: float
    text: str
    climbs_or_needs_gps: bool
    """The vehicle's own failsafe would climb (into the roof) or need GPS (which it lacks)."""


def failsafe_findings(values: dict[str, float | None]) -> list[FailsafeFinding]:
    """What is unsafe underground in ``values`` (PX4 name -> value; None: could not be read)."""
    out: list[FailsafeFinding] = []
    for name in WATCHED:
        value = values.get(name)
        if value is None:
            out.append(FailsafeFinding(name, float("nan"), "could not be read", False))
            continue
        table = {"COM_OBL_RC_ACT": _OFFBOARD_LOSS, "NAV_DLL_ACT": _DATA_LINK_LOSS}.get(name)
        if table is not None:
            if int(value) in table:
                label, what, climbs = table[int(value)]
                out.append(FailsafeFinding(name, value, f"{label} {what}", climbs))
        elif value < 0.5:
            out.append(
                FailsafeFinding(name, value, "a setpoint gap this short ends OFFBOARD", False)
            )
        elif value > 5.0:
            out.append(
                FailsafeFinding(name, value, "PX4 flies on a stale setpoint that long", False)
            )
    return out


class ParamReader:
    """PARAM_REQUEST_READ and the PARAM_VALUE answers of one vehicle (values as numbers)."""

    def __init__(self, link: Px4Link) -> None:
        self.link = link
        self._lock = threading.Lock()
        self.values: dict[str, float] = {}
        link.add_listener(self._on_message)

    def request(self, names: tuple[str, ...]) -> None:
        """Ask for every one of ``names`` not heard yet."""
        for name in names:
            if name not in self.values:
                self.link.send(
                    "param_request_read",
                    self.link.system_id,
                    MavComponent.AUTOPILOT1,
                    name.encode(),
                    -1,
                )

    def missing(self, names: tuple[str, ...]) -> list[str]:
        with self._lock:
            return [n for n in names if n not in self.values]

    def _on_message(self, msg: Any, now_s: float) -> None:
        if msg.get_type() != "PARAM_VALUE":
            return
        raw = msg.param_id
        name = (raw.decode(errors="replace") if isinstance(raw, bytes) else str(raw)).split(
            "\x00", 1
        )[0]
        value = float(msg.param_value)
        if msg.param_type in _INTEGER_TYPES:
            # PX4 sends integers bytewise in the float (PARAM_ENCODE_BYTEWISE).
            value = float(struct.unpack("<i", struct.pack("<f", value))[0])
        with self._lock:
            self.values[name] = value
