"""Wavefront OBJ meshes, read line by line into compact arrays, within the mesh budget.

open3d's OBJ reader drops faces of more than three vertices, which low-poly tiles (the Gazebo
cave) are full of, so OBJ is read here, with polygons split into triangle fans. Vertices and
triangles go into typed arrays (24 bytes each, not a Python list of lists), and the counts are
checked against the budget as they grow: a face is counted before its fan is made, so one face
line of ten million vertices is refused after a count over its bytes, not after gigabytes of
triangles. The loop runs over file lines, not voxels.
"""

from __future__ import annotations

import re
from array import array
from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.budget import MAX_TRIANGLES, MAX_VERTICES, check_count
from missionctl.maps.headers import DECIMATE

__all__ = ["read_obj"]

#: A line longer than this is parsed with numpy, not split into Python objects.
LONG_LINE_BYTES = 1 << 16
_SPACE = np.zeros(256, dtype=bool)
_SPACE[[9, 10, 11, 12, 13, 32]] = True


def _tokens(line: bytes) -> int:
    """How many whitespace-separated tokens a line holds, without splitting it."""
    if len(line) < LONG_LINE_BYTES:
        return len(line.split())
    space = _SPACE[np.frombuffer(line, dtype=np.uint8)]
    return int(np.count_nonzero(~space[1:] & space[:-1])) + int(not space[0])


def _face(line: bytes, n_tokens: int) -> npt.NDArray[np.int64]:
    """The vertex indices of a face line (``f 1/1/1 2/2/2 ...``: the part before each '/')."""
    if len(line) < LONG_LINE_BYTES:
        text = line.decode("utf-8", "replace")
        return np.array([int(tok.split("/")[0]) for tok in text.split()[1:]], dtype=np.int64)
    if b"/" in line:
        line = re.sub(rb"/\S*", b"", line)
    idx = np.fromstring(line[1:], dtype=np.int64, sep=" ")
    if len(idx) != n_tokens - 1:
        raise ValueError("a face index is not an integer")
    return idx


def _not_finite(path: Path, vertex: int) -> MapError:
    """The error for the 0-based ``vertex``, at the line that gives it (found only now)."""
    seen = -1
    with path.open("rb") as fh:
        for number, line in enumerate(fh, start=1):
            if line[:2] in (b"v ", b"v\t"):
                seen += 1
                if seen == vertex:
                    text = line.decode("utf-8", "replace").strip()
                    return MapError(
                        f"{path}:{number}: vertex {vertex + 1} is not finite: {text[:80]!r}"
                    )
    return MapError(f"{path}: vertex {vertex + 1} is not finite")


def read_obj(path: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Vertices (V, 3) and triangles (T, 3) of a Wavefront OBJ, polygons as triangle fans.

    Raises
    ------
    MapError
        ``FILE:LINE: cannot parse ...`` for a malformed line, a vertex that is not finite, a
        face that refers to a vertex that does not exist, or more vertices or triangles than
        the budget (:mod:`missionctl.maps.budget`).
    """
    vertices = array("d")
    triangles = array("q")
    n_vertices = n_triangles = 0
    try:
        fh = path.open("rb")
    except OSError as exc:
        raise MapError(f"{path}: cannot read mesh: {exc.strerror or exc}") from exc
    with fh:
        for number, line in enumerate(fh, start=1):
            kind = line[:2]
            try:
                if kind in (b"v ", b"v\t"):
                    # At most 5 pieces: a vertex line of a million numbers is not split whole.
                    words = line.decode("utf-8", "replace").split(None, 4)[1:4]
                    xyz = [float(v) for v in words]
                    if len(xyz) != 3:
                        raise ValueError("a vertex needs x, y and z")
                    vertices.extend(xyz)
                    n_vertices += 1
                    if n_vertices > MAX_VERTICES:
                        check_count(
                            n_vertices,
                            MAX_VERTICES,
                            subject=f"{path}:{number}: the mesh has more than",
                            unit="vertices",
                            fix=DECIMATE,
                        )
                elif kind in (b"f ", b"f\t"):
                    corners = _tokens(line) - 1
                    if corners < 3:
                        continue
                    check_count(
                        n_triangles + corners - 2,
                        MAX_TRIANGLES,
                        subject=f"{path}:{number}: the mesh has at least",
                        unit="triangles",
                        fix=DECIMATE,
                    )
                    idx = _face(line, corners + 1)
                    # OBJ indices are 1-based; negative ones count back from the latest vertex.
                    idx = np.where(idx > 0, idx - 1, n_vertices + idx)
                    fan = np.empty((corners - 2, 3), dtype=np.int64)
                    fan[:, 0] = idx[0]
                    fan[:, 1] = idx[1:-1]
                    fan[:, 2] = idx[2:]
                    triangles.frombytes(fan.tobytes())
                    n_triangles += corners - 2
            except ValueError as exc:
                text = line.decode("utf-8", "replace").strip()
                raise MapError(f"{path}:{number}: cannot parse {text[:80]!r}: {exc}") from exc
    v = np.frombuffer(vertices, dtype=np.float64).reshape(-1, 3)
    t = np.frombuffer(triangles, dtype=np.int64).reshape(-1, 3)
    finite = np.isfinite(v).all(axis=1)
    if not finite.all():
        raise _not_finite(path, int(np.argmin(finite)))
    if len(t) and (t.max() >= len(v) or t.min() < 0):
        raise MapError(f"{path}: a face refers to a vertex that does not exist")
    return v, t
