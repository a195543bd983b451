"""Hostile MAVLink traffic (``tests/hostile/mavlink_traffic.py``) against a flying emulated PX4
and its dispatcher, in one process under 2 GB: every case leaves the vehicle flying and the
dispatcher without a fault, and none takes long."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import ROOT
from tests.hostile.mavlink_traffic import CASES, MEMORY_LIMIT_BYTES


@pytest.fixture(scope="module")
def results(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    path = Path(tmp_path_factory.mktemp("mavlink")) / "results.json"
    subprocess.run(
        [sys.executable, "-m", "tests.hostile.mavlink_traffic", str(path)],
        cwd=ROOT,
        check=True,
        timeout=600,
    )
    doc: dict[str, Any] = json.loads(path.read_text())
    return doc


@pytest.mark.parametrize("name", sorted(CASES))
def test_hostile_traffic(name: str, results: dict[str, Any]) -> None:
    result = results[name]
    assert result["problem"] is None, result["problem"]
    assert result["seconds"] < 60.0


def test_the_traffic_ran_under_2_gb(results: dict[str, Any]) -> None:
    assert MEMORY_LIMIT_BYTES == 2 * 2**30 and "_limits" not in CASES
    assert results["_limits"]["rlimit_as"] == [MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES]
