"""The fault file of ``missionctl emulate --faults``: parsing and its error messages."""

from __future__ import annotations

from pathlib import Path

import pytest

from missionctl.emulator import load_faults, parse_faults
from missionctl.errors import MissionError
from missionctl.mavlink import Px4Mode


def test_all_applies_to_every_vehicle_and_vehicles_override(tmp_path: Path) -> None:
    path = tmp_path / "faults.yaml"
    path.write_text(
        "seed: 3\n"
        "all: {loss_in: 0.05, loss_out: 0.05}\n"
        "vehicles:\n"
        "  2:\n"
        "    ack_lost: 1\n"
        "    reject_first: 2\n"
        "    reject_commands: [176]\n"
        "    link_loss_s: [30, null]\n"
        "    mode_change: {after_takeoff_s: 15, to: AUTO_LOITER}\n"
    )
    plan = load_faults(path)
    assert plan.seed == 3
    one, two = plan.for_vehicle(1), plan.for_vehicle(2)
    assert one.loss_in == 0.05 and one.ack_lost == 0
    assert two.loss_out == 0.05 and two.ack_lost == 1  # inherits 'all'
    assert two.reject_commands == (176,)
    assert two.link_down(31.0) and not two.link_down(29.0)
    assert two.mode_change_after_takeoff_s == 15.0
    assert two.mode_change_to is Px4Mode.AUTO_LOITER


def test_json_fault_file(tmp_path: Path) -> None:
    path = tmp_path / "faults.json"
    path.write_text('{"vehicles": {"1": {"reboot_at_s": 12}}}')
    assert load_faults(path).for_vehicle(1).reboot_at_s == 12.0


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        (
            {"all": {"loss_in": 1.5}},
            "f.yaml: all.loss_in: must be a probability in [0, 1], got 1.5",
        ),
        ({"vehicles": {"x": {}}}, "f.yaml: vehicles.x: expected a system id (1, 2, ...)"),
        (
            {"all": {"mode_change": {"at_s": 1, "to": "FLY"}}},
            "f.yaml: all.mode_change.to: unknown PX4 mode 'FLY'",
        ),
        (
            {"all": {"link_loss_s": [1]}},
            "f.yaml: all.link_loss_s: must be [start_s, end_s or null], got [1]",
        ),
        ({"oops": 1}, "f.yaml: unknown top-level key(s) ['oops']"),
        # Numbers under the rule of every mission time: finite, at most 1,000,000 s.
        (
            {"all": {"delay_out_s": float("nan")}},
            "f.yaml: all.delay_out_s: must be a finite number, got .nan",
        ),
        (
            {"vehicles": {1: {"reboot_at_s": float("inf")}}},
            "f.yaml: vehicles.1.reboot_at_s: must be a finite number, got .inf",
        ),
        (
            {"all": {"link_loss_s": [float("nan"), None]}},
            "f.yaml: all.link_loss_s: must be a finite number, got .nan",
        ),
        (
            {"all": {"mode_change": {"at_s": "soon"}}},
            "f.yaml: all.mode_change.at_s: must be a number of seconds >= 0, got 'soon'",
        ),
        (
            {"all": {"heartbeat_stop_at_s": 10**400}},
            "f.yaml: all.heartbeat_stop_at_s: must be at most 1000000 in size, got an integer of "
            "401 digits",
        ),
    ],
)
def test_bad_fault_files_name_the_key(doc: object, message: str) -> None:
    with pytest.raises(MissionError) as err:
        parse_faults(doc, "f.yaml")
    assert str(err.value).startswith(message)


def test_unknown_fault_lists_the_known_ones() -> None:
    with pytest.raises(
        MissionError, match=r"all.packet_loss: unknown fault 'packet_loss' \(known: "
    ):
        parse_faults({"all": {"packet_loss": 0.1}}, "f.yaml")


def test_missing_file_is_a_mission_error(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match="cannot read fault file"):
        load_faults(tmp_path / "nope.yaml")
