"""Authenticated messages: an HMAC over every encoded message, under the mission key.

Every process of a mission holds the same key (an environment variable, ``comms.zenoh.key_env``).
A frame on the network is::

    0xA5 | stamp (8 bytes, big-endian, microseconds of the sender's wall clock) | message | tag

where ``message`` is the bytes of :func:`missionctl.protocol.encode` and ``tag`` the first 16
bytes of HMAC-SHA256(key, topic | 0x00 | stamp | message). The topic (the Zenoh key the frame
travels on, which names its sender and receiver) is inside the tag, so a frame cannot be moved
from one agent's key to another's.

Replays are refused the way MAVLink 2 signing refuses them: a sender's stamps grow strictly
(one sender process per topic), and a receiver accepts on each topic only a stamp newer than the
last it accepted there; the first frame it hears on a topic must be stamped within
:data:`FRESHNESS_S` of its own clock, so that a message recorded long ago is refused by a
receiver that has just started. The machines' clocks must therefore agree within that much (the
base station can serve NTP over the mesh).

A frame that is too short, malformed or whose tag does not match is a stranger's
(``unauthenticated``); one with a stamp not newer than the last, or stale, is ``replayed``. Both
are dropped and counted, never raised.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
import threading
import time
from collections.abc import Callable

from missionctl.errors import TransportError
from missionctl.keys import key_from_text

__all__ = ["FRESHNESS_S", "MIN_KEY_CHARS", "Authenticator", "mission_key"]

#: How far from the receiver's clock the first frame heard on a topic may be stamped [s].
FRESHNESS_S = 60.0
#: The shortest mission key accepted, in characters.
MIN_KEY_CHARS = 16
_MAGIC = 0xA5
_HEADER = struct.Struct(">BQ")
_TAG_BYTES = 16
#: Bytes a frame adds to the message it carries.
OVERHEAD = _HEADER.size + _TAG_BYTES


def mission_key(variable: str, environ: dict[str, str] | None = None) -> bytes:
    """The mission key from the environment variable ``variable`` (32 bytes).

    Raises :class:`TransportError` naming the variable when it is unset or too short; the key
    itself is never shown.
    """
    secret = (os.environ if environ is None else environ).get(variable, "").strip()
    if len(secret) < MIN_KEY_CHARS:
        state = "is not set" if not secret else f"holds fewer than {MIN_KEY_CHARS} characters"
        raise TransportError(
            f"comms.zenoh.key_env: ${variable} {state}: every process of the mission needs the "
            "same mission key (64 hex digits, or a long passphrase); or set comms.zenoh.security "
            "to tls or none"
        )
    return key_from_text(secret)


class Authenticator:
    """Seals frames this process sends and opens (verifies) frames it receives.

    ``wall_us`` is the clock (microseconds since the epoch); a test may give its own.
    """

    def __init__(self, key: bytes, *, wall_us: Callable[[], int] | None = None) -> None:
        self._key = key
        self._wall_us = wall_us or (lambda: time.time_ns() // 1000)
        self._last_sent = 0
        self._heard: dict[str, int] = {}
        self._lock = threading.Lock()
        self.unauthenticated = 0
        """Frames dropped because they were not sealed with the mission key."""
        self.replayed = 0
        """Frames dropped because their stamp was not newer than the last, or stale."""

    def _tag(self, topic: str, header: bytes, message: bytes) -> bytes:
        mac = hmac.new(self._key, topic.encode("utf-8") + b"\x00" + header, hashlib.sha256)
        mac.update(message)
        return mac.digest()[:_TAG_BYTES]

    def seal(self, topic: str, message: bytes) -> bytes:
        """The frame that carries ``message`` on ``topic``."""
        with self._lock:  # stamps grow strictly even when threads send at once
            stamp = max(self._wall_us(), self._last_sent + 1)
            self._last_sent = stamp
        header = _HEADER.pack(_MAGIC, stamp)
        return header + message + self._tag(topic, header, message)

    def open(self, topic: str, frame: bytes) -> bytes | None:
        """The message a frame received on ``topic`` carries, or None (dropped and counted)."""
        if len(frame) < OVERHEAD + 1 or frame[0] != _MAGIC:
            self.unauthenticated += 1
            return None
        header = frame[: _HEADER.size]
        message, tag = frame[_HEADER.size : -_TAG_BYTES], frame[-_TAG_BYTES:]
        if not hmac.compare_digest(tag, self._tag(topic, header, message)):
            self.unauthenticated += 1
            return None
        _, stamp = _HEADER.unpack(header)
        last = self._heard.get(topic)
        if last is None:
            fresh = abs(stamp - self._wall_us()) <= FRESHNESS_S * 1e6
        else:
            fresh = stamp > last
        if not fresh:
            self.replayed += 1
            return None
        self._heard[topic] = stamp
        return message
