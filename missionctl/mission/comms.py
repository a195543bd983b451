"""The communication model: Wi-Fi mesh nodes with a range, and scripted radio-loss windows.

An agent can talk to the coordinator when it is within ``range_m`` of at least one mesh node (with
no nodes, everywhere is in range) and is not inside one of its scripted loss windows. Every
announce, bid and award message that crosses the link is serialized here, so that
``bytes_exchanged`` counts what a real radio would carry.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping

from missionctl.spec.model import CommsNode, Vec3

__all__ = ["Comms", "message_bytes"]


def message_bytes(message: Mapping[str, object]) -> int:
    """Size of a message as compact JSON (UTF-8), the wire format this model assumes."""
    return len(json.dumps(message, separators=(",", ":"), sort_keys=True).encode())


class Comms:
    """Who is in contact with the coordinator, and how many bytes were exchanged.

    Parameters
    ----------
    nodes:
        The mesh nodes; empty means the whole map is covered.
    loss_windows_s:
        Per agent, the ``(start_s, end_s)`` windows in which its radio is down.
    """

    def __init__(
        self,
        nodes: Iterable[CommsNode] = (),
        loss_windows_s: Mapping[str, Iterable[tuple[float, float]]] | None = None,
    ) -> None:
        self.nodes = tuple(nodes)
        self._windows = {k: tuple(v) for k, v in (loss_windows_s or {}).items()}
        self.bytes_exchanged = 0

    def in_range(self, position_m: Vec3) -> bool:
        """Whether a position is covered by some mesh node."""
        if not self.nodes:
            return True
        return any(math.dist(position_m, n.position_m) <= n.range_m for n in self.nodes)

    def radio_down(self, agent: str, t_s: float) -> bool:
        """Whether the agent is in a scripted loss window at ``t_s`` (end exclusive)."""
        return any(t0 <= t_s < t1 for t0, t1 in self._windows.get(agent, ()))

    def in_contact(self, agent: str, position_m: Vec3, t_s: float) -> bool:
        """Whether the agent and the coordinator can exchange messages now."""
        return not self.radio_down(agent, t_s) and self.in_range(position_m)

    def send(self, message: Mapping[str, object]) -> int:
        """Count one message on the link and return its size [bytes]."""
        size = message_bytes(message)
        self.bytes_exchanged += size
        return size
