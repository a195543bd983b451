"""What the commands that load a mission's map share: the cache choice and the labelling note."""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import typer

from missionctl.commands._output import stderr

if TYPE_CHECKING:
    from missionctl.maps import VoxelMap
    from missionctl.maps.cache import MapCache


NoCacheOption = Annotated[
    bool,
    typer.Option(
        "--no-cache",
        help="Import the map and build its planner graphs afresh, without the user's map "
        "cache (neither read nor written).",
    ),
]
"""``--no-cache`` of the commands that plan on a mission's map (plan, run)."""


def mission_map_cache(no_cache: bool) -> MapCache | None:
    """The user's map cache, or None under ``--no-cache``."""
    if no_cache:
        return None
    from missionctl.maps.cache import MapCache

    return MapCache.default()


def print_labelling(voxel_map: VoxelMap, *, warnings: bool = True) -> None:
    """Say, on stderr, which free-space rule labelled an imported scan, and any warning."""
    labelling = voxel_map.labelling
    if labelling is None or labelling.rule not in ("closed", "open-top"):
        return  # a generated map, an OctoMap or a plain .npz: nothing to say
    stderr(f"free space: {labelling.note}")
    for warning in labelling.warnings if warnings else ():
        stderr(f"warning: {warning}")
