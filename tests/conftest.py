"""Shared test fixtures: canonical paths of the repository and its real test maps.

Two guards hold for the whole session: the suite never reads a ``shared`` folder beside the
repository (a plain clone has none; the real maps live in ``tests/data``), and nothing writes to
the user's cache folder (``XDG_CACHE_HOME`` points to a temporary folder, for this process and
every subprocess it starts).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
LIBRARIES = ROOT / "capability_libraries"
#: Real third-party maps, with their licences (``tests/data/README.md``).
DATA = ROOT / "tests" / "data"
#: Where the real maps were once read from; a plain clone has no such folder.
OUTSIDE_SHARED = ROOT.parent / "shared"
REFERENCE_LIBRARY = LIBRARIES / "px4_quadrotor.yaml"
FIELD_DEMO = EXAMPLES / "field_demo" / "mission.yaml"


@pytest.fixture
def root() -> Path:
    return ROOT


@pytest.fixture
def data_dir() -> Path:
    """The real test maps (``tests/data``)."""
    return DATA


def _outside_shared(path: Any) -> bool:
    if not isinstance(path, str | bytes | os.PathLike):
        return False  # a file descriptor
    # String operations only: a hook that touched the file system would audit itself.
    full = os.path.normpath(os.path.abspath(os.fsdecode(path)))
    return full == str(OUTSIDE_SHARED) or full.startswith(str(OUTSIDE_SHARED) + os.sep)


def _refuse_outside_shared(event: str, args: tuple[Any, ...]) -> None:
    """Audit hook: reading ``../shared`` fails the test that tries, as on a plain clone."""
    if event in ("open", "os.listdir", "os.scandir") and args and _outside_shared(args[0]):
        raise PermissionError(
            f"tests must not read {args[0]!s}: the suite must pass on a plain clone; "
            "test data belongs in tests/data"
        )


sys.addaudithook(_refuse_outside_shared)


def pytest_configure(config: pytest.Config) -> None:
    """Point the user cache folder at a temporary one for the whole session."""
    folder = tempfile.mkdtemp(prefix="missionctl-test-cache-")
    os.environ["XDG_CACHE_HOME"] = folder
    config.add_cleanup(lambda: shutil.rmtree(folder, ignore_errors=True))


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
