"""``px4_session``: everything ``missionctl run --px4 [--emulate]`` needs, in one context manager.

It combines the dispatcher (:mod:`missionctl.vehicles.px4`) and the emulator
(:mod:`missionctl.emulator`), which never import each other, so it sits above both. It yields
the vehicles (agent name -> :class:`Px4Vehicle`), the clock the mission loop must use,
and the loop step; with ``emulate=True`` it first starts one emulated PX4 per agent in-process on
loopback. On exit every link and emulator is closed::

    with px4_session(mission, emulate=args.emulate, voxel_map=grid) as s:
        report = run_mission(s.mission, vehicles=s.vehicles, clock=s.clock)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

from missionctl.mavlink import REHEARSAL_MAX_STEP_S, ScaledClock
from missionctl.mavlink.modes import Profile
from missionctl.spec.model import Mission
from missionctl.vehicles.px4.backend import Px4Tuning
from missionctl.vehicles.px4.fleet import Px4Fleet, connect_fleet
from missionctl.vehicles.px4.fleet import mission_key as _mission_key
from missionctl.vehicles.px4.link import check_port_free

__all__ = ["Px4Session", "px4_session"]


@dataclass(frozen=True)
class Px4Session:
    """What a mission run on PX4 needs: the vehicles, the shared clock and the loop's step."""

    vehicles: Px4Fleet
    clock: ScaledClock
    dt_s: float
    """Wall seconds the mission loop sleeps per step (0.2 s of mission time)."""
    mission: Mission
    """The mission as flown (its links rewritten when ``free_ports`` was asked for)."""
    emulators: Any = None
    """The :class:`missionctl.emulator.EmulatorFleet`, when emulating."""


@contextmanager
def px4_session(
    mission: Mission,
    *,
    emulate: bool = False,
    voxel_map: Any = None,
    faults: Any = None,
    time_scale: float = 1.0,
    free_ports: bool = False,
    signing_key: bytes | None = None,
    tuning: Px4Tuning | None = None,
    ready_timeout_s: float = 30.0,
    step_s: float = 0.2,
    on_emulator_error: Callable[[str], None] | None = None,
    profile: Profile = "gps-denied",
    on_warning: Callable[[str], None] | None = None,
    accept_failsafe: bool = False,
) -> Iterator[Px4Session]:
    """Connect to the mission's PX4s (starting emulated ones first if ``emulate``).

    Parameters
    ----------
    mission:
        The loaded mission; agent i is PX4 system id i + 1 on its ``link:``.
    emulate:
        Start one emulated PX4 per agent on loopback (a rehearsal), colliding with ``voxel_map``
        and with the faults of ``faults`` (a :class:`missionctl.emulator.FaultPlan`).
    time_scale:
        Run PX4 time faster than the wall clock (emulation only; a real PX4 runs at 1). When
        emulating, the clock pauses while the process is stalled (see :class:`ScaledClock`),
        so the figure is the most it runs faster.
    free_ports:
        When emulating, use free loopback ports instead of the links' (parallel rehearsals).
    signing_key:
        MAVLink 2 signing key; default ``$MISSIONCTL_MAVLINK_KEY``, none if unset.
    step_s:
        Mission-time step of the loop.
    profile:
        When emulating: ``"gps-denied"`` (the default, as in a mine) or ``"gps"``. The emulated
        vehicles are set up for a mine (:data:`missionctl.emulator.params.MINE_PARAMS`).
    on_warning:
        Hears each failsafe parameter that makes offboard flight unsafe underground.
    accept_failsafe:
        Fly even when a vehicle's own failsafe would climb or need GPS (else DispatchError).
    on_emulator_error:
        When emulating, called at once with each error of an emulated vehicle (a message it
        could not handle, a crash); default: logged.

    Raises
    ------
    DispatchError
        A vehicle is not ready within ``ready_timeout_s`` (the message says which and why).
    MissionError
        An agent has no usable ``link:``.
    """
    if not emulate and time_scale != 1.0:
        raise ValueError("a real PX4 runs on the wall clock: time_scale must be 1")
    # Emulated PX4s share this process and its stalls: an elastic clock pauses for them.
    clock = ScaledClock(time_scale, max_step_s=REHEARSAL_MAX_STEP_S if emulate else None)
    key = signing_key if signing_key is not None else _mission_key(mission)
    with ExitStack() as stack:
        emulators = None
        if emulate:
            from missionctl.emulator import free_udp_ports, start_for_mission
            from missionctl.emulator.params import MINE_PARAMS

            if free_ports:
                ports = free_udp_ports(len(mission.agents))
                mission = dataclasses.replace(
                    mission,
                    agents=tuple(
                        dataclasses.replace(a, link=f"udpin:127.0.0.1:{p}")
                        for a, p in zip(mission.agents, ports, strict=True)
                    ),
                )
            else:
                # Before any emulator sends: ours, with the same system ids, would fly in
                # whatever rehearsal already listens on these ports.
                for agent in mission.agents:
                    if agent.link:
                        check_port_free(agent.link)
            emulators = stack.enter_context(
                start_for_mission(
                    mission,
                    map=voxel_map,
                    faults=faults,
                    clock=clock,
                    signing_key=key,
                    on_error=on_emulator_error,
                    profile=profile,
                    params=MINE_PARAMS,
                )
            )
        vehicles = stack.enter_context(
            connect_fleet(
                mission,
                clock=clock,
                signing_key=key,
                tuning=tuning,
                ready_timeout_s=ready_timeout_s,
                on_warning=on_warning,
                accept_failsafe=accept_failsafe,
            )
        )
        yield Px4Session(
            vehicles=vehicles,
            clock=clock,
            dt_s=step_s / time_scale,
            mission=mission,
            emulators=emulators,
        )
