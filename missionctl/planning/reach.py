"""``validate``'s question to the planner: can any of these agents reach this task at all?

Answered by the planners' connected regions (:meth:`Planner.reachable`), one planner per map,
risk model and flight ceiling, built once per ``validate`` run and taken from the map cache
when ``run`` built its graph before: no cost-to-go field is computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from missionctl.maps.cache import MapCache
from missionctl.maps.voxelmap import VoxelMap
from missionctl.planning.cache import make_planner
from missionctl.planning.planner import Planner
from missionctl.spec.model import RiskParams, Vec3

__all__ = ["ReachCheck"]


@dataclass
class ReachCheck:
    """A :data:`missionctl.maps.pointcheck.Reachability`: whether any start (each under its own
    ceiling) reaches the goal on the map."""

    cache: MapCache | None = None
    _planners: dict[tuple[int, RiskParams, float | None], tuple[VoxelMap, Planner]] = field(
        default_factory=dict, repr=False
    )

    def __call__(
        self,
        voxel_map: VoxelMap,
        risk: RiskParams,
        starts: Sequence[tuple[Vec3, float | None]],
        goal_m: Vec3,
    ) -> bool:
        for start, ceiling in starts:
            if self._planner(voxel_map, risk, ceiling).reachable(np.asarray([start]), goal_m)[0]:
                return True
        return False

    def _planner(self, voxel_map: VoxelMap, risk: RiskParams, ceiling: float | None) -> Planner:
        # By identity: the map is kept beside its planner, so its id is not reused meanwhile.
        key = (id(voxel_map), risk, ceiling)
        if key not in self._planners:
            planner = make_planner(voxel_map, risk, ceiling_m=ceiling, cache=self.cache)
            self._planners[key] = (voxel_map, planner)
        return self._planners[key][1]
