"""Vehicle backends for ``missionctl run``: the dry run (default) or PX4, optionally emulated.

A dry run needs nothing here: :func:`~missionctl.mission.run_mission` makes ``SimVehicle``
objects on a :class:`~missionctl.mission.VirtualClock`. For ``--px4`` this module opens one
``Px4Vehicle`` per agent (its ``link:``) on a wall clock, and with ``--emulate`` first starts one
emulated PX4 per agent on loopback, so the very same mission loop flies over MAVLink.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from typing import Any

from missionctl.spec.model import Mission

__all__ = ["px4_backends"]


@contextmanager
def px4_backends(
    mission: Mission, *, grid: Any, emulate: bool, time_scale: float = 1.0
) -> Iterator[tuple[dict[str, Any], Any]]:
    """``(vehicles, clock)`` for a PX4 mission; links are closed (emulators stopped) on exit.

    ``time_scale`` > 1 runs the emulated PX4s and the mission clock faster than real time
    (emulation only; real vehicles fly at 1).
    """
    from missionctl.vehicles.px4 import ScaledClock, connect_fleet

    clock = ScaledClock(time_scale if emulate else 1.0)
    with ExitStack() as stack:
        if emulate:
            from missionctl.emulator import start_for_mission

            stack.enter_context(start_for_mission(mission, map=grid, clock=clock))
        vehicles = stack.enter_context(connect_fleet(mission, clock=clock))
        yield dict(vehicles), clock
