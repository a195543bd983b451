"""Cross-reference checks shared by the document kinds."""

from __future__ import annotations

from missionctl.errors import Location
from missionctl.spec.yamlio import Document

__all__ = ["duplicate_problems"]


def duplicate_problems(
    doc: Document, section: str, key: str, noun: str, *, verb: str = "defined"
) -> list[tuple[Location, str]]:
    """One problem per item of the list ``section`` whose ``key`` repeats an earlier item's.

    Only items that passed the schema take part (see :meth:`Document.items`).
    """
    first: dict[object, int] = {}
    problems: list[tuple[Location, str]] = []
    for i, item in doc.items(section):
        value = item[key]
        if value in first:
            line = doc.location((section, first[value], key)).line
            problems.append(
                (
                    doc.location((section, i, key)),
                    f"{section}[{i}].{key}: duplicate {noun} '{value}' "
                    f"(first {verb} at line {line})",
                )
            )
        else:
            first[value] = i
    return problems
