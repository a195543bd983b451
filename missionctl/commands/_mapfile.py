"""What the ``map`` commands share: a point written on the command line, and the map to read.

A map argument is a voxel map (``.npz``), an OctoMap, or a mission file: then it is the mission's
map, built as ``plan`` and ``run`` build it (a generator, an imported mesh), and the mission's
starts and tasks can be drawn on it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.spec import Mission

__all__ = ["MAP_HELP", "parse_point", "read_map"]

MAP_HELP = "A voxel map (.npz), an OctoMap (.bt, .ot), or a mission file (its map)."

MISSION_SUFFIXES = (".yaml", ".yml")


def parse_point(text: str, option: str) -> tuple[float, float, float]:
    """``x,y,z`` as three floats, or a usage error naming ``option``."""
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, z = (float(p) for p in parts)
    except ValueError:
        raise typer.BadParameter(f"'{text}' is not a point x,y,z", param_hint=option) from None
    return (x, y, z)


def read_map(path: Path) -> tuple[VoxelMap, Mission | None]:
    """The map at ``path`` (and the mission, if ``path`` is one), with progress after 1 s."""
    from missionctl.report.progress import DelayedProgress

    progress = DelayedProgress()
    try:
        if path.suffix.lower() in MISSION_SUFFIXES:
            from missionctl.mission import load_mission_map
            from missionctl.spec import load_mission

            mission = load_mission(path)
            return load_mission_map(mission), mission
        from missionctl.maps.importers import import_map

        return import_map(path, report=progress), None
    finally:
        progress.stop()
