"""The map cache: what a map costs to build, kept on disk and found again by content.

``plan`` and ``run`` on the same map would otherwise voxelize the scan, label its free space,
compute the risk field and build the planner's graph every time (a minute for a large STL).
Each of those results is an *entry* of a *kind* (``voxels``, ``graph``; issue 16 adds cost-to-go
``field`` entries the same way), stored as one ``.npz`` file under the user's cache folder
(``platformdirs``: ``$XDG_CACHE_HOME/missionctl/maps`` on Linux, ``~/.cache/...`` by default).

Entries are content-addressed: the key is a SHA-256 over everything the result depends on
(:func:`cache_key`): the input file's bytes, every setting, and the source code that computes
it (:func:`code_fingerprint`), so a new release, a changed setting or an edited file is simply a
different key, never a stale hit. Each entry records its format version, kind and key; a file
that is truncated, garbled or of another version is deleted and rebuilt, never an error.
Writes go to a temporary file that is renamed into place, so a concurrent reader sees a whole
entry or none. The folder is pruned to :data:`MAX_BYTES`, least recently used first.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import zipfile
import zlib
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from missionctl.files import atomic_output

__all__ = ["FORMAT", "MAX_BYTES", "MapCache", "cache_key", "code_fingerprint", "file_digest"]

#: Version of the entry layout; bump it when what an entry holds changes meaning.
FORMAT = 1
#: The cache folder is kept under this size (least recently used entries go first).
MAX_BYTES = 2 * 1024**3
_META = "__cache_meta__"


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    return str(value)


def cache_key(*parts: Any) -> str:
    """A hex SHA-256 of ``parts``: bytes as they are, anything else (dataclasses as their fields)
    as canonical JSON."""
    digest = hashlib.sha256()
    for part in parts:
        if isinstance(part, bytes | bytearray | memoryview):
            data = bytes(part)
            digest.update(b"b%d:" % len(data))
            digest.update(data)
        else:
            text = json.dumps(part, sort_keys=True, default=_plain).encode()
            digest.update(b"j%d:" % len(text))
            digest.update(text)
    return digest.hexdigest()


def code_fingerprint(modules: Iterable[str]) -> str:
    """A hash of the source of the named modules (``missionctl.maps.risk``, ...).

    Part of every key, so that a result computed by other code is never taken for this code's.
    """
    import importlib.util

    digest = hashlib.sha256()
    for name in sorted(modules):
        spec = importlib.util.find_spec(name)
        origin = spec.origin if spec is not None else None
        digest.update(name.encode())
        if origin is not None and Path(origin).is_file():
            digest.update(Path(origin).read_bytes())
    return digest.hexdigest()


def file_digest(path: Path) -> bytes:
    """SHA-256 of a file's bytes, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.digest()


class MapCache:
    """A folder of content-addressed entries (see the module docstring).

    Parameters
    ----------
    root : Path
        The folder; created on first write.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)

    @classmethod
    def default(cls) -> MapCache:
        """The user's cache folder for maps (honours ``XDG_CACHE_HOME`` on Linux)."""
        import platformdirs

        return cls(Path(platformdirs.user_cache_dir("missionctl")) / "maps")

    def path(self, kind: str, key: str) -> Path:
        """Where the entry of ``kind`` and ``key`` lives."""
        return self.root / kind / f"{key}.npz"

    def load(self, kind: str, key: str) -> dict[str, np.ndarray] | None:
        """The arrays of an entry, or None if there is none (or it was corrupt or stale)."""
        path = self.path(kind, key)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data[_META]))
                if meta != {"format": FORMAT, "kind": kind, "key": key}:
                    raise ValueError(f"entry is {meta}")
                arrays = {name: np.asarray(data[name]) for name in data.files if name != _META}
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, zlib.error):
            # Truncated by a crash, garbled, or written by another format: build it again.
            self._remove(path)
            return None
        with contextlib.suppress(OSError):
            os.utime(path)  # recently used: pruned last
        return arrays

    def store(
        self, kind: str, key: str, arrays: Mapping[str, np.ndarray], *, compress: bool = False
    ) -> bool:
        """Write an entry; False (and nothing written) if the folder is not writable."""
        path = self.path(kind, key)
        meta = np.array(json.dumps({"format": FORMAT, "kind": kind, "key": key}))
        save = np.savez_compressed if compress else np.savez
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            members: dict[str, Any] = {_META: meta, **arrays}
            with atomic_output(path) as fh:
                save(fh, **members)
        except OSError:
            return False  # a read-only or full disk costs speed, never the command
        self.prune()
        return True

    def entries(self) -> list[Path]:
        """Every entry file, of every kind."""
        if not self.root.is_dir():
            return []
        return [p for p in self.root.glob("*/*.npz") if not p.name.startswith(".")]

    def prune(self, max_bytes: int = MAX_BYTES) -> None:
        """Delete least recently used entries until the folder is under ``max_bytes``."""
        sized = []
        for p in self.entries():
            try:
                st = p.stat()
            except OSError:
                continue
            sized.append((st.st_mtime, st.st_size, p))
        total = sum(size for _, size, _ in sized)
        for _, size, p in sorted(sized, key=lambda e: (e[0], str(e[2]))):
            if total <= max_bytes:
                break
            self._remove(p)
            total -= size

    @staticmethod
    def _remove(path: Path) -> None:
        with contextlib.suppress(OSError):
            path.unlink()
