"""One MAVLink connection to one PX4: GCS heartbeat, a reader thread, and the latest state.

Only messages from the expected system id and its autopilot component count, and a heartbeat
counts only if it says MAV_AUTOPILOT_PX4: on a shared network anything else is somebody else's
vehicle (or a GCS). All times are in the given clock's seconds.

pymavlink connections are not thread-safe: a ``udpin`` connection adds every new sender address
to a set in ``recv`` while ``write`` iterates that set, and both sides share the codec's sequence,
parse buffer and signing state. So every call into the connection, reads and writes, goes
through one lock (:attr:`Px4Link._io`); the reader waits for data *outside* it, so a send never
waits for a read timeout. An exception on one of the link's threads (or of a listener or
service running there) does not kill the thread or print a traceback: the first one is kept in
:attr:`Px4Link.failure`, which the vehicle reports as its fault.
"""

from __future__ import annotations

import contextlib
import errno
import socket
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from missionctl.errors import DispatchError, MissionError
from missionctl.mavlink import (
    LandedState,
    MavAutopilot,
    MavComponent,
    MavState,
    MavType,
    ScaledClock,
    parse_link,
)
from missionctl.mavlink.codec import check_signature_first, mavutil
from missionctl.vehicles.px4.peer import UdpPeer

__all__ = ["LinkState", "LocalPosition", "Px4Link", "check_port_free"]

#: Messages taken from the connection per turn of the lock, so a flood cannot starve the senders.
_READ_BATCH = 32


@dataclass(frozen=True)
class LocalPosition:
    """One LOCAL_POSITION_NED sample (local NED metres and m/s) and when it arrived."""

    time_boot_ms: int
    position_ned_m: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    received_s: float


@dataclass
class LinkState:
    """What the link has heard from the vehicle so far; read under :attr:`Px4Link.lock`."""

    heartbeat_s: float | None = None
    base_mode: int = 0
    custom_mode: int = 0
    system_status: int = 0
    position: LocalPosition | None = None
    positions_received: int = 0
    home_ned_m: tuple[float, float, float] | None = None
    home_received_s: float | None = None
    landed_state: LandedState | int | None = None
    rebooted: bool = False
    battery_fraction: float | None = None
    """Remaining charge 0..1 (BATTERY_STATUS or SYS_STATUS ``battery_remaining``; -1: unknown)."""
    boot_ms: int | None = None
    """The newest boot time the vehicle reported (SYSTEM_TIME, LOCAL_POSITION_NED) [ms]."""
    other_systems: frozenset[int] = frozenset()


def check_port_free(url: str) -> None:
    """Refuse a ``udpin`` port another process holds.

    pymavlink binds with SO_REUSEADDR, so a second bind "succeeds" and the two processes then
    steal each other's datagrams: two missions (or a mission and a GCS) on one port fly
    neither. A trial bind without the option tells.
    """
    try:
        link = parse_link(url)
    except MissionError:
        return  # not ours to judge here: opening the link says what is wrong
    if not link.is_udp_listen:
        return
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        probe.bind((link.host, link.port))
    except OSError as exc:
        if exc.errno == errno.EADDRINUSE:
            raise DispatchError(
                f"cannot listen on {url!r}: UDP port {link.port} is already in use by another "
                "process (another missionctl run, MAVSDK or a GCS?)"
            ) from None
    finally:
        probe.close()


class Px4Link:
    """A pymavlink connection to the PX4 with ``system_id``, with its own reader and GCS heartbeat.

    ``on_message(msg, now_s)`` callbacks run on the reader thread for every accepted message.
    """

    def __init__(
        self,
        url: str,
        *,
        system_id: int,
        clock: ScaledClock,
        signing_key: bytes | None = None,
        source_system: int = 255,
        source_component: int = MavComponent.MISSIONPLANNER,
    ) -> None:
        self.url = url
        self.system_id = system_id
        self.clock = clock
        self.source_system = source_system
        self.lock = threading.RLock()
        self.state = LinkState()
        self.statustexts: deque[tuple[float, int, str]] = deque(maxlen=50)
        self.failure: str | None = None
        """The first exception on one of this link's threads (``name: repr``), or None."""
        self._io = threading.Lock()
        self._stop = threading.Event()
        self._listeners: list[Callable[[Any, float], None]] = []
        self._services: list[Callable[[float], None]] = []
        try:
            link = parse_link(url)
        except MissionError as exc:
            raise DispatchError(str(exc)) from None
        device, options = link.pymavlink_args()
        check_port_free(url)
        try:
            self._conn = mavutil().mavlink_connection(
                device,
                source_system=source_system,
                source_component=source_component,
                dialect="common",
                **options,
            )
        except (OSError, ValueError) as exc:
            raise DispatchError(f"cannot open MAVLink link {url!r}: {exc}") from None
        if signing_key is not None:
            # The key itself is never logged or put in a message.
            self._conn.setup_signing(signing_key, sign_outgoing=True)
            check_signature_first(self._conn.mav)
        self.signed = signing_key is not None
        self.udp_peer = UdpPeer(self._conn) if link.is_udp_listen else None
        """The one address a udpin link talks to (locked at the first valid heartbeat)."""
        self._threads = [
            threading.Thread(
                target=self.guarded(self._read), name=f"px4-read-{system_id}", daemon=True
            ),
            threading.Thread(
                target=self.guarded(self._housekeep), name=f"px4-gcs-{system_id}", daemon=True
            ),
        ]
        for thread in self._threads:
            thread.start()

    # -- API ------------------------------------------------------------------------------------
    @property
    def mav(self) -> Any:
        """The pymavlink MAVLink codec; call its ``*_send`` methods through :meth:`send`."""
        return self._conn.mav

    def send(self, name: str, *args: Any) -> None:
        """Call ``mav.<name>_send(*args)`` under the connection's lock (see the module doc)."""
        # A UDP send can fail while the network is down; the retries and monitors cope.
        with self._io, contextlib.suppress(OSError):
            getattr(self._conn.mav, f"{name}_send")(*args)

    def record_failure(self, where: str, exc: BaseException) -> None:
        """Keep the first exception of a background thread as :attr:`failure`."""
        with self.lock:
            if self.failure is None:
                self.failure = f"{where}: {exc!r}"

    def guarded(self, body: Callable[[], None]) -> Callable[[], None]:
        """``body`` as a thread target that records an exception instead of printing it."""

        def run() -> None:
            try:
                body()
            except Exception as exc:  # any bug must reach fault(), not a traceback on stderr
                self.record_failure(threading.current_thread().name, exc)

        return run

    def add_listener(self, fn: Callable[[Any, float], None]) -> None:
        self._listeners.append(fn)

    def add_service(self, fn: Callable[[float], None]) -> None:
        """``fn(now_s)`` runs on the housekeeping thread at about 20 Hz (retries, monitors)."""
        self._services.append(fn)

    def heartbeat_age_s(self) -> float:
        with self.lock:
            hb = self.state.heartbeat_s
        return float("inf") if hb is None else self.clock.now_s() - hb

    def close(self) -> None:
        self._stop.set()
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=2.0)
        with self._io:
            self._conn.close()

    # -- threads --------------------------------------------------------------------------------
    def _read(self) -> None:
        # A member of an elastic clock: the link-loss timer measures this thread's silence.
        with self.clock.member():
            while not self._stop.is_set():
                self.clock.now_s()  # check in, even while the vehicle is silent
                try:
                    # Wait outside the lock, so that the senders are never held up by a read.
                    self._conn.select(min(0.05, 0.05 / self.clock.time_scale))
                except (OSError, ValueError):
                    if self._stop.is_set():
                        return
                    self._clock_wait(0.05)  # a socket in trouble must not spin the CPU
                    continue
                for msg, address in self._take():
                    self._dispatch(msg, address)

    def _take(self) -> list[tuple[Any, tuple[str, int] | None]]:
        """Up to ``_READ_BATCH`` parsed messages and their senders, under the connection's lock."""
        if self.udp_peer is not None:
            with self._io:
                try:
                    return list(self.udp_peer.read(_READ_BATCH))
                except OSError:
                    return []  # a closed socket: the next turn decides
        msgs: list[tuple[Any, tuple[str, int] | None]] = []
        with self._io:
            while len(msgs) < _READ_BATCH:
                try:
                    msg = self._conn.recv_match(blocking=False)
                except (OSError, ValueError, TypeError):
                    break  # a closed socket or a malformed packet: the next turn decides
                if msg is None:
                    break
                msgs.append((msg, None))
        return msgs

    def _dispatch(self, msg: Any, address: tuple[str, int] | None = None) -> None:
        if msg.get_type() == "BAD_DATA":
            return
        now = self.clock.now_s()
        px4_heartbeat = msg.get_type() == "HEARTBEAT" and msg.autopilot == MavAutopilot.PX4
        if msg.get_srcSystem() != self.system_id:
            if px4_heartbeat:
                with self.lock:
                    self.state.other_systems |= {msg.get_srcSystem()}
            return
        if msg.get_srcComponent() != MavComponent.AUTOPILOT1:
            return
        peer = self.udp_peer
        if peer is not None and peer.peer is None:
            if not px4_heartbeat or address is None:
                return  # nothing counts, and nothing is answered, before the vehicle's heartbeat
            with self._io:
                peer.lock(address)
        self._update(msg, now)
        for fn in list(self._listeners):
            # One failing listener must not blind the others (or stop the reader).
            try:
                fn(msg, now)
            except Exception as exc:
                self.record_failure(f"{threading.current_thread().name} ({msg.get_type()})", exc)

    def _update(self, msg: Any, now_s: float) -> None:
        kind = msg.get_type()
        with self.lock:
            st = self.state
            if kind == "HEARTBEAT":
                if msg.autopilot != MavAutopilot.PX4:
                    return
                st.heartbeat_s = now_s
                st.base_mode, st.custom_mode = msg.base_mode, msg.custom_mode
                st.system_status = msg.system_status
            elif kind in ("BATTERY_STATUS", "SYS_STATUS"):
                if 0 <= msg.battery_remaining <= 100:
                    st.battery_fraction = msg.battery_remaining / 100.0
            elif kind == "SYSTEM_TIME":
                self._boot_clock(st, msg.time_boot_ms)
            elif kind == "LOCAL_POSITION_NED":
                self._boot_clock(st, msg.time_boot_ms)
                st.position = LocalPosition(
                    msg.time_boot_ms, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz), now_s
                )
                st.positions_received += 1
            elif kind == "HOME_POSITION":
                st.home_ned_m = (msg.x, msg.y, msg.z)
                st.home_received_s = now_s
            elif kind == "EXTENDED_SYS_STATE":
                st.landed_state = msg.landed_state
            elif kind == "STATUSTEXT":
                text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
                self.statustexts.append((now_s, msg.severity, text))

    @staticmethod
    def _boot_clock(st: LinkState, time_boot_ms: int) -> None:
        # The boot clock went back: the autopilot restarted. SYSTEM_TIME (1 Hz) says so before
        # the estimator is up again; LOCAL_POSITION_NED (30 Hz) as soon as it is.
        if st.boot_ms is not None and time_boot_ms + 1000 < st.boot_ms:
            st.rebooted = True
        st.boot_ms = time_boot_ms

    def _housekeep(self) -> None:
        next_heartbeat = 0.0
        while not self._clock_wait(0.05):
            now = self.clock.now_s()
            if now >= next_heartbeat:
                next_heartbeat = now + 1.0
                self.send("heartbeat", MavType.GCS, MavAutopilot.INVALID, 0, 0, MavState.ACTIVE)
            for fn in list(self._services):
                try:
                    fn(now)
                except Exception as exc:  # the GCS heartbeat and the other services go on
                    self.record_failure(threading.current_thread().name, exc)

    def _clock_wait(self, dt_s: float) -> bool:
        return self.clock.wait(self._stop, dt_s)
