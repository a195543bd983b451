"""``missionctl serve``: a mission as a live service with the operator API, journal and resume."""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import emit_json, stderr
from missionctl.commands._policy import PolicyOverride


class Start(StrEnum):
    now = "now"
    paused = "paused"


class TransportName(StrEnum):
    local = "local"
    zenoh = "zenoh"


def serve(
    mission_path: Annotated[
        Path | None,
        typer.Argument(metavar="MISSION", help="Mission YAML file (optional with --resume)."),
    ] = None,
    journal: Annotated[
        Path | None, typer.Option(metavar="FILE", help="Journal the mission to this new file.")
    ] = None,
    resume: Annotated[
        Path | None,
        typer.Option(
            metavar="FILE", help="Resume the mission journaled in FILE (and go on in it)."
        ),
    ] = None,
    host: Annotated[
        str, typer.Option(help="Address to listen on; other than loopback needs --token-env.")
    ] = "127.0.0.1",
    port: Annotated[int, typer.Option(min=0, max=65535, help="TCP port (0: any free).")] = 8765,
    token_env: Annotated[
        str | None,
        typer.Option(metavar="VAR", help="Require the bearer token held in this variable."),
    ] = None,
    time_scale: Annotated[
        float,
        typer.Option(
            min=0.01, max=1000, help="Mission seconds per wall second (dry run, --emulate)."
        ),
    ] = 1.0,
    start: Annotated[
        Start, typer.Option(help="now, or paused until POST /api/mission/start.")
    ] = Start.now,
    px4: Annotated[bool, typer.Option("--px4", help="Fly PX4 vehicles over MAVLink.")] = False,
    emulate: Annotated[
        bool, typer.Option("--emulate", help="With --px4: start emulated PX4s on loopback first.")
    ] = False,
    policy: PolicyOverride = None,
    report: Annotated[
        Path | None, typer.Option(help="Write the final report JSON here when serving ends.")
    ] = None,
    exit_when_done: Annotated[
        bool, typer.Option("--exit-when-done", help="Stop serving once every task is closed.")
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the final report JSON on stdout.")
    ] = False,
    transport: Annotated[
        TransportName,
        typer.Option(
            help="local: the agents fly in this process; zenoh: coordinate missionctl agent "
            "processes on their own machines (comms.zenoh)."
        ),
    ] = TransportName.local,
    listen: Annotated[
        list[str] | None,
        typer.Option(metavar="LOCATOR", help="With --transport zenoh: listen here (repeatable)."),
    ] = None,
    connect: Annotated[
        list[str] | None,
        typer.Option(metavar="LOCATOR", help="With --transport zenoh: connect here (repeatable)."),
    ] = None,
    zenoh_config: Annotated[
        Path | None,
        typer.Option(metavar="FILE", help="With --transport zenoh: this machine's Zenoh config."),
    ] = None,
) -> None:
    """Run a mission as a live service: the operator API on HTTP, a journal, a safe stop."""
    from missionctl.files import check_outputs
    from missionctl.report.output import check_output_path, write_text
    from missionctl.service.server import ServeOptions
    from missionctl.service.server import serve as run_server

    if emulate and not px4:
        raise typer.BadParameter("--emulate needs --px4", param_hint="--emulate")
    if journal is not None and resume is not None:
        raise typer.BadParameter(
            "a resumed mission goes on in its own journal", param_hint="--journal"
        )
    check_outputs(
        {"--report": report, "--journal": journal},
        {"the mission": mission_path, "the journal to resume": resume},
    )
    if report is not None:
        check_output_path(report, "--report")
    zenoh = transport is TransportName.zenoh
    if not zenoh and (listen or connect or zenoh_config):
        raise typer.BadParameter(
            "--listen, --connect and --zenoh-config need --transport zenoh", param_hint="--listen"
        )
    options = ServeOptions(
        mission=mission_path,
        journal=journal,
        resume=resume,
        host=host,
        port=port,
        token_env=token_env,
        time_scale=time_scale,
        start=start.value,
        px4=px4,
        emulate=emulate,
        policy=policy,
        exit_when_done=exit_when_done,
        transport=transport.value,
        zenoh_listen=tuple(listen) if listen else None,
        zenoh_connect=tuple(connect) if connect else None,
        zenoh_config=zenoh_config,
    )
    result = run_server(
        options, on_ready=lambda url: stderr(f"serving on {url} (Ctrl-C stops)"), log=stderr
    )
    if report is not None:
        import json

        write_text(report, json.dumps(result.report, indent=2, sort_keys=True) + "\n", "--report")
        stderr(f"wrote {report}")
    stderr(f"mission {result.state}")
    if as_json:
        emit_json(result.report)
    if result.error is not None:
        stderr(f"error: {result.error}")
        sys.exit(1)
