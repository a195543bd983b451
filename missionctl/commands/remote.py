"""The client commands of a running ``missionctl serve``: ``task``, ``agent command``, ``status``.

Each takes ``--url`` (default ``$MISSIONCTL_URL``, else http://127.0.0.1:8765) and ``--json``,
and exits 1 with the server's message when it refuses, or when nothing answers.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any

import typer

from missionctl.commands._output import emit_json, stderr
from missionctl.commands.agent import AgentGroup

task_app = typer.Typer(help="Add, list, edit and cancel the tasks of a served mission.")
agent_app = typer.Typer(
    cls=AgentGroup,
    help="missionctl agent MISSION --name NAME runs one agent on this machine (over Zenoh, "
    "joining serve --transport zenoh); missionctl agent command AGENT COMMAND commands one "
    "agent of a served mission.",
)

Url = Annotated[
    str | None,
    typer.Option("--url", help="The server (default $MISSIONCTL_URL, else http://127.0.0.1:8765)."),
]
TokenEnv = Annotated[
    str, typer.Option(metavar="VAR", help="Variable holding the server's bearer token.")
]
Json = Annotated[bool, typer.Option("--json", help="Print the server's answer as JSON.")]


def _point(text: str | None) -> tuple[float, float, float] | None:
    if text is None:
        return None
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, z = (float(p) for p in parts)
    except ValueError:
        raise typer.BadParameter(
            f"expected X,Y,Z in metres, got '{text}'", param_hint="--at"
        ) from None
    return (x, y, z)


def _client(url: str | None, token_env: str) -> Any:
    from missionctl.service.client import Client

    return Client(url, token_env=token_env)


def _print_task(task: dict[str, Any], verb: str, as_json: bool) -> None:
    if as_json:
        emit_json(task)
    else:
        where = ", ".join(f"{c:g}" for c in task["location_m"])
        stderr(f"{verb} task {task['id']} at ({where}): {task['status']}")


@task_app.command("add")
def task_add(
    task_id: Annotated[str, typer.Argument(metavar="ID", help="The new task's id.")],
    at: Annotated[str, typer.Option("--at", metavar="X,Y,Z", help="Location [m], ENU.")],
    dwell: Annotated[float | None, typer.Option(min=0, help="Dwell at the point [s].")] = None,
    priority: Annotated[float | None, typer.Option(help="Priority (higher first).")] = None,
    requires: Annotated[str | None, typer.Option(help="Capability the agent needs.")] = None,
    task_type: Annotated[str | None, typer.Option("--type", help="Task type.")] = None,
    url: Url = None,
    token_env: TokenEnv = "MISSIONCTL_TOKEN",
    as_json: Json = False,
) -> None:
    """Add an inspection task; it goes to the next auction round."""
    location = _point(at)
    assert location is not None
    task = _client(url, token_env).add_task(
        task_id, location, dwell_s=dwell, priority=priority, requires=requires, task_type=task_type
    )
    _print_task(task, "added", as_json)


@task_app.command("list")
def task_list(
    url: Url = None, token_env: TokenEnv = "MISSIONCTL_TOKEN", as_json: Json = False
) -> None:
    """Every task with its status, agent and times."""
    from missionctl.report.console import PrintableConsole
    from missionctl.service.tables import tasks_table

    tasks = _client(url, token_env).tasks()
    if as_json:
        emit_json(tasks)
    else:
        PrintableConsole().print(tasks_table(tasks))


@task_app.command("edit")
def task_edit(
    task_id: Annotated[str, typer.Argument(metavar="ID")],
    at: Annotated[
        str | None, typer.Option("--at", metavar="X,Y,Z", help="New location [m].")
    ] = None,
    dwell: Annotated[float | None, typer.Option(min=0, help="New dwell [s].")] = None,
    priority: Annotated[float | None, typer.Option(help="New priority.")] = None,
    url: Url = None,
    token_env: TokenEnv = "MISSIONCTL_TOKEN",
    as_json: Json = False,
) -> None:
    """Move a task or change its dwell or priority (only before it starts)."""
    task = _client(url, token_env).edit_task(
        task_id, location_m=_point(at), dwell_s=dwell, priority=priority
    )
    _print_task(task, "edited", as_json)


@task_app.command("cancel")
def task_cancel(
    task_id: Annotated[str, typer.Argument(metavar="ID")],
    url: Url = None,
    token_env: TokenEnv = "MISSIONCTL_TOKEN",
    as_json: Json = False,
) -> None:
    """Cancel a task (its agent drops it)."""
    _print_task(_client(url, token_env).cancel_task(task_id), "cancelled", as_json)


class Command(StrEnum):
    return_home = "return_home"
    hold = "hold"
    land = "land"
    resume = "resume"
    exclude = "exclude"


@agent_app.command("command")
def agent_command(
    name: Annotated[str, typer.Argument(metavar="AGENT")],
    command: Annotated[
        Command,
        typer.Argument(metavar="COMMAND", help="return_home, hold, land, resume or exclude."),
    ],
    url: Url = None,
    token_env: TokenEnv = "MISSIONCTL_TOKEN",
    as_json: Json = False,
) -> None:
    """Send an agent an operator command."""
    answer = _client(url, token_env).agent_command(name, command.value)
    if as_json:
        emit_json(answer)
    else:
        stderr(answer["detail"])


def status(
    url: Url = None, token_env: TokenEnv = "MISSIONCTL_TOKEN", as_json: Json = False
) -> None:
    """The served mission's state, clock and task counts, and every agent."""
    from missionctl.report.console import PrintableConsole
    from missionctl.service.tables import agents_table, mission_line

    answer = _client(url, token_env).status()
    if as_json:
        emit_json(answer)
        return
    console = PrintableConsole()
    console.print(mission_line(answer["mission"]), markup=False, highlight=False)
    console.print(agents_table(answer["agents"]))
