"""A fleet of emulated PX4 vehicles on loopback, in-process: ``start_fleet``."""

from __future__ import annotations

import socket
from collections.abc import Sequence
from types import TracebackType
from typing import Protocol

from missionctl.emulator.faults import FaultPlan
from missionctl.emulator.server import VehicleServer
from missionctl.emulator.vehicle import Px4Params
from missionctl.errors import MissionError
from missionctl.spec.model import Mission, Vec3
from missionctl.vehicles.px4.clock import ScaledClock
from missionctl.vehicles.px4.frames import LocalFrame

__all__ = [
    "EmulatorFleet",
    "FreeSpace",
    "free_udp_ports",
    "link_port",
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
) -> EmulatorFleet:
    """Start ``n`` emulated PX4 vehicles, instance i with system id ``system_ids[i]`` or i + 1.

    Instance i sends to ``host:gcs_ports[i]`` (default 14540 + i) from ``vehicle_ports[i]``
    (default 0, any free port; ``missionctl emulate`` uses PX4's 14580 + i). ``spawns_enu_m`` puts
    each vehicle's local origin in the world map for collisions (default: 2 m apart along x).
    Pass the dispatcher's ``clock`` (or the same ``time_scale``) so both sides agree on time.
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
                )
            )
    except OSError:
        for server in servers:
            server.stop()
        raise
    for server in servers:
        server.start()
    return EmulatorFleet(servers, clock, host)


def link_port(url: str) -> tuple[str, int]:
    """(host, port) of a ``udpin:HOST:PORT`` / ``udp:HOST:PORT`` link URL; raises ValueError."""
    scheme, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if scheme not in ("udpin", "udp") or not host or not port.isdigit():
        raise ValueError(url)
    return host, int(port)


def start_for_mission(
    mission: Mission,
    *,
    map: FreeSpace | None = None,
    faults: FaultPlan | None = None,
    time_scale: float = 1.0,
    clock: ScaledClock | None = None,
    seed: int = 0,
    signing_key: bytes | None = None,
) -> EmulatorFleet:
    """One emulated PX4 per agent, for a rehearsal of ``mission`` (``run --px4 --emulate``).

    Vehicle i (the agent's ``system_id``, default i + 1, as
    :func:`missionctl.vehicles.px4.connect_fleet` assumes) starts
    at the agent's ``start_m`` and sends to the port of the agent's ``link:`` on 127.0.0.1 (a
    ``udpin:0.0.0.0:P`` link listens there too).
    """
    ports: list[int] = []
    for agent in mission.agents:
        try:
            _, port = link_port(agent.link or "")
        except ValueError:
            raise MissionError(
                f"agents.{agent.name}.link: the emulator needs a 'udpin:HOST:PORT' link, "
                f"not {agent.link!r}"
            ) from None
        ports.append(port)
    return start_fleet(
        len(mission.agents),
        map=map,
        faults=faults,
        time_scale=time_scale,
        clock=clock,
        spawns_enu_m=[a.start_m for a in mission.agents],
        gcs_ports=ports,
        seed=seed,
        signing_key=signing_key,
        system_ids=[a.system_id or i + 1 for i, a in enumerate(mission.agents)],
    )
