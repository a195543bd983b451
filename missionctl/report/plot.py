"""The top-down figure of a mission: the map, each agent's path in its own colour, the tasks."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from missionctl.errors import MissionError
from missionctl.report.model import MissionReport

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap

__all__ = ["plot_formats", "plot_paths"]


def plot_formats() -> frozenset[str]:
    """The file suffixes :func:`plot_paths` can write (matplotlib's formats, without the dot)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return frozenset(FigureCanvasBase.get_supported_filetypes())


def plot_paths(report: MissionReport, grid: VoxelMap, path: Path, *, title: str = "") -> None:
    """Write a PNG (or any of :func:`plot_formats` by suffix) of the mission seen from above.

    Raises
    ------
    MissionError
        If the file cannot be written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from missionctl.maps.render import draw_map

    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    try:
        draw_map(ax, grid)  # top-down: a column is free if any voxel of it is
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
