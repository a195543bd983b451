"""Render the field reference of ``docs/formats.md`` from the JSON Schemas.

The reference tables in that file are generated, so they cannot drift from the schemas: a test
regenerates them and compares. Regenerate after changing a schema with
``python -m missionctl.spec.formatdoc docs/formats.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from missionctl.files import write_atomic
from missionctl.spec.schema import KINDS, schema_for

__all__ = ["BEGIN", "END", "render_reference", "update_file"]

BEGIN = "<!-- BEGIN GENERATED REFERENCE: do not edit; see missionctl/spec/formatdoc.py -->"
END = "<!-- END GENERATED REFERENCE -->"


def _type(prop: dict[str, Any]) -> str:
    if "$ref" in prop:
        name = prop["$ref"].rsplit("/", 1)[-1]
        return "[3 numbers]" if name == "vec3" else f"`{name}`"
    if "const" in prop:
        return f"`{prop['const']}`"
    if "enum" in prop:
        return " \\| ".join(f"`{v}`" for v in prop["enum"])
    if "oneOf" in prop:
        return " or ".join(_type(p) for p in prop["oneOf"])
    t = prop.get("type", "any")
    if t == "array":
        items = prop.get("items", {})
        inner = _type(items) if items else "any"
        if prop.get("minItems") is not None and prop.get("minItems") == prop.get("maxItems"):
            return f"[{prop['minItems']} × {inner}]"
        return f"list of {inner}"
    if (
        t == "object"
        and "additionalProperties" in prop
        and isinstance(prop["additionalProperties"], dict)
    ):
        return f"mapping of name → {_type(prop['additionalProperties'])}"
    return str(t)


def _constraints(prop: dict[str, Any]) -> str:
    parts = []
    if "exclusiveMinimum" in prop:
        parts.append(f"> {prop['exclusiveMinimum']}")
    if "minimum" in prop:
        parts.append(f"≥ {prop['minimum']}")
    if "maximum" in prop:
        parts.append(f"≤ {prop['maximum']:,}")
    if "pattern" in prop:
        # A titled pattern names its form in words; the regular expression is for machines.
        parts.append(prop["title"] if "title" in prop else f"matches `{prop['pattern']}`")
    return ", ".join(parts)


def _table(obj: dict[str, Any], defs: dict[str, Any] | None = None) -> list[str]:
    required = set(obj.get("required", []))
    rows = ["| field | type | required | default | description |", "|---|---|---|---|---|"]
    for name, prop in obj.get("properties", {}).items():
        default = f"`{prop['default']}`" if "default" in prop else ""
        desc = prop.get("description", "")
        if "$ref" in prop and not desc:
            target = prop["$ref"].rsplit("/", 1)[-1]
            sub = (defs or {}).get(target, {})
            # An object has its own section below; anything else (a vec3) says what it is here.
            desc = f"See `{target}` below." if _is_object(sub) else sub.get("description", "")
        extra = _constraints(prop)
        if extra:
            desc = f"{desc} ({extra})" if desc else extra
        req = "yes" if name in required else ""
        rows.append(f"| `{name}` | {_type(prop)} | {req} | {default} | {desc} |")
    return rows


def _section(
    heading: str, description: str | None, obj: dict[str, Any], defs: dict[str, Any]
) -> list[str]:
    """A ``####`` heading, its description (if any) and the field table of ``obj``."""
    lines = [f"#### {heading}", ""]
    if description:
        lines += [description, ""]
    return [*lines, *_table(obj, defs), ""]


def _is_object(node: dict[str, Any]) -> bool:
    return node.get("type") == "object" and "properties" in node


def render_reference() -> str:
    """The generated Markdown: one section per kind, one table per object."""
    out: list[str] = [BEGIN, ""]
    for kind in KINDS:
        schema = schema_for(kind)
        out += [f"### `kind: {kind}`", "", schema.get("description", ""), ""]
        defs = schema.get("$defs", {})
        out += _table(schema, defs)
        out.append("")
        for name, sub in defs.items():
            if _is_object(sub):
                out += _section(f"`{name}`", sub.get("description", ""), sub, defs)
            elif sub.get("type") == "array":
                item = sub.get("items", {})
                if isinstance(item, dict) and item.get("type") == "object":
                    out += _section(f"`{name}` items", sub.get("description"), item, defs)
        for prop_name, prop in schema.get("properties", {}).items():
            if _is_object(prop):
                out += _section(f"`{prop_name}`", prop.get("description", ""), prop, defs)
            items = prop.get("items", {})
            if prop.get("type") == "array" and items.get("type") == "object":
                out += _section(f"`{prop_name}` items", prop.get("description", ""), items, defs)
                for sub_name, sub in items.get("properties", {}).items():
                    if _is_object(sub):
                        out += _section(
                            f"`{prop_name}[].{sub_name}`", sub.get("description", ""), sub, defs
                        )
        for sub_name, sub in schema.get("$defs", {}).items():
            for field_name, field in sub.get("properties", {}).items():
                nested = field.get("items", field)
                if _is_object(nested):
                    title = f"{sub_name}.{field_name}" + ("[]" if nested is not field else "")
                    out += _section(f"`{title}`", field.get("description", ""), nested, defs)
    out.append(END)
    return "\n".join(out) + "\n"


def update_file(path: Path) -> bool:
    """Replace the generated block of ``path``; True if the file changed."""
    text = path.read_text(encoding="utf-8")
    start, end = text.index(BEGIN), text.index(END) + len(END) + 1
    new = text[:start] + render_reference() + text[end:]
    if new != text:
        write_atomic(path, new)
        return True
    return False


if __name__ == "__main__":
    update_file(Path(sys.argv[1]))
