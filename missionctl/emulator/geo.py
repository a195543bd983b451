"""The ``gps`` profile's global position: the local NED frame placed on the globe.

PX4 SITL's default origin (Zurich), and a flat-earth conversion, which is what PX4's own
``map_projection`` does over the few hundred metres a vehicle flies here.
"""

from __future__ import annotations

import math

from missionctl.mavlink import Ned

__all__ = ["ORIGIN_ALT_M", "ORIGIN_LAT_DEG", "ORIGIN_LON_DEG", "to_global"]

ORIGIN_LAT_DEG = 47.397742
ORIGIN_LON_DEG = 8.545594
ORIGIN_ALT_M = 488.0
_EARTH_RADIUS_M = 6_371_000.0


def to_global(ned: Ned) -> tuple[float, float, float]:
    """(latitude deg, longitude deg, altitude AMSL m) of a local NED point."""
    lat = ORIGIN_LAT_DEG + math.degrees(ned[0] / _EARTH_RADIUS_M)
    lon = ORIGIN_LON_DEG + math.degrees(
        ned[1] / (_EARTH_RADIUS_M * math.cos(math.radians(ORIGIN_LAT_DEG)))
    )
    return lat, lon, ORIGIN_ALT_M - ned[2]
