"""``missionctl map import|info|render|query|points``: voxel maps."""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import typer

from missionctl.commands._mapfile import MAP_HELP, parse_point, read_map
from missionctl.commands._output import emit_json, stderr
from missionctl.commands.map_query import POINT_ARGS, map_points, map_query

map_app = typer.Typer(
    name="map",
    help="Import, inspect and draw voxel maps.",
    no_args_is_help=True,
    rich_markup_mode=None,
)


class UpAxis(StrEnum):
    z = "z"
    y = "y"


class EnclosureChoice(StrEnum):
    """The free-space rules; a test keeps them equal to ``missionctl.spec.model.ENCLOSURES``."""

    auto = "auto"
    closed = "closed"
    open_top = "open-top"


def _print_map_info(info: dict[str, Any]) -> None:
    def vec(v: list[float]) -> str:
        return "(" + ", ".join(f"{float(c):.2f}" for c in v) + ")"

    shape = " x ".join(str(n) for n in info["shape"])
    sys.stdout.write(
        f"shape: {shape}\n"
        f"resolution_m: {info['resolution_m']:g}\n"
        f"origin_m: {vec(info['origin_m'])}\n"
        f"bounds_min_m: {vec(info['bounds_min_m'])}\n"
        f"bounds_max_m: {vec(info['bounds_max_m'])}\n"
        f"free: {info['free']}\noccupied: {info['occupied']}\nunknown: {info['unknown']}\n"
    )


@map_app.command("import")
def map_import(
    src: Annotated[
        Path,
        typer.Argument(
            help="Mesh (STL, OBJ, PLY, OFF, glTF), point cloud (PCD, PLY, XYZ), OctoMap "
            "(.bt, .ot) or Gazebo world (.sdf).",
            metavar="SRC",
        ),
    ],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="The voxel map to write (.npz).", metavar="OUT")
    ],
    resolution_m: Annotated[
        float | None,
        typer.Option(
            "--resolution",
            "-r",
            help="Voxel size [m] (> 0). Required except for OctoMaps (default: their own).",
        ),
    ] = None,
    up: Annotated[
        UpAxis, typer.Option("--up", help="Up axis of the mesh or cloud; y is rotated to z.")
    ] = UpAxis.z,
    free_seed: Annotated[
        list[str] | None,
        typer.Option(
            "--free-seed",
            help="A point x,y,z in open space to flood-fill free space from (repeatable; "
            "default: the largest open region the free-space rule allows).",
            metavar="X,Y,Z",
        ),
    ] = None,
    enclosure: Annotated[
        EnclosureChoice,
        typer.Option(
            "--enclosure",
            help="Free-space rule: closed (free space sees rock in all six axis directions: "
            "scans with a roof), open-top (rock below within --open-top-height-m and walls on "
            "both sides: scans without a roof, open drift ends) or auto (closed, else open-top; "
            "it says which it used).",
        ),
    ] = EnclosureChoice.auto,
    open_top_height_m: Annotated[
        float,
        typer.Option(
            "--open-top-height-m",
            help="Open-top rule: free space reaches this high above the floor [m]; also the "
            "map's default flight ceiling.",
        ),
    ] = 3.0,
    gap_voxels: Annotated[
        int,
        typer.Option(
            "--gap-voxels", min=0, help="Close holes up to twice this many voxels before the fill."
        ),
    ] = 1,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the new map's info as one JSON document.")
    ] = False,
) -> None:
    """Voxelize a mesh, point cloud, OctoMap or Gazebo world into a .npz voxel map."""
    from missionctl.maps.importers import import_map
    from missionctl.report.progress import DelayedProgress
    from missionctl.spec.model import FreeSpaceSpec

    seeds = [parse_point(p, "--free-seed") for p in free_seed or []]
    if not 0 < open_top_height_m < float("inf"):
        raise typer.BadParameter(
            f"{open_top_height_m:g} is not a height > 0", param_hint="--open-top-height-m"
        )
    if output.suffix.lower() != ".npz":  # refused before a long import, not after it
        raise typer.BadParameter(f"'{output}' must be named *.npz", param_hint="--output")
    progress = DelayedProgress()
    try:
        vm = import_map(
            src,
            resolution_m=resolution_m,
            up="y" if up is UpAxis.y else "z",
            free_seeds_m=seeds,
            free_space=FreeSpaceSpec(
                enclosure=enclosure.value,
                open_top_height_m=open_top_height_m,
                gap_voxels=gap_voxels,
            ),
            report=progress,
        )
    finally:
        progress.stop()
    vm.save(output)
    info = vm.info()
    stderr(f"wrote {output}")
    labelling = vm.labelling
    if labelling is not None:
        stderr(f"free space: {labelling.note}")
        for warning in labelling.warnings:
            stderr(f"warning: {warning}")
    if as_json:
        extra = {} if labelling is None else {"labelling": labelling.to_json()}
        emit_json({"output": str(output), **info, **extra})
    else:
        _print_map_info(info)


@map_app.command("info")
def map_info(
    map_path: Annotated[Path, typer.Argument(help=MAP_HELP, metavar="MAP")],
    as_json: Annotated[
        bool,
        typer.Option(
            "--json",
            help="One JSON document: shape, resolution_m, origin_m, bounds_min_m, bounds_max_m, "
            "free, occupied, unknown.",
        ),
    ] = False,
) -> None:
    """Print a map's shape, resolution, origin, bounds and voxel counts."""
    info = read_map(map_path)[0].info()
    if as_json:
        emit_json(info)
    else:
        _print_map_info(info)


@map_app.command("render")
def map_render(
    map_path: Annotated[Path, typer.Argument(help=MAP_HELP, metavar="MAP")],
    output: Annotated[
        Path,
        typer.Option(
            "--output", "-o", help="The picture to write: *.png, *.svg or *.pdf.", metavar="FILE"
        ),
    ],
    z: Annotated[
        float | None,
        typer.Option("--z", help="Draw the horizontal slice at this height [m], not a top view."),
    ] = None,
    crop: Annotated[
        bool,
        typer.Option(
            "--crop",
            help="Show only the free space (and a mission's starts and tasks), with a margin.",
        ),
    ] = False,
    as_json: Annotated[
        bool,
        typer.Option(
            "--json", help="Print what was drawn: output, format, view_m, z_m, grid_m, legend."
        ),
    ] = False,
) -> None:
    """Draw a map top-down (free where any voxel of a column is free), or a slice at --z, with a
    metre grid and a legend; a mission's starts and tasks are drawn on its map."""
    from missionctl.maps.render import TaskMark, check_format, render_map

    check_format(output)  # before a map that may take long to build
    vm, mission = read_map(map_path)
    starts = [a.start_m for a in mission.agents] if mission is not None else []
    tasks = (
        [TaskMark(t.id, t.location_m, added=t.added_at_s > 0) for t in mission.tasks]
        if mission is not None
        else []
    )
    summary = render_map(
        vm,
        output,
        z=z,
        crop=crop,
        starts_m=starts,
        tasks=tasks,
        title=mission.name if mission is not None else "",
    )
    stderr(f"wrote {output}")
    if as_json:
        emit_json(summary)


map_app.command("query", context_settings=POINT_ARGS)(map_query)
map_app.command("points")(map_points)
