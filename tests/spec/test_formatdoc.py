"""docs/formats.md carries the field reference generated from the schemas, up to date."""

from __future__ import annotations

from missionctl.spec.formatdoc import BEGIN, END, render_reference
from missionctl.spec.schema import KINDS, schema_for
from tests.conftest import ROOT


def test_formats_doc_matches_schemas() -> None:
    text = (ROOT / "docs" / "formats.md").read_text(encoding="utf-8")
    block = text[text.index(BEGIN) : text.index(END) + len(END) + 1]
    assert block == render_reference(), (
        "docs/formats.md is stale: run python -m missionctl.spec.formatdoc docs/formats.md"
    )


def test_every_schema_field_is_documented() -> None:
    reference = render_reference()
    for kind in KINDS:
        schema = schema_for(kind)
        for name in schema["properties"]:
            assert f"| `{name}` |" in reference
        for sub in schema.get("$defs", {}).values():
            for name in sub.get("properties", {}):
                assert f"| `{name}` |" in reference


def test_every_section_and_field_says_something() -> None:
    # An empty section description, an empty field description, or a "See X below." with no
    # section X below are what a reader of docs/formats.md found before.
    import re

    reference = render_reference()
    sections = re.split(r"^#### ", reference, flags=re.MULTILINE)[1:]
    headings = {s.split("\n", 1)[0] for s in sections}
    for section in sections:
        heading, body = section.split("\n", 1)
        first = body.strip().split("\n", 1)[0]
        assert not first.startswith("| field"), f"section {heading} has no description"
    for row in re.findall(r"^\| `[^`]+` \|.*\|$", reference, flags=re.MULTILINE):
        description = row.rsplit("|", 2)[-2].strip()
        assert description, f"a field has no description: {row}"
        for name in re.findall(r"See `([^`]+)` below\.", description):
            assert f"`{name}`" in headings, f"{row} points to no section"
