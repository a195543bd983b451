"""Label free space in a scan's occupied voxels: a rule, a fill from seeds, and a sanity check.

The rules (``closed``, ``open-top``) are in :mod:`missionctl.maps.freespace`. ``auto`` tries the
closed rule and falls back to the open-top rule when a seed is not enclosed, or, without seeds,
when the closed rule leaves too little free space; the map's :class:`Labelling` says which rule
was used and why. A result that is tiny (under :data:`MIN_FREE_VOXELS` voxels, or under
:data:`MIN_FREE_FRACTION` of the grid) carries a warning that says what to try.
Everything the fill does not reach, and is not occupied, is UNKNOWN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.freespace import close_gaps, closed_space, open_top_space
from missionctl.maps.progress import Report, noop
from missionctl.maps.voxelmap import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    Labelling,
    VoxelMap,
    count_values,
    format_point,
)
from missionctl.spec.model import FreeSpaceSpec, Vec3

__all__ = ["MIN_FREE_FRACTION", "MIN_FREE_VOXELS", "label_free_space"]

BoolGrid = npt.NDArray[np.bool_]

#: Fewer free voxels than this is a warning: no mine worth planning in is that small.
MIN_FREE_VOXELS = 2_000
#: Less free space than this share of the scan's grid is a warning, too.
MIN_FREE_FRACTION = 0.002

_HINT = (
    "try the open-top rule (enclosure open-top) with a height above the floor that the "
    "drifts have, a free-space seed inside a drift, or more gap voxels"
)


@dataclass(frozen=True)
class _Fill:
    """The outcome of one rule: the chosen free voxels, or why a seed could not be used."""

    rule: str
    fill: BoolGrid | None
    #: The seed (name, point) that is not in the rule's space, if any.
    failure: tuple[str, Vec3] | None = None

    @property
    def failed_seed(self) -> str:
        """The failed seed as messages name it: ``agent 'a1' start_m (1.00, 2.00, 0.50)``."""
        return "" if self.failure is None else f"{self.failure[0]} {format_point(self.failure[1])}"


def _seed_voxel(
    space: BoolGrid, occupied: BoolGrid, vm: VoxelMap, seed: Vec3, name: str, reach: int
) -> tuple[int, int, int] | None:
    """The voxel of the fill space a seed starts from (the nearest within ``reach`` voxels).

    None if the seed is in open space that the rule does not let the fill enter.
    """
    ijk = vm.world_to_index(seed)
    if not vm.index_in_bounds(ijk):
        raise MapError(
            f"{name} {format_point(seed)} is outside the map (bounds "
            f"{format_point(vm.bounds_min_m)} to {format_point(vm.bounds_max_m)})"
        )
    i, j, k = (int(v) for v in ijk)
    if occupied[i, j, k]:
        raise MapError(
            f"{name} {format_point(seed)} is inside rock (occupied voxel [{i}, {j}, {k}])"
        )
    lo = np.maximum(ijk - reach, 0)
    hi = np.minimum(ijk + reach + 1, space.shape)
    hits = np.argwhere(space[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]])
    if len(hits) == 0:
        return None
    best = hits[np.argmin(np.linalg.norm(hits + lo - ijk, axis=1))] + lo
    return int(best[0]), int(best[1]), int(best[2])


def _fill(
    rule: str,
    space: BoolGrid,
    occupied: BoolGrid,
    vm: VoxelMap,
    seeds: Sequence[tuple[str, Vec3]],
    reach: int,
) -> _Fill:
    """The connected regions of ``space`` that hold a seed, or the largest one without seeds."""
    from scipy import ndimage

    labels, n = ndimage.label(space)
    if not seeds:
        if n == 0:
            return _Fill(rule, np.zeros(space.shape, dtype=bool))
        sizes = count_values(labels, n + 1)
        sizes[0] = 0
        return _Fill(rule, labels == int(np.argmax(sizes)))
    chosen = set()
    for name, point in seeds:
        voxel = _seed_voxel(space, occupied, vm, point, name, reach)
        if voxel is None:
            return _Fill(rule, None, (name, point))
        chosen.add(int(labels[voxel]))
    return _Fill(rule, np.isin(labels, sorted(chosen)))


def _tiny(free: int, total: int) -> bool:
    return free < MIN_FREE_VOXELS or free < MIN_FREE_FRACTION * total


def _open_top_why(
    closed: BoolGrid, vm: VoxelMap, point: Vec3, height_voxels: int, height_m: float
) -> str:
    """Which condition of the open-top rule fails at a seed, in words."""
    i, j, k = (int(v) for v in vm.world_to_index(point))
    column = closed[i, j, max(k - height_voxels, 0) : k]
    if not column.any():
        return f"no floor within {height_m:g} m below it"
    return "no walls on both sides of it along x or y"


def label_free_space(
    occupied: BoolGrid,
    *,
    origin_m: npt.ArrayLike,
    resolution_m: float,
    seeds_m: Sequence[Vec3] = (),
    seed_names: Sequence[str] = (),
    free_space: FreeSpaceSpec | None = None,
    enclosed_directions: int = 6,
    report: Report | None = None,
) -> VoxelMap:
    """A :class:`VoxelMap` whose free space is the fill from the seeds (see the module docstring).

    Parameters
    ----------
    occupied : bool ndarray (nx, ny, nz)
        Surface (or solid) voxels.
    origin_m, resolution_m
        The grid's placement, as in :class:`VoxelMap`.
    seeds_m : sequence of (x, y, z)
        Points in open space. With none, the largest region the rule allows is taken.
    seed_names : sequence of str
        How error messages name each seed (``agent 'a1' start_m``); default "free-space seed".
    free_space : FreeSpaceSpec
        The rule (``enclosure``), the open-top height and the gap closing.
    enclosed_directions : int
        Closed rule: of the six axis rays from a voxel, how many must meet rock.
    report : callable(stage, fraction), optional
        Progress callback.

    Raises
    ------
    MapError
        If a seed is outside the map, inside rock, or not in open space the rule allows.
    """
    from scipy import ndimage

    spec = free_space or FreeSpaceSpec()
    note = report or noop
    names = list(seed_names) + ["free-space seed" for _ in range(len(seed_names), len(seeds_m))]
    seeds = list(zip(names, seeds_m, strict=True))
    vm = VoxelMap(
        np.where(occupied, OCCUPIED, UNKNOWN), origin_m=origin_m, resolution_m=resolution_m
    )
    gap = spec.gap_voxels
    reach = gap + 1
    note("labelling free space: closing gaps", 0.0)
    closed = close_gaps(occupied, gap)
    total = int(occupied.size)
    height_voxels = math.floor(spec.open_top_height_m / resolution_m + 1e-9)
    height = spec.open_top_height_m

    outcome: _Fill | None = None
    closed_result: _Fill | None = None
    why_auto = ""
    if spec.enclosure in ("closed", "auto"):
        note("labelling free space: closed rule", 0.2)
        outcome = _fill(
            "closed", closed_space(closed, enclosed_directions), occupied, vm, seeds, reach
        )
        if outcome.failure is not None and spec.enclosure == "closed":
            raise MapError(
                f"{outcome.failed_seed} is not enclosed by the map's surfaces under the closed "
                "rule (it is outside the mine, in a gap narrower than the gap closing, or the "
                "scan has no roof: try enclosure open-top)"
            )
        if spec.enclosure == "auto":
            if outcome.failure is not None:
                why_auto = f"{outcome.failed_seed} is not enclosed under the closed rule"
            elif outcome.fill is not None and _tiny(int(outcome.fill.sum()), total):
                why_auto = f"the closed rule labels only {int(outcome.fill.sum()):,} voxels free"
                closed_result = outcome
            if why_auto:
                outcome = None
    if outcome is None:
        note("labelling free space: open-top rule", 0.4)
        space = open_top_space(closed, height_voxels)
        outcome = _fill("open-top", space, occupied, vm, seeds, reach)
        if outcome.failure is not None:
            rules = "the closed or the open-top rule" if why_auto else "the open-top rule"
            why = _open_top_why(closed, vm, outcome.failure[1], height_voxels, height)
            raise MapError(
                f"{outcome.failed_seed} is not in open space under {rules} ({why}): it is "
                "outside the mine, or in a gap narrower than the gap closing"
            )
        if closed_result is not None:
            # The closed rule worked but found little: keep whichever rule found more, so that
            # a closed scan that is simply small keeps its closed labelling.
            assert closed_result.fill is not None and outcome.fill is not None
            if closed_result.fill.sum() >= outcome.fill.sum():
                outcome, why_auto = closed_result, ""
    assert outcome.fill is not None
    fill = outcome.fill
    if gap > 0 and fill.any():
        note("labelling free space: corners", 0.7)
        # The closing also filled concave corners and edges inside the mine; give those back to
        # the fill, growing only into voxels the closing added (3 * gap steps reach a corner of
        # three walls; a closed hole is plugged, never passed).
        added = closed & ~occupied
        mask = added | fill
        if outcome.rule == "open-top":
            # ... and never above the fill's own top nearby, so that a wall's corner does not
            # lift free space over the height limit.
            nz = fill.shape[2]
            top = np.where(fill.any(axis=2), nz - 1 - np.argmax(fill[:, :, ::-1], axis=2), -1)
            near = ndimage.maximum_filter(top, size=2 * 3 * gap + 1, mode="constant", cval=-1)
            mask &= np.arange(fill.shape[2])[None, None, :] <= near[:, :, None]
        fill = ndimage.binary_dilation(fill, iterations=3 * gap, mask=mask)
    state = np.full(occupied.shape, UNKNOWN, dtype=np.uint8)
    state[fill] = FREE
    state[occupied] = OCCUPIED
    free = int(fill.sum())
    labelling = _labelling(outcome.rule, spec, why_auto, free, total, bool(seeds))
    note("labelling free space", 1.0)
    return VoxelMap(state, origin_m=origin_m, resolution_m=resolution_m, labelling=labelling)


def _labelling(
    rule: str, spec: FreeSpaceSpec, why_auto: str, free: int, total: int, seeded: bool
) -> Labelling:
    if rule == "open-top":
        what = f"open-top rule, free space up to {spec.open_top_height_m:g} m above the floor"
    else:
        what = "closed rule, free space enclosed in all six axis directions"
    note = f"{what}" + (f" (auto: {why_auto})" if why_auto else f" ({spec.enclosure})")
    warnings: tuple[str, ...] = ()
    if _tiny(free, total):
        share = 100.0 * free / total if total else 0.0
        start = "the seeds' regions hold" if seeded else "the largest region holds"
        warnings = (
            f"only {free:,} voxels are free ({share:.3g} % of the scan's {total:,}-voxel grid; "
            f"{rule} rule, {start} no more): the scan may be open or the fill may have started "
            f"outside the mine; {_HINT}",
        )
    return Labelling(
        rule=rule,
        note=note,
        open_top_height_m=spec.open_top_height_m if rule == "open-top" else None,
        warnings=warnings,
    )
