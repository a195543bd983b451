"""Voxel maps: the occupancy grid, loading and importing, generators, the risk field, rendering.

Heavy libraries (open3d, matplotlib) are imported inside the functions that need them.
"""

from missionctl.maps.generators import generate_cave, generate_tunnels, tunnel_skeleton
from missionctl.maps.loading import load_map
from missionctl.maps.risk import clearance_m, risk_field
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, VoxelMap, format_point

__all__ = [
    "FREE",
    "OCCUPIED",
    "UNKNOWN",
    "VoxelMap",
    "clearance_m",
    "format_point",
    "generate_cave",
    "generate_tunnels",
    "load_map",
    "risk_field",
    "tunnel_skeleton",
]
