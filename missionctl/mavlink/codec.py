"""Lazy pymavlink imports, always MAVLink 2.

pymavlink picks its wire version when first imported, from the ``MAVLINK20`` environment variable,
so it is set here before the import. Nothing else in missionctl imports pymavlink directly, which
keeps ``missionctl --help``, tree building and dry runs free of it.
"""

from __future__ import annotations

import hashlib
import os
from types import ModuleType

__all__ = ["SIGNING_KEY_ENV", "common", "mavutil", "signing_key_from_env", "signing_key_from_text"]

#: Environment variable with the MAVLink 2 signing secret (64 hex digits or a passphrase).
SIGNING_KEY_ENV = "MISSIONCTL_MAVLINK_KEY"


def common() -> ModuleType:
    """The MAVLink 2 ``common`` dialect module (message classes, enums, MAVLink codec)."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink.dialects.v20 import common as dialect

    return dialect


def mavutil() -> ModuleType:
    """``pymavlink.mavutil``, imported with MAVLink 2 selected."""
    os.environ["MAVLINK20"] = "1"
    from pymavlink import mavutil as module

    return module


def signing_key_from_text(secret: str) -> bytes:
    """The 32-byte MAVLink 2 signing key: 64 hex digits as given, else SHA-256 of a passphrase.

    The SHA-256 rule is what QGroundControl and MAVProxy (``signing setup``) use.
    """
    text = secret.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    return hashlib.sha256(text.encode("utf-8")).digest()


def signing_key_from_env(variable: str = SIGNING_KEY_ENV) -> bytes | None:
    """The signing key from the environment variable (``$MISSIONCTL_MAVLINK_KEY``), or None."""
    secret = os.environ.get(variable, "")
    return signing_key_from_text(secret) if secret.strip() else None
