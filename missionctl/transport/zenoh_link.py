"""The Zenoh transport: the coordinator and each agent in its own process, on its own machine.

Every message travels on its own Zenoh key, one per message kind and per agent, under the
mission's prefix (``missionctl/<mission>`` unless ``comms.zenoh.prefix`` says otherwise)::

    <prefix>/announce, <prefix>/beacon            coordinator -> every agent
    <prefix>/announce/<agent>                     coordinator -> one agent (a whole pool)
    <prefix>/{award,cancel,command,welcome}/<agent> coordinator -> one agent
    <prefix>/{join,bid,started,finished,heartbeat}/<agent>  agent -> coordinator

The payload is the message's own compact encoding (:func:`missionctl.protocol.encode`), sealed
by :class:`~missionctl.transport.auth.Authenticator` under ``security: hmac``. Zenoh delivers on
its own threads; an endpoint queues what arrives and hands it over on its owner's thread in
:meth:`~missionctl.transport.base.Endpoint.poll` (so the agent and the coordinator never run on
two threads at once). A message whose frame does not open, that does not decode, or that names
another sender than its key is dropped and counted.

The Zenoh session is configured from ``comms.zenoh`` (mode, locators, multicast scouting) over
an optional Zenoh configuration file, which reaches every other Zenoh setting (TLS, lease,
buffers). Messages go out at once (``express``), reliable where the link is, and dropped rather
than queued without end when a link is congested: the protocol is built for loss.
"""

from __future__ import annotations

import contextlib
import json
import re
import threading
import time
from collections import Counter, deque
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from missionctl.errors import TransportError
from missionctl.protocol import (
    COORDINATOR,
    Announce,
    Award,
    Beacon,
    Bid,
    Cancel,
    Command,
    Finished,
    Heartbeat,
    Join,
    Message,
    Started,
    Welcome,
    encode,
)
from missionctl.spec.model import ZenohSettings
from missionctl.transport.auth import Authenticator, mission_key
from missionctl.transport.base import BROADCAST, Endpoint, Transport

if TYPE_CHECKING:
    import zenoh

__all__ = ["ZenohTransport", "key_prefix", "zenoh_config"]

_KIND: dict[type, str] = {
    Announce: "announce",
    Beacon: "beacon",
    Award: "award",
    Cancel: "cancel",
    Command: "command",
    Welcome: "welcome",
    Join: "join",
    Bid: "bid",
    Started: "started",
    Finished: "finished",
    Heartbeat: "heartbeat",
}
BROADCAST_KINDS = ("announce", "beacon")
TO_AGENT_KINDS = ("award", "cancel", "command", "welcome")
FROM_AGENT_KINDS = ("join", "bid", "started", "finished", "heartbeat")
#: The default locator of a mission that says none: one machine, loopback.
DEFAULT_LOCATOR = "tcp/127.0.0.1:7447"
_CHUNK = re.compile(r"^[A-Za-z0-9_.~+-]+$")
#: Wall seconds without a message from the other side after which an endpoint is out of contact,
#: until its owner sets its own (an agent: the heartbeat timeout at the mission's time scale).
_DEFAULT_CONTACT_S = 5.0


def key_prefix(settings: ZenohSettings, mission_name: str) -> str:
    """The key prefix of a mission's messages (``missionctl/<name>`` by default)."""
    if settings.prefix is not None:
        return settings.prefix
    if not _CHUNK.match(mission_name):
        raise TransportError(
            f"mission name '{mission_name}' cannot be part of a Zenoh key (letters, digits and "
            "_ . ~ + - only): rename the mission or set comms.zenoh.prefix"
        )
    return f"missionctl/{mission_name}"


def _check_chunk(name: str) -> str:
    if not _CHUNK.match(name):
        raise TransportError(
            f"agent name '{name}' cannot be part of a Zenoh key (letters, digits and _ . ~ + - "
            "only): rename the agent"
        )
    return name


def zenoh_config(
    settings: ZenohSettings,
    *,
    coordinator: bool,
    listen: Iterable[str] | None = None,
    connect: Iterable[str] | None = None,
    config_file: Path | None = None,
) -> zenoh.Config:
    """The Zenoh configuration of one process of the mission.

    Read ``config_file`` (default ``comms.zenoh.config_file``), then apply over it the mode, the
    multicast scouting and the locators: ``listen``/``connect`` (a command line's), else the
    side's ``comms.zenoh.coordinator`` or ``agents``, else the file's own, else the default
    (the coordinator listens on :data:`DEFAULT_LOCATOR`, an agent connects to it). An agent that
    is given no listen locator listens on none (it needs none in a star around the coordinator).
    """
    import zenoh

    path = config_file if config_file is not None else settings.config_file
    try:
        conf = zenoh.Config.from_file(str(path)) if path is not None else zenoh.Config()
    except (zenoh.ZError, OSError, ValueError) as exc:
        raise TransportError(f"cannot read the Zenoh configuration {path}: {exc}") from None
    side = settings.coordinator if coordinator else settings.agents
    given_listen = tuple(listen) if listen is not None else side.listen
    given_connect = tuple(connect) if connect is not None else side.connect
    from_file = path is not None
    try:
        conf.insert_json5("mode", json.dumps(settings.mode))
        conf.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
        if given_listen:
            conf.insert_json5("listen/endpoints", json.dumps(list(given_listen)))
        elif not from_file or not _has_endpoints(conf, "listen/endpoints"):
            default = [DEFAULT_LOCATOR] if coordinator else []
            conf.insert_json5("listen/endpoints", json.dumps(default))
        if given_connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(given_connect)))
        elif not from_file or not _has_endpoints(conf, "connect/endpoints"):
            default = [] if coordinator else [DEFAULT_LOCATOR]
            conf.insert_json5("connect/endpoints", json.dumps(default))
    except zenoh.ZError as exc:
        raise TransportError(f"Zenoh refuses the configuration: {exc}") from None
    return conf


def _has_endpoints(conf: zenoh.Config, key: str) -> bool:
    value = json.loads(conf.get_json(key))
    if isinstance(value, dict):  # per mode: {"router": [...], "peer": [...]}
        return any(bool(v) for v in value.values())
    return bool(value)


class ZenohEndpoint(Endpoint):
    """One party's end: the coordinator's, or one agent's."""

    def __init__(self, name: str, transport: ZenohTransport) -> None:
        super().__init__(name)
        self._transport = transport
        self._messages: list[Message] = []
        self.contact_timeout_s = _DEFAULT_CONTACT_S
        """Wall seconds without a message from the other side before :meth:`in_contact` is
        false."""
        self._heard_s = -1e18
        self.misaddressed = 0
        """Messages dropped because they named another sender than the key they came on."""

    def send(self, message: Message, to: str) -> None:
        self._transport._send(message, to)

    def set_contact_timeout(self, wall_s: float) -> None:
        self.contact_timeout_s = wall_s

    def dropped(self) -> dict[str, int]:
        auth = self._transport.auth
        return {
            "rejected": self.rejected,
            "unauthenticated": 0 if auth is None else auth.unauthenticated,
            "replayed": 0 if auth is None else auth.replayed,
            "misaddressed": self.misaddressed,
        }

    def in_contact(self) -> bool:
        return time.monotonic() - self._heard_s <= self.contact_timeout_s

    def heard_s_ago(self) -> float:
        """Wall seconds since a message from the other side was accepted."""
        return time.monotonic() - self._heard_s

    def poll(self) -> None:
        transport = self._transport
        while transport._arrived:
            topic, frame = transport._arrived.popleft()
            transport._count_in(topic, len(frame))
            data = frame if transport.auth is None else transport.auth.open(topic, frame)
            if data is None:
                continue
            message = self._decode(data)
            if message is None:
                continue
            if not transport._from_its_sender(topic, message):
                self.misaddressed += 1
                continue
            self._heard_s = time.monotonic()
            if self._handler is not None:
                self._handler(message)
            else:
                self._messages.append(message)

    def receive(self) -> list[Message]:
        self.poll()
        out, self._messages = self._messages, []
        return out


class ZenohTransport(Transport):
    """The transport of one process of a mission spread over machines (see the module).

    Parameters
    ----------
    config:
        The process's Zenoh configuration (:func:`zenoh_config`).
    prefix:
        The mission's key prefix (:func:`key_prefix`).
    party:
        :data:`~missionctl.protocol.COORDINATOR`, or the name of this process's agent.
    agents:
        Every agent of the mission (the coordinator subscribes to their keys).
    key:
        The mission key (``security: hmac``), or None (``tls``, ``none``).
    """

    synchronous = False

    def __init__(
        self,
        config: zenoh.Config,
        *,
        prefix: str,
        party: str,
        agents: Iterable[str],
        key: bytes | None,
    ) -> None:
        import zenoh

        self.prefix = prefix
        self.party = party
        self.agents = tuple(_check_chunk(a) for a in agents)
        if party != COORDINATOR and party not in self.agents:
            raise TransportError(f"no agent '{party}' in this mission")
        self.auth = None if key is None else Authenticator(key)
        self._arrived: deque[tuple[str, bytes]] = deque()
        self.bytes_out: Counter[str] = Counter()
        """Bytes of the frames sent, per message kind."""
        self.bytes_in: Counter[str] = Counter()
        """Bytes of the frames received (before they were checked), per message kind."""
        self._lock = threading.Lock()
        try:
            self.session = zenoh.open(config)
        except zenoh.ZError as exc:
            raise TransportError(f"cannot open the Zenoh session: {exc}") from None
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._subscribers: list[zenoh.Subscriber[None]] = []
        if party == COORDINATOR:
            for kind in FROM_AGENT_KINDS:
                self._subscribe(f"{prefix}/{kind}/*")
        else:
            for kind in BROADCAST_KINDS:
                self._subscribe(f"{prefix}/{kind}")
            self._subscribe(f"{prefix}/announce/{party}")
            for kind in TO_AGENT_KINDS:
                self._subscribe(f"{prefix}/{kind}/{party}")
        self._endpoint = ZenohEndpoint(party, self)

    @classmethod
    def for_mission(
        cls,
        settings: ZenohSettings,
        *,
        mission_name: str,
        party: str,
        agents: Iterable[str],
        listen: Iterable[str] | None = None,
        connect: Iterable[str] | None = None,
        config_file: Path | None = None,
        environ: Mapping[str, str] | None = None,
    ) -> ZenohTransport:
        """The transport of ``party`` in a mission with these ``comms.zenoh`` settings."""
        prefix = key_prefix(settings, mission_name)
        key = None
        if settings.security == "hmac":
            key = mission_key(settings.key_env, dict(environ) if environ is not None else None)
        config = zenoh_config(
            settings,
            coordinator=party == COORDINATOR,
            listen=listen,
            connect=connect,
            config_file=config_file,
        )
        return cls(config, prefix=prefix, party=party, agents=agents, key=key)

    # -- the Transport interface ----------------------------------------------------------------
    def endpoint(self, name: str) -> ZenohEndpoint:
        if name != self.party:
            raise TransportError(f"this process is '{self.party}', not '{name}'")
        return self._endpoint

    @property
    def bytes_sent(self) -> int:
        """Bytes of every frame this process sent or received: for the coordinator, all the
        mission's traffic through the base station."""
        return sum(self.bytes_out.values()) + sum(self.bytes_in.values())

    def close(self) -> None:
        """Leave the network (idempotent)."""
        if not self.session.is_closed():
            self.session.close()

    def __enter__(self) -> ZenohTransport:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- inside ---------------------------------------------------------------------------------
    def _subscribe(self, key: str) -> None:
        def arrive(sample: zenoh.Sample) -> None:
            # On a Zenoh thread: queue, and let the owner's thread do the rest.
            self._arrived.append((str(sample.key_expr), sample.payload.to_bytes()))

        self._subscribers.append(self.session.declare_subscriber(key, arrive))

    def _topic(self, message: Message, to: str) -> str:
        kind = _KIND[type(message)]
        if kind in BROADCAST_KINDS and (kind != "announce" or to == BROADCAST):
            return f"{self.prefix}/{kind}"
        agent = to if self.party == COORDINATOR else self.party
        return f"{self.prefix}/{kind}/{agent}"

    def _send(self, message: Message, to: str) -> None:
        import zenoh

        if self.party == COORDINATOR and to != BROADCAST and to not in self.agents:
            return
        topic = self._topic(message, to)
        data = encode(message)
        frame = data if self.auth is None else self.auth.seal(topic, data)
        with self._lock:
            publisher = self._publishers.get(topic)
            if publisher is None:
                publisher = self.session.declare_publisher(
                    topic,
                    congestion_control=zenoh.CongestionControl.DROP,
                    express=True,
                )
                self._publishers[topic] = publisher
            self.bytes_out[_KIND[type(message)]] += len(frame)
        with contextlib.suppress(zenoh.ZError):  # the session is closing: a message lost
            publisher.put(frame)

    def _count_in(self, topic: str, size: int) -> None:
        rest = topic[len(self.prefix) + 1 :]
        self.bytes_in[rest.split("/", 1)[0]] += size

    def _from_its_sender(self, topic: str, message: Message) -> bool:
        """Whether the message came on the key of its kind, from the sender the key names."""
        kind = _KIND[type(message)]
        parts = topic[len(self.prefix) + 1 :].split("/")
        if parts[0] != kind:
            return False
        if self.party != COORDINATOR:
            if len(parts) == 1:
                return kind in BROADCAST_KINDS
            return (kind in TO_AGENT_KINDS or kind == "announce") and parts[-1] == self.party
        return (
            isinstance(message, Join | Bid | Started | Finished | Heartbeat)
            and parts[-1] in self.agents
            and message.agent == parts[-1]
        )
