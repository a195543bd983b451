"""The ``missionctl`` command line: the typer app, and the one place errors become exit codes.

Exit codes: 0 success; 1 invalid input or an infeasible request (a :class:`MissionctlError`);
2 a usage error (typer/click). The commands live in :mod:`missionctl.commands`, one module per
command or group; each parses, calls the library and prints. Heavy libraries are imported inside
the commands so that ``missionctl --help`` stays fast.
"""

from __future__ import annotations

import sys

import typer

from missionctl.commands import agent as agent_command
from missionctl.commands import emulate, plan, remote, report, run, serve, synth, validate
from missionctl.commands import map as map_commands
from missionctl.commands._output import stderr
from missionctl.commands._policy import PolicyCommand
from missionctl.errors import MissionctlError

app = typer.Typer(
    name="missionctl",
    help="Plan and run inspection missions for fleets of aerial robots in underground mines.",
    no_args_is_help=True,
    add_completion=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


@app.callback()
def _root() -> None:
    """Plan and run inspection missions for fleets of aerial robots in underground mines."""


app.command()(validate.validate)
app.command()(synth.synth)
app.add_typer(map_commands.map_app, name="map")
app.command(cls=PolicyCommand)(plan.plan)
app.command(cls=PolicyCommand)(run.run)
app.command()(emulate.emulate)
app.command(cls=PolicyCommand)(serve.serve)
app.add_typer(remote.task_app, name="task")
remote.agent_app.command(agent_command.RUN, hidden=True, cls=agent_command.RunCommand)(
    agent_command.agent
)
app.add_typer(remote.agent_app, name="agent")
app.command()(remote.status)
app.command()(report.report)


def main() -> None:
    """Console entry point: run the app, turning library errors into a message and exit code 1."""
    try:
        app()
    except MissionctlError as exc:
        stderr(f"error: {exc}")
        sys.exit(1)


if __name__ == "__main__":
    main()
