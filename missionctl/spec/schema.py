"""JSON-Schema validation of documents, with messages that point at the YAML a user wrote.

There is one schema per ``kind`` in ``schemas/`` (shipped inside the wheel as
``missionctl/schemas``). jsonschema's raw messages are rewritten into short sentences that name
the field; the location comes from the document's marks.
"""

from __future__ import annotations

import difflib
import functools
import json
import math
from importlib import resources
from pathlib import Path
from typing import Any

from jsonschema import Draft202012Validator
from jsonschema.exceptions import ValidationError, best_match

from missionctl.errors import Location, SpecError
from missionctl.spec.numbers import show_number
from missionctl.spec.yamlio import Document, FieldPath, format_path

__all__ = ["KINDS", "did_you_mean", "schema_for", "schema_path", "validate_schema"]

#: ``kind`` -> schema file name.
KINDS: dict[str, str] = {
    "CapabilityLibrary": "capability_library.schema.json",
    "Mission": "mission.schema.json",
}


def _schema_dir() -> Path:
    # In a wheel the schemas live inside the package; in a source checkout (editable install)
    # they are the top-level ``schemas/`` folder next to the package.
    packaged = Path(str(resources.files("missionctl"))) / "schemas"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parents[2] / "schemas"


def schema_path(kind: str) -> Path:
    return _schema_dir() / KINDS[kind]


@functools.cache
def schema_for(kind: str) -> dict[str, Any]:
    with schema_path(kind).open(encoding="utf-8") as fh:
        schema: dict[str, Any] = json.load(fh)
    return schema


@functools.cache
def _validator(kind: str) -> Draft202012Validator:
    return Draft202012Validator(schema_for(kind))


def did_you_mean(word: str, choices: list[str] | tuple[str, ...] | set[str]) -> str:
    """`` (did you mean 'x'?)`` when a close name exists, else the empty string."""
    close = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in choices}
        if word.lower() in lowered:
            close = [lowered[word.lower()]]
    return f" (did you mean '{close[0]}'?)" if close else ""


_TYPE_NAMES = {
    "object": "a mapping",
    "array": "a list",
    "string": "a string",
    "number": "a number",
    "integer": "an integer",
    "boolean": "true or false",
    "null": "null",
}


def _describe(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        shown = value if len(value) <= 40 else value[:37] + "..."
        return f"string '{shown}'"
    return f"{value!r}"


def _quote(value: Any) -> str:
    """A scalar as a user wrote it: strings in quotes, other values described."""
    return f"'{value}'" if isinstance(value, str) else _describe(value)


_BOUNDS = {"exclusiveMinimum": "greater than", "minimum": "at least", "maximum": "at most"}


def _message(error: ValidationError, doc: Document) -> tuple[FieldPath, str, bool]:
    """(path, message, point-at-key) for one schema error."""
    path: FieldPath = tuple(error.absolute_path)
    where = format_path(path) or "top level"
    v = error.validator
    value = error.instance
    expected: Any = error.validator_value
    schema = error.schema if isinstance(error.schema, dict) else {}
    if v == "additionalProperties" and isinstance(value, dict):
        allowed = list(schema.get("properties", {}))
        extra = [k for k in value if k not in allowed]
        key = str(extra[0]) if extra else "?"
        hint = did_you_mean(key, allowed)
        if not hint:
            hint = f" (allowed: {', '.join(allowed)})"
        return (*path, key), f"{where}: unknown field '{key}'{hint}", True
    if v == "required":
        missing = str(expected[0]) if expected else "?"
        for name in expected:
            if isinstance(value, dict) and name not in value:
                missing = str(name)
                break
        return path, f"{where}: missing required field '{missing}'", False
    if v == "type":
        names = [expected] if isinstance(expected, str) else list(expected)
        want = " or ".join(_TYPE_NAMES.get(n, n) for n in names)
        return path, f"{where}: expected {want}, got {_describe(value)}", False
    if v == "enum":
        choices = ", ".join(str(c) for c in expected)
        hint = did_you_mean(str(value), [str(c) for c in expected])
        return path, f"{where}: {_quote(value)} is not one of {choices}{hint}", False
    if v == "const":
        return path, f"{where}: expected '{error.validator_value}', got {_describe(value)}", False
    if v in _BOUNDS:
        got = show_number(value) if isinstance(value, int | float) else _describe(value)
        bound = show_number(expected)
        return path, f"{where}: must be {_BOUNDS[v]} {bound}, got {got}", False
    if v in ("minItems", "maxItems") and isinstance(value, list):
        if schema.get("minItems") == schema.get("maxItems"):
            n = schema.get("minItems")
            return path, f"{where}: expected {n} items, got {len(value)}", False
        if v == "minItems":
            return path, f"{where}: expected at least {error.validator_value} items", False
        return path, f"{where}: expected at most {error.validator_value} items", False
    if v == "minLength":
        return path, f"{where}: must not be empty", False
    if v == "pattern":
        if "title" in schema:  # a form named in words, which says more than its regex
            return path, f"{where}: {_quote(value)} is not {schema['title']}", False
        return path, f"{where}: {_describe(value)} does not match {error.validator_value}", False
    if v == "uniqueItems":
        return path, f"{where}: items must be unique", False
    if v in ("oneOf", "anyOf") and error.context:
        return _message(best_match(error.context), doc)
    return path, f"{where}: {error.message}", False


def _not_finite(data: Any) -> list[tuple[FieldPath, float]]:
    """Every NaN or infinity in the data, with its path (iterative: the document is bounded)."""
    found: list[tuple[FieldPath, float]] = []
    stack: list[tuple[FieldPath, Any]] = [((), data)]
    seen: set[int] = set()  # an alias is one object: look at it once
    while stack:
        path, value = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            found.append((path, value))
        elif isinstance(value, dict | list) and id(value) not in seen:
            seen.add(id(value))
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack.extend(((*path, k), v) for k, v in items)
    return found


def validate_schema(doc: Document, kind: str) -> tuple[list[tuple[Location, str]], Document]:
    """Every schema problem of a document, located and sorted by position, and the document
    with the parts that hold them marked failed (see :meth:`Document.with_failures`).

    On top of the schema, no number anywhere may be NaN or infinite: JSON Schema's range
    checks let NaN through (see :mod:`missionctl.spec.numbers`).
    """
    problems: list[tuple[Location, str]] = []
    failed: list[FieldPath] = []
    seen: set[tuple[int, int, str]] = set()

    def add(path: FieldPath, message: str, loc: Location) -> None:
        failed.append(path)
        ident = (loc.line, loc.column, message)
        if ident not in seen:
            seen.add(ident)
            problems.append((loc, message))

    not_finite = _not_finite(doc.data)
    for path, value in not_finite:
        where = format_path(path) or "top level"
        message = f"{where}: must be a finite number, got {show_number(value)}"
        add(path, message, doc.location(path))
    reported = {path for path, _ in not_finite}
    for error in _validator(kind).iter_errors(doc.data):
        if tuple(error.absolute_path) in reported:
            continue  # an infinity is also past the maximum: one message is enough
        path, message, at_key = _message(error, doc)
        add(tuple(error.absolute_path), message, doc.location(path, key=at_key))
    problems.sort(key=lambda p: (p[0].line, p[0].column))
    return problems, doc.with_failures(failed)


def check_kind(doc: Document) -> str:
    """The document's ``kind``, or a :class:`SpecError` naming what is wrong with it."""
    data = doc.data
    known = ", ".join(KINDS)
    if "kind" not in data:
        raise doc.error((), f"missing 'kind'; expected one of {known}")
    kind = data["kind"]
    if not isinstance(kind, str) or kind not in KINDS:
        hint = did_you_mean(str(kind), list(KINDS))
        raise doc.error(("kind",), f"unknown kind {_quote(kind)}{hint}; expected one of {known}")
    return kind


def raise_problems(problems: list[tuple[Location, str]]) -> None:
    if problems:
        raise SpecError(problems)
