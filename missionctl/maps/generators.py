"""Seeded map generators for examples, tests and benchmarks: mine drifts and caves.

Both generators return a :class:`VoxelMap` whose origin is the world origin, so the centre of voxel
``(i, j, k)`` is ``(i, j, k) * resolution_m`` and the map covers ``[0, size_m)`` up to half a voxel.
Everything that is not open space is OCCUPIED rock; a shell of rock at least one voxel thick
surrounds the open space, so nothing leaks out of the map. The same seed always gives the same map.

The tunnel network has a *deterministic skeleton*, so that examples can name points in it without
knowing the seed: a main (haulage) drift along ``y = size_y / 2`` from ``x = 3`` m, cross-cuts every
25 m from ``x = 30`` m (while ``x <= size_x - 30`` m) spanning ``y = 10`` to ``size_y - 10`` m, and
for maps wider than 100 m parallel drifts every 40 m from the main drift. The seed draws the drift
widths (4-5 m; the main drift 5-5.5 m) and heights (3-4 m above a floor at z = 0.5 m), dead-end
stubs off the cross-cuts, and the roughness of walls and roof. Every skeleton point is free for
every seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.budget import grid_shape
from missionctl.maps.voxelmap import FREE, OCCUPIED, Labelling, VoxelMap, count_values

__all__ = [
    "DEFAULT_CAVE_SIZE_M",
    "DEFAULT_TUNNELS_SIZE_M",
    "generate_cave",
    "generate_tunnels",
    "tunnel_skeleton",
]

DEFAULT_TUNNELS_SIZE_M = (120.0, 60.0, 8.0)
DEFAULT_CAVE_SIZE_M = (100.0, 100.0, 30.0)
#: Largest extent a generator accepts, in metres (x, y, z).
MAX_SIZE_M = (400.0, 400.0, 30.0)
#: The fewest voxels a generated map has along each axis.
MIN_VOXELS_ACROSS = 4
FLOOR_Z_M = 0.5
_GENERATED = Labelling("generator", "free space: generated with the map")

Segment = tuple[tuple[float, float], tuple[float, float]]


def _grid_shape(
    size_m: Sequence[float] | None, default: Sequence[float], res: float
) -> tuple[int, ...]:
    size = tuple(float(v) for v in (size_m if size_m is not None else default))
    if len(size) != 3:
        raise MapError(f"generator size_m must have 3 values, got {list(size)}")
    if not 0 < res < math.inf:
        raise MapError(f"generator resolution_m must be > 0 and finite, got {res:g}")
    for axis, (v, top) in enumerate(zip(size, MAX_SIZE_M, strict=True)):
        if not 0 < v <= top:
            raise MapError(f"generator size_m[{axis}] = {v:g} m is out of range (0, {top:g}] m")
    # A grid too coarse to hold a rock shell and room between is no map, and its extent (the
    # voxels times the resolution) would give the skeleton 1e306 cross-cuts at 1e308 m.
    thinnest = min(range(3), key=lambda axis: size[axis])
    if size[thinnest] / res < MIN_VOXELS_ACROSS:
        raise MapError(
            f"generator resolution_m = {res:g} m leaves size_m[{thinnest}] = "
            f"{size[thinnest]:g} m fewer than {MIN_VOXELS_ACROSS} voxels; use a finer resolution "
            f"(at most {size[thinnest] / MIN_VOXELS_ACROSS:g} m)"
        )
    # Checked before any array is made: a tiny resolution would take all memory, not fail.
    return grid_shape(
        lambda r: [max(1, round(v / r)) if math.isfinite(v / r) else v / r for v in size],
        res,
        what="generator",
        grid=f"the grid of size_m {' x '.join(f'{v:g}' for v in size)} m",
        other_fix="a smaller size_m",
    )


def tunnel_skeleton(size_m: Sequence[float]) -> list[Segment]:
    """The drift centre lines (x, y pairs, metres) that every seed of :func:`generate_tunnels` has.

    The first segment is the main drift; the others are cross-cuts and parallel drifts.
    """
    sx, sy = float(size_m[0]), float(size_m[1])
    y_mid = sy / 2.0
    cuts = [30.0 + 25.0 * k for k in range(int(max(0.0, sx - 60.0) // 25.0) + 1)]
    cuts = [x for x in cuts if x <= max(30.0, sx - 30.0) and x < sx - 3.0] or [sx / 2.0]
    y_lo, y_hi = min(10.0, y_mid), max(sy - 10.0, y_mid)
    segments: list[Segment] = [((3.0, y_mid), (cuts[-1], y_mid))]
    segments += [((x, y_lo), (x, y_hi)) for x in cuts]
    if sy > 100.0:
        for j in range(1, int((sy / 2.0 - 10.0) // 40.0) + 1):
            for y in (y_mid - 40.0 * j, y_mid + 40.0 * j):
                segments.append(((cuts[0], y), (cuts[-1], y)))
    return segments


def _segment_distance(
    px: npt.NDArray[np.float64], py: npt.NDArray[np.float64], seg: Segment
) -> npt.NDArray[np.float64]:
    """Distance [m] from grid points to a 2-D segment (vectorized over the points)."""
    (ax, ay), (bx, by) = seg
    dx, dy = bx - ax, by - ay
    den = dx * dx + dy * dy
    t = np.zeros_like(px) if den == 0 else np.clip(((px - ax) * dx + (py - ay) * dy) / den, 0, 1)
    return np.hypot(px - (ax + t * dx), py - (ay + t * dy))


def _smooth_noise(
    rng: np.random.Generator, dims: int, waves: int, wavelength_m: tuple[float, float]
) -> Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]:
    """Smooth noise in about [-1, 1]: a sum of random plane waves.

    The waves are drawn now; the returned function evaluates them at points of shape
    (..., dims), so a caller can evaluate only where it needs values (the cave, box by box).
    """
    direction = rng.normal(size=(waves, dims))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    k = 2 * np.pi / rng.uniform(*wavelength_m, size=waves)
    phase = rng.uniform(0, 2 * np.pi, size=waves)
    wave_vectors = (direction * k[:, None]).T

    def noise(p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.sin(p @ wave_vectors + phase).sum(axis=-1) / waves * np.sqrt(2.0)

    return noise


def generate_tunnels(
    *,
    seed: int,
    size_m: Sequence[float] | None = None,
    resolution_m: float = 0.5,
) -> VoxelMap:
    """A mine: drifts 4-5 m wide and 3-4 m high with junctions, in rock (see module docstring).

    Parameters
    ----------
    seed : int
        Seed of every random choice.
    size_m : (x, y, z), optional
        Extent of the map [m], at most 400 x 400 x 30; default 120 x 60 x 8.
    resolution_m : float
        Voxel size [m].
    """
    shape = _grid_shape(size_m, DEFAULT_TUNNELS_SIZE_M, resolution_m)
    size = [n * resolution_m for n in shape]
    rng = np.random.default_rng(seed)
    skeleton = tunnel_skeleton(size)
    widths = [float(rng.uniform(5.0, 5.5))] + [float(rng.uniform(4.0, 5.0)) for _ in skeleton[1:]]
    heights = [float(rng.uniform(3.5, 4.0))] + [float(rng.uniform(3.0, 4.0)) for _ in skeleton[1:]]
    segments = list(skeleton)
    # Dead-end stubs (old stopes, niches) off the cross-cuts, between the cross-cuts.
    cuts = skeleton[1:]
    for _ in range(int(rng.integers(2, 4)) * max(1, len(cuts) // 3)):
        (cx, ylo), (_, yhi) = cuts[int(rng.integers(len(cuts)))]
        y0 = float(rng.uniform(ylo + 3.0, yhi - 3.0)) if yhi - ylo > 6.0 else ylo
        length = float(rng.uniform(6.0, 12.0))
        angle = float(rng.uniform(-0.5, 0.5)) + (0.0 if rng.random() < 0.5 else np.pi)
        x1 = float(np.clip(cx + length * np.cos(angle), 4.0, size[0] - 4.0))
        y1 = float(np.clip(y0 + length * np.sin(angle), 4.0, size[1] - 4.0))
        segments.append(((cx, y0), (x1, y1)))
        widths.append(float(rng.uniform(3.5, 4.5)))
        heights.append(float(rng.uniform(3.0, 3.5)))

    nx, ny, nz = shape
    xs = np.arange(nx) * resolution_m
    ys = np.arange(ny) * resolution_m
    px, py = np.meshgrid(xs, ys, indexing="ij")
    pxy = np.stack([px, py], axis=-1)
    # Rough walls: the wall sits within +-0.25 m of its nominal place.
    wall = 0.25 * _smooth_noise(rng, 2, 6, (3.0, 9.0))(pxy)
    roof = 0.2 * _smooth_noise(rng, 2, 6, (3.0, 9.0))(pxy)
    inside = np.zeros((nx, ny), dtype=bool)
    ceiling = np.full((nx, ny), -np.inf)
    for seg, width, height in zip(segments, widths, heights, strict=True):
        d = _segment_distance(px, py, seg)
        hit = d < width / 2.0 + wall
        inside |= hit
        ceiling = np.where(hit, np.maximum(ceiling, FLOOR_Z_M + height + roof), ceiling)
    # Keep a rock shell of one voxel on every side of the map.
    inside[[0, -1], :] = False
    inside[:, [0, -1]] = False
    zs = np.arange(nz) * resolution_m
    top = size[2] - 1.5 * resolution_m
    free = (
        inside[:, :, None]
        & (zs[None, None, :] > FLOOR_Z_M)
        & (zs[None, None, :] < np.minimum(ceiling, top)[:, :, None])
    )
    state = np.where(free, np.uint8(FREE), np.uint8(OCCUPIED))
    return VoxelMap(
        state, origin_m=(0.0, 0.0, 0.0), resolution_m=resolution_m, labelling=_GENERATED
    )


def _box_slices(
    lo: npt.ArrayLike, hi: npt.ArrayLike, res: float, shape: Sequence[int]
) -> tuple[slice, ...]:
    lo_i = np.maximum(np.floor(np.asarray(lo) / res).astype(int), 1)
    hi_i = np.minimum(np.ceil(np.asarray(hi) / res).astype(int) + 1, np.asarray(shape) - 1)
    return tuple(slice(int(a), int(max(a, b))) for a, b in zip(lo_i, hi_i, strict=True))


def _ellipsoid_value(
    p: npt.NDArray[np.float64], *, centre: npt.NDArray[np.float64], radii: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Approximate signed distance [m] to an ellipsoid (negative inside)."""
    return (np.linalg.norm((p - centre) / radii, axis=-1) - 1.0) * float(radii.min())


def _capsule_value(
    p: npt.NDArray[np.float64],
    *,
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    radius: float,
) -> npt.NDArray[np.float64]:
    """Signed distance [m] to a capsule of the given radius around segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-9), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1) - radius


def generate_cave(
    *,
    seed: int,
    size_m: Sequence[float] | None = None,
    resolution_m: float = 0.5,
) -> VoxelMap:
    """A cave: irregular chambers joined by passages (a spanning tree plus a few loops).

    Parameters
    ----------
    seed : int
        Seed of every random choice.
    size_m : (x, y, z), optional
        Extent of the map [m], at most 400 x 400 x 30; default 100 x 100 x 30.
    resolution_m : float
        Voxel size [m].

    Notes
    -----
    Only the largest connected open region is kept, so every free voxel reaches every other.
    """
    from scipy import ndimage
    from scipy.sparse.csgraph import minimum_spanning_tree
    from scipy.spatial.distance import cdist

    shape = _grid_shape(size_m, DEFAULT_CAVE_SIZE_M, resolution_m)
    size = np.array([n * resolution_m for n in shape])
    rng = np.random.default_rng(seed)
    n_chambers = int(np.clip(size[0] * size[1] / 700.0, 3, 150))
    rz_max = max(1.5, min(5.0, size[2] / 2.0 - 1.5))
    radii = np.column_stack(
        [
            rng.uniform(4.0, 9.0, n_chambers),
            rng.uniform(4.0, 9.0, n_chambers),
            rng.uniform(min(2.0, rz_max), rz_max, n_chambers),
        ]
    )
    margin = radii + 1.5
    centres = rng.uniform(0, 1, (n_chambers, 3)) * np.maximum(size - 2 * margin, 0) + margin
    centres[:, 2] = np.clip(
        centres[:, 2], margin[:, 2], np.maximum(size[2] - margin[:, 2], margin[:, 2])
    )
    dist = cdist(centres, centres)
    tree = minimum_spanning_tree(dist).tocoo()
    edges = list(zip(tree.row.tolist(), tree.col.tolist(), strict=True))
    # A few loops: join random chambers to their second-nearest neighbour.
    for i in rng.choice(n_chambers, size=max(1, n_chambers // 4), replace=False):
        j = int(np.argsort(dist[i])[2]) if n_chambers > 2 else int(np.argsort(dist[i])[1])
        edges.append((int(i), j))
    noise = _smooth_noise(np.random.default_rng(rng.integers(2**63)), 3, 6, (3.0, 8.0))
    free = np.zeros(shape, dtype=bool)
    res = resolution_m

    def carve(
        lo: npt.NDArray[np.float64],
        hi: npt.NDArray[np.float64],
        implicit: Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]],
    ) -> None:
        sl = _box_slices(lo, hi, res, shape)
        grids = np.meshgrid(*(np.arange(s.start, s.stop) * res for s in sl), indexing="ij")
        p = np.stack(grids, axis=-1)
        if p.size == 0:
            return
        value = implicit(p) + 0.6 * noise(p)
        free[sl] |= value < 0

    for c, r in zip(centres, radii, strict=True):
        carve(c - r - 1, c + r + 1, partial(_ellipsoid_value, centre=c, radii=r))
    for i, j in edges:
        a, b = centres[i], centres[j]
        radius = float(rng.uniform(1.8, 2.5))
        capsule = partial(_capsule_value, a=a, b=b, radius=radius)
        carve(np.minimum(a, b) - radius - 1, np.maximum(a, b) + radius + 1, capsule)
    labels, n = ndimage.label(free)
    if n > 1:
        sizes = count_values(labels, n + 1)
        sizes[0] = 0
        free = labels == int(np.argmax(sizes))
    state = np.where(free, np.uint8(FREE), np.uint8(OCCUPIED))
    return VoxelMap(
        state, origin_m=(0.0, 0.0, 0.0), resolution_m=resolution_m, labelling=_GENERATED
    )
