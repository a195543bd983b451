"""A PX4-faithful quadrotor emulator on loopback MAVLink, to test and rehearse PX4 dispatch.

See docs/px4.md. ``start_fleet`` runs vehicles in-process; ``missionctl emulate`` runs them as a
stand-alone server. pymavlink is imported only when a server starts.
"""

from __future__ import annotations

from missionctl.emulator.faults import FaultPlan, VehicleFaults, load_faults, parse_faults
from missionctl.emulator.fleet import (
    EmulatorFleet,
    free_udp_ports,
    serve_until_stopped,
    start_fleet,
    start_for_mission,
)
from missionctl.emulator.vehicle import Px4Params, VehicleModel

__all__ = [
    "EmulatorFleet",
    "FaultPlan",
    "Px4Params",
    "VehicleFaults",
    "VehicleModel",
    "free_udp_ports",
    "load_faults",
    "parse_faults",
    "serve_until_stopped",
    "start_fleet",
    "start_for_mission",
]
