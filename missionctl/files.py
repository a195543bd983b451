"""Reading input files safely: the one place that decides what missionctl will open.

A leaf module (it imports only the standard library and :mod:`missionctl.errors`), so that every
package can use it. An input must be a regular file: a named pipe would block the reader
forever, and a device such as ``/dev/zero`` would be read until memory runs out. Both are refused
by name from ``stat``, before any ``open``; :func:`read_input` then opens without blocking and
checks the opened file again, so that a file swapped for a pipe in between is refused too, and
reads no more than its limit.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path

from missionctl.errors import InputFileError, MissionctlError

__all__ = ["input_problem", "read_input", "require_input"]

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
