"""The README's quick start is exactly two commands, and CI runs the test command verbatim."""

from __future__ import annotations

import re
import subprocess
import sys

from tests.conftest import ROOT


def _quick_start_commands() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return [block.strip() for block in re.findall(r"```bash\n(.*?)```", section, re.S)]


def test_quick_start_has_two_commands() -> None:
    commands = _quick_start_commands()
    assert len(commands) == 2
    assert all("\n" not in c for c in commands)


def test_ci_runs_the_readme_test_command() -> None:
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert _quick_start_commands()[1] in ci.splitlines()


def test_help_lists_every_command_with_help_text() -> None:
    import click
    from typer.main import get_command

    from missionctl.cli import app

    def visit(command: click.Command, name: str) -> None:
        assert command.help, f"command '{name}' has no help text"
        for param in command.params:
            if isinstance(param, click.Option):
                assert param.help, f"option {param.name} of '{name}' has no help text"
        if isinstance(command, click.Group):
            for sub_name, sub in command.commands.items():
                visit(sub, f"{name} {sub_name}".strip())

    visit(get_command(app), "")


def test_python_m_missionctl_works() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "missionctl", "--help"], capture_output=True, text=True, check=True
    )
    assert "validate" in out.stdout


def test_help_does_not_import_heavy_libraries() -> None:
    code = (
        "import sys; from typer.testing import CliRunner; from missionctl.cli import app; "
        "CliRunner().invoke(app, ['--help']); "
        "print(','.join(m for m in ('open3d','pymavlink','matplotlib','scipy','py_trees',"
        "'fastapi','uvicorn','httpx','sqlite3') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
