"""PX4 dispatch over MAVLink (pymavlink): offboard position control in each vehicle's local frame.

Importing this package does not import pymavlink; opening a link does. See docs/px4.md.
"""

from __future__ import annotations

from missionctl.vehicles.px4.backend import Px4Tuning, Px4Vehicle
from missionctl.vehicles.px4.fleet import Px4Fleet, connect_fleet

__all__ = ["Px4Fleet", "Px4Tuning", "Px4Vehicle", "connect_fleet"]
