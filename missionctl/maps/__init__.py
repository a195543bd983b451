"""Voxel maps: the occupancy grid, loading and importing, generators, the risk field, rendering,
and what the map says about a point (diagnosis, query, placement).

Heavy libraries (open3d, matplotlib) are imported inside the functions that need them.
"""

from missionctl.maps.diagnosis import PointProblem, diagnose, diagnose_points
from missionctl.maps.generators import generate_cave, generate_tunnels, tunnel_skeleton
from missionctl.maps.loading import load_map
from missionctl.maps.placement import pick_starts, pick_task_points
from missionctl.maps.query import PointQuery, query_point
from missionctl.maps.risk import clearance_m, risk_field
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap, format_point

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "PointProblem",
    "PointQuery",
    "VoxelMap",
    "clearance_m",
    "diagnose",
    "diagnose_points",
    "format_point",
    "generate_cave",
    "generate_tunnels",
    "load_map",
    "pick_starts",
    "pick_task_points",
    "query_point",
    "risk_field",
    "tunnel_skeleton",
]
