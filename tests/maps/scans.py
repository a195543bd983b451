"""Synthetic open-top mine scans with a known free volume: floors and walls only, no roof.

Each scan is a list of triangles built here (written as binary STL by :func:`write_stl`) and the
plan of its open area, so a test can compute the true free volume (open area x height) and check
every free voxel against the geometry, independently of the importer. Walls can be cut into long
thin horizontal strips, as survey meshes often are.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1


@dataclass(frozen=True)
class Scan:
    """Triangles (T, 3, 3) [m] and the plan: open rectangles, minus blocked ones (pillars)."""

    triangles: np.ndarray
    open_rects: tuple[Rect, ...]
    blocked_rects: tuple[Rect, ...]
    wall_height_m: float

    def open_area_m2(self) -> float:
        # The open rectangles do not overlap, and every blocked one lies inside one of them.
        area = sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in self.open_rects)
        return area - sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in self.blocked_rects)

    def inside(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Whether each plan point (N, 2) lies in the open area, at least ``margin_m`` from walls
        (a negative margin admits points just outside)."""
        x, y = xy[:, 0], xy[:, 1]

        def within(r: Rect, m: float) -> np.ndarray:
            return (x > r[0] + m) & (x < r[2] - m) & (y > r[1] + m) & (y < r[3] - m)

        ok = np.zeros(len(xy), dtype=bool)
        for r in self.open_rects:
            ok |= within(r, margin_m)
        for r in self.blocked_rects:
            ok &= ~within(r, -margin_m)
        return ok


def quad(p0: tuple, p1: tuple, p2: tuple, p3: tuple) -> list[np.ndarray]:
    """Two triangles of the planar quad p0-p1-p2-p3 (in order round its edge)."""
    a, b, c, d = (np.asarray(p, dtype=float) for p in (p0, p1, p2, p3))
    return [np.stack([a, b, c]), np.stack([a, c, d])]


def floor(r: Rect, z: float = 0.0) -> list[np.ndarray]:
    x0, y0, x1, y1 = r
    return quad((x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z))


def wall(
    a: tuple[float, float], b: tuple[float, float], height_m: float, strips: int = 1
) -> list[np.ndarray]:
    """A vertical wall from plan point a to b, from z = 0 to ``height_m``, in ``strips`` rows."""
    out: list[np.ndarray] = []
    z = np.linspace(0.0, height_m, strips + 1)
    for z0, z1 in itertools.pairwise(z):
        out += quad((*a, z0), (*b, z0), (*b, z1), (*a, z1))
    return out


def room_and_pillar(
    size_m: tuple[float, float] = (40.0, 30.0),
    pillar_m: float = 4.0,
    spacing_m: float = 10.0,
    wall_height_m: float = 5.0,
    strips: int = 1,
    pillar_strips: int | None = None,
) -> Scan:
    """A rectangular panel walled all round, with square pillars on a grid, and no roof.

    The floor is cut out under the pillars, as a scanner sees it: a pillar's inside has no floor.
    ``strips`` cuts the outer walls into that many rows, strips as long as the panel and
    ``wall_height_m / strips`` tall; ``pillar_strips`` (default: ``strips``) the pillars' walls.
    """
    lx, ly = size_m
    h = pillar_m / 2
    centres = [
        (cx, cy)
        for cx in np.arange(spacing_m, lx - h, spacing_m)
        for cy in np.arange(spacing_m, ly - h, spacing_m)
    ]
    pillars = tuple((cx - h, cy - h, cx + h, cy + h) for cx, cy in centres)
    xs = sorted({0.0, lx, *(p[0] for p in pillars), *(p[2] for p in pillars)})
    ys = sorted({0.0, ly, *(p[1] for p in pillars), *(p[3] for p in pillars)})
    tris: list[np.ndarray] = []
    for x0, x1 in itertools.pairwise(xs):
        for y0, y1 in itertools.pairwise(ys):
            mid = ((x0 + x1) / 2, (y0 + y1) / 2)
            if not any(p[0] < mid[0] < p[2] and p[1] < mid[1] < p[3] for p in pillars):
                tris += floor((x0, y0, x1, y1))
    corners = [(0.0, 0.0), (lx, 0.0), (lx, ly), (0.0, ly)]
    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        tris += wall(a, b, wall_height_m, strips)
    for x0, y0, x1, y1 in pillars:
        ring = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        for a, b in zip(ring, ring[1:] + ring[:1], strict=True):
            tris += wall(a, b, wall_height_m, strips if pillar_strips is None else pillar_strips)
    return Scan(np.stack(tris), ((0.0, 0.0, lx, ly),), pillars, wall_height_m)


def drift_network(wall_height_m: float = 4.0, strips: int = 1) -> Scan:
    """Three drifts that cross and branch, each open at its ends: five open portals, no roof.

    A runs along x (5 m wide, 60 m long), B along y across it (4 m wide), C branches off A's
    north side towards +y. ``strips`` cuts every wall into that many long thin rows.
    """
    a_rect = (0.0, 18.0, 60.0, 23.0)
    b_south, b_north = (28.0, 0.0, 32.0, 18.0), (28.0, 23.0, 32.0, 40.0)
    c_rect = (45.0, 23.0, 49.0, 40.0)
    rects = (a_rect, b_south, b_north, c_rect)
    tris: list[np.ndarray] = []
    for r in rects:
        tris += floor(r)
    walls = [
        ((0.0, 18.0), (28.0, 18.0)),
        ((32.0, 18.0), (60.0, 18.0)),
        ((0.0, 23.0), (28.0, 23.0)),
        ((32.0, 23.0), (45.0, 23.0)),
        ((49.0, 23.0), (60.0, 23.0)),
        ((28.0, 0.0), (28.0, 18.0)),
        ((32.0, 0.0), (32.0, 18.0)),
        ((28.0, 23.0), (28.0, 40.0)),
        ((32.0, 23.0), (32.0, 40.0)),
        ((45.0, 23.0), (45.0, 40.0)),
        ((49.0, 23.0), (49.0, 40.0)),
    ]
    for a, b in walls:
        tris += wall(a, b, wall_height_m, strips)
    return Scan(np.stack(tris), rects, (), wall_height_m)


def write_stl(path: Path, triangles: np.ndarray) -> Path:
    """Write triangles (T, 3, 3) as a binary STL (normals from the corner order)."""
    tris = np.asarray(triangles, dtype=np.float32)
    normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, length, out=np.zeros_like(normals), where=length > 0)
    record = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attr", "<u2")])
    data = np.zeros(len(tris), dtype=record)
    data["normal"] = normals
    data["corners"] = tris
    with path.open("wb") as out:
        out.write(b"missionctl synthetic open-top scan".ljust(80, b" "))
        out.write(np.uint32(len(tris)).tobytes())
        out.write(data.tobytes())
    return path
