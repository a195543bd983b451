"""``missionctl emulate`` as a stand-alone server: endpoints, a dispatcher connects, Ctrl-C exits 0."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from missionctl.cli import app
from missionctl.emulator import free_udp_ports
from missionctl.vehicles.px4 import Px4Vehicle, ScaledClock


def test_emulate_serves_until_interrupted() -> None:
    (base,) = free_udp_ports(1)
    proc = subprocess.Popen(
        [sys.executable, "-m", "missionctl", "emulate", "--vehicles", "1",
         "--base-port", str(base), "--vehicle-base-port", "0", "--time-scale", "4", "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    vehicle = None
    try:
        assert proc.stdout is not None
        lines = []
        while not lines or lines[-1] != "}\n":  # one indented JSON document, then it serves
            lines.append(proc.stdout.readline())
        doc = json.loads("".join(lines))
        assert doc["vehicles"][0]["system_id"] == 1
        assert doc["vehicles"][0]["sends_to"] == f"127.0.0.1:{base}"
        url = doc["vehicles"][0]["dispatcher_url"]
        assert url == f"udpin:127.0.0.1:{base}"
        vehicle = Px4Vehicle(
            "uav1", url=url, system_id=1, origin_enu_m=(0.0, 0.0, 0.0), clock=ScaledClock(4.0)
        )
        vehicle.wait_ready(20.0)
    finally:
        if vehicle is not None:
            vehicle.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    assert "PX4 emulator: system 1 on 127.0.0.1:" in err
    assert err.rstrip().endswith("stopped")


def test_emulate_bad_fault_file_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "f.yaml"
    path.write_text("all: {loss_in: 2}\n")
    result = CliRunner().invoke(app, ["emulate", "--faults", str(path)])
    assert result.exit_code == 1
    assert f"{path}: all.loss_in: must be a probability in [0, 1], got 2" in str(result.exception)


def test_emulate_has_help_for_every_option() -> None:
    result = CliRunner().invoke(app, ["emulate", "--help"])
    assert result.exit_code == 0
    for option in ("--vehicles", "--map", "--faults", "--mission", "--time-scale", "--json"):
        assert option in result.output
