"""The export formats by name, and writing one tree in every format (plus Graphviz renders)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Literal

from missionctl.bt.export_btcpp import to_btcpp
from missionctl.bt.export_dot import dot_available, render, to_dot
from missionctl.bt.export_json import to_json
from missionctl.bt.export_text import to_text
from missionctl.bt.tree import Node
from missionctl.errors import SynthesisError
from missionctl.files import write_atomic

__all__ = [
    "EXTENSIONS",
    "FORMATS",
    "Format",
    "export",
    "make_folder",
    "write_bytes",
    "write_text",
    "write_tree",
]

Format = Literal["text", "json", "dot", "btcpp"]

#: Exporter of each format: (tree, tree ID, named subtrees) -> text. The tree ID names the tree
#: where the format has a name; only BehaviorTree.CPP writes named subtrees as separate trees.
FORMATS: dict[str, Callable[[Node, str, Mapping[str, Node]], str]] = {
    "text": lambda node, tree_id, subtrees: to_text(node),
    "json": lambda node, tree_id, subtrees: to_json(node) + "\n",
    "dot": lambda node, tree_id, subtrees: to_dot(node, title=tree_id),
    "btcpp": lambda node, tree_id, subtrees: to_btcpp(node, tree_id=tree_id, subtrees=subtrees),
}
#: File extension of each format.
EXTENSIONS: dict[str, str] = {"text": "txt", "json": "json", "dot": "dot", "btcpp": "xml"}


def export(
    node: Node,
    fmt: str,
    *,
    tree_id: str = "MainTree",
    subtrees: Mapping[str, Node] | None = None,
) -> str:
    """The tree in format ``fmt`` (one of :data:`FORMATS`); see :func:`to_btcpp` for subtrees."""
    try:
        exporter = FORMATS[fmt]
    except KeyError:
        raise ValueError(f"unknown format {fmt!r}; expected one of {', '.join(FORMATS)}") from None
    return exporter(node, tree_id, subtrees or {})


def write_text(path: Path, text: str) -> Path:
    """Write a UTF-8 file (atomically, see :func:`missionctl.files.atomic_output`); an unwritable
    path is a :class:`SynthesisError` naming it."""
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise SynthesisError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path


def write_bytes(path: Path, data: bytes) -> Path:
    """Write a binary file (atomically); an unwritable path is a :class:`SynthesisError`."""
    try:
        write_atomic(path, data)
    except OSError as exc:
        raise SynthesisError(f"{path}: cannot write: {exc.strerror or exc}") from None
    return path


def make_folder(path: Path) -> Path:
    """Create a folder and its parents; a path that cannot be one is a :class:`SynthesisError`."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SynthesisError(f"{path}: cannot create folder: {exc.strerror or exc}") from None
    return path


def write_tree(
    node: Node,
    stem: Path,
    *,
    tree_id: str,
    subtrees: Mapping[str, Node] | None = None,
    renders: bool | None = None,
    rendered: dict[tuple[str, str], Path] | None = None,
) -> list[Path]:
    """Write ``stem.txt``, ``.json``, ``.dot`` and ``.xml``, and ``.svg``/``.png`` renders.

    ``renders=None`` renders when Graphviz ``dot`` is on the PATH. ``rendered``, shared across
    calls, maps (DOT text, format) to a render already written: an identical tree (agents of
    one platform) is then copied rather than run through ``dot`` again. Returns the files
    written.
    """
    make_folder(stem.parent)
    written: list[Path] = []
    texts = {fmt: export(node, fmt, tree_id=tree_id, subtrees=subtrees) for fmt in EXTENSIONS}
    for fmt, ext in EXTENSIONS.items():
        written.append(write_text(stem.with_name(f"{stem.name}.{ext}"), texts[fmt]))
    if renders is None:
        renders = dot_available()
    if renders:
        for fmt in ("svg", "png"):
            path = stem.with_name(f"{stem.name}.{fmt}")
            earlier = None if rendered is None else rendered.get((texts["dot"], fmt))
            if earlier is None:
                render(texts["dot"], path, fmt)
            else:
                write_bytes(path, earlier.read_bytes())
            if rendered is not None:
                rendered[(texts["dot"], fmt)] = path
            written.append(path)
    return written
