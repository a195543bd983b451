"""Draw a voxel map with matplotlib: a top-down view, or a horizontal slice at one height.

:func:`draw_map` draws on any axes, so mission plots (:mod:`missionctl.report.plot`) draw the same
base map, grid and legend, and put paths on top. What makes a picture readable:

- free, rock and unknown space in colours that cannot be confused (white, dark brown-grey, pale
  blue), with a legend of those present;
- a metre grid whose spacing suits the extent (1, 2, 5, 10, 20, 50 ... m);
- a view cropped to what matters (:func:`view_box`: the free space and the given points, with a
  margin) rather than the whole bounding box of a scan;
- starts and tasks in marks the legend explains (:func:`draw_starts`, :func:`draw_tasks`).

Figures are written as PNG, SVG or PDF, by the output's suffix.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.files import atomic_output
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap
from missionctl.spec.model import Vec3

__all__ = [
    "COLOURS",
    "FORMATS",
    "TaskMark",
    "View",
    "draw_map",
    "draw_starts",
    "draw_tasks",
    "render_map",
    "view_box",
]

#: RGB of each voxel state: free white, rock dark, unknown a pale blue (never mistaken for free).
COLOURS = {FREE: (1.0, 1.0, 1.0), OCCUPIED: (0.33, 0.31, 0.29), UNKNOWN: (0.74, 0.81, 0.90)}
_NAMES = {FREE: "free", OCCUPIED: "rock", UNKNOWN: "unknown"}
#: The file suffixes a render can be written as.
FORMATS = (".png", ".svg", ".pdf")
#: Margin [m] around what a cropped view must show.
DEFAULT_MARGIN_M = 3.0

#: A view's extent in world metres: (x_min, x_max, y_min, y_max).
View = tuple[float, float, float, float]


@dataclass(frozen=True)
class TaskMark:
    """A task as a plot shows it: planned by the mission or ``added`` by the operator, and its
    ``state``: ``planned`` (not run yet), ``done``, ``not_done`` or ``cancelled``."""

    id: str
    location_m: Vec3
    added: bool = False
    state: Literal["planned", "done", "not_done", "cancelled"] = "planned"


def _column_view(voxel_map: VoxelMap, z_m: float | None) -> npt.NDArray[np.int_]:
    """Voxel state per (x, y) column of the view: the slice at ``z_m``, or top-down (free where
    any voxel of the column is free, else rock where any is, else unknown)."""
    state = voxel_map.state
    if z_m is None:
        free = np.any(state == FREE, axis=2)
        rock = np.any(state == OCCUPIED, axis=2)
        return np.where(free, FREE, np.where(rock, OCCUPIED, UNKNOWN))
    lo, hi = voxel_map.bounds_min_m[2], voxel_map.bounds_max_m[2]
    # NaN fails both comparisons, so it is refused here too, not cast to an index.
    if not lo <= z_m < hi:
        raise MapError(f"slice height z = {z_m:g} m is outside the map (z from {lo:g} to {hi:g} m)")
    k = int(np.floor((z_m - voxel_map.origin_m[2]) / voxel_map.resolution_m + 0.5))
    return np.asarray(state[:, :, min(k, state.shape[2] - 1)], dtype=np.int_)


def view_box(
    voxel_map: VoxelMap,
    points_m: Sequence[Sequence[float]] = (),
    *,
    crop: bool = True,
    free_space: bool = True,
    margin_m: float = DEFAULT_MARGIN_M,
) -> View:
    """The extent to draw: the whole map, or (``crop``) the box around the points (starts,
    tasks, paths) and, with ``free_space``, the map's free space, grown by ``margin_m`` and kept
    inside the map."""
    lo, hi = voxel_map.bounds_min_m, voxel_map.bounds_max_m
    full: View = (float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1]))
    if not crop:
        return full
    xy = np.zeros((0, 2))
    free = np.argwhere(np.any(voxel_map.state == FREE, axis=2)) if free_space else xy
    if len(free):
        half = 0.5 * voxel_map.resolution_m
        centres = voxel_map.origin_m[:2] + free * voxel_map.resolution_m
        xy = np.vstack([centres.min(axis=0) - half, centres.max(axis=0) + half])
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)[:, :2] if len(points_m) else xy[:0]
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    xy = np.vstack([xy, pts])
    if len(xy) == 0:
        return full
    a, b = xy.min(axis=0) - margin_m, xy.max(axis=0) + margin_m
    return (
        max(full[0], float(a[0])),
        min(full[1], float(b[0])),
        max(full[2], float(a[1])),
        min(full[3], float(b[1])),
    )


def grid_step_m(extent_m: float) -> float:
    """A grid spacing [m] from 1, 2, 5, 10, 20, 50 ... that gives at most about 12 lines."""
    step = 1.0
    while extent_m / step > 12:
        step *= 2.5 if str(int(step))[0] == "2" else 2.0
    return step


def _metre_grid(ax: Any, view: View) -> None:
    from matplotlib.ticker import MultipleLocator

    step = grid_step_m(max(view[1] - view[0], view[3] - view[2]))
    for axis in (ax.xaxis, ax.yaxis):
        axis.set_major_locator(MultipleLocator(step))
        axis.set_minor_locator(MultipleLocator(step / (5 if step >= 5 else 2 if step >= 2 else 1)))
    ax.grid(which="major", color="0.45", linewidth=0.6, alpha=0.55)
    ax.grid(which="minor", color="0.6", linewidth=0.3, alpha=0.35)
    ax.set_axisbelow(False)  # over the map image, which would hide it


def draw_map(
    ax: Any,
    voxel_map: VoxelMap,
    z: float | None = None,
    *,
    view: View | None = None,
) -> list[Any]:
    """Draw the map on matplotlib axes, in world metres, with a metre grid; returns the legend
    handles of the states shown (free, rock, unknown).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    voxel_map : VoxelMap
        The map.
    z : float, optional
        Height [m] of a horizontal slice; by default a top-down view of every column (free if
        any voxel of it is free).
    view : (x_min, x_max, y_min, y_max), optional
        The extent to show (see :func:`view_box`); the whole map by default.

    Raises
    ------
    MapError
        If ``z`` is not within the map's height.
    """
    from matplotlib.patches import Patch

    states = _column_view(voxel_map, z)
    palette = np.array([COLOURS[FREE], COLOURS[OCCUPIED], COLOURS[UNKNOWN]])
    lo, hi = voxel_map.bounds_min_m, voxel_map.bounds_max_m
    ax.imshow(
        palette[states.T],
        origin="lower",
        extent=(lo[0], hi[0], lo[1], hi[1]),
        interpolation="nearest",
    )
    view = view or view_box(voxel_map, crop=False)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_xlabel("x [m] (east)")
    ax.set_ylabel("y [m] (north)")
    ax.set_aspect("equal")
    ax.set_title("top-down view" if z is None else f"slice at z = {z:g} m")
    _metre_grid(ax, view)
    present = set(np.unique(_shown(voxel_map, states, view)).tolist())
    return [
        Patch(facecolor=COLOURS[s], edgecolor="0.3", linewidth=0.6, label=_NAMES[s])
        for s in (FREE, UNKNOWN, OCCUPIED)
        if s in present
    ]


def _shown(voxel_map: VoxelMap, states: npt.NDArray[np.int_], view: View) -> npt.NDArray[np.int_]:
    """The column states inside the view (for the legend: only what can be seen)."""
    res = voxel_map.resolution_m
    i0, j0 = (np.floor((np.array(view[::2]) - voxel_map.origin_m[:2]) / res + 0.5)).astype(int)
    i1, j1 = (np.floor((np.array(view[1::2]) - voxel_map.origin_m[:2]) / res + 0.5)).astype(int)
    return states[max(i0, 0) : max(i1 + 1, 0), max(j0, 0) : max(j1 + 1, 0)]


def draw_starts(
    ax: Any, starts_m: Sequence[Vec3], colours: Sequence[Any] | None = None
) -> list[Any]:
    """Squares at the agents' starts (in each agent's colour, if given); the legend handle."""
    from matplotlib.lines import Line2D

    for i, p in enumerate(starts_m):
        colour = colours[i] if colours is not None else "0.55"
        ax.plot(p[0], p[1], "s", color=colour, markersize=7, markeredgecolor="k", zorder=5)
    if not starts_m:
        return []
    return [
        Line2D([], [], marker="s", linestyle="", color="0.55", markeredgecolor="k", label="start")
    ]


#: Marker per task origin, and how a state fills it.
_TASK_MARKER = {False: "*", True: "D"}
_TASK_SIZE = {False: 13, True: 8}
_TASK_RED = "crimson"


def draw_tasks(ax: Any, tasks: Sequence[TaskMark]) -> list[Any]:
    """Each task's mark and id; returns the legend handles of the kinds present.

    A star is a task of the mission, a diamond one the operator added. Filled red: planned or
    done; hollow: not done; a grey cross: cancelled.
    """
    import matplotlib.patheffects as pe
    from matplotlib.lines import Line2D

    kinds: dict[tuple[bool, str], None] = {}
    outline = [pe.withStroke(linewidth=2.5, foreground="white")]
    for t in tasks:
        x, y = t.location_m[0], t.location_m[1]
        if t.state == "cancelled":
            ax.plot(x, y, "X", color="0.45", markersize=9, markeredgecolor="k", zorder=6)
        else:
            face = "white" if t.state == "not_done" else _TASK_RED
            ax.plot(
                x,
                y,
                _TASK_MARKER[t.added],
                markersize=_TASK_SIZE[t.added],
                markerfacecolor=face,
                markeredgecolor="darkred",
                markeredgewidth=1.2,
                zorder=6,
            )
        kinds[(t.added, t.state)] = None
        ax.annotate(
            t.id,
            (x, y),
            fontsize=7,
            xytext=(4, 4),
            textcoords="offset points",
            path_effects=outline,
            zorder=7,
        )
    handles = []
    words = {"planned": "task", "done": "task done", "not_done": "task not done"}
    for added, state in kinds:
        if state == "cancelled":
            continue
        face = "white" if state == "not_done" else _TASK_RED
        label = ("operator-added " if added else "") + words[state]
        handles.append(
            Line2D(
                [],
                [],
                marker=_TASK_MARKER[added],
                linestyle="",
                markersize=_TASK_SIZE[added],
                markerfacecolor=face,
                markeredgecolor="darkred",
                label=label,
            )
        )
    if any(state == "cancelled" for _, state in kinds):
        handles.append(
            Line2D(
                [],
                [],
                marker="X",
                linestyle="",
                color="0.45",
                markeredgecolor="k",
                label="cancelled task",
            )
        )
    return handles


def figure_size_in(
    view: View, *, longest_in: float = 10.0, extra_in: float = 1.2
) -> tuple[float, float]:
    """A figure size [in] with the view's aspect: its longer side ``longest_in``, plus room for
    labels; never thinner than 3 in."""
    width, height = view[1] - view[0], view[3] - view[2]
    scale = longest_in / max(width, height, 1e-9)
    return (max(3.0, width * scale) + extra_in, max(3.0, height * scale) + 0.8)


def check_format(out: Path) -> str:
    """The output's format from its suffix (``png``, ``svg``, ``pdf``), or a MapError."""
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise MapError(
            f"{out}: a render is written as PNG, SVG or PDF; name the output *.png, *.svg or *.pdf"
        )
    return suffix[1:]


def render_map(
    voxel_map: VoxelMap,
    out: str | Path,
    z: float | None = None,
    *,
    crop: bool = False,
    starts_m: Sequence[Vec3] = (),
    tasks: Sequence[TaskMark] = (),
    title: str = "",
) -> dict[str, Any]:
    """Write the map (see :func:`draw_map`) as PNG, SVG or PDF by the suffix of ``out``, with
    ``starts_m`` and ``tasks`` on it; ``crop`` shows only the free space and those points.

    Returns a summary: ``output``, ``format``, ``view_m`` (x_min, x_max, y_min, y_max), ``z_m``,
    ``grid_m`` (the grid's spacing) and ``legend`` (the entries shown).

    Raises
    ------
    MapError
        If ``out`` has another suffix or cannot be written, or ``z`` is outside the map.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    fmt = check_format(out)
    points = [*starts_m, *(t.location_m for t in tasks)]
    view = view_box(voxel_map, points, crop=crop)
    fig, ax = plt.subplots(figsize=figure_size_in(view, extra_in=2.2))
    try:
        handles = draw_map(ax, voxel_map, z, view=view)
        handles += draw_starts(ax, starts_m)
        handles += draw_tasks(ax, tasks)
        if title:
            ax.set_title(f"{title}: {ax.get_title()}")
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
        fig.tight_layout()
        with atomic_output(out) as handle:
            fig.savefig(handle, dpi=120, format=fmt)
    except OSError as exc:
        raise MapError(f"{out}: cannot write the render: {exc.strerror or exc}") from exc
    finally:
        plt.close(fig)
    return {
        "output": str(out),
        "format": fmt,
        "view_m": [round(v, 3) for v in view],
        "z_m": z,
        "grid_m": grid_step_m(max(view[1] - view[0], view[3] - view[2])),
        "legend": [h.get_label() for h in handles],
    }
