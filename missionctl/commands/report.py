"""``missionctl report --journal FILE``: a served mission's report, rebuilt from its journal."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from missionctl.commands._output import stderr


def report(
    journal: Annotated[
        Path, typer.Option(metavar="FILE", help="The journal of `missionctl serve --journal`.")
    ],
    output: Annotated[
        Path | None, typer.Option("--output", "-o", help="Write the report JSON here.")
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the report JSON on stdout (tables to stderr).")
    ] = False,
) -> None:
    """Rebuild a mission's report from its journal alone (no mission file is read)."""
    from missionctl.files import check_outputs
    from missionctl.report import agent_table, mission_table, report_json, task_table
    from missionctl.report.console import PrintableConsole
    from missionctl.report.output import check_output_path, write_text
    from missionctl.service.server import report_from_journal

    check_outputs({"--output": output}, {"the journal": journal})
    if output is not None:
        check_output_path(output, "--output")
    result = report_from_journal(journal)
    if output is not None:
        write_text(output, report_json(result), "--output")
        stderr(f"wrote {output}")
    out = PrintableConsole(stderr=True) if as_json else PrintableConsole()
    for table in (mission_table(result), task_table(result), agent_table(result)):
        out.print(table)
    if as_json:
        sys.stdout.write(report_json(result))
