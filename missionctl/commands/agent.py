"""``missionctl agent MISSION --name NAME``: one agent of a mission, on its own machine.

``agent`` is also the group of ``agent command`` (an operator's command to a served mission's
agent), so :class:`AgentGroup` reads ``missionctl agent MISSION ...`` as its hidden ``run``
command whenever the first word is not one of its commands.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer
from typer.core import TyperCommand, TyperGroup
from typer.core import _click as click  # the click that typer ships and types against

from missionctl.commands._output import emit_json, stderr

__all__ = ["AgentGroup", "RunCommand", "agent"]

#: The hidden command that ``missionctl agent MISSION ...`` runs.
RUN = "run"


class AgentGroup(TyperGroup):
    """A group whose first word, when it names no command, is the ``run`` command's MISSION."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        if args and args[0] not in self.commands and args[0] not in ("--help", "-h"):
            args = [RUN, *args]
        return super().parse_args(ctx, args)


class RunCommand(TyperCommand):
    """The hidden ``run``: its usage line says ``missionctl agent [OPTIONS] MISSION``, as it is
    typed, rather than the ``run`` that :class:`AgentGroup` puts in."""

    def format_usage(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        path = ctx.parent.command_path if ctx.parent is not None else ctx.command_path
        formatter.write_usage(path, " ".join(self.collect_usage_pieces(ctx)))


def _event_line(event: Any) -> str:
    data = " ".join(f"{k}={v}" for k, v in event.data.items())
    task = f" {event.task}" if event.task else ""
    return f"t={event.t_s:.1f}s {event.agent or ''} {event.type}{task} {data}".rstrip()


def agent(
    mission_path: Annotated[Path, typer.Argument(metavar="MISSION", help="Mission YAML file.")],
    name: Annotated[str, typer.Option("--name", metavar="NAME", help="Which agent this is.")],
    sim: Annotated[bool, typer.Option("--sim", help="Fly the simulator (the default).")] = False,
    px4: Annotated[
        bool, typer.Option("--px4", help="Fly the agent's PX4 over MAVLink at its link:.")
    ] = False,
    emulate: Annotated[
        bool, typer.Option("--emulate", help="With --px4: start an emulated PX4 here first.")
    ] = False,
    time_scale: Annotated[
        float,
        typer.Option(min=0.01, max=1000, help="With --px4 --emulate: the emulator's time scale."),
    ] = 1.0,
    listen: Annotated[
        list[str] | None,
        typer.Option(metavar="LOCATOR", help="Zenoh locator to listen on (repeatable)."),
    ] = None,
    connect: Annotated[
        list[str] | None,
        typer.Option(
            metavar="LOCATOR", help="Zenoh locator to connect to, e.g. tcp/10.0.0.1:7447."
        ),
    ] = None,
    zenoh_config: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="This machine's Zenoh configuration (JSON5)."),
    ] = None,
    report: Annotated[
        Path | None, typer.Option(metavar="FILE", help="Write the agent's own report here.")
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the agent's own report JSON on stdout.")
    ] = False,
    no_cache: Annotated[
        bool,
        typer.Option(
            "--no-cache",
            help="Build the map and the planner's graph and fields without the map "
            "cache (neither read nor written).",
        ),
    ] = False,
) -> None:
    """Run one agent on this machine: it joins the coordinator (serve --transport zenoh), bids
    with its own planner and flies its own vehicle until the mission is over."""
    from missionctl.onboard import AgentOptions, run_agent
    from missionctl.report.output import check_output_path, write_text

    if sim and px4:
        raise typer.BadParameter("choose --sim or --px4", param_hint="--px4")
    if emulate and not px4:
        raise typer.BadParameter("--emulate needs --px4", param_hint="--emulate")
    if report is not None:
        check_output_path(report, "--report")
    options = AgentOptions(
        mission=mission_path,
        name=name,
        px4=px4,
        emulate=emulate,
        time_scale=time_scale,
        listen=tuple(listen) if listen else None,
        connect=tuple(connect) if connect else None,
        zenoh_config=zenoh_config,
    )
    summary = run_agent(options, log=stderr, on_event=lambda event: stderr(_event_line(event)))
    if report is not None:
        write_text(report, json.dumps(summary, indent=2) + "\n", "--report")
    finished = ", ".join(tid for tid, _ in summary["finished"]) or "none"
    stderr(f"{name}: mission {summary['mission_state']}; finished {finished}")
    if as_json:
        emit_json(summary)
