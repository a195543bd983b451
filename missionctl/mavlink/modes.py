"""PX4 flight modes: (main, sub) custom-mode pairs and the heartbeat's ``custom_mode`` word.

The numbers are PX4's (``src/modules/commander/px4_custom_mode.h``). A heartbeat packs them as
``custom_mode = (sub << 24) | (main << 16)``; DO_SET_MODE takes them *unpacked* in param2 and
param3 (PX4 casts each to a byte, so the packed word there names no mode at all).
"""

from __future__ import annotations

from enum import Enum, IntEnum
from typing import Literal

__all__ = [
    "Profile",
    "Px4AutoMode",
    "Px4MainMode",
    "Px4Mode",
    "custom_mode_word",
    "mode_from_word",
    "mode_name",
]


#: What a PX4's estimator has: ``gps-denied``, a local position only (vision or lidar odometry,
#: as in a mine), so the modes that need a global position (Hold, Return, Mission) cannot run;
#: or ``gps``, a GNSS fix as well.
Profile = Literal["gps-denied", "gps"]


class Px4MainMode(IntEnum):
    """PX4_CUSTOM_MAIN_MODE."""

    MANUAL = 1
    ALTCTL = 2
    POSCTL = 3
    AUTO = 4
    ACRO = 5
    OFFBOARD = 6
    STABILIZED = 7


class Px4AutoMode(IntEnum):
    """PX4_CUSTOM_SUB_MODE_AUTO: the sub mode of main mode AUTO."""

    READY = 1
    TAKEOFF = 2
    LOITER = 3
    MISSION = 4
    RTL = 5
    LAND = 6


class Px4Mode(Enum):
    """A PX4 navigation state as it appears in the heartbeat: (main mode, sub mode)."""

    MANUAL = (Px4MainMode.MANUAL, 0)
    ALTCTL = (Px4MainMode.ALTCTL, 0)
    POSCTL = (Px4MainMode.POSCTL, 0)
    AUTO_READY = (Px4MainMode.AUTO, Px4AutoMode.READY)
    AUTO_TAKEOFF = (Px4MainMode.AUTO, Px4AutoMode.TAKEOFF)
    AUTO_LOITER = (Px4MainMode.AUTO, Px4AutoMode.LOITER)
    """PX4's "Hold"."""
    AUTO_MISSION = (Px4MainMode.AUTO, Px4AutoMode.MISSION)
    AUTO_RTL = (Px4MainMode.AUTO, Px4AutoMode.RTL)
    AUTO_LAND = (Px4MainMode.AUTO, Px4AutoMode.LAND)
    ACRO = (Px4MainMode.ACRO, 0)
    OFFBOARD = (Px4MainMode.OFFBOARD, 0)
    STABILIZED = (Px4MainMode.STABILIZED, 0)

    @property
    def main(self) -> int:
        return int(self.value[0])

    @property
    def sub(self) -> int:
        return int(self.value[1])

    @property
    def word(self) -> int:
        """The heartbeat's ``custom_mode``."""
        return custom_mode_word(self)

    @classmethod
    def from_pair(cls, main: int, sub: int) -> Px4Mode | None:
        """The mode DO_SET_MODE's (param2, param3) name, as PX4 reads them, or None.

        PX4 ignores the sub mode outside AUTO.
        """
        for mode in cls:
            if mode.main == main and (main != Px4MainMode.AUTO or mode.sub == sub):
                return mode
        return None


def custom_mode_word(mode: Px4Mode) -> int:
    """The heartbeat's ``custom_mode``: ``(sub << 24) | (main << 16)``."""
    return (mode.sub << 24) | (mode.main << 16)


def mode_from_word(word: int) -> Px4Mode | None:
    """The mode a heartbeat ``custom_mode`` names, or None for a word PX4 never sends."""
    pair = ((word >> 16) & 0xFF, (word >> 24) & 0xFF)
    for mode in Px4Mode:
        if (mode.main, mode.sub) == pair:
            return mode
    return None


def mode_name(word: int) -> str:
    """A readable name for a heartbeat ``custom_mode`` word (hex if PX4 never sends it)."""
    mode = mode_from_word(word)
    return mode.name if mode is not None else f"custom mode 0x{word:08x}"
