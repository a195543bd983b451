"""Helpers for spec tests: write a document, run ``missionctl validate`` in-process."""

from __future__ import annotations

from pathlib import Path

from typer.testing import CliRunner

from missionctl.cli import app
from tests.conftest import REFERENCE_LIBRARY

LIB = REFERENCE_LIBRARY.as_posix()

MISSION = f"""kind: Mission
name: m
map:
  generator: {{type: tunnels, seed: 1}}
agents:
  - name: a
    library: {LIB}
    start_m: [0, 0, 1]
    speed_mps: 1
    capabilities: [camera]
tasks:
  - {{id: T1, location_m: [1, 2, 3]}}
"""


def validate(*paths: Path | str, fmt: str = "text", check_map: bool = False) -> tuple[int, str]:
    """Exit code and stdout of ``missionctl validate``.

    The documents' own checks by default (``--no-map``): the points of :data:`MISSION` are not
    meant to be free in its map; tests/maps/test_pointcheck.py checks points against maps.
    """
    flags = [] if check_map else ["--no-map"]
    result = CliRunner().invoke(app, ["validate", "--format", fmt, *flags, *map(str, paths)])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return result.exit_code, result.stdout


def write(tmp: Path, name: str, text: str | bytes) -> Path:
    path = tmp / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path
