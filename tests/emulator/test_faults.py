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
        ({"vehicles": {"x": {}}}, "f.yaml: vehicles.x: expected a system id (1 to 255), got 'x'"),
        # Booleans are no numbers (YAML's true is Python's 1), floats and 0 are no system ids.
        ({"vehicles": {True: {}}}, "f.yaml: vehicles.True: expected a system id (1 to 255)"),
        ({"vehicles": {1.5: {}}}, "f.yaml: vehicles.1.5: expected a system id (1 to 255)"),
        ({"vehicles": {"0": {}}}, "f.yaml: vehicles.0: expected a system id (1 to 255), got '0'"),
        ({"vehicles": {1: {}, "1": {}}}, "f.yaml: vehicles.1: system id 1 is given twice"),
        (
            {"all": {"loss_in": True}},
            "f.yaml: all.loss_in: must be a probability in [0, 1], got True",
        ),
        (
            {"all": {"ack_loss": float("nan")}},
            "f.yaml: all.ack_loss: must be a probability in [0, 1], got nan",
        ),
        (
            {"all": {"ack_lost": True}},
            "f.yaml: all.ack_lost: must be a count from 0 to 1,000,000, got True",
        ),
        (
            {"all": {"reject_first": 10**400}},
            "f.yaml: all.reject_first: must be a count from 0 to 1,000,000, got an integer of 401 "
            "digits",
        ),
        (
            {"all": {"reject_commands": [176, False]}},
            "f.yaml: all.reject_commands: must be a list of MAV_CMD ids (0 to 65535), got [176, "
            "False]",
        ),
        ({"all": {"ack_duplicate": "no"}}, "f.yaml: all.ack_duplicate: must be true or false"),
        ({"all": {"delay_in_s": False}}, "f.yaml: all.delay_in_s: must be a number of seconds"),
        ({"seed": True}, "f.yaml: seed must be an integer from 0 to 4294967295, got True"),
        ({"seed": 2**64}, "f.yaml: seed must be an integer from 0 to 4294967295, got 1844"),
        (
            {"all": {"mode_change": {"at_s": 1, "to": "POSCTL", "when": 2}}},
            "f.yaml: all.mode_change: unknown key 'when' (known: after_takeoff_s, at_s, to)",
        ),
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


def test_yaml_booleans_and_nan_in_a_fault_file_are_refused_with_their_line(
    tmp_path: Path,
) -> None:
    """As written in YAML (``true``, ``.nan``), through ``load_faults``, as ``emulate`` reads."""
    for text, message in (
        ("all: {loss_out: true}\n", "all.loss_out: must be a probability in [0, 1], got True"),
        ("vehicles: {1: {delay_out_s: .nan}}\n", "delay_out_s: must be a finite number, got .nan"),
        ("all: {link_loss_s: [.inf, null]}\n", "link_loss_s: must be a finite number, got .inf"),
    ):
        path = tmp_path / "f.yaml"
        path.write_text(text)
        with pytest.raises(MissionError) as err:
            load_faults(path)
        assert str(err.value).endswith(message), str(err.value)


def test_missing_file_is_a_mission_error(tmp_path: Path) -> None:
    with pytest.raises(MissionError, match="cannot read fault file"):
        load_faults(tmp_path / "nope.yaml")
