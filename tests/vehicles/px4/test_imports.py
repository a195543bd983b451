"""pymavlink is imported only when a link or an emulator opens, never by importing missionctl."""

from __future__ import annotations

import subprocess
import sys


def test_importing_px4_and_emulator_does_not_import_pymavlink() -> None:
    code = (
        "import sys, missionctl.cli, missionctl.vehicles.px4, missionctl.emulator; "
        "print('pymavlink' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_pymavlink_is_imported_as_mavlink_2() -> None:
    code = (
        "from missionctl.vehicles.px4.mavlink import mavutil; import os; m = mavutil(); "
        "print(os.environ['MAVLINK20'], m.mavlink.WIRE_PROTOCOL_VERSION)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["1", "2.0"]
