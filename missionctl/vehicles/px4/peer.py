"""One peer per ``udpin`` link: locked to the vehicle's address at its first valid heartbeat.

pymavlink's ``udpin`` keeps every sender address forever and sends every message to all of
them, under the link's lock. A flood of one-byte datagrams from 20,000 ports made one send take
61 ms and a real-time mission lose its vehicle; every stranger also received the vehicle's
setpoints and commands. :class:`UdpPeer` reads the socket itself instead: until the expected
PX4 has sent a valid HEARTBEAT nothing is answered, and from then on the link talks to that
address alone. Datagrams from any other address are dropped before they are parsed, and
counted. With signing, only a correctly signed heartbeat can claim the link.
"""

from __future__ import annotations

import errno
import time
from typing import Any

__all__ = ["UdpPeer"]

_MAX_DATAGRAM = 65535


class UdpPeer:
    """Reads a pymavlink ``udpin`` connection's datagrams, keeping those of its one peer."""

    def __init__(self, conn: Any) -> None:
        self.conn = conn
        self.peer: tuple[str, int] | None = None
        """The vehicle's address, once its first valid heartbeat arrived."""
        self.dropped = 0
        """Datagrams from any other address since the lock (never parsed, never answered)."""
        conn.clients.clear()  # pymavlink answers its clients: none until the lock

    def lock(self, address: tuple[str, int]) -> None:
        self.peer = address
        self.conn.clients = {address}
        self.conn.clients_last_alive = {address: time.time()}

    def read(self, limit: int) -> list[tuple[Any, tuple[str, int]]]:
        """Up to about ``limit`` messages with the address each came from."""
        out: list[tuple[Any, tuple[str, int]]] = []
        for _ in range(limit):
            try:
                data, address = self.conn.port.recvfrom(_MAX_DATAGRAM)
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.ECONNREFUSED, None):
                    raise
                break
            if self.peer is not None and address != self.peer:
                self.dropped += 1
                continue
            try:
                msgs = self.conn.mav.parse_buffer(data) or []
            except Exception:  # a malformed datagram: robust parsing gives up on it
                continue
            out.extend((msg, address) for msg in msgs)
            if len(out) >= limit:
                break
        return out
