"""pymavlink is imported only when a link or an emulator opens, never by importing missionctl."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT


def test_importing_px4_and_emulator_does_not_import_pymavlink() -> None:
    code = (
        "import sys, missionctl.cli, missionctl.mavlink, missionctl.vehicles.px4, missionctl.emulator, "
        "missionctl.px4_session; "
        "print('pymavlink' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pymavlink_is_imported_as_mavlink_2() -> None:
    code = (
        "from missionctl.mavlink.codec import mavutil; import os; m = mavutil(); "
        "print(os.environ['MAVLINK20'], m.mavlink.WIRE_PROTOCOL_VERSION)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "2.0"]


def _imports(package: Path) -> set[tuple[str, str]]:
    """(module file, imported missionctl module) for every import under ``package``."""
    found: set[tuple[str, str]] = set()
    for path in package.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                found.add((path.name, node.module))
            elif isinstance(node, ast.Import):
                found.update((path.name, alias.name) for alias in node.names)
    return {(f, m) for f, m in found if m.startswith("missionctl")}


def test_the_dispatcher_and_the_emulator_never_import_each_other() -> None:
    pkg = ROOT / "missionctl"
    emulator, vehicles, leaf = (
        _imports(pkg / "emulator"),
        _imports(pkg / "vehicles"),
        _imports(pkg / "mavlink"),
    )
    assert [i for i in emulator if i[1].startswith("missionctl.vehicles")] == []
    assert [i for i in vehicles if i[1].startswith("missionctl.emulator")] == []
    # The leaf they share imports neither (nor anything above it but the model, the errors and
    # the keys from text that the mission key shares with MAVLink signing).
    assert {m for _, m in leaf} <= {
        "missionctl.errors",
        "missionctl.keys",
        "missionctl.spec.model",
        *(
            f"missionctl.mavlink.{name}"
            for name in ("clock", "codec", "enums", "frames", "links", "modes")
        ),
    }
