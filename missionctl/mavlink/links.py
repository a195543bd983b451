"""MAVLink link URLs (an agent's ``link:``): the one parser, and what pymavlink opens for each.

The forms are pymavlink's, plus ``serial:`` for a radio or USB link::

    udpin:HOST:PORT      listen on HOST:PORT and answer whoever talks (PX4's offboard link)
    udp:HOST:PORT        the same as udpin
    udpout:HOST:PORT     send to HOST:PORT
    tcp:HOST:PORT        connect to HOST:PORT
    tcpin:HOST:PORT      listen for one TCP connection on HOST:PORT
    serial:DEVICE[:BAUD] a serial device such as /dev/ttyUSB0 (default 57600 baud, a SiK radio's)

The mission schema checks ``link:`` with :data:`LINK_URL_PATTERN` (so ``validate`` reports a bad
URL at its line); ``tests/mavlink/test_links.py`` keeps the schema's copy equal to this one.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

from missionctl.errors import MissionError

__all__ = ["LINK_FORMS", "LINK_URL_PATTERN", "LinkUrl", "parse_link"]

_PORT = r"([1-9][0-9]{0,3}|[1-5][0-9]{4}|6[0-4][0-9]{3}|65[0-4][0-9]{2}|655[0-2][0-9]|6553[0-5])"
#: The grammar of a link URL, as one regular expression (also the mission schema's pattern).
LINK_URL_PATTERN = (
    r"^(?:(udpin|udpout|udp|tcpin|tcp):([A-Za-z0-9][A-Za-z0-9._-]*):" + _PORT + r"|"
    r"serial:(/[^:\s]+)(?::([1-9][0-9]{2,6}))?)$"
)
#: The forms, for messages.
LINK_FORMS = (
    "udpin:HOST:PORT, udp:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
    "or serial:DEVICE[:BAUD]"
)
_RE = re.compile(LINK_URL_PATTERN)
_DEFAULT_BAUD = 57600

Scheme = Literal["udpin", "udp", "udpout", "tcp", "tcpin", "serial"]


@dataclass(frozen=True)
class LinkUrl:
    """A parsed link URL. Network links have ``host`` and ``port``; serial ones ``device``."""

    scheme: Scheme
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = _DEFAULT_BAUD

    @property
    def listens(self) -> bool:
        """True for a link that binds a local port (udpin, udp, tcpin)."""
        return self.scheme in ("udpin", "udp", "tcpin")

    @property
    def is_udp_listen(self) -> bool:
        return self.scheme in ("udpin", "udp")

    def pymavlink_args(self) -> tuple[str, dict[str, int]]:
        """``mavutil.mavlink_connection``'s device string and keyword arguments."""
        if self.scheme == "serial":
            return self.device, {"baud": self.baud}
        return f"{self.scheme}:{self.host}:{self.port}", {}

    def __str__(self) -> str:
        if self.scheme == "serial":
            return f"serial:{self.device}:{self.baud}"
        return f"{self.scheme}:{self.host}:{self.port}"


def parse_link(url: str, where: str = "link") -> LinkUrl:
    """Parse ``url``; a :class:`MissionError` naming ``where`` and what is wrong otherwise.

    >>> parse_link("udpin:127.0.0.1:14540").port
    14540
    >>> parse_link("serial:/dev/ttyUSB0").baud
    57600
    """
    match = _RE.fullmatch(url) if isinstance(url, str) else None
    if match is None:
        raise MissionError(f"{where}: {url!r} is not a MAVLink link URL ({_why(url)})")
    scheme, host, port, device, baud = match.groups()
    if device is not None:
        return LinkUrl("serial", device=device, baud=int(baud) if baud else _DEFAULT_BAUD)
    return LinkUrl(scheme, host=host, port=int(port))  # type: ignore[arg-type]


def _why(url: object) -> str:
    """The first thing wrong with a URL that does not match, in words."""
    if not isinstance(url, str):
        return "not a string"
    scheme, _, rest = url.partition(":")
    if scheme == "serial":
        return "expected serial:DEVICE[:BAUD] with an absolute device path and a numeric baud"
    if scheme not in ("udpin", "udp", "udpout", "tcp", "tcpin"):
        return f"unknown scheme {scheme!r}; expected {LINK_FORMS}"
    host, _, port = rest.rpartition(":")
    if not host:
        return f"expected {scheme}:HOST:PORT"
    if not port.isdigit():
        return f"the port {port!r} is not a number"
    if not 1 <= int(port) <= 65535:
        return f"the port {port} is not in 1-65535"
    return f"the host {host!r} is not a host name or IPv4 address"
