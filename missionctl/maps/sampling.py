"""Surfaces to occupied voxels: triangles sampled along rows, points binned, in bounded memory.

A triangle is covered by segments: rows parallel to its longest edge, every quarter voxel from
that edge to the opposite corner, and its two other edges. Each segment is sampled every quarter
voxel or closer and the samples are binned. The samples follow a triangle's area (not the square
of its longest edge, as a barycentric grid would): a 100 m strip 10 cm wide gets about 800 x 2
samples, not 320,000.

Memory is bounded per triangle and in total: the segments are made a block at a time from a few
bytes per triangle (its row count and which edge is longest), a segment longer than a chunk is
cut into pieces, and samples are binned :data:`CHUNK_POINTS` at a time, so that neither a 2 km
triangle nor a mesh of millions makes an array larger than a chunk. The samples a mesh needs are
bounded from above before any is made (:func:`sample_bound`), and a mesh that would take more
than :data:`~missionctl.maps.budget.MAX_SAMPLES` is refused.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "CHUNK_POINTS",
    "TriangleRows",
    "grid_for_bounds",
    "mark_points",
    "occupied_from_points",
    "sample_bound",
    "segment_voxels",
    "triangle_rows",
    "triangle_segments",
    "voxelize_triangles",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Samples per chunk of :func:`voxelize_triangles` (about 50 B each while a chunk is binned;
#: small enough that a chunk's arrays stay in the processor's cache).
CHUNK_POINTS = 250_000
#: Segments made at a time (about 100 B each).
BLOCK_SEGMENTS = 100_000
#: Triangles measured at a time by :func:`triangle_rows`.
BLOCK_TRIANGLES = 250_000


@dataclass(frozen=True)
class TriangleRows:
    """How each triangle is cut into segments, in a few bytes per triangle.

    Attributes
    ----------
    rows : ndarray of int64 (T,)
        Rows after the longest edge: the triangle's segments are ``rows + 1`` rows (the longest
        edge is the first, the opposite corner the last) and its two other edges.
    turn : ndarray of int8 (T,)
        Which corner starts the longest edge (corners ``turn, turn + 1, turn + 2`` mod 3 are
        ``a, b, c`` with ``a-b`` the longest edge).
    first : ndarray of int64 (T + 1,)
        Index of each triangle's first segment in the concatenation of all segments.
    bound : float
        An upper bound of the samples all segments take (:func:`sample_bound`).
    """

    rows: IntArray
    turn: npt.NDArray[np.int8]
    first: IntArray
    bound: float

    @property
    def n_segments(self) -> int:
        return int(self.first[-1])


def _turned(
    corners: FloatArray, turn: npt.NDArray[np.int8] | None = None
) -> tuple[FloatArray, FloatArray, FloatArray, npt.NDArray[np.int8]]:
    """Corners (a, b, c) of triangles (T, 3, 3), turned so that a-b is the longest edge (found
    if ``turn`` is None), and the turn."""
    if turn is None:
        turn = np.argmax(_lengths(np.roll(corners, -1, axis=1) - corners), axis=1).astype(np.int8)
    order = (turn[:, None].astype(np.int64) + np.arange(3)[None, :]) % 3
    turned = np.take_along_axis(corners, order[:, :, None], axis=1)
    return turned[:, 0], turned[:, 1], turned[:, 2], turn


def _lengths(vectors: FloatArray) -> FloatArray:
    """Euclidean lengths over the last axis (einsum: half ``np.linalg.norm``'s time)."""
    return np.sqrt(np.einsum("...k,...k->...", vectors, vectors))


def sample_bound(
    base_m: FloatArray, sides_m: FloatArray, rows: IntArray, spacing_m: float
) -> FloatArray:
    """An upper bound of the samples of each triangle's segments, from its longest edge
    (``base_m``), the sum of its two other edges (``sides_m``) and its rows.

    Row ``k`` of ``r`` is ``base (1 - k / r)`` long, so its samples are at most that over the
    spacing plus 2; the two other edges take at most their length over the spacing plus 2.
    """
    n_rows = rows.astype(np.float64) + 1
    return base_m / spacing_m * n_rows / 2 + 2 * n_rows + sides_m / spacing_m + 4


def triangle_rows(vertices: FloatArray, triangles: IntArray, spacing_m: float) -> TriangleRows:
    """The rows of every triangle at ``spacing_m`` (see :class:`TriangleRows`), measured
    :data:`BLOCK_TRIANGLES` at a time.

    A triangle of longest edge ``L`` and height ``h`` over it gets ``ceil(h / spacing_m)``
    rows after its longest edge (at least one).
    """
    n = len(triangles)
    rows = np.empty(n, dtype=np.int64)
    turn = np.empty(n, dtype=np.int8)
    bound = 0.0
    for lo in range(0, n, BLOCK_TRIANGLES):
        hi = min(n, lo + BLOCK_TRIANGLES)
        corners = vertices[triangles[lo:hi]]
        edges = np.roll(corners, -1, axis=1) - corners  # edge k runs from corner k to k + 1
        lengths = _lengths(edges)
        longest = np.argmax(lengths, axis=1)
        turn[lo:hi] = longest
        base = np.take_along_axis(lengths, longest[:, None], axis=1)[:, 0]
        twice_area = _lengths(np.cross(edges[:, 0], edges[:, 1]))
        height = np.divide(twice_area, base, out=np.zeros_like(base), where=base > 0)
        # In floats first: a triangle of 1e300 m must not wrap an int64 round to a negative.
        r = np.maximum(1.0, np.ceil(height / spacing_m))
        rows[lo:hi] = np.minimum(r, 2.0**62).astype(np.int64)
        sides = lengths.sum(axis=1) - base
        bound += float(sample_bound(base, sides, rows[lo:hi], spacing_m).sum())
    first = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(rows + 3, out=first[1:])
    return TriangleRows(rows=rows, turn=turn, first=first, bound=bound)


def triangle_segments(
    vertices: FloatArray,
    triangles: IntArray,
    spacing_m: float,
    plan: TriangleRows | None = None,
    span: tuple[int, int] | None = None,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Segments ``span = (lo, hi)`` (default: all) of the concatenation of every triangle's
    segments: its ``rows + 1`` rows parallel to its longest edge, then its other two edges.

    Each segment is later sampled every ``spacing_m`` or closer, so the samples number about
    ``area / spacing_m**2`` plus the perimeter's share: a long, thin strip gets a few rows of
    many points, not the square grid of its longest edge.

    Returns
    -------
    starts, ends : ndarray (S, 3)
        Segment end points [m].
    steps : ndarray of int64 (S,)
        How many pieces each segment is cut into (its samples are ``steps + 1`` points).
    """
    plan = plan if plan is not None else triangle_rows(vertices, triangles, spacing_m)
    lo, hi = span if span is not None else (0, plan.n_segments)
    seg = np.arange(lo, hi, dtype=np.int64)
    tri = np.searchsorted(plan.first, seg, side="right") - 1
    local = seg - plan.first[tri]
    rows = plan.rows[tri]
    # Corners of the block's triangles once each, then one row per segment.
    t0 = int(tri[0]) if len(tri) else 0
    t1 = int(tri[-1]) + 1 if len(tri) else 0
    a, b, c, _ = _turned(vertices[triangles[t0:t1]], plan.turn[t0:t1])
    a, b, c = a[tri - t0], b[tri - t0], c[tri - t0]
    t = (np.minimum(local, rows) / rows)[:, None]
    starts = a + t * (c - a)
    ends = b + t * (c - b)
    edge_bc, edge_ca = local == rows + 1, local == rows + 2
    starts[edge_bc], ends[edge_bc] = b[edge_bc], c[edge_bc]
    starts[edge_ca], ends[edge_ca] = c[edge_ca], a[edge_ca]
    steps = np.ceil(_lengths(ends - starts) / spacing_m).astype(np.int64)
    return starts, ends, steps


def _pieces(
    starts: FloatArray, deltas: FloatArray, steps: IntArray, most: int
) -> tuple[FloatArray, FloatArray, IntArray]:
    """The segments with every one of more than ``most`` steps cut into pieces of ``most``."""
    count = np.maximum(1, -(-steps // most))
    if int(count.max(initial=1)) == 1:
        return starts, deltas, steps
    seg = np.repeat(np.arange(len(steps)), count)
    j = np.arange(len(seg)) - np.repeat(np.cumsum(count) - count, count)
    total = steps[seg]
    done = np.minimum(j * most, total)
    piece = np.minimum(most, total - done)
    scale = np.divide(1.0, total, out=np.zeros(len(total)), where=total > 0)[:, None]
    new_starts = starts[seg] + deltas[seg] * (done[:, None] * scale)
    new_deltas = deltas[seg] * (piece[:, None] * scale)
    return new_starts, new_deltas, piece


def segment_voxels(
    starts: FloatArray,
    deltas: FloatArray,
    steps: IntArray,
    shape: tuple[int, int, int],
) -> IntArray:
    """Flat (C-order) indices of the voxels of ``steps + 1`` evenly spaced samples per segment.

    ``starts`` and ``deltas`` (end minus start) are in voxel coordinates, where coordinate ``c``
    lies in voxel ``round(c)``. One axis at a time, so no (N, 3) array of samples is ever made;
    samples outside the grid are dropped.
    """
    counts = steps + 1
    seg = np.repeat(np.arange(len(steps), dtype=np.int64), counts)
    u = np.arange(len(seg), dtype=np.float64)
    u -= np.repeat((np.cumsum(counts) - counts).astype(np.float64), counts)
    u /= np.repeat(np.maximum(steps, 1).astype(np.float64), counts)
    # The flat index summed in floats (exact: a grid has far fewer than 2^53 voxels), so that
    # each axis costs no integer copy.
    flat = np.zeros(len(seg), dtype=np.float64)
    inside = np.ones(len(seg), dtype=bool)
    strides = (shape[1] * shape[2], shape[2], 1)
    for axis in range(3):
        c = np.ascontiguousarray(starts[:, axis])[seg]
        c += u * np.ascontiguousarray(deltas[:, axis])[seg]
        c += 0.5
        np.floor(c, out=c)
        inside &= c >= 0
        inside &= c < shape[axis]
        c *= strides[axis]
        flat += c
    return flat[inside].astype(np.int64)


def _chunks(
    vertices: FloatArray,
    triangles: IntArray,
    plan: TriangleRows,
    origin_m: FloatArray,
    resolution_m: float,
) -> Iterator[tuple[FloatArray, FloatArray, IntArray]]:
    """Segments in voxel coordinates (starts, deltas, steps), about :data:`CHUNK_POINTS`
    samples at a time, block by block."""
    spacing = resolution_m / 4
    for lo in range(0, plan.n_segments, BLOCK_SEGMENTS):
        hi = min(plan.n_segments, lo + BLOCK_SEGMENTS)
        starts, ends, steps = triangle_segments(vertices, triangles, spacing, plan, (lo, hi))
        # In voxel coordinates from here on: the centre of voxel (i, j, k) is at (i, j, k).
        starts = (starts - origin_m) / resolution_m
        deltas = (ends - origin_m) / resolution_m - starts
        del ends
        starts, deltas, steps = _pieces(starts, deltas, steps, CHUNK_POINTS)
        cumulative = np.cumsum(steps + 1)
        first = 0
        done = 0
        while first < len(steps):
            # The segments up to the next multiple of CHUNK_POINTS samples (at least one).
            last = max(
                first + 1, int(np.searchsorted(cumulative, done + CHUNK_POINTS, side="right"))
            )
            yield starts[first:last], deltas[first:last], steps[first:last]
            done = int(cumulative[last - 1])
            first = last


def voxelize_triangles(
    vertices: FloatArray,
    triangles: IntArray,
    origin_m: FloatArray,
    shape: tuple[int, int, int],
    resolution_m: float,
    report: Callable[[str, float], None] | None = None,
    plan: TriangleRows | None = None,
) -> npt.NDArray[np.bool_]:
    """The voxels the triangles pass through, sampled every quarter voxel, chunk by chunk.

    Samples are binned a chunk of about :data:`CHUNK_POINTS` at a time, so memory stays flat
    however large the mesh or a triangle, and ``report`` gets the fraction of the samples done
    (of :attr:`TriangleRows.bound`, then 1.0). ``plan`` is :func:`triangle_rows` at a quarter
    of ``resolution_m``, if the caller measured the mesh already.
    """
    occupied = np.zeros(shape, dtype=bool)
    if len(triangles) == 0:
        return occupied
    plan = plan if plan is not None else triangle_rows(vertices, triangles, resolution_m / 4)
    stage = f"voxelizing {len(triangles):,} triangles"
    flat_grid = occupied.reshape(-1)
    done = 0
    last = 0.0
    for starts, deltas, steps in _chunks(vertices, triangles, plan, origin_m, resolution_m):
        flat_grid[segment_voxels(starts, deltas, steps, shape)] = True
        done += int((steps + 1).sum())
        if report is not None:
            fraction = min(done / plan.bound, 1.0)
            if fraction > last:
                report(stage, fraction)
                last = fraction
    if report is not None and last < 1.0:
        report(stage, 1.0)
    return occupied


def grid_for_bounds(
    lo: FloatArray, hi: FloatArray, resolution_m: float, pad_voxels: int
) -> tuple[FloatArray, FloatArray]:
    """Origin (a multiple of the resolution) and voxels per axis (floats, possibly huge: check
    them with :func:`missionctl.maps.budget.grid_shape` before use) of a grid covering
    [lo, hi] plus padding."""
    with np.errstate(over="ignore", invalid="ignore"):  # huge is for the budget to refuse
        first = np.floor(lo / resolution_m + 0.5) - pad_voxels
        last = np.floor(hi / resolution_m + 0.5) + pad_voxels
        return first * resolution_m, last - first + 1


#: Points binned at a time by :func:`mark_points`.
CHUNK_MARKS = 1_000_000


def mark_points(
    occupied: npt.NDArray[np.bool_], points: FloatArray, origin_m: FloatArray, resolution_m: float
) -> None:
    """Set every voxel of ``occupied`` that contains a point (points outside are dropped),
    :data:`CHUNK_MARKS` points at a time."""
    top = np.array(occupied.shape)
    for lo in range(0, len(points), CHUNK_MARKS):
        chunk = points[lo : lo + CHUNK_MARKS]
        ijk = np.floor((chunk - origin_m) / resolution_m + 0.5)
        inside = np.all((ijk >= 0) & (ijk < top), axis=1)
        cells = ijk[inside].astype(np.int64)
        occupied[cells[:, 0], cells[:, 1], cells[:, 2]] = True


def occupied_from_points(
    points: FloatArray, origin_m: FloatArray, shape: tuple[int, int, int], resolution_m: float
) -> npt.NDArray[np.bool_]:
    """The boolean grid of voxels that contain at least one point (points outside are dropped)."""
    occupied = np.zeros(shape, dtype=bool)
    mark_points(occupied, points, origin_m, resolution_m)
    return occupied
