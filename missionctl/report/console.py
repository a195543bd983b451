"""The rich consoles the commands print tables on.

Rich wraps output to the terminal's width, and to 80 columns when the output is not a terminal.
A table written to a file or a pipe is read by a program or kept as a record, so there it is
printed whole, at its natural width; on a terminal it still fits the window. Every string a
console renders (titles, cells, lines) has its control characters spelled out first
(:func:`missionctl.terminal.printable`): a mission's name is the user's, not the terminal's.
"""

from __future__ import annotations

import sys
from typing import Any, TextIO

from rich.console import Console
from rich.text import Text

from missionctl.terminal import printable

__all__ = ["PrintableConsole", "console_for", "stderr_console", "stdout_console"]

#: The width a console without a terminal is given: wide enough that no table is cut or wrapped
#: (rich draws a table at its natural width, never wider, so nothing is padded to it).
UNBOUNDED_COLUMNS = 100_000


class PrintableConsole(Console):
    """A rich console that spells out control characters in every string it renders."""

    def render_str(self, text: str, **kwargs: Any) -> Text:
        return super().render_str(printable(text), **kwargs)


def console_for(file: TextIO) -> Console:
    """A console on ``file``: the terminal's width on a terminal, unbounded elsewhere."""
    console = PrintableConsole(file=file)
    if not console.is_terminal:
        console = PrintableConsole(file=file, width=UNBOUNDED_COLUMNS)
    return console


def stdout_console() -> Console:
    """:func:`console_for` standard output (read at call time, so tests can capture it)."""
    return console_for(sys.stdout)


def stderr_console() -> Console:
    """:func:`console_for` standard error."""
    return console_for(sys.stderr)
