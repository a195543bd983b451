"""The hostile-input suite: every case under 2 GB of address space, bounded in time, exit 0 or
1 with one message, never a traceback (``tests/hostile/cases.py`` generates the cases)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import ROOT
from tests.hostile.cases import Case, yaml_cases
from tests.hostile.driver import LIMIT_KEY, MEMORY_LIMIT_BYTES

with tempfile.TemporaryDirectory() as _scratch:
    NAMES = sorted(yaml_cases(Path(_scratch)))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, Case], dict[str, Any]]:
    """Every case, written to a folder and run once by the driver, in one process."""
    folder = tmp_path_factory.mktemp("hostile")
    (folder / "inputs").mkdir()
    cases = yaml_cases(folder / "inputs")
    cases_file, results_file = folder / "cases.json", folder / "results.json"
    cases_file.write_text(json.dumps({name: asdict(case) for name, case in cases.items()}))
    subprocess.run(
        [sys.executable, "-m", "tests.hostile.driver", str(cases_file), str(results_file)],
        cwd=ROOT,
        check=True,
        timeout=sum(case.timeout_s for case in cases.values()),
    )
    return cases, json.loads(results_file.read_text())


def messages(result: dict[str, Any]) -> list[str]:
    """The lines that report problems: ``error: ...`` on stderr, or ``validate``'s lines."""
    lines = [line for line in result["stderr"].splitlines() if line.startswith("error: ")]
    lines += [line for line in result["stdout"].splitlines() if ": " in line]
    return lines


@pytest.mark.parametrize("name", NAMES)
def test_hostile_case(name: str, run: tuple[dict[str, Case], dict[str, Any]]) -> None:
    cases, results = run
    case, result = cases[name], results[name]
    assert result["escaped"] is None, result["escaped"]
    assert "Traceback" not in result["stderr"] + result["stdout"]
    assert result["exit"] == case.exit, result
    if case.exit == 1:
        (message,) = messages(result)
        assert case.message in message


def test_every_case_ran_under_2_gb(run: tuple[dict[str, Case], dict[str, Any]]) -> None:
    cases, results = run
    assert LIMIT_KEY not in cases
    assert MEMORY_LIMIT_BYTES == 2 * 2**30
    assert results[LIMIT_KEY]["rlimit_as"] == [MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES]
