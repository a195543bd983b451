"""MAVLink 2 signing: the signature is checked before its timestamp is believed, and a mission's
signing settings are kept (a named variable that is unset, or require_signing without a key,
refuses to fly instead of flying unsigned)."""

from __future__ import annotations

import pytest

from missionctl.errors import MissionError
from missionctl.mavlink.codec import (
    check_signature_first,
    common,
    mission_signing_key,
    signing_key_from_text,
)

KEY, WRONG = bytes(range(32)), bytes(32)


class _Sink:
    data = b""

    def write(self, buf: bytes) -> None:
        self.data = bytes(buf)


def _signed(key: bytes, timestamp: int) -> bytes:
    mav = common().MAVLink(_Sink(), srcSystem=1, srcComponent=1)
    mav.signing.secret_key, mav.signing.sign_outgoing = key, True
    mav.signing.link_id, mav.signing.timestamp = 0, timestamp
    mav.send(mav.heartbeat_encode(2, 12, 1, 0, 3))
    return bytes(mav.file.data)


def _receiver(fixed: bool) -> object:
    mav = common().MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    mav.signing.secret_key = KEY
    if fixed:
        check_signature_first(mav)
    return mav


def _types(mav: object, data: bytes) -> list[str]:
    return [m.get_type() for m in mav.parse_buffer(data) or []]  # type: ignore[attr-defined]


@pytest.mark.parametrize("fixed", [False, True], ids=["pymavlink", "checked first"])
def test_a_forged_timestamp_blocks_the_stream_only_in_plain_pymavlink(fixed: bool) -> None:
    rx = _receiver(fixed)
    assert _types(rx, _signed(KEY, 1000)) == ["HEARTBEAT"]
    # A junk signature on the vehicle's stream (link 0, system 1, component 1) at 2^48 - 2.
    assert _types(rx, _signed(WRONG, 2**48 - 2)) == ["BAD_DATA"]
    genuine = _types(rx, _signed(KEY, 1002))
    # pymavlink 2.4.50 stored the forged timestamp: every genuine packet is now "old". If a
    # pymavlink release fixes that, the first case fails and the wrapper may go.
    assert genuine == (["HEARTBEAT"] if fixed else ["BAD_DATA"])


def test_replays_are_still_refused() -> None:
    rx = _receiver(True)
    packet = _signed(KEY, 5000)
    assert _types(rx, packet) == ["HEARTBEAT"]
    assert _types(rx, packet) == ["BAD_DATA"]


def test_a_named_signing_variable_must_be_set(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("TEST_SIGNING_KEY", raising=False)
    with pytest.raises(MissionError) as err:
        mission_signing_key("TEST_SIGNING_KEY", where="m.yaml: ")
    assert str(err.value) == (
        "m.yaml: mavlink.signing_key_env names $TEST_SIGNING_KEY, which is not set: refusing "
        "to fly unsigned (set it, or remove signing_key_env)"
    )
    monkeypatch.setenv("TEST_SIGNING_KEY", "a passphrase")
    assert mission_signing_key("TEST_SIGNING_KEY") == signing_key_from_text("a passphrase")


def test_require_signing_needs_a_key(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("MISSIONCTL_MAVLINK_KEY", raising=False)
    assert mission_signing_key(None) is None  # unsigned, as the mission allows
    with pytest.raises(MissionError, match=r"^mavlink.require_signing is true, but no signing"):
        mission_signing_key(None, require_signing=True)
    monkeypatch.setenv("MISSIONCTL_MAVLINK_KEY", "x" * 64)
    assert mission_signing_key(None, require_signing=True) == signing_key_from_text("x" * 64)
