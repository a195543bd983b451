"""``missionctl run``: the mission loop, in the dry-run simulator or on PX4."""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import stderr
from missionctl.commands._policy import complete_policy, policy_name
from missionctl.mavlink.modes import Profile


class PlotExtent(StrEnum):
    mission = "mission"
    map = "map"


def run(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="Mission YAML file.")],
    policy: Annotated[
        str | None,
        typer.Option(
            metavar="NAME",
            callback=policy_name,
            autocompletion=complete_policy,
            help="Override auction.policy.",
        ),
    ] = None,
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
) -> None:
    """Run a mission: auction rounds, behaviour trees, faults, report (dry run unless --px4)."""
    import functools

    from rich.live import Live

    from missionctl.mission import AddTask, MissionProgress, load_mission_map, run_mission
    from missionctl.mission.scripting import (
        parse_add_task,
        parse_cancel_task,
        parse_comm_loss,
        parse_fail,
    )
    from missionctl.report import agent_table, mission_table, report_json, task_table
    from missionctl.report.console import stderr_console, stdout_console
    from missionctl.report.live import progress_table
    from missionctl.report.output import check_output_path, write_text
    from missionctl.spec import load_mission

    mission = load_mission(mission_path)
    faults = [parse_fail(f, mission) for f in fail or []]
    faults += [parse_comm_loss(c, mission) for c in comm_loss or []]
    adds: tuple[AddTask, ...] = ()
    for a in add_task or []:
        adds += (parse_add_task(a, mission, adds),)
    cancels = [parse_cancel_task(c, mission, adds) for c in cancel_task or []]
    # Before the mission flies: a result that cannot be written would be lost with it.
    if report is not None:
        check_output_path(report, "--report")
    if plot is not None:
        from missionctl.report.plot import plot_formats

        check_output_path(plot, "--plot", suffixes=plot_formats())
    err = stderr_console()
    live = Live(console=err, refresh_per_second=8, transient=True) if err.is_terminal else None
    last: list[MissionProgress] = []

    def on_progress(snapshot: MissionProgress) -> None:
        # Rendering every simulated step would dominate a dry run; rich refreshes at 8 Hz.
        if live is not None and (not last or snapshot.t_s - last[0].t_s >= 1.0 or realtime):
            last[:] = [snapshot]
            live.update(progress_table(snapshot))

    if emulate and not px4:
        raise typer.BadParameter("--emulate needs --px4", param_hint="--emulate")
    grid = load_mission_map(mission)  # once: the run and the plot share it

    # The options every backend shares; the PX4 session adds its vehicles, clock and step.
    fly = functools.partial(
        run_mission,
        policy=policy,
        faults=faults,
        operator_events=[*adds, *cancels],
        realtime=realtime,
        progress=on_progress,
        voxel_map=grid,
    )

    if live is not None:
        live.start()
    try:
        if px4:
            from missionctl.px4_session import px4_session

            with px4_session(
                mission,
                emulate=emulate,
                voxel_map=grid,
                time_scale=time_scale if emulate else 1.0,
                on_emulator_error=stderr,
                profile=profile,
                on_warning=lambda text: stderr(f"warning: {text}"),
                accept_failsafe=accept_failsafe,
            ) as session:
                result = fly(
                    session.mission,
                    vehicles=session.vehicles,
                    clock=session.clock,
                )
        else:
            result = fly(mission)
    finally:
        if live is not None:
            live.stop()
    if report is not None:
        write_text(report, report_json(result), "--report")
        stderr(f"wrote {report}")
    if plot is not None:
        from missionctl.report.plot import plot_paths

        plot_paths(result, grid, plot, title=mission.name, extent=extent.value)
        stderr(f"wrote {plot}")
    out = err if as_json else stdout_console()
    for table in (mission_table(result), task_table(result), agent_table(result)):
        out.print(table)
    if as_json:
        sys.stdout.write(report_json(result))
