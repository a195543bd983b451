"""``missionctl agent``: one word for two things, ``agent MISSION --name NAME`` (an agent on its
own machine) and ``agent command AGENT COMMAND`` (an operator's command); usage errors exit 2,
bad input 1, with the messages a user sees."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.conftest import ROOT

MISSION = "examples/field_demo/mission.yaml"


def _missionctl(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(Path(sys.executable).parent / "missionctl"), *args],  # the installed command
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_the_group_explains_both_forms() -> None:
    out = _missionctl("agent", "--help")
    assert out.returncode == 0
    assert "missionctl agent MISSION --name NAME runs one agent on this machine" in out.stdout
    assert "command  Send an agent an operator command." in out.stdout
    run_help = _missionctl("agent", MISSION, "--help")
    assert run_help.stdout.startswith("Usage: missionctl agent [OPTIONS] {MISSION}")
    for option in ("--name", "--sim", "--px4", "--emulate", "--listen", "--connect", "--json"):
        assert option in run_help.stdout


def test_usage_errors_exit_2() -> None:
    no_name = _missionctl("agent", MISSION)
    assert no_name.returncode == 2
    assert no_name.stderr.startswith("Usage: missionctl agent [OPTIONS] {MISSION}")
    assert "Missing option '--name'" in no_name.stderr
    both = _missionctl("agent", MISSION, "--name", "uav1", "--sim", "--px4")
    assert both.returncode == 2
    assert "Invalid value for --px4: choose --sim or --px4" in both.stderr
    alone = _missionctl("agent", MISSION, "--name", "uav1", "--emulate")
    assert alone.returncode == 2
    assert "Invalid value for --emulate: --emulate needs --px4" in alone.stderr


def test_an_agent_the_mission_does_not_have_exits_1() -> None:
    out = _missionctl("agent", MISSION, "--name", "uav9")
    assert out.returncode == 1
    assert out.stderr == (
        f"error: {MISSION}: no agent 'uav9' in this mission (agents: uav1, uav2, uav3)\n"
    )
