"""The top-down figure of a mission: the map, each agent's path in its own colour, the tasks."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from missionctl.errors import MissionError
from missionctl.report.model import MissionReport
from missionctl.vehicles.sim.occupancy import OCCUPIED, OccupancyGrid

__all__ = ["draw_base_map", "plot_formats", "plot_paths"]


def plot_formats() -> frozenset[str]:
    """The file suffixes :func:`plot_paths` can write (matplotlib's formats, without the dot)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return frozenset(FigureCanvasBase.get_supported_filetypes())


def draw_base_map(ax: Any, grid: OccupancyGrid) -> None:
    """The maps package's renderer when it exists, else a top-down projection of the rock.

    A column of voxels is drawn as rock when none of its voxels is free (floors and roofs are
    rock everywhere, so projecting occupied voxels would paint the whole map).
    """
    import importlib

    try:
        draw_map = importlib.import_module("missionctl.maps.render").draw_map
    except (ImportError, AttributeError):
        draw_map = None
    if draw_map is not None:
        draw_map(ax, grid, z=None)
        return
    occupied = ~np.any(np.asarray(grid.state) != OCCUPIED, axis=2)
    origin = np.asarray(grid.origin_m, dtype=float)
    res = float(grid.resolution_m)
    nx, ny = occupied.shape
    extent = (
        origin[0] - res / 2,
        origin[0] + (nx - 0.5) * res,
        origin[1] - res / 2,
        origin[1] + (ny - 0.5) * res,
    )
    ax.imshow(occupied.T, origin="lower", extent=extent, cmap="Greys", alpha=0.6)


def plot_paths(report: MissionReport, grid: OccupancyGrid, path: Path, *, title: str = "") -> None:
    """Write a PNG (or any of :func:`plot_formats` by suffix) of the mission seen from above.

    Raises
    ------
    MissionError
        If the file cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    try:
        draw_base_map(ax, grid)
        colours = plt.get_cmap("tab10")
        for i, (name, pts) in enumerate(sorted(report.paths_m.items())):
            if not pts:
                continue
            xy = np.asarray(pts, dtype=float)
            colour = colours(i % 10)
            ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, linewidth=1.6, label=name)
            home = report.homes_m.get(name, tuple(xy[0]))
            ax.plot(home[0], home[1], "s", color=colour, markersize=7, markeredgecolor="k")
        for t in report.tasks:
            marker = "*" if t.finished_s is not None else "x"
            ax.plot(t.location_m[0], t.location_m[1], marker, color="crimson", markersize=10)
            ax.annotate(
                t.id,
                (t.location_m[0], t.location_m[1]),
                fontsize=7,
                xytext=(3, 3),
                textcoords="offset points",
            )
        ax.set_xlabel("x [m] (east)")
        ax.set_ylabel("y [m] (north)")
        ax.set_aspect("equal")
        ax.set_title(
            title or f"{report.duration_s:.0f} s, {report.total_distance_m:.0f} m in total"
        )
        ax.legend(loc="best", fontsize=8)
        fig.tight_layout()
        fig.savefig(path)
    except OSError as exc:
        raise MissionError(f"{path}: cannot write the plot: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
