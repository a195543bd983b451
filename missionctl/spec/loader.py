"""Loading and validating documents: the one entry point from YAML files to the typed model."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from missionctl.errors import Location, SpecError
from missionctl.spec.library import build_library, check_library
from missionctl.spec.mission import (
    build_mission,
    check_mission,
    check_mission_goals,
    is_file,
    resolve,
)
from missionctl.spec.model import CapabilityLibrary, Mission
from missionctl.spec.schema import check_kind, validate_schema
from missionctl.spec.yamlio import Document, FieldPath, load_document
from missionctl.terminal import github_data, github_property, printable

__all__ = [
    "LibraryCheck",
    "MissionCheck",
    "ValidationReport",
    "load_library",
    "load_mission",
    "locate_fields",
    "validate_paths",
]

#: A further check of a mission document, run by :func:`validate_paths` after the built-in ones
#: (for example the points against the map, which lives in a layer above ``spec``). It reads
#: the parts that passed the schema (:meth:`Document.items`) and returns located problems.
MissionCheck = Callable[[Document], list[tuple[Location, str]]]
#: A further check of a library that passed every check of its own (for example that its trees
#: can be synthesized, which needs ``bt``, a layer above). A library with problems here is not
#: used by the missions that name it, like one that failed its schema.
LibraryCheck = Callable[[Document, CapabilityLibrary], list[tuple[Location, str]]]

YAML_SUFFIXES = (".yaml", ".yml")


@dataclass
class _Session:
    """Caches libraries by resolved path so each is read and reported once per run."""

    libraries: dict[Path, CapabilityLibrary | None] = field(default_factory=dict)
    problems: list[tuple[Location, str]] = field(default_factory=list)
    checks: Sequence[LibraryCheck] = ()

    def library(self, path: Path) -> CapabilityLibrary | None:
        key = path.resolve()
        if key not in self.libraries:
            try:
                doc, library = _library_document(path)
            except SpecError as exc:
                self.problems.extend(exc.problems)
                self.libraries[key] = None
            else:
                found = [problem for check in self.checks for problem in check(doc, library)]
                self.problems.extend(found)
                self.libraries[key] = None if found else library
        return self.libraries[key]


def _checked(path: Path, expect: str | None = None) -> tuple[Document, list[tuple[Location, str]]]:
    """The document with its failed parts marked, and its schema problems.

    A file that cannot be read, or whose ``kind`` is missing or wrong, raises: nothing in it
    can be checked further.
    """
    doc = load_document(path)
    kind = check_kind(doc)
    if expect is not None and kind != expect:
        raise doc.error(("kind",), f"expected kind '{expect}', got '{kind}'")
    problems, doc = validate_schema(doc, kind)
    return doc, problems


def _library_document(path: Path) -> tuple[Document, CapabilityLibrary]:
    doc, problems = _checked(path, "CapabilityLibrary")
    problems += check_library(doc)
    if problems:
        raise SpecError(problems)
    return doc, build_library(doc)


def _load_library(path: Path) -> CapabilityLibrary:
    return _library_document(path)[1]


def load_library(path: str | Path) -> CapabilityLibrary:
    """Load, validate and type a ``CapabilityLibrary`` file. Raises :class:`SpecError`."""
    return _load_library(Path(path))


def _mission_problems(
    doc: Document, session: _Session
) -> tuple[list[tuple[Location, str]], dict[int, CapabilityLibrary]]:
    """The cross-reference problems of the parts of a mission that passed the schema, and the
    libraries of its agents; problems inside a library go to the session."""
    problems = check_mission(doc)
    libraries: dict[int, CapabilityLibrary] = {}
    for i, agent in doc.items("agents"):
        target = resolve(doc, agent["library"])
        if is_file(target):  # a missing one is a problem of check_mission
            lib = session.library(target)
            if lib is not None:
                libraries[i] = lib
    problems.extend(check_mission_goals(doc, libraries))
    return problems, libraries


def load_mission(path: str | Path) -> Mission:
    """Load, validate and type a ``Mission`` file and the libraries it references."""
    doc, problems = _checked(Path(path), "Mission")
    session = _Session()
    cross, libraries = _mission_problems(doc, session)
    problems += cross
    if session.problems or problems:
        raise SpecError(session.problems + problems)
    return build_mission(doc, libraries)


@dataclass(frozen=True)
class ValidationReport:
    """The outcome of :func:`validate_paths`: the files checked and every problem found."""

    files: tuple[Path, ...]
    problems: tuple[tuple[Location, str], ...]
    #: What could not be checked, and why (for example a mesh map that was never imported).
    notes: tuple[str, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_json(self) -> list[dict[str, object]]:
        """Every problem as ``{file, line, column, path, message}`` (``validate --format json``)."""
        return [
            {
                "file": loc.file,
                "line": loc.line,
                "column": loc.column,
                "path": loc.path,
                "message": msg,
            }
            for loc, msg in self.problems
        ]

    def to_text(self) -> str:
        """One ``FILE:LINE:COLUMN: message`` line per problem, as editors parse them (control
        characters in a path or a name spelled out, see :mod:`missionctl.terminal`)."""
        return "".join(
            f"{printable(loc.prefix(), newlines=False)}: {printable(msg, newlines=False)}\n"
            for loc, msg in self.problems
        )

    def to_github(self) -> str:
        """One GitHub Actions ``::error`` annotation per problem, escaped by GitHub's rules: a
        crafted file name cannot close the annotation and start another."""
        return "".join(
            f"::error file={github_property(loc.file)},line={loc.line},col={loc.column}"
            f"::{github_data(msg)}\n"
            for loc, msg in self.problems
        )

    def summary(self) -> str:
        """``3 files valid`` or ``2 problems in 3 files checked``."""
        n = len(self.files)
        files = f"{n} file{'s' if n != 1 else ''}"
        if self.ok:
            return f"{files} valid"
        p = len(self.problems)
        return f"{p} problem{'s' if p != 1 else ''} in {files} checked"


def _collect(paths: list[Path]) -> tuple[list[Path], list[tuple[Location, str]]]:
    files: list[Path] = []
    problems: list[tuple[Location, str]] = []
    for path in paths:
        if path.is_dir():
            found = sorted(p for p in path.rglob("*") if p.suffix in YAML_SUFFIXES and p.is_file())
            if not found:
                problems.append((Location(str(path), 1, 1), "no YAML files in this folder"))
            files.extend(found)
        elif path.exists():
            files.append(path)
        else:
            problems.append((Location(str(path), 1, 1), "file not found"))
    return files, problems


def validate_paths(
    paths: Sequence[Path],
    *,
    mission_checks: Sequence[MissionCheck] = (),
    library_checks: Sequence[LibraryCheck] = (),
) -> ValidationReport:
    """Validate files and folders (recursively, ``*.yaml`` and ``*.yml``), collecting all problems.

    A mission's libraries are validated with it; problems in a library are reported once, at the
    library's own file, however many missions and folders reach it. Each of ``mission_checks``
    runs on every mission document that could be read, each of ``library_checks`` on every
    library that passed its own checks.
    """
    files, problems = _collect(list(paths))
    session = _Session(checks=library_checks)
    for path in files:
        try:
            doc, schema_problems = _checked(path)
            if doc.data["kind"] == "CapabilityLibrary":
                session.library(path)  # reports its problems once, however many missions use it
            else:
                problems.extend(schema_problems)
                problems.extend(_mission_problems(doc, session)[0])
                for check in mission_checks:
                    problems.extend(check(doc))
        except SpecError as exc:
            problems.extend(exc.problems)
    problems.extend(session.problems)
    unique: list[tuple[Location, str]] = []
    seen: set[tuple[str, int, int, str]] = set()
    # Through SpecError, which keeps every message on one line (a value may hold a newline).
    for loc, msg in SpecError(problems).problems:
        ident = (loc.file, loc.line, loc.column, msg)
        if ident not in seen:
            seen.add(ident)
            unique.append((loc, msg))
    unique.sort(key=lambda p: (p[0].file, p[0].line, p[0].column))
    return ValidationReport(files=tuple(files), problems=tuple(unique))


def locate_fields(path: Path, fields: Sequence[FieldPath]) -> list[Location | None]:
    """Where each field is written in the YAML file ``path``; None for a field the file does not
    have (a mission changed in code) and for every field if the file cannot be read.

    For messages about a loaded mission (``plan``, ``run``) that should point at the same
    ``FILE:LINE:COLUMN`` as ``validate`` does.
    """
    try:
        doc = load_document(path)
    except SpecError:
        return [None] * len(fields)
    return [doc.location(f) if f in doc.value_marks else None for f in fields]
