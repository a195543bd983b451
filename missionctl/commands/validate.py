"""``missionctl validate``: check documents against their schemas and cross-references."""

from __future__ import annotations

import sys
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import emit_json, stderr


class ValidateFormat(StrEnum):
    text = "text"
    json = "json"
    github = "github"


def _github_escape(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def validate(
    paths: Annotated[
        list[Path], typer.Argument(help="Mission or capability-library files, or folders of them.")
    ],
    output_format: Annotated[
        ValidateFormat,
        typer.Option("--format", "-f", help="text, json (a list of problems) or github."),
    ] = ValidateFormat.text,
    as_json: Annotated[bool, typer.Option("--json", help="Same as --format json.")] = False,
    no_map: Annotated[
        bool,
        typer.Option(
            "--no-map",
            help="Do not check the agents' starts and the task points against the mission's map.",
        ),
    ] = False,
) -> None:
    """Check documents against their schemas and cross-references, and missions' points against
    their maps. Exit 1 if any is invalid."""
    from missionctl.maps.pointcheck import validate_with_map

    if as_json:
        output_format = ValidateFormat.json
    report = validate_with_map(paths, check_map=not no_map)
    for note in report.notes:
        stderr(f"note: {note}")
    if output_format is ValidateFormat.json:
        emit_json(
            [
                {
                    "file": loc.file,
                    "line": loc.line,
                    "column": loc.column,
                    "path": loc.path,
                    "message": msg,
                }
                for loc, msg in report.problems
            ]
        )
    elif output_format is ValidateFormat.github:
        for loc, msg in report.problems:
            sys.stdout.write(
                f"::error file={loc.file},line={loc.line},col={loc.column}::{_github_escape(msg)}\n"
            )
    else:
        for loc, msg in report.problems:
            sys.stdout.write(f"{loc.prefix()}: {msg}\n")
    n = len(report.files)
    if report.ok:
        stderr(f"{n} file{'s' if n != 1 else ''} valid")
    else:
        p = len(report.problems)
        stderr(f"{p} problem{'s' if p != 1 else ''} in {n} file{'s' if n != 1 else ''} checked")
        raise typer.Exit(1)
