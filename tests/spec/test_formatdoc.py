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
