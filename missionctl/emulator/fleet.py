"""A fleet of emulated PX4 vehicles on loopback, in-process: ``start_fleet``."""

from __future__ import annotations

import signal
import socket
import threading
from collections.abc import Callable, Sequence
from types import TracebackType
from typing import Protocol

from missionctl.emulator.faults import FaultPlan
from missionctl.emulator.params import Profile
from missionctl.emulator.server import VehicleServer
from missionctl.emulator.vehicle import Px4Params
from missionctl.errors import MissionError
from missionctl.mavlink import LocalFrame, ScaledClock, parse_link
from missionctl.spec.model import Mission, Vec3

__all__ = [
    "EmulatorFleet",
    "FreeSpace",
    "free_udp_ports",
    "serve_until_stopped",
    "start_fleet",
    "start_for_mission",
]

_OCCUPIED, _OUTSIDE = 1, -1
GCS_BASE_PORT = 14540
VEHICLE_BASE_PORT = 14580


def free_udp_ports(n: int, host: str = "127.0.0.1") -> list[int]:
    """``n`` UDP ports free right now on ``host`` (for tests and rehearsals that run in parallel).

    All are held open together while choosing, so they are distinct.
    """
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind((host, 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


class FreeSpace(Protocol):
    """Anything that says whether a world point is free, such as ``missionctl.maps.VoxelMap``."""

    def is_free(self, point: Vec3) -> bool: ...


class _Obstacle:
    """Local NED point -> True if it is in rock, through the vehicle's own frame and the map."""

    def __init__(self, world: FreeSpace, frame: LocalFrame) -> None:
        self.world = world
        self.frame = frame
        # A VoxelMap also knows "unknown": only occupied voxels (and outside the map) are rock.
        self._state_at = getattr(world, "state_at", None)

    def __call__(self, ned: Vec3) -> bool:
        p = self.frame.to_enu(ned)
        if self._state_at is not None:
            return int(self._state_at(p)) in (_OCCUPIED, _OUTSIDE)
        return not self.world.is_free(p)


class EmulatorFleet:
    """Running emulated vehicles; a context manager that stops them on exit."""

    def __init__(self, servers: list[VehicleServer], clock: ScaledClock, host: str) -> None:
        self.servers = servers
        self.clock = clock
        self.host = host

    @property
    def urls(self) -> list[str]:
        """The dispatcher URL of each vehicle: ``udpin:HOST:GCS_PORT``."""
        return [f"udpin:{self.host}:{s.gcs_address[1]}" for s in self.servers]

    def endpoints(self) -> list[dict[str, object]]:
        """Each vehicle's system id, listen and send addresses, dispatcher URL and spawn point."""
        return [
            {
                "system_id": s.system_id,
                "listens": f"{s.bound_address[0]}:{s.bound_address[1]}",
                "sends_to": f"{s.gcs_address[0]}:{s.gcs_address[1]}",
                "dispatcher_url": url,
                "spawn_enu_m": list(s.spawn_enu_m),
            }
            for s, url in zip(self.servers, self.urls, strict=True)
        ]

    def errors(self) -> list[str]:
        """Every vehicle's errors so far (a message it could not handle, a crash), oldest first."""
        return [e for s in self.servers for e in s.errors]

    def vehicle(self, index: int) -> VehicleServer:
        """The server of instance ``index`` (system id ``index + 1``)."""
        return self.servers[index]

    def stop(self) -> None:
        for server in self.servers:
            server.stop()

    def __enter__(self) -> EmulatorFleet:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


def start_fleet(
    n: int,
    *,
    map: FreeSpace | None = None,
    faults: FaultPlan | None = None,
    time_scale: float = 1.0,
    clock: ScaledClock | None = None,
    spawns_enu_m: Sequence[Vec3] | None = None,
    gcs_ports: Sequence[int] | None = None,
    vehicle_ports: Sequence[int] | None = None,
    host: str = "127.0.0.1",
    params: Px4Params | None = None,
    seed: int = 0,
    signing_key: bytes | None = None,
    system_ids: Sequence[int] | None = None,
    on_error: Callable[[str], None] | None = None,
    profile: Profile = "gps-denied",
) -> EmulatorFleet:
    """Start ``n`` emulated PX4 vehicles, instance i with system id ``system_ids[i]`` or i + 1.

    Instance i sends to ``host:gcs_ports[i]`` (default 14540 + i) from ``vehicle_ports[i]``
    (default 0, any free port; ``missionctl emulate`` uses PX4's 14580 + i). ``spawns_enu_m`` puts
    each vehicle's local origin in the world map for collisions (default: 2 m apart along x).
    Pass the dispatcher's ``clock`` (or the same ``time_scale``) so both sides agree on time.
    ``profile`` is ``"gps-denied"`` (a local position only, as in a mine) or ``"gps"``.
    """
    if n < 1:
        raise ValueError(f"a fleet needs at least one vehicle, not {n}")
    clock = clock or ScaledClock(time_scale)
    plan = faults or FaultPlan()
    servers: list[VehicleServer] = []
    try:
        for i in range(n):
            spawn = spawns_enu_m[i] if spawns_enu_m is not None else (2.0 * i, 0.0, 0.0)
            obstacle = _Obstacle(map, LocalFrame(spawn)) if map is not None else None
            gcs_port = gcs_ports[i] if gcs_ports is not None else GCS_BASE_PORT + i
            own_port = vehicle_ports[i] if vehicle_ports is not None else 0
            sysid = system_ids[i] if system_ids is not None else i + 1
            servers.append(
                VehicleServer(
                    system_id=sysid,
                    gcs_address=(host, gcs_port),
                    bind_address=(host, own_port),
                    clock=clock,
                    params=params,
                    faults=plan.for_vehicle(sysid),
                    seed=plan.seed + seed,
                    obstacle=obstacle,
                    signing_key=signing_key,
                    spawn_enu_m=spawn,
                    on_error=on_error,
                    profile=profile,
                )
            )
    except OSError:
        for server in servers:
            server.stop()
        raise
    for server in servers:
        server.start()
    return EmulatorFleet(servers, clock, host)


def start_for_mission(
    mission: Mission,
    *,
    map: FreeSpace | None = None,
    faults: FaultPlan | None = None,
    time_scale: float = 1.0,
    clock: ScaledClock | None = None,
    seed: int = 0,
    signing_key: bytes | None = None,
    count: int | None = None,
    vehicle_ports: Sequence[int] | None = None,
    on_error: Callable[[str], None] | None = None,
    profile: Profile = "gps-denied",
    params: Px4Params | None = None,
) -> EmulatorFleet:
    """One emulated PX4 per agent (the first ``count``), for a rehearsal of ``mission``.

    This is what ``run --px4 --emulate`` and ``emulate --mission`` start. Vehicle i has the
    agent's ``system_id`` (default i + 1, as :func:`missionctl.vehicles.px4.connect_fleet`
    assumes), starts at the agent's ``start_m`` and sends to the agent's ``udpin:HOST:PORT``
    link (``0.0.0.0`` is reached on 127.0.0.1). ``vehicle_ports`` are the ports the vehicles
    listen on (default: any free one). ``on_error(text)`` hears each vehicle error at once;
    ``profile`` and ``params`` (PX4's defaults if None) as for :func:`start_fleet`.
    """
    agents = mission.agents if count is None else mission.agents[:count]
    ports: list[int] = []
    hosts: set[str] = set()
    for agent in agents:
        where = f"agents.{agent.name}.link"
        link = parse_link(agent.link, where) if agent.link else None
        if link is None or not link.is_udp_listen:
            raise MissionError(
                f"{where}: the emulator needs a 'udpin:HOST:PORT' link, not {agent.link!r}"
            )
        ports.append(link.port)
        hosts.add("127.0.0.1" if link.host in ("0.0.0.0", "localhost") else link.host)
    if len(hosts) > 1:
        # One emulator process sends from one address; a dispatcher elsewhere is a real fleet.
        raise MissionError(f"the emulator sends to one host, and the links name {sorted(hosts)}")
    return start_fleet(
        len(agents),
        map=map,
        faults=faults,
        time_scale=time_scale,
        clock=clock,
        spawns_enu_m=[a.start_m for a in agents],
        gcs_ports=ports,
        vehicle_ports=vehicle_ports,
        host=hosts.pop() if hosts else "127.0.0.1",
        seed=seed,
        signing_key=signing_key,
        system_ids=[a.system_id or i + 1 for i, a in enumerate(agents)],
        on_error=on_error,
        profile=profile,
        params=params,
    )


def serve_until_stopped(fleet: EmulatorFleet) -> None:
    """Serve until SIGINT (KeyboardInterrupt) or SIGTERM, then stop the fleet."""
    stop = threading.Event()
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        fleet.stop()
