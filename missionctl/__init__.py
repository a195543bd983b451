"""missionctl: declarative planning and execution of multi-robot inspection missions in mines."""

from missionctl.errors import MissionctlError

__all__ = ["MissionctlError", "__version__"]
__version__ = "0.1.0"
