"""The transport interface: endpoints that send and receive messages as encoded bytes.

Each party (the coordinator, every agent) holds one :class:`Endpoint`. Sending encodes the
message with :func:`missionctl.protocol.encode`; a receiver decodes what arrives, and a message
that does not decode is logged, counted in :attr:`Endpoint.rejected` and dropped: one bad message
never stops a mission. A receiver either polls (:meth:`Endpoint.receive`, what the coordinator
does once per step) or sets a handler that is called with each message as it arrives (what an
agent does).
"""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Callable

from missionctl.errors import ProtocolError
from missionctl.protocol import Message, decode

__all__ = ["BROADCAST", "Endpoint", "Handler", "Transport"]

#: The address of a coordinator message to every agent (an announce).
BROADCAST = "*"

#: Called with each decoded message as it arrives.
Handler = Callable[[Message], None]

_log = logging.getLogger("missionctl.transport")


class Endpoint(ABC):
    """One party's end of a transport."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.rejected = 0
        """Messages that arrived but did not decode (logged and dropped)."""
        self._inbox: list[bytes] = []
        self._handler: Handler | None = None

    @abstractmethod
    def send(self, message: Message, to: str) -> None:
        """Send ``message`` to the party ``to`` (:data:`BROADCAST`: every agent)."""

    @abstractmethod
    def in_contact(self) -> bool:
        """Whether this party can reach the coordinator (or, for the coordinator, anyone) now."""

    def set_contact_timeout(self, wall_s: float) -> None:  # noqa: B027 (optional, empty)
        """How long without a message from the other side before :meth:`in_contact` turns
        false [wall s]: a network endpoint's rule. In process, contact is the link's state."""

    def dropped(self) -> dict[str, int]:
        """What arrived and was dropped, by reason (``rejected``: did not decode)."""
        return {"rejected": self.rejected}

    def poll(self) -> None:  # noqa: B027 (an optional hook, empty by default)
        """Deliver, on the calling thread, what arrived on the transport's own threads.

        A network transport receives on threads of its own; its owner calls this once per step
        so that handlers run on the owner's thread. An in-process transport delivers as it
        sends: nothing to do.
        """

    def set_handler(self, handler: Handler | None) -> None:
        """Deliver every later message to ``handler`` as it arrives, instead of queueing it."""
        self._handler = handler
        if handler is not None:
            queued, self._inbox = self._inbox, []
            for data in queued:
                self._deliver(data)

    def receive(self) -> list[Message]:
        """The messages that arrived since the last call, decoded, in arrival order."""
        self.poll()
        queued, self._inbox = self._inbox, []
        out: list[Message] = []
        for data in queued:
            message = self._decode(data)
            if message is not None:
                out.append(message)
        return out

    def _deliver(self, data: bytes) -> None:
        """Called by the transport with the bytes of one arriving message."""
        if self._handler is None:
            self._inbox.append(data)
            return
        message = self._decode(data)
        if message is not None:
            self._handler(message)

    def _decode(self, data: bytes) -> Message | None:
        try:
            return decode(data)
        except ProtocolError as exc:
            self.rejected += 1
            _log.warning("%s: dropped a message that does not decode: %s", self.name, exc)
            return None


class Transport(ABC):
    """Carries encoded messages between named parties.

    ``synchronous`` says that a message sent is delivered before :meth:`Endpoint.send` returns
    (an in-process transport): the coordinator then closes an auction round as soon as it has
    broadcast the announce, for every bid that can arrive has arrived. Otherwise it waits for the
    bids until ``auction.bid_timeout_s``.
    """

    synchronous: bool = False

    @abstractmethod
    def endpoint(self, name: str) -> Endpoint:
        """The endpoint of party ``name`` (:data:`~missionctl.protocol.COORDINATOR` or an agent)."""

    @property
    @abstractmethod
    def bytes_sent(self) -> int:
        """Bytes of every encoded message put on the link so far."""

    def update(self, now_s: float) -> list[tuple[str, bool]]:
        """Bring link states to mission time ``now_s``; the ``(agent, up)`` links that changed.

        A transport that cannot see links (a network) reports none; the default.
        """
        return []

    def silence(self, name: str) -> None:  # noqa: B027 (an optional hook, empty by default)
        """Party ``name`` stopped for good (a failed agent): it neither sends nor hears."""
