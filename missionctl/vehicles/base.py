"""The vehicle interface is the mission's (:mod:`missionctl.mission.vehicle`); backends here."""

from missionctl.mission.vehicle import VehicleBackend

__all__ = ["VehicleBackend"]
