"""``missionctl run``: the mission loop, in the dry-run simulator or on PX4."""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._maps import NoCacheOption
from missionctl.commands._output import stderr
from missionctl.commands._policy import PolicyOverride
from missionctl.mavlink.modes import Profile


class PlotExtent(StrEnum):
    mission = "mission"
    map = "map"


def run(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="Mission YAML file.")],
    policy: PolicyOverride = None,
    report: Annotated[
        Path | None, typer.Option(help="Write the report JSON (the documented contract) here.")
    ] = None,
    plot: Annotated[
        Path | None,
        typer.Option(help="Write a top-down plot of the agents' paths (PNG, SVG, PDF...)."),
    ] = None,
    extent: Annotated[
        PlotExtent,
        typer.Option(
            help="What the plot shows: the mission (its paths, starts, tasks) or the map."
        ),
    ] = PlotExtent.mission,
    realtime: Annotated[
        bool, typer.Option("--realtime", help="Pace the dry run to wall-clock time.")
    ] = False,
    fail: Annotated[
        list[str] | None,
        typer.Option("--fail", metavar="AGENT@T", help="The agent stops dead at T s (repeat)."),
    ] = None,
    comm_loss: Annotated[
        list[str] | None,
        typer.Option(
            "--comm-loss", metavar="AGENT@T0-T1", help="The agent's radio is down T0..T1 s."
        ),
    ] = None,
    add_task: Annotated[
        list[str] | None,
        typer.Option("--add-task", metavar="ID:x,y,z@T", help="The operator adds a task at T s."),
    ] = None,
    cancel_task: Annotated[
        list[str] | None,
        typer.Option("--cancel-task", metavar="ID@T", help="The operator cancels a task at T s."),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the report JSON on stdout (tables to stderr).")
    ] = False,
    px4: Annotated[
        bool, typer.Option("--px4", help="Fly PX4 vehicles over MAVLink (each agent's link:).")
    ] = False,
    emulate: Annotated[
        bool, typer.Option("--emulate", help="With --px4: start emulated PX4s on loopback first.")
    ] = False,
    time_scale: Annotated[
        float, typer.Option(min=0.1, help="With --emulate: run the emulated PX4s this much faster.")
    ] = 1.0,
    profile: Annotated[
        Profile,
        typer.Option(help="With --emulate: gps-denied (a local position only) or gps."),
    ] = "gps-denied",
    accept_failsafe: Annotated[
        bool,
        typer.Option(
            "--accept-failsafe",
            help="With --px4: fly even if a vehicle's own failsafe would climb or need GPS.",
        ),
    ] = False,
    no_cache: NoCacheOption = False,
    log_bids: Annotated[
        bool,
        typer.Option(
            "--log-bids",
            help="Keep every agent's bids of every round in the event log and report "
            "(default: one summary per round).",
        ),
    ] = False,
) -> None:
    """Run a mission: auction rounds, behaviour trees, faults, report (dry run unless --px4)."""
    from missionctl.commands._maps import mission_map_cache, print_labelling
    from missionctl.errors import MissionError, MissionStopped
    from missionctl.flight import fly
    from missionctl.mission import load_mission_map
    from missionctl.mission.preflight import check_behaviour, mission_tasks, scripted_events
    from missionctl.mission.safestop import SafeStop, StopControl
    from missionctl.mission.scripting import parse_script
    from missionctl.report.live import LiveProgress, print_report
    from missionctl.report.output import check_outputs, write_results
    from missionctl.report.progress import DelayedProgress
    from missionctl.spec import load_mission

    if emulate and not px4:
        raise typer.BadParameter("--emulate needs --px4", param_hint="--emulate")
    mission = load_mission(mission_path)
    faults, events = parse_script(
        mission,
        fail=fail or [],
        comm_loss=comm_loss or [],
        add_task=add_task or [],
        cancel_task=cancel_task or [],
    )
    # Before any map or vehicle (PX4 would connect first): trees and primitives, as validate.
    check_behaviour(mission, mission_tasks(mission, scripted_events(mission, events)))
    # Before the flight: a result must not be lost, nor overwrite what the mission came from.
    check_outputs(report=report, plot=plot, mission=mission)
    cache = mission_map_cache(no_cache)
    setup = DelayedProgress()  # the map and planner set-up, when it takes over a second
    try:
        grid = load_mission_map(mission, cache=cache, report=setup)  # the run and plot share it
    except BaseException:
        setup.stop()  # the bar goes before the error is printed
        raise
    print_labelling(grid)
    control = StopControl()
    failure: str | None = None
    paced = realtime or px4
    progress = LiveProgress(
        every_s=0.0 if paced else 1.0, lines_every_s=5.0 if paced else None, setup=setup
    )
    # The safe stop: SIGINT and SIGTERM bring the fleet down, and the report is still written.
    with progress as live, control.signals():
        try:
            result = fly(
                mission,
                grid,
                policy=policy,
                faults=faults,
                operator_events=events,
                realtime=realtime,
                px4=px4,
                emulate=emulate,
                time_scale=time_scale,
                profile=profile,
                accept_failsafe=accept_failsafe,
                progress=live.update,
                on_emulator_error=stderr,
                on_warning=lambda text: stderr(f"warning: {text}"),
                stop=SafeStop(control, mission.stop),
                cache=cache,
                report=setup,
                log_bids=log_bids,
            )
        except MissionStopped as exc:  # down safely after an error: the report is written
            result, failure = exc.report, str(exc)
    written = write_results(
        result, grid, report=report, plot=plot, title=mission.name, extent=extent.value
    )
    for path in written:
        stderr(f"wrote {path}")
    print_report(result, as_json=as_json)
    if failure is not None:
        raise MissionError(failure)
    if control.count:
        stderr(f"interrupted by {control.reason}: the report is marked interrupted")
        raise typer.Exit(130 if control.reason == "SIGINT" else 143)
