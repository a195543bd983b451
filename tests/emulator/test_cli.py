"""``missionctl emulate`` as a stand-alone server: endpoints, a dispatcher connects, Ctrl-C exits 0."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from missionctl.cli import app
from missionctl.emulator import free_udp_ports
from missionctl.mavlink import ScaledClock, signing_key_from_text
from missionctl.vehicles.px4 import Px4Vehicle
from missionctl.vehicles.px4.params import WATCHED
from tests.conftest import FIELD_DEMO, LIBRARIES, CliRun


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


def test_emulate_mission_takes_system_ids_and_the_missions_signing_key(tmp_path: Path) -> None:
    # emulate --mission goes through start_for_mission: the agents' system_id and the key in
    # the variable that mavlink.signing_key_env names (its own copy ignored both).
    ports = free_udp_ports(3)
    text = FIELD_DEMO.read_text().replace("../../capability_libraries/", f"{LIBRARIES}/")
    for i, port in enumerate(ports):
        text = text.replace(f"link: udpin:127.0.0.1:{14540 + i}", f"link: udpin:127.0.0.1:{port}")
    text = text.replace(
        f"link: udpin:127.0.0.1:{ports[1]}", f"link: udpin:127.0.0.1:{ports[1]}\n    system_id: 7"
    )
    text += "mavlink: {signing_key_env: TEST_EMULATE_KEY}\n"
    mission = tmp_path / "mission.yaml"
    mission.write_text(text)
    env = {**os.environ, "TEST_EMULATE_KEY": "a mine's passphrase"}
    env.pop("MISSIONCTL_MAVLINK_KEY", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "missionctl", "emulate", "--mission", str(mission),
         "--vehicle-base-port", "0", "--time-scale", "4", "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    vehicle = None
    try:
        doc = _endpoints(proc)
        assert [v["system_id"] for v in doc["vehicles"]] == [1, 7, 3]
        assert [v["sends_to"] for v in doc["vehicles"]] == [f"127.0.0.1:{p}" for p in ports]
        assert doc["vehicles"][1]["spawn_enu_m"] == [4.0, 32.0, 1.0]
        vehicle = Px4Vehicle(
            "uav2",
            url=f"udpin:127.0.0.1:{ports[1]}",
            system_id=7,
            origin_enu_m=(4.0, 32.0, 1.0),
            clock=ScaledClock(4.0),
            signing_key=signing_key_from_text("a mine's passphrase"),
        )
        vehicle.wait_ready(20.0)  # signed heartbeats from system 7: only then is it ready
        # A rehearsal's vehicles are set up for a mine, so that run --px4 flies them.
        deadline = time.monotonic() + 10.0
        while vehicle.params.missing(WATCHED) and time.monotonic() < deadline:
            vehicle.params.request(WATCHED)
            time.sleep(0.2)
        assert vehicle.params.values["COM_OBL_RC_ACT"] == 4  # Land
    finally:
        if vehicle is not None:
            vehicle.close()
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err


def _endpoints(proc: subprocess.Popen[str]) -> dict[str, Any]:
    """The JSON document ``emulate --json`` prints before it serves."""
    assert proc.stdout is not None
    lines: list[str] = []
    while not lines or lines[-1] != "}\n":
        line = proc.stdout.readline()
        assert line, f"emulate exited: {proc.communicate(timeout=10)[1]}"
        lines.append(line)
    doc: dict[str, Any] = json.loads("".join(lines))
    return doc


def test_emulate_prints_a_vehicles_error_at_once(
    cli: CliRun, monkeypatch: pytest.MonkeyPatch
) -> None:
    # While it serves, an error of any vehicle (here: a message it could not handle) is
    # printed on stderr as it happens, not kept until the end.
    import missionctl.emulator as emulator

    printed_while_serving: list[bool] = []

    def serve(fleet: emulator.EmulatorFleet) -> None:
        fleet.vehicle(0)._message_error("HEARTBEAT {...}", ZeroDivisionError("x"))
        printed_while_serving.append(True)
        fleet.stop()

    monkeypatch.setattr(emulator, "serve_until_stopped", serve)
    (base,) = free_udp_ports(1)
    code, _, err = cli("emulate", "--base-port", str(base), "--vehicle-base-port", "0")
    assert code == 0 and printed_while_serving == [True]
    assert "px4-emulator-1: ZeroDivisionError('x') handling HEARTBEAT {...} (it goes on)" in err


def test_a_mission_naming_an_unset_signing_variable_is_refused(
    tmp_path: Path, cli: CliRun, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv("TEST_UNSET_KEY", raising=False)
    text = FIELD_DEMO.read_text().replace("../../capability_libraries/", f"{LIBRARIES}/")
    mission = tmp_path / "mission.yaml"
    mission.write_text(text + "mavlink: {signing_key_env: TEST_UNSET_KEY}\n")
    code, _, err = cli("emulate", "--mission", str(mission), "--vehicle-base-port", "0")
    assert code == 1
    assert err.strip() == (
        f"error: {mission}: mavlink.signing_key_env names $TEST_UNSET_KEY, which is not set: "
        "refusing to fly unsigned (set it, or remove signing_key_env)"
    )
