"""The top-down figure of a mission: the map, each agent's path, the starts and the tasks.

Readable where it matters: the view is cropped to the mission (its paths, starts and tasks, with
a margin; ``extent="map"`` shows the whole map); paths that share a drift stay apart, each with
its own colour, dash pattern and a small sideways offset on the page; a legend explains every
mark: starts, tasks done or not, tasks the operator added, cancelled tasks, and where an agent
failed.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from missionctl.errors import MissionError
from missionctl.files import atomic_output
from missionctl.report.model import MissionReport
from missionctl.terminal import printable

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.render import TaskMark

__all__ = ["EXTENTS", "plot_formats", "plot_paths", "task_marks"]

#: What a plot shows: the mission's extent (paths, starts, tasks) or the whole map.
EXTENTS = ("mission", "map")
#: Dash patterns, cycled with the colours so that two paths differ in two ways.
_DASHES: tuple[Any, ...] = ("-", (0, (5, 2)), (0, (1.5, 1.5)), (0, (6, 2, 1.5, 2)))
#: Sideways separation of overlapping paths on the page [points].
_OFFSET_PT = 1.6


def plot_formats() -> frozenset[str]:
    """The file suffixes :func:`plot_paths` can write (matplotlib's formats, without the dot)."""
    from matplotlib.backend_bases import FigureCanvasBase

    return frozenset(FigureCanvasBase.get_supported_filetypes())


def task_marks(report: MissionReport) -> list[TaskMark]:
    """How each task of a finished run is drawn (see :func:`missionctl.maps.render.draw_tasks`)."""
    from missionctl.maps.render import TaskMark

    marks = []
    for t in report.tasks:
        if t.status == "cancelled":
            state: Literal["done", "not_done", "cancelled"] = "cancelled"
        elif t.finished_s is not None or t.status == "finished":
            state = "done"
        else:
            state = "not_done"
        marks.append(TaskMark(t.id, t.location_m, added=t.added_s > 0, state=state))
    return marks


def plot_paths(
    report: MissionReport,
    grid: VoxelMap,
    path: Path,
    *,
    title: str = "",
    extent: Literal["mission", "map"] = "mission",
) -> dict[str, Any]:
    """Write a PNG (or any of :func:`plot_formats`, by suffix) of the mission seen from above.

    Returns what was drawn: ``view_m`` (x_min, x_max, y_min, y_max), ``paths`` (per agent: its
    ``colour`` as RGB, ``dash`` pattern and ``offset_pt`` on the page) and ``legend`` (the
    entries shown).

    Raises
    ------
    MissionError
        If the file cannot be written, or ``extent`` is not one of :data:`EXTENTS`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.transforms import offset_copy

    from missionctl.maps.render import (
        draw_map,
        draw_starts,
        draw_tasks,
        figure_size_in,
        view_box,
    )

    if extent not in EXTENTS:
        raise MissionError(f"plot extent must be one of {', '.join(EXTENTS)}, not '{extent}'")
    names = sorted(report.paths_m)
    homes = [report.homes_m.get(n, report.paths_m[n][0]) for n in names if report.paths_m[n]]
    marks = task_marks(report)
    points = [p for n in names for p in report.paths_m[n]] + homes + [m.location_m for m in marks]
    # The mission's box, not the free space's: a real mine is far larger than one mission.
    view = view_box(
        grid, points, crop=extent == "mission" and bool(points), free_space=False, margin_m=5.0
    )
    fig, ax = plt.subplots(figsize=figure_size_in(view, extra_in=2.4), dpi=120)
    try:
        handles = draw_map(ax, grid, view=view)
        tab10 = plt.get_cmap("tab10")
        # Without tab10's red: tasks are red, and so is the mark of a failed agent.
        palette = [tab10(k) for k in range(10) if k != 3]
        failed = {a.name for a in report.agents if a.failed}
        n = len(names)
        start_colours = []
        drawn: list[dict[str, Any]] = []
        for i, name in enumerate(names):
            pts = report.paths_m[name]
            if not pts:
                continue
            xy = np.asarray(pts, dtype=float)
            colour = palette[i % len(palette)]
            shift = (i - (n - 1) / 2) * _OFFSET_PT
            moved = offset_copy(ax.transData, fig=fig, x=shift, y=shift, units="points")
            ax.plot(
                xy[:, 0],
                xy[:, 1],
                linestyle=_DASHES[i % len(_DASHES)],
                color=colour,
                linewidth=1.7,
                transform=moved,
                label=name + (" (failed)" if name in failed else ""),
                zorder=4,
            )
            start_colours.append(colour)
            drawn.append(
                {
                    "agent": name,
                    "colour": [round(float(c), 3) for c in colour[:3]],
                    "dash": str(_DASHES[i % len(_DASHES)]),
                    "offset_pt": shift,
                }
            )
            if name in failed:
                ax.plot(
                    xy[-1, 0],
                    xy[-1, 1],
                    "X",
                    color="red",
                    markersize=12,
                    markeredgecolor="k",
                    zorder=8,
                )
        path_handles, _ = ax.get_legend_handles_labels()
        handles = path_handles + handles
        handles += draw_starts(ax, homes, start_colours)
        handles += draw_tasks(ax, marks)
        if failed:
            handles.append(
                Line2D(
                    [],
                    [],
                    marker="X",
                    linestyle="",
                    color="red",
                    markeredgecolor="k",
                    markersize=10,
                    label="agent failed here",
                )
            )
        summary = f"{report.duration_s:.0f} s, {report.total_distance_m:.0f} m in total"
        # A title is a name: spelled out like one, so that a character no font draws (a lone
        # surrogate, which matplotlib refused with a TypeError) cannot fail the plot.
        ax.set_title(f"{printable(title, newlines=False)}: {summary}" if title else summary)
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        fig.tight_layout()
        with atomic_output(path) as handle:
            fig.savefig(handle, format=Path(path).suffix.lstrip(".").lower())
    except OSError as exc:
        raise MissionError(f"{path}: cannot write the plot: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)
    return {
        "view_m": [round(v, 3) for v in view],
        "paths": drawn,
        "legend": [h.get_label() for h in handles],
    }
