"""The dry-run vehicle backend: kinematics on a virtual clock, checked against the voxel map."""

from missionctl.vehicles.sim.occupancy import first_blocked, points_blocked
from missionctl.vehicles.sim.vehicle import SimVehicle

__all__ = ["SimVehicle", "first_blocked", "points_blocked"]
