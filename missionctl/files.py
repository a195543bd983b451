"""Files in and out: the one place that decides what missionctl opens and how it writes.

A leaf module (it imports only the standard library and :mod:`missionctl.errors`), so that every
package can use it.

Reading: an input must be a regular file. A named pipe would block the reader forever, and a
device such as ``/dev/zero`` would be read until memory runs out. Both are refused by name from
``stat``, before any ``open``; :func:`read_input` then opens without blocking and checks the
opened file again, so that a file swapped for a pipe in between is refused too, and reads no
more than its limit.

Writing: every file goes through :func:`atomic_output`, a temporary file in the same folder
renamed over the target, so that a full disk or a crash never leaves a truncated file where a
good one was; :func:`check_outputs` refuses an output that would overwrite an input or another
output.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO

from missionctl.errors import InputFileError, MissionctlError, OutputPathError

__all__ = [
    "atomic_output",
    "check_outputs",
    "input_problem",
    "read_input",
    "require_input",
    "write_atomic",
]

_KINDS = (
    (stat.S_ISDIR, "is a directory, not a file"),
    (stat.S_ISFIFO, "is a named pipe (FIFO), not a regular file"),
    (stat.S_ISCHR, "is a character device, not a regular file"),
    (stat.S_ISBLK, "is a block device, not a regular file"),
    (stat.S_ISSOCK, "is a socket, not a regular file"),
)


def _mode_problem(mode: int) -> str | None:
    if stat.S_ISREG(mode):
        return None
    return next((text for test, text in _KINDS if test(mode)), "is not a regular file")


def input_problem(path: Path) -> str | None:
    """Why ``path`` cannot be an input file (``"file not found"``, ``"is a named pipe ..."``), or
    None when it is a regular file (symbolic links are followed). Never raises, never opens."""
    try:
        mode = os.stat(path).st_mode
    except (FileNotFoundError, NotADirectoryError):
        return "file not found"
    except ValueError:  # a NUL byte in the path, possible through a YAML escape
        return "file not found"
    except OSError as exc:
        return f"cannot read file: {exc.strerror or exc}"
    return _mode_problem(mode)


def require_input(
    path: Path,
    *,
    error: Callable[[str], MissionctlError] | None = None,
    missing: str = "file not found",
) -> int:
    """The size in bytes of the regular file ``path``, or an error naming it and the reason.

    For inputs that a third-party reader opens by name (open3d, numpy), which cannot be given
    an open file: this is the check before it. The error is ``error(f"{path}: {reason}")``
    (default :class:`InputFileError`); ``missing`` is the reason for a path that does not exist.
    """
    problem = input_problem(path)
    if problem is not None:
        reason = missing if problem == "file not found" else problem
        raise InputFileError(path, reason) if error is None else error(f"{path}: {reason}")
    return os.stat(path).st_size


def read_input(path: Path, *, max_bytes: int) -> bytes:
    """The bytes of the regular file ``path``, refusing anything else or more than ``max_bytes``.

    Raises :class:`InputFileError` naming the path and the reason.
    """
    require_input(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY)
    except OSError as exc:
        raise InputFileError(path, f"cannot read file: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as handle:
        problem = _mode_problem(os.fstat(fd).st_mode)
        if problem is not None:
            raise InputFileError(path, problem)
        try:
            data = handle.read(max_bytes + 1)
        except OSError as exc:
            raise InputFileError(path, f"cannot read file: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise InputFileError(path, f"file is larger than the limit of {_size(max_bytes)}")
    return data


def _size(n: int) -> str:
    return f"{n / 2**20:g} MiB" if n >= 2**20 else f"{n} bytes"


# -- writing --------------------------------------------------------------------------------

_UMASK_LOCK = threading.Lock()


def _file_mode() -> int:
    """The mode a new file gets from the process's umask (mkstemp makes files 0600)."""
    with _UMASK_LOCK:  # os.umask can only be read by setting it
        mask = os.umask(0o022)
        os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def atomic_output(path: Path) -> Iterator[BinaryIO]:
    """A binary file to write ``path`` through: a temporary file in the same folder, flushed to
    disk and renamed over ``path`` when the block ends, removed if it raises.

    A full disk, a crash or an error mid-write leaves the old file whole (or no file), never a
    truncated one: the rename is atomic on POSIX. ``OSError`` from creating the temporary file
    or from the rename propagates, for the caller to name the output.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, _file_mode())
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_atomic(path: Path, data: bytes | str) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` through :func:`atomic_output`."""
    with atomic_output(path) as handle:
        handle.write(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except (OSError, ValueError):
        return False


def check_outputs(outputs: Mapping[str, Path | None], inputs: Mapping[str, Path | None]) -> None:
    """Refuse (:class:`OutputPathError`) an output that names an input, or another output.

    ``outputs`` and ``inputs`` map what each path is (``"--report"``, ``"the mission"``) to the
    path, or None when not given. Paths are compared as the files they name (symbolic and hard
    links included), so ``--report m.yaml`` cannot overwrite the mission it runs.
    """
    given = [(what, Path(p)) for what, p in outputs.items() if p is not None]
    sources = [(what, Path(p)) for what, p in inputs.items() if p is not None]
    for i, (what, path) in enumerate(given):
        for source, input_path in sources:
            if _same(path, input_path):
                raise OutputPathError(
                    f"{what} {path}: is {source} ({input_path}); refusing to overwrite an input"
                )
        for other, other_path in given[:i]:
            if _same(path, other_path):
                raise OutputPathError(
                    f"{what} {path}: is also {other}; give each output its own file"
                )
