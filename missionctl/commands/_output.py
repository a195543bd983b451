"""What every command writes: one JSON document on stdout, text and messages for people.

Text goes through :func:`missionctl.terminal.printable`, so that a name or a path with control
characters in it is spelled out rather than obeyed by the terminal. JSON needs nothing: it
escapes every control character, and every non-ASCII one, itself.
"""

from __future__ import annotations

import json
import sys

from missionctl.terminal import printable


def emit_json(payload: object) -> None:
    """One JSON document on stdout, as every ``--json`` contract says."""
    sys.stdout.write(json.dumps(payload, indent=2, sort_keys=False) + "\n")


def stdout(text: str) -> None:
    """Text for people on stdout (lines, a table, a tree), newline-terminated."""
    sys.stdout.write(printable(text if text.endswith("\n") else text + "\n"))


def stderr(message: str) -> None:
    """A progress line or message for the user, on stderr."""
    sys.stderr.write(printable(message) + "\n")
