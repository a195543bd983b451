"""Risk-aware planning: the voxel graph, cost-to-go fields, bids (path lengths) and paths.

See docs/planning.md for the cost model, the definitions of path cost and length, and the
shortcut rule.
"""

from missionctl.planning.cache import FleetPlanners, fleet_planners, make_planner
from missionctl.planning.field import CostToGoField, compute_field, tree_lengths_m
from missionctl.planning.graph import NEIGHBOUR_OFFSETS, VoxelGraph, build_graph, traversable_mask
from missionctl.planning.path import PlannedPath, polyline_length_m, segment_voxels, simplify
from missionctl.planning.planner import DEFAULT_UNKNOWN_REACH_M, Planner

__all__ = [
    "DEFAULT_UNKNOWN_REACH_M",
    "NEIGHBOUR_OFFSETS",
    "CostToGoField",
    "FleetPlanners",
    "PlannedPath",
    "Planner",
    "VoxelGraph",
    "build_graph",
    "compute_field",
    "fleet_planners",
    "make_planner",
    "polyline_length_m",
    "segment_voxels",
    "simplify",
    "traversable_mask",
    "tree_lengths_m",
]
