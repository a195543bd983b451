"""Link URLs: the one parser, its messages, and the mission schema's copy of its grammar."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from missionctl.errors import MissionError
from missionctl.mavlink import LINK_URL_PATTERN, LinkUrl, parse_link
from missionctl.mavlink.links import LINK_FORMS
from tests.conftest import FIELD_DEMO, LIBRARIES, ROOT, CliRun


@pytest.mark.parametrize(
    ("url", "parsed", "pymavlink"),
    [
        ("udpin:0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540), ("udpin:0.0.0.0:14540", {})),
        ("udp:127.0.0.1:1", LinkUrl("udp", "127.0.0.1", 1), ("udp:127.0.0.1:1", {})),
        ("udpout:10.0.0.2:65535", LinkUrl("udpout", "10.0.0.2", 65535), None),
        ("tcp:companion.local:5760", LinkUrl("tcp", "companion.local", 5760), None),
        ("tcpin:0.0.0.0:5760", LinkUrl("tcpin", "0.0.0.0", 5760), None),
        (
            "serial:/dev/ttyUSB0",
            LinkUrl("serial", device="/dev/ttyUSB0", baud=57600),
            ("/dev/ttyUSB0", {"baud": 57600}),
        ),
        (
            "serial:/dev/serial/by-id/usb-3DR:921600",
            LinkUrl("serial", device="/dev/serial/by-id/usb-3DR", baud=921600),
            ("/dev/serial/by-id/usb-3DR", {"baud": 921600}),
        ),
    ],
)
def test_good_urls(url: str, parsed: LinkUrl, pymavlink: tuple[str, dict[str, int]] | None) -> None:
    assert parse_link(url) == parsed
    if pymavlink is not None:
        assert parsed.pymavlink_args() == pymavlink


@pytest.mark.parametrize(
    ("url", "why"),
    [
        ("udpin:127.0.0.1:PORT", "the port 'PORT' is not a number"),
        ("udpin:127.0.0.1:70000", "the port 70000 is not in 1-65535"),
        ("udpin:127.0.0.1:0", "the port 0 is not in 1-65535"),
        ("udpin:14540", "expected udpin:HOST:PORT"),
        (
            "http://x:1",
            "unknown scheme 'http'; expected udpin:HOST:PORT, udp:HOST:PORT, "
            "udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or serial:DEVICE[:BAUD]",
        ),
        ("udpin:bad host:14540", "the host 'bad host' is not a host name or IPv4 address"),
        (
            "serial:ttyUSB0",
            "expected serial:DEVICE[:BAUD] with an absolute device path and a numeric baud",
        ),
        ("udpin:127.0.0.1:14540\n", "the port '14540\\n' is not a number"),
    ],
)
def test_bad_urls_say_what_is_wrong(url: str, why: str) -> None:
    with pytest.raises(MissionError) as err:
        parse_link(url, "agents.uav1.link")
    assert str(err.value) == f"agents.uav1.link: {url!r} is not a MAVLink link URL ({why})"


def test_the_mission_schema_checks_links_with_the_same_grammar() -> None:
    schema = json.loads((ROOT / "schemas" / "mission.schema.json").read_text())
    link = schema["$defs"]["agent"]["properties"]["link"]
    assert link["pattern"] == LINK_URL_PATTERN
    assert link["title"] == f"a MAVLink link URL: {LINK_FORMS}"


@given(st.text(max_size=40))
def test_the_schema_pattern_and_the_parser_agree(text: str) -> None:
    # jsonschema applies "pattern" with re.search; the parser matches the whole string.
    try:
        parse_link(text)
        parsed = True
    except MissionError:
        parsed = False
    searched = re.search(LINK_URL_PATTERN, text) is not None
    assert parsed == (searched and not text.endswith("\n"))


def test_str_is_a_url_that_parses_back() -> None:
    for url in ("udpin:0.0.0.0:14540", "serial:/dev/ttyACM0:115200"):
        assert str(parse_link(url)) == url
        assert parse_link(str(parse_link(url))) == parse_link(url)


def test_a_bad_link_is_a_validate_error_at_its_line(tmp_path: Path, cli: CliRun) -> None:
    text = (
        FIELD_DEMO.read_text()
        .replace("link: udpin:127.0.0.1:14541", "link: udpin:127.0.0.1:PORT")
        .replace("../../capability_libraries/", f"{LIBRARIES}/")
    )
    mission = tmp_path / "mission.yaml"
    mission.write_text(text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "PORT" in t)
    column = text.splitlines()[line - 1].index("udpin") + 1
    code, out, _ = cli("validate", str(mission))
    assert code == 1
    assert out.splitlines() == [
        f"{mission}:{line}:{column}: agents[1].link: 'udpin:127.0.0.1:PORT' is not a MAVLink "
        "link URL: udpin:HOST:PORT, udp:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
        "tcpin:HOST:PORT or serial:DEVICE[:BAUD]"
    ]
