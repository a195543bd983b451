"""Secrets given as text (an environment variable): 32-byte keys, as MAVLink tools derive them.

Both MAVLink 2 signing (:mod:`missionctl.mavlink`) and the mission key that authenticates the
messages between machines (:mod:`missionctl.transport.auth`) take a key this way.
"""

from __future__ import annotations

import hashlib

__all__ = ["key_from_text"]


def key_from_text(secret: str) -> bytes:
    """A 32-byte key: 64 hex digits as given, else the SHA-256 of the text as a passphrase.

    The SHA-256 rule is what QGroundControl and MAVProxy (``signing setup``) use.

    >>> len(key_from_text("correct horse battery staple"))
    32
    >>> key_from_text("00" * 32) == bytes(32)
    True
    """
    text = secret.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()
