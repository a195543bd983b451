"""The map budget: how large a map, a mesh or a point cloud may be, checked before allocating.

Every way of making a voxel grid (an import of a mesh, point cloud, SDF world or OctoMap, a
generator, an ``.npz`` read) asks :func:`grid_shape` or :func:`check_voxels` for its size
*before* any array of that size exists, so that a small file that claims a huge grid (a 66-byte
OctoMap, an ``.npz`` whose header lies, a resolution of 0.01 m) is refused in a moment with a
message that says what to change, never after gigabytes. Meshes and clouds are counted (their
triangles, points and the samples that voxelize them) the same way, from their headers where the
format has one.

The limits and what they cost are in docs/planning.md, "Size limits": a generated map at the
voxel limit peaks at 0.4 to 0.8 GB and an import of 96.5 M voxels at 1.1 GB, within the 2 GB
of address space the hostile-input suite gives every command.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable

from missionctl.errors import MapError

__all__ = [
    "MAX_OCTREE_NODES",
    "MAX_POINTS",
    "MAX_SAMPLES",
    "MAX_TRIANGLES",
    "MAX_VERTICES",
    "MAX_VOXELS",
    "check_count",
    "check_voxels",
    "count_text",
    "grid_shape",
]

#: The most voxels a map's grid may have (a 100-million-voxel import peaks at about 1.3 GB).
MAX_VOXELS = 100_000_000
#: The most triangles a mesh (or an SDF world, all its meshes together) may have.
MAX_TRIANGLES = 4_000_000
#: The most vertices a mesh may have (an STL repeats every corner: three a triangle).
MAX_VERTICES = 3 * MAX_TRIANGLES
#: The most points a point cloud may have.
MAX_POINTS = 20_000_000
#: The most nodes an OctoMap may have (its leaves, inner nodes and the arrays that parse them
#: take about 40 bytes a node).
MAX_OCTREE_NODES = 10_000_000
#: The most surface samples a mesh's voxelization may take (16 per voxel of surface at a
#: quarter-voxel spacing: a mesh whose triangles pile up far past its grid is refused).
MAX_SAMPLES = 2_000_000_000


def count_text(count: float) -> str:
    """A count as messages print it: ``272,952,833``, or ``4.4e+12`` past what digits help."""
    if not math.isfinite(count):
        return "infinitely many" if count > 0 else "an undefined number of"
    if count < 1e15:
        return f"{int(count):,}"
    return f"{count:.2g}"


def check_voxels(count: float, *, subject: str, fix: str) -> None:
    """Refuse a grid of ``count`` voxels past :data:`MAX_VOXELS`.

    The message is ``{subject} {count} voxels (limit 100,000,000); {fix}``; ``subject`` names
    the file or field and ends with its verb (``"m.npz: 'occupied' (...) has"``).

    Raises
    ------
    MapError
        If ``count`` is over the limit, infinite or NaN.
    """
    check_count(count, MAX_VOXELS, subject=subject, unit="voxels", fix=fix)


def check_count(count: float, limit: int, *, subject: str, unit: str, fix: str) -> None:
    """Refuse ``count`` ``unit`` (triangles, points, samples) past ``limit``, as
    :func:`check_voxels` does voxels."""
    if not count <= limit:  # NaN too
        raise MapError(f"{subject} {count_text(count)} {unit} (limit {limit:,}); {fix}")


def _voxels(dims: Iterable[float]) -> float:
    # In floats: an extent of 1e300 m or a resolution of 1e-300 m is inf, not a 600-digit int.
    with_floats = [float(d) for d in dims]
    if any(math.isnan(d) for d in with_floats):
        return math.nan
    return math.prod(max(d, 1.0) for d in with_floats)


def _coarsest_needed(dims_at: Callable[[float], Iterable[float]], resolution_m: float) -> float:
    """The finest resolution (two significant digits) at or above ``resolution_m`` whose grid
    fits the budget, or NaN if none does within a factor of a million."""
    hi = resolution_m
    for _ in range(40):
        hi *= 2.0
        if _voxels(dims_at(hi)) <= MAX_VOXELS:
            break
    else:
        return math.nan
    lo = resolution_m
    for _ in range(60):  # bisection; the grid shrinks as the resolution grows
        mid = math.sqrt(lo * hi)
        if _voxels(dims_at(mid)) <= MAX_VOXELS:
            hi = mid
        else:
            lo = mid
    step = 10.0 ** (math.floor(math.log10(hi)) - 1)
    rounded = math.ceil(hi / step - 1e-9) * step
    while _voxels(dims_at(rounded)) > MAX_VOXELS:
        rounded += step
    return float(f"{rounded:.6g}")


def grid_shape(
    dims_at: Callable[[float], Iterable[float]],
    resolution_m: float,
    *,
    what: str,
    grid: str = "the grid",
    other_fix: str | None = None,
) -> tuple[int, int, int]:
    """The shape of a grid at ``resolution_m``, refused past :data:`MAX_VOXELS`.

    Parameters
    ----------
    dims_at : callable(resolution_m) -> (nx, ny, nz)
        The grid's voxels per axis at a resolution, as floats (they may be huge or infinite):
        the budget is checked before any of them becomes an int, and is asked again at coarser
        resolutions to say which one would fit.
    resolution_m : float
        The resolution asked for [m].
    what : str
        The file or field the grid is for (``"/maps/mine.stl"``, ``"generator"``).
    grid : str
        What the grid is called in the message (``"the OctoMap's grid"``).
    other_fix : str, optional
        Another way out, after the resolution (``"a smaller size_m"``).

    Raises
    ------
    MapError
        ``{what}: at 0.01 m the grid (12,000 x 6,000 x 800) would have 57,600,000,000 voxels
        (limit 100,000,000); use a coarser resolution (at least 0.084 m)``.
    """
    dims = [max(float(d), 1.0) for d in dims_at(resolution_m)]
    count = _voxels(dims)
    if not count <= MAX_VOXELS:
        sizes = " x ".join(count_text(d) for d in dims)
        needed = _coarsest_needed(dims_at, resolution_m)
        fix = "use a coarser resolution"
        if math.isfinite(needed):
            fix += f" (at least {needed:g} m)"
        if other_fix:
            fix += f" or {other_fix}"
        subject = f"{what}: at {resolution_m:g} m {grid} ({sizes}) would have"
        check_voxels(count, subject=subject, fix=fix)
    nx, ny, nz = (int(d) for d in dims)
    return nx, ny, nz
