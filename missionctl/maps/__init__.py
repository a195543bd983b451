"""Voxel maps: the occupancy grid, loading and importing, free-space labelling, generators, the
risk field, the flight ceiling, rendering, and what the map says about a point (diagnosis,
query, placement).

Heavy libraries (open3d, matplotlib) are imported inside the functions that need them.
"""

from missionctl.maps.ceiling import (
    above_ceiling,
    default_ceiling_m,
    effective_ceiling_m,
    height_above_floor_m,
    under_ceiling,
)
from missionctl.maps.diagnosis import PointProblem, diagnose, diagnose_points
from missionctl.maps.generators import generate_cave, generate_tunnels, tunnel_skeleton
from missionctl.maps.loading import load_map
from missionctl.maps.placement import pick_starts, pick_task_points
from missionctl.maps.query import PointQuery, query_point
from missionctl.maps.risk import clearance_m, risk_field
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, Labelling, VoxelMap, format_point

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "Labelling",
    "PointProblem",
    "PointQuery",
    "VoxelMap",
    "above_ceiling",
    "clearance_m",
    "default_ceiling_m",
    "diagnose",
    "diagnose_points",
    "effective_ceiling_m",
    "format_point",
    "generate_cave",
    "generate_tunnels",
    "height_above_floor_m",
    "load_map",
    "pick_starts",
    "pick_task_points",
    "query_point",
    "risk_field",
    "tunnel_skeleton",
    "under_ceiling",
]
