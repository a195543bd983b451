"""PX4 flight modes: (main, sub) custom-mode pairs and the heartbeat's ``custom_mode`` word.

The numbers are PX4's (``px4_custom_mode.h``). A heartbeat packs them as
``custom_mode = (sub << 24) | (main << 16)``; DO_SET_MODE takes them *unpacked* in param2 and
param3.
"""

from __future__ import annotations

from enum import Enum

__all__ = ["Mode", "custom_mode_word", "mode_from_word", "mode_name"]


class Mode(Enum):
    """A PX4 navigation state as it appears in the heartbeat: (main mode, sub mode)."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)
    """PX4's "Hold"."""
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)

    @property
    def main(self) -> int:
        return self.value[0]

    @property
    def sub(self) -> int:
        return self.value[1]


def custom_mode_word(mode: Mode) -> int:
    """The heartbeat's ``custom_mode``: ``(sub << 24) | (main << 16)``."""
    return (mode.sub << 24) | (mode.main << 16)


def mode_from_word(word: int) -> Mode | None:
    """The mode a heartbeat ``custom_mode`` names, or None for a word PX4 never sends."""
    pair = ((word >> 16) & 0xFF, (word >> 24) & 0xFF)
    for mode in Mode:
        if mode.value == pair:
            return mode
    return None


def mode_name(word: int) -> str:
    """A readable name for a heartbeat ``custom_mode`` word (hex if PX4 never sends it)."""
    mode = mode_from_word(word)
    return mode.name if mode is not None else f"custom mode 0x{word:08x}"
