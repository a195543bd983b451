"""ENU world <-> a vehicle's local NED frame: the only code in missionctl that converts.

PX4 starts its local NED frame where the estimator initialised, so each vehicle has its own
origin: its spawn point (home) in the ENU world map. Axes swap and z flips:
``x_ned = y_enu``, ``y_ned = x_enu``, ``z_ned = -z_enu``; heading ``yaw_ned = pi/2 - yaw_enu``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from missionctl.spec.model import Vec3

__all__ = ["LocalFrame", "Ned"]

#: A point or vector in a vehicle's local NED frame (north, east, down) [m or m/s].
Ned = tuple[float, float, float]


@dataclass(frozen=True)
class LocalFrame:
    """One vehicle's local NED frame, whose origin is ``origin_enu_m`` in the ENU world.

    >>> frame = LocalFrame(origin_enu_m=(10.0, 20.0, 1.0))
    >>> frame.to_ned((11.0, 23.0, 3.0))
    (3.0, 1.0, -2.0)
    >>> frame.to_enu((3.0, 1.0, -2.0))
    (11.0, 23.0, 3.0)
    """

    origin_enu_m: Vec3 = (0.0, 0.0, 0.0)

    def to_ned(self, world_enu_m: Vec3) -> Ned:
        """World ENU point -> local NED point."""
        e = world_enu_m[0] - self.origin_enu_m[0]
        n = world_enu_m[1] - self.origin_enu_m[1]
        u = world_enu_m[2] - self.origin_enu_m[2]
        return (n, e, -u)

    def to_enu(self, local_ned_m: Ned) -> Vec3:
        """Local NED point -> world ENU point."""
        n, e, d = local_ned_m
        o = self.origin_enu_m
        return (o[0] + e, o[1] + n, o[2] - d)

    @staticmethod
    def velocity_to_enu(ned_mps: Ned) -> Vec3:
        """A NED velocity (no origin) in ENU."""
        return (ned_mps[1], ned_mps[0], -ned_mps[2])

    @staticmethod
    def yaw_to_ned(yaw_enu_rad: float) -> float:
        """ENU heading (from east, counter-clockwise) -> NED yaw (from north, clockwise)."""
        return math.remainder(math.pi / 2 - yaw_enu_rad, math.tau)

    @staticmethod
    def yaw_to_enu(yaw_ned_rad: float) -> float:
        return math.remainder(math.pi / 2 - yaw_ned_rad, math.tau)
