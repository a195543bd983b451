"""The README's promise: every command that prints results has ``--json``."""

from __future__ import annotations

from typing import Any

from typer.main import get_command

from missionctl.cli import app


def _leaves(command: Any, prefix: str = "") -> list[tuple[str, Any]]:
    if hasattr(command, "commands"):  # a group (typer's own click types)
        return [
            leaf
            for name, sub in sorted(command.commands.items())
            for leaf in _leaves(sub, f"{prefix} {name}".strip())
        ]
    return [(prefix, command)]


def test_every_command_has_json() -> None:
    leaves = _leaves(get_command(app))
    assert len(leaves) >= 10
    missing = [
        name
        for name, command in leaves
        if not any("--json" in getattr(p, "opts", ()) for p in command.params)
    ]
    assert missing == []
