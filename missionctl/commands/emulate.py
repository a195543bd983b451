"""``missionctl emulate``: PX4-like vehicles on loopback MAVLink until interrupted."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import emit_json, stderr
from missionctl.errors import MissionctlError
from missionctl.mavlink.modes import Profile


def emulate(
    vehicles: Annotated[
        int | None,
        typer.Option(
            "--vehicles",
            "-n",
            min=1,
            help="Number of vehicles (default: one per agent of --mission, else 1).",
        ),
    ] = None,
    map_path: Annotated[
        Path | None,
        typer.Option("--map", metavar="MAP", help="Voxel map (.npz) to collide with."),
    ] = None,
    faults_path: Annotated[
        Path | None,
        typer.Option("--faults", metavar="FILE", help="YAML/JSON fault file (docs/px4.md)."),
    ] = None,
    mission_path: Annotated[
        Path | None,
        typer.Option(
            "--mission",
            metavar="MISSION",
            help="Take spawn points, link ports and (without --map) the map from a mission.",
        ),
    ] = None,
    host: Annotated[str, typer.Option(help="Address the vehicles send to (the GCS).")] = (
        "127.0.0.1"
    ),
    base_port: Annotated[
        int, typer.Option(help="GCS port of vehicle 0; vehicle i uses BASE_PORT + i.")
    ] = 14540,
    vehicle_base_port: Annotated[
        int,
        typer.Option(help="Port vehicle 0 listens on (PX4 SITL: 14580); 0: any free port."),
    ] = 14580,
    time_scale: Annotated[
        float, typer.Option(min=0.01, help="Run PX4 time this many times faster than real time.")
    ] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the position noise and packet loss.")] = 0,
    profile: Annotated[
        Profile,
        typer.Option(help="gps-denied: a local position only, as in a mine; gps: with a GNSS fix."),
    ] = "gps-denied",
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the endpoints as JSON on stdout, then run.")
    ] = False,
) -> None:
    """Run PX4-like vehicles on UDP (system id i+1, sending to HOST:BASE_PORT+i) until Ctrl-C."""
    from missionctl.emulator import load_faults, serve_until_stopped, start_fleet, start_for_mission
    from missionctl.emulator.params import MINE_PARAMS
    from missionctl.mavlink import signing_key_from_env
    from missionctl.vehicles.px4.fleet import mission_key

    world = None
    if map_path is not None:
        from missionctl.maps import load_map
        from missionctl.spec.model import MapSpec

        world = load_map(MapSpec(file=map_path))
    plan = load_faults(faults_path) if faults_path is not None else None
    n = vehicles or 1
    try:
        if mission_path is not None:
            from missionctl.mission import load_mission_map
            from missionctl.spec import load_mission

            mission = load_mission(mission_path)
            n = min(vehicles or len(mission.agents), len(mission.agents))
            own = [vehicle_base_port + i for i in range(n)] if vehicle_base_port else None
            fleet = start_for_mission(
                mission,
                map=world if world is not None else load_mission_map(mission),
                faults=plan,
                time_scale=time_scale,
                seed=seed,
                signing_key=mission_key(mission),
                count=n,
                vehicle_ports=own,
                on_error=stderr,
                profile=profile,
                # A rehearsal of the mission: vehicles set up for a mine, as run --px4 wants.
                params=MINE_PARAMS,
            )
        else:
            fleet = start_fleet(
                n,
                map=world,
                faults=plan,
                time_scale=time_scale,
                gcs_ports=[base_port + i for i in range(n)],
                vehicle_ports=[vehicle_base_port + i if vehicle_base_port else 0 for i in range(n)],
                host=host,
                seed=seed,
                signing_key=signing_key_from_env(),
                on_error=stderr,
                profile=profile,
            )
    except OSError as exc:
        raise MissionctlError(f"cannot bind the emulator's UDP ports: {exc}") from None
    endpoints = fleet.endpoints()
    if as_json:
        emit_json({"vehicles": endpoints, "time_scale": time_scale})
        sys.stdout.flush()
    for e in endpoints:
        stderr(f"PX4 emulator: system {e['system_id']} on {e['listens']} -> {e['sends_to']}")
    stderr("running; Ctrl-C to stop")
    serve_until_stopped(fleet)
    stderr("stopped")
