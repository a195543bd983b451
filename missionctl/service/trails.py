"""Where the agents have been: their trails for a page to draw, and their heading.

Both come from the paths the mission's tracker records (one point per step while an agent
moves), so a page opened in mid-mission draws the whole way flown, not only what it saw.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from missionctl.spec.model import Vec3

__all__ = ["decimate", "heading_deg"]

#: A horizontal move shorter than this [m] says nothing of the heading (hovering noise, a
#: climb straight up).
_MIN_MOVE_M = 0.05
#: How far back [points] to look for the last horizontal move (a long climb or a landing).
_LOOK_BACK = 200


def heading_deg(path: Sequence[Vec3]) -> float | None:
    """The direction of the last horizontal move along ``path``: degrees counter-clockwise
    from east (ENU x), in (-180, 180]; None if the path has no such move (not yet flown)."""
    if len(path) < 2:
        return None
    x1, y1, _ = path[-1]
    for k in range(len(path) - 2, max(-1, len(path) - 2 - _LOOK_BACK), -1):
        x0, y0, _ = path[k]
        dx, dy = x1 - x0, y1 - y0
        if math.hypot(dx, dy) >= _MIN_MOVE_M:
            return round(math.degrees(math.atan2(dy, dx)), 1)
    return None


def decimate(path: Sequence[Vec3], step_m: float) -> list[list[float]]:
    """``path`` thinned to about one point per ``step_m`` flown (the first and the last point
    kept), rounded to the centimetre. Vectorized: a long mission's path has 10^5 points."""
    if not path:
        return []
    points = np.asarray(path, dtype=float).reshape(-1, 3)
    flown = np.concatenate(([0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))))
    bucket = np.floor(flown / step_m)
    keep = np.flatnonzero(np.diff(bucket, prepend=-1.0) > 0)
    if keep[-1] != len(points) - 1:
        keep = np.append(keep, len(points) - 1)
    return [[float(v) for v in p] for p in np.round(points[keep], 2)]
