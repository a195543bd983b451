"""PX4 dispatch over MAVLink (pymavlink): offboard position control in each vehicle's local frame.

Importing this package does not import pymavlink; opening a link does. See docs/px4.md.
"""

from __future__ import annotations

from missionctl.vehicles.px4.backend import Px4Tuning, Px4Vehicle
from missionctl.vehicles.px4.clock import ScaledClock
from missionctl.vehicles.px4.fleet import (
    SIGNING_KEY_ENV,
    Px4Fleet,
    connect_fleet,
    signing_key_from_env,
)
from missionctl.vehicles.px4.frames import LocalFrame
from missionctl.vehicles.px4.session import Px4Session, px4_session

__all__ = [
    "SIGNING_KEY_ENV",
    "LocalFrame",
    "Px4Fleet",
    "Px4Session",
    "Px4Tuning",
    "Px4Vehicle",
    "ScaledClock",
    "connect_fleet",
    "px4_session",
    "signing_key_from_env",
]
