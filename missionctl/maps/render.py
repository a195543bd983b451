"""Draw a voxel map with matplotlib: a top-down view, or a horizontal slice at one height.

:func:`draw_map` draws on any axes, so mission plots draw the same base map and overlay paths.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from missionctl.errors import MapError
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap

__all__ = ["draw_map", "render_map"]

#: RGB of unknown, rock and free space.
COLOURS = {UNKNOWN: (0.93, 0.93, 0.93), OCCUPIED: (0.35, 0.33, 0.30), FREE: (1.0, 1.0, 1.0)}


def _image(voxel_map: VoxelMap, z_m: float | None) -> np.ndarray:
    """RGB image (ny, nx, 3) of the view, row 0 at the lowest y."""
    state = voxel_map.state
    if z_m is None:
        # Top-down: free where any voxel of the column is free; else rock where any is rock.
        free = np.any(state == FREE, axis=2)
        rock = np.any(state == OCCUPIED, axis=2)
        view = np.where(free, FREE, np.where(rock, OCCUPIED, UNKNOWN))
    else:
        lo, hi = voxel_map.bounds_min_m[2], voxel_map.bounds_max_m[2]
        # NaN fails both comparisons, so it is refused here too, not cast to an index.
        if not lo <= z_m < hi:
            raise MapError(
                f"slice height z = {z_m:g} m is outside the map (z from {lo:g} to {hi:g} m)"
            )
        k = int(np.floor((z_m - voxel_map.origin_m[2]) / voxel_map.resolution_m + 0.5))
        view = state[:, :, min(k, state.shape[2] - 1)]
    palette = np.array([COLOURS[FREE], COLOURS[OCCUPIED], COLOURS[UNKNOWN]])
    return palette[view.T]


def draw_map(ax: Any, voxel_map: VoxelMap, z: float | None = None) -> Any:
    """Draw the map on matplotlib axes, in world metres; returns the image artist.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    voxel_map : VoxelMap
        The map.
    z : float, optional
        Height [m] of a horizontal slice; by default a top-down view of every column (free if
        any voxel of it is free).

    Raises
    ------
    MapError
        If ``z`` is not within the map's height.
    """
    lo, hi = voxel_map.bounds_min_m, voxel_map.bounds_max_m
    artist = ax.imshow(
        _image(voxel_map, z),
        origin="lower",
        extent=(lo[0], hi[0], lo[1], hi[1]),
        interpolation="nearest",
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title("top-down view" if z is None else f"slice at z = {z:g} m")
    return artist


def render_map(voxel_map: VoxelMap, out_png: str | Path, z: float | None = None) -> Path:
    """Write a PNG of the map (see :func:`draw_map`) and return its path.

    Raises
    ------
    MapError
        If ``out_png`` is not a ``.png`` or cannot be written, or ``z`` is outside the map.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_png)
    if out.suffix.lower() != ".png":
        raise MapError(f"{out}: the render is a PNG; name the output *.png")
    lo, hi = voxel_map.bounds_min_m, voxel_map.bounds_max_m
    width = float(hi[0] - lo[0])
    height = float(hi[1] - lo[1])
    scale = 10.0 / max(width, height, 1e-9)
    fig, ax = plt.subplots(figsize=(max(3.0, width * scale) + 1.0, max(3.0, height * scale) + 0.8))
    try:
        draw_map(ax, voxel_map, z)
        fig.tight_layout()
        fig.savefig(out, dpi=120)
    except OSError as exc:
        raise MapError(f"{out}: cannot write the render: {exc.strerror or exc}") from exc
    finally:
        plt.close(fig)
    return out
