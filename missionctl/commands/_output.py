"""What every command writes: one JSON document on stdout, messages on stderr."""

from __future__ import annotations

import json
import sys


def emit_json(payload: object) -> None:
    """One JSON document on stdout, as every ``--json`` contract says."""
    sys.stdout.write(json.dumps(payload, indent=2, sort_keys=False) + "\n")


def stderr(message: str) -> None:
    """A progress line or message for the user, on stderr."""
    sys.stderr.write(message + "\n")
