"""Lazy pymavlink imports, always MAVLink 2.

pymavlink picks its wire version when first imported, from the ``MAVLINK20`` environment variable,
so it is set here before the import. Nothing else in missionctl imports pymavlink directly, which
keeps ``missionctl --help``, tree building and dry runs free of it.
"""

from __future__ import annotations

import functools
import hashlib
import os
from types import ModuleType
from typing import Any, ClassVar

from missionctl.keys import key_from_text

__all__ = [
    "SIGNING_KEY_ENV",
    "check_signature_first",
    "common",
    "mavutil",
    "mission_signing_key",
    "protocol_version_message",
    "signing_key_from_env",
    "signing_key_from_text",
]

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
    """The 32-byte MAVLink 2 signing key: 64 hex digits as given, else SHA-256 of a passphrase
    (:func:`missionctl.keys.key_from_text`)."""
    return key_from_text(secret)


def signing_key_from_env(variable: str = SIGNING_KEY_ENV) -> bytes | None:
    """The signing key from the environment variable (``$MISSIONCTL_MAVLINK_KEY``), or None."""
    secret = os.environ.get(variable, "")
    return signing_key_from_text(secret) if secret.strip() else None


def mission_signing_key(
    signing_key_env: str | None, require_signing: bool = False, where: str = ""
) -> bytes | None:
    """The signing key a mission flies with; a :class:`MissionError` when it would fly unsigned
    against its own settings.

    A mission that names ``mavlink.signing_key_env`` needs that variable set: unset, the links
    would silently fly unsigned. One that names none uses ``$MISSIONCTL_MAVLINK_KEY`` if set.
    ``mavlink.require_signing`` refuses to fly with no key at all. ``where`` prefixes the
    message (the mission's file).
    """
    from missionctl.errors import MissionError

    if signing_key_env is not None:
        key = signing_key_from_env(signing_key_env)
        if key is None:
            raise MissionError(
                f"{where}mavlink.signing_key_env names ${signing_key_env}, which is not set: "
                "refusing to fly unsigned (set it, or remove signing_key_env)"
            )
        return key
    key = signing_key_from_env(SIGNING_KEY_ENV)
    if key is None and require_signing:
        raise MissionError(
            f"{where}mavlink.require_signing is true, but no signing key is set "
            f"(${SIGNING_KEY_ENV}, or the variable mavlink.signing_key_env names)"
        )
    return key


def protocol_version_message(mav: Any, version: int = 200) -> Any:
    """A PROTOCOL_VERSION (id 300) for ``mav`` to send: MAVLink 2.0, as PX4 answers it.

    pymavlink 2.4.50's ``common`` dialect lacks this message (MAVLink's common.xml has it), so
    its class is made here, the way pymavlink generates them, and registered so that a
    pymavlink peer decodes it too.
    """
    cls = _protocol_version_class()
    return cls(version, 100, version, [0] * 8, [0] * 8)


@functools.cache
def _protocol_version_class() -> type:
    import struct

    dialect = common()

    class ProtocolVersion(dialect.MAVLink_message):  # type: ignore[name-defined]
        id = 300
        msgname = "PROTOCOL_VERSION"
        fieldnames: ClassVar[list[str]] = [
            "version",
            "min_version",
            "max_version",
            "spec_version_hash",
            "library_version_hash",
        ]
        ordered_fieldnames = fieldnames
        fieldtypes: ClassVar[list[str]] = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
        fielddisplays_by_name: ClassVar[dict[str, str]] = {}
        fieldenums_by_name: ClassVar[dict[str, str]] = {}
        fieldunits_by_name: ClassVar[dict[str, str]] = {}
        native_format = bytearray(b"<HHHBB")
        orders: ClassVar[list[int]] = [0, 1, 2, 3, 4]
        lengths: ClassVar[list[int]] = [1, 1, 1, 8, 8]
        array_lengths: ClassVar[list[int]] = [0, 0, 0, 8, 8]
        # x25 CRC of the message's name and fields, as mavgen computes it.
        crc_extra = 217
        unpacker = struct.Struct("<HHH8B8B")
        instance_field = None
        instance_offset = -1

        def __init__(
            self,
            version: int,
            min_version: int,
            max_version: int,
            spec_version_hash: list[int],
            library_version_hash: list[int],
        ) -> None:
            dialect.MAVLink_message.__init__(self, self.id, self.msgname)
            self._fieldnames = self.fieldnames
            self._instance_field = None
            self._instance_offset = -1
            self.version = version
            self.min_version = min_version
            self.max_version = max_version
            self.spec_version_hash = spec_version_hash
            self.library_version_hash = library_version_hash

        def pack(self, mav: Any, force_mavlink1: bool = False) -> bytes:
            body = self.unpacker.pack(
                self.version,
                self.min_version,
                self.max_version,
                *self.spec_version_hash,
                *self.library_version_hash,
            )
            return bytes(self._pack(mav, self.crc_extra, body, force_mavlink1=force_mavlink1))

    dialect.mavlink_map[300] = ProtocolVersion
    return ProtocolVersion


def check_signature_first(mav: Any) -> None:
    """Make ``mav`` (a pymavlink ``MAVLink`` codec) verify a signature before its timestamp.

    pymavlink 2.4.50's ``check_signature`` stores a packet's timestamp for its stream (link id,
    system, component) before it compares the hash. One forged packet with a junk signature,
    the vehicle's stream key and timestamp 2^48 - 1 then makes every later genuine packet "old":
    the link is cut by a stranger without the key. Here the hash comes first, and only a packet
    that carries the key may move a stream's timestamp (and ours) forward.
    """
    signing = mav.signing
    unpack = mav.mav_sign_unpacker.unpack

    def check(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
        key = signing.secret_key
        if key is None:
            return False
        digest = hashlib.sha256(bytes(key) + bytes(msgbuf[:-6])).digest()[:6]
        if digest != bytes(msgbuf[-6:]):
            return False
        low, high = unpack(msgbuf[-12:-6])
        timestamp = low + (high << 32)
        stream = (msgbuf[-13], src_system, src_component)
        last = signing.stream_timestamps.get(stream)
        if last is not None and timestamp <= last:
            return False  # a replay
        if last is None and timestamp + 6000 * 1000 < signing.timestamp:
            return False  # a new stream more than a minute behind our time
        signing.stream_timestamps[stream] = timestamp
        signing.timestamp = max(signing.timestamp, timestamp)
        return True

    mav.check_signature = check
