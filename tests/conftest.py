"""Shared test fixtures: canonical paths of the repository and the shared real maps."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
LIBRARIES = ROOT / "capability_libraries"
#: Real third-party maps; CI has them beside the repository, as ``../shared/data``.
SHARED_DATA = ROOT.parent / "shared" / "data"
REFERENCE_LIBRARY = LIBRARIES / "px4_quadrotor.yaml"
FIELD_DEMO = EXAMPLES / "field_demo" / "mission.yaml"


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.fail(f"shared real maps not found at {SHARED_DATA}; CI must provide ../shared/data")
    return SHARED_DATA


#: ``cli("plan", path, "--json")`` -> (exit code, stdout, stderr).
CliRun = Callable[..., tuple[int, str, str]]


@pytest.fixture
def cli(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> CliRun:
    """Run ``missionctl ARGS`` through ``main()`` in this process.

    ``main()`` is the console entry point, so a library error takes the real exit-1 path; a
    subprocess would cost seconds of imports per call.
    """
    from missionctl.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        monkeypatch.setattr(sys, "argv", ["missionctl", *args])
        with pytest.raises(SystemExit) as info:
            main()
        out, err = capsys.readouterr()
        code = info.value.code
        return (0 if code is None else int(code)), out, err

    return run
