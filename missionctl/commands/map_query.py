"""``missionctl map query`` and ``map points``: check a point, and get points that are sure to
be free."""

from __future__ import annotations

import itertools
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from missionctl.commands._mapfile import MAP_HELP, parse_point, read_map
from missionctl.commands._output import emit_json

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.spec import Mission

#: A point such as ``-3,2,1`` must not be taken for an option.
POINT_ARGS = {"ignore_unknown_options": True}

CEILING_OPTION = typer.Option(
    "--ceiling-m",
    min=0.0,
    help="Flight ceiling [m above the floor]; default: the mission's map.ceiling_m when MAP is a "
    "mission, else the map's own (the open-top height of an open-top scan), else none.",
)


def _ceiling(voxel_map: VoxelMap, mission: Mission | None, given: float | None) -> float | None:
    from missionctl.maps.ceiling import effective_ceiling_m

    if given is not None:
        return given
    return effective_ceiling_m(voxel_map, mission.map if mission is not None else None)


def _vec(v: list[float] | None) -> str:
    return "-" if v is None else "(" + ", ".join(f"{c:.2f}" for c in v) + ")"


def _num(v: float | None, unit: str = " m") -> str:
    return "-" if v is None else f"{v:.2f}{unit}"


def _print_query(doc: dict[str, Any]) -> None:
    near = _vec(doc["nearest_free_m"])
    if doc["nearest_free_distance_m"] is not None:
        near += f", {doc['nearest_free_distance_m']:.2f} m away"
    clearance = doc["clearance_m"]
    floor = _num(doc["floor_z_m"])
    if doc["height_above_floor_m"] is not None:
        floor += f" ({doc['height_above_floor_m']:.2f} m below the point)"
    lines = [
        f"point_m: {_vec(doc['point_m'])}",
        f"state: {doc['state']}",
        f"voxel: {'-' if doc['voxel'] is None else doc['voxel']}",
        "clearance_m: "
        + ("no rock in the map" if clearance is None and doc["voxel"] else _num(clearance)),
        f"floor_z_m: {floor}",
        f"nearest_free_m: {near}",
        "ceiling_m: "
        + ("none" if doc["ceiling_m"] is None else f"{doc['ceiling_m']:g} m above the floor"),
        "usable: yes" if doc["usable"] else f"usable: no: {doc['problem']}",
    ]
    sys.stdout.write("\n".join(lines) + "\n")


def map_query(
    map_path: Annotated[Path, typer.Argument(help=MAP_HELP, metavar="MAP")],
    point: Annotated[
        str, typer.Argument(help="The point x,y,z [m], for example 30,12.5,2.", metavar="X,Y,Z")
    ],
    as_json: Annotated[
        bool,
        typer.Option(
            "--json",
            help="One JSON document: point_m, voxel, state, clearance_m, floor_z_m, "
            "height_above_floor_m, nearest_free_m, nearest_free_distance_m, ceiling_m, usable, "
            "problem.",
        ),
    ] = False,
    ceiling_m: Annotated[float | None, CEILING_OPTION] = None,
) -> None:
    """What the map says about a point: its voxel's state, its clearance to rock, the floor
    below it, the nearest free point, and whether it can be a start or task."""
    from missionctl.maps.query import query_point

    p = parse_point(point, "X,Y,Z")
    voxel_map, mission = read_map(map_path)
    ceiling = _ceiling(voxel_map, mission, ceiling_m)
    doc = query_point(voxel_map, p, ceiling_m=ceiling).to_json()
    if as_json:
        emit_json(doc)
    else:
        _print_query(doc)


def _yaml_number(v: float) -> str:
    return repr(round(float(v), 2))


def map_points(
    map_path: Annotated[Path, typer.Argument(help=MAP_HELP, metavar="MAP")],
    count: Annotated[int, typer.Option("--count", "-n", min=1, help="How many points.")],
    clearance_m: Annotated[
        float,
        typer.Option("--clearance-m", min=0.0, help="Least distance from rock [m] of every point."),
    ] = 1.5,
    seed: Annotated[
        int, typer.Option(help="Seed of the first point; the rest follow from it.")
    ] = 0,
    prefix: Annotated[str, typer.Option(help="Task ids are PREFIX1, PREFIX2, ...")] = "P",
    as_json: Annotated[
        bool, typer.Option("--json", help="One JSON document: the settings and the tasks.")
    ] = False,
    ceiling_m: Annotated[float | None, CEILING_OPTION] = None,
) -> None:
    """Well spread free points, printed as YAML tasks to paste into a mission.

    Farthest-point sampling over the free voxels at least --clearance-m from rock, in the
    free region of a mission's agents (MAP is a mission: the points also keep away from its
    tasks and starts, and their ids from its ids), else in the largest free region.
    """
    from missionctl.maps.placement import pick_task_points

    voxel_map, mission = read_map(map_path)
    near = [a.start_m for a in mission.agents] if mission is not None else []
    # Away from what the mission has: a candidate at a task or at the drones' home adds nothing.
    taken = [*near, *(t.location_m for t in mission.tasks)] if mission is not None else []
    ceiling = _ceiling(voxel_map, mission, ceiling_m)
    points = pick_task_points(
        voxel_map,
        count,
        seed=seed,
        clearance_m=clearance_m,
        near_m=near,
        ceiling_m=ceiling,
        taken_m=taken,
    )
    used = {t.id for t in mission.tasks} if mission is not None else set()
    ids = (f"{prefix}{i}" for i in itertools.count(1) if f"{prefix}{i}" not in used)
    tasks: list[dict[str, Any]] = [{"id": next(ids), "location_m": list(p)} for p in points]
    if as_json:
        emit_json(
            {
                "map": str(map_path),
                "clearance_m": clearance_m,
                "ceiling_m": ceiling,
                "seed": seed,
                "tasks": tasks,
            }
        )
        return
    region = "the agents' free region" if near else "the largest free region"
    under = "" if ceiling is None else f", under the {ceiling:g} m flight ceiling"
    start = (
        f"away from the mission's {len(mission.tasks)} tasks and {len(near)} starts"
        if mission is not None
        else f"seed {seed}"
    )
    out = [
        f"# {count} points of {map_path}: free, at least {clearance_m:g} m from rock{under}, "
        f"spread over {region} ({start})",
        "tasks:",
    ]
    for t in tasks:
        xyz = ", ".join(_yaml_number(c) for c in t["location_m"])
        out.append(f"  - {{id: {t['id']}, location_m: [{xyz}]}}")
    sys.stdout.write("\n".join(out) + "\n")
