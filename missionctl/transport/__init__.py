"""How encoded messages travel between the coordinator and the agents.

:class:`Transport` is the interface; :class:`SimulatedMesh` (mesh nodes with a range, scripted
radio loss, byte counts) is the first implementation, used by every in-process mission.
"""

from missionctl.transport.base import BROADCAST, Endpoint, Handler, Transport
from missionctl.transport.mesh import SimulatedMesh

__all__ = ["BROADCAST", "Endpoint", "Handler", "SimulatedMesh", "Transport"]
