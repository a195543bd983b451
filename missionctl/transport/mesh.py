"""The simulated radio mesh: nodes with a range, scripted loss windows, and byte counts.

An agent can talk to the coordinator when it is within ``range_m`` of at least one mesh node
(with no nodes, everywhere is in range), is not inside one of its scripted loss windows, and has
not failed. Delivery is instantaneous and in order, in this process: a message sent over a link
that is up arrives before :meth:`Endpoint.send` returns; one sent over a link that is down is
lost. Every message crosses as the bytes of :func:`missionctl.protocol.encode`, and
:attr:`SimulatedMesh.bytes_sent` counts them: a broadcast once (one radio transmission), any
other message once per link it crossed.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Iterable, Mapping

from missionctl.protocol import COORDINATOR, Message, encode
from missionctl.protocol.codec import KINDS
from missionctl.spec.model import CommsNode, Vec3
from missionctl.transport.base import BROADCAST, Endpoint, Transport

__all__ = ["SimulatedMesh"]

_KIND_NAMES = {code: cls.__name__.lower() for cls, code in KINDS.items()}


class _MeshEndpoint(Endpoint):
    def __init__(self, name: str, mesh: SimulatedMesh) -> None:
        super().__init__(name)
        self._mesh = mesh

    def send(self, message: Message, to: str) -> None:
        self._mesh._send(self.name, to, message)

    def in_contact(self) -> bool:
        if self.name == COORDINATOR:
            return any(self._mesh._up.values())
        return self._mesh._up.get(self.name, False)


class SimulatedMesh(Transport):
    """The in-process transport of dry runs and of PX4 missions flown from one machine.

    Parameters
    ----------
    agents:
        The agents' names.
    position_of:
        Where an agent is now (its vehicle's position): what the range check reads.
    nodes:
        The mesh nodes; empty means the whole map is covered.
    loss_windows_s:
        Per agent, the ``(start_s, end_s)`` windows in which its radio is down (end exclusive).
    """

    synchronous = True

    def __init__(
        self,
        agents: Iterable[str],
        *,
        position_of: Callable[[str], Vec3],
        nodes: Iterable[CommsNode] = (),
        loss_windows_s: Mapping[str, Iterable[tuple[float, float]]] | None = None,
    ) -> None:
        self.nodes = tuple(nodes)
        self._windows = {k: tuple(v) for k, v in (loss_windows_s or {}).items()}
        self._position_of = position_of
        self._agents = tuple(agents)
        self._up = dict.fromkeys(self._agents, True)
        self._silent: set[str] = set()
        self._endpoints: dict[str, _MeshEndpoint] = {}
        self._bytes = 0
        self.bytes_by_kind: Counter[str] = Counter()
        """Bytes sent per message kind (``announce``, ``bid``, ..., ``heartbeat``)."""

    # -- the radio model ------------------------------------------------------------------------
    def in_range(self, position_m: Vec3) -> bool:
        """Whether a position is covered by some mesh node."""
        if not self.nodes:
            return True
        return any(math.dist(position_m, n.position_m) <= n.range_m for n in self.nodes)

    def radio_down(self, agent: str, t_s: float) -> bool:
        """Whether the agent is in a scripted loss window at ``t_s`` (end exclusive)."""
        return any(t0 <= t_s < t1 for t0, t1 in self._windows.get(agent, ()))

    def in_contact(self, agent: str, position_m: Vec3, t_s: float) -> bool:
        """Whether an agent at ``position_m`` could talk to the coordinator at ``t_s``."""
        return not self.radio_down(agent, t_s) and self.in_range(position_m)

    def update(self, now_s: float) -> list[tuple[str, bool]]:
        changed: list[tuple[str, bool]] = []
        for name in self._agents:
            up = name not in self._silent and self.in_contact(name, self._position_of(name), now_s)
            if up != self._up[name]:
                self._up[name] = up
                changed.append((name, up))
        return changed

    def silence(self, name: str) -> None:
        self._silent.add(name)
        self._up[name] = False

    def link_up(self, agent: str) -> bool:
        """The agent's link as of the last :meth:`update`."""
        return self._up[agent]

    # -- the Transport interface ----------------------------------------------------------------
    def endpoint(self, name: str) -> Endpoint:
        if name not in self._endpoints:
            self._endpoints[name] = _MeshEndpoint(name, self)
        return self._endpoints[name]

    @property
    def bytes_sent(self) -> int:
        return self._bytes

    def _count(self, data: bytes) -> None:
        self._bytes += len(data)
        # [version, kind, ...]: after a one-byte array header, or MessagePack's 3-byte array16.
        kind = data[2] if data[0] < 0xDC else data[4]
        self.bytes_by_kind[_KIND_NAMES[kind]] += len(data)

    def _send(self, sender: str, to: str, message: Message) -> None:
        data = encode(message)
        if sender != COORDINATOR:
            if not self._up.get(sender, False):
                return  # the agent's radio is down: nothing leaves it
            self._count(data)
            target = self._endpoints.get(COORDINATOR)
            if target is not None:
                target._deliver(data)
            return
        if to == BROADCAST:
            reached = [n for n in self._agents if self._up[n] and n in self._endpoints]
            if reached:
                self._count(data)
            for name in reached:
                self._endpoints[name]._deliver(data)
            return
        if self._up.get(to, False) and to in self._endpoints:
            self._count(data)
            self._endpoints[to]._deliver(data)
