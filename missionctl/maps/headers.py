"""What a map file says it holds, read from its header before anything reads it whole.

An ``.npz`` voxel map's arrays are sized from their ``.npy`` headers: :func:`check_npz` reads
each header inside the zip (a few hundred bytes) and refuses a grid past the voxel budget before
numpy allocates it, however far the compressed data would expand (numpy reads no more than the
header's shape).


open3d sizes its arrays from a file's header: a 200-byte PCD that declares 10^16 points makes
it throw ``std::bad_alloc``, and a binary STL's triangle count is read whole however large.
So the triangle, vertex and point counts are taken from the header first (binary STL, PLY,
OFF, PCD, glTF/GLB; XYZ-like text files by their lines), checked against the file's size (a
count that the file's bytes cannot hold is a corrupt header) and against the budget
(:mod:`missionctl.maps.budget`), and only then is the file handed to open3d.
"""

from __future__ import annotations

import json
import math
import re
import struct
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from missionctl.errors import MapError
from missionctl.maps.budget import (
    MAX_POINTS,
    MAX_TRIANGLES,
    MAX_VERTICES,
    MAX_VOXELS,
    check_count,
    check_voxels,
)

__all__ = ["DECIMATE", "Declared", "check_declared", "check_npz", "declared_counts"]

#: How much of a file a text header may take.
HEADER_BYTES = 1 << 16
DECIMATE = (
    "decimate the mesh (for example open3d's simplify_quadric_decimation or MeshLab's "
    "quadric edge collapse) or split it"
)


@dataclass(frozen=True)
class Declared:
    """Counts a file's header declares (None: the format has no such count)."""

    triangles: int | None = None
    vertices: int | None = None
    points: int | None = None


def _head(path: Path, size: int = HEADER_BYTES) -> bytes:
    try:
        with path.open("rb") as fh:
            return fh.read(size)
    except OSError as exc:
        raise MapError(f"{path}: cannot read: {exc.strerror or exc}") from exc


def _count(path: Path, what: str, text: str | bytes) -> int:
    value = text.decode("ascii", "replace") if isinstance(text, bytes) else text
    if not re.fullmatch(r"\s*\d{1,30}\s*", value):
        raise MapError(f"{path}: the {what} '{value.strip()[:40]}' is not a count")
    return int(value)


def _stl(path: Path, size: int) -> Declared:
    head = _head(path, 84)
    if len(head) == 84:
        (n,) = struct.unpack("<I", head[80:84])
        if size == 84 + 50 * n:
            return Declared(triangles=n, vertices=3 * n)
    if head.lstrip()[:5].lower() == b"solid":
        n = _occurrences(path, b"endloop")  # one a facet
        return Declared(triangles=n, vertices=3 * n)
    if len(head) < 84:
        raise MapError(f"{path}: not an STL file ({size} bytes, shorter than a binary header)")
    raise MapError(
        f"{path}: the binary STL header declares {n:,} triangles ({84 + 50 * n:,} bytes) but the "
        f"file has {size:,} bytes: it is truncated or not an STL file"
    )


def _occurrences(path: Path, token: bytes) -> int:
    """How many times ``token`` occurs in a file, read in blocks (C speed, constant memory)."""
    count = 0
    tail = b""
    try:
        with path.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 22), b""):
                data = tail + block
                count += data.count(token)
                # Keep what could start a token cut by the block's end (never a whole one).
                tail = data[len(data) - len(token) + 1 :]
    except OSError as exc:
        raise MapError(f"{path}: cannot read: {exc.strerror or exc}") from exc
    return count


def _ply(path: Path, as_points: bool) -> Declared:
    head = _head(path)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        raise MapError(f"{path}: not a PLY file (no 'ply ... end_header' header)")
    counts: dict[str, int] = {}
    for line in head[:end].decode("ascii", "replace").splitlines():
        words = line.split()
        if len(words) == 3 and words[0] == "element":
            counts[words[1]] = _count(path, f"PLY element '{words[1]}' count", words[2])
    if as_points or not counts.get("face"):  # a cloud, or a mesh file of vertices alone
        return Declared(points=counts.get("vertex"))
    return Declared(triangles=counts.get("face"), vertices=counts.get("vertex"))


def _off(path: Path) -> Declared:
    lines = [
        ln.split(b"#")[0].strip() for ln in _head(path).splitlines()[:1000] if ln.split(b"#")[0]
    ]
    lines = [ln for ln in lines if ln]
    if not lines or not lines[0].startswith(b"OFF"):
        raise MapError(f"{path}: not an OFF file (its first line must be 'OFF')")
    counts = lines[0][3:].split() or (lines[1].split() if len(lines) > 1 else [])
    if len(counts) < 2:
        raise MapError(f"{path}: the OFF header has no vertex and face counts")
    nv = _count(path, "OFF vertex count", counts[0])
    nf = _count(path, "OFF face count", counts[1])
    return Declared(triangles=nf, vertices=nv)


def _pcd(path: Path, size: int) -> Declared:
    fields: dict[str, str] = {}
    for line in _head(path).decode("ascii", "replace").splitlines():
        words = line.split(None, 1)
        if not words or words[0].startswith("#"):
            continue
        fields[words[0].upper()] = words[1] if len(words) > 1 else ""
        if words[0].upper() == "DATA":
            break
    if "DATA" not in fields:
        raise MapError(f"{path}: not a PCD file (no DATA line in its header)")
    points = _count(path, "PCD header POINTS", fields.get("POINTS", "0"))
    width = _count(path, "PCD header WIDTH", fields.get("WIDTH", "0"))
    height = _count(path, "PCD header HEIGHT", fields.get("HEIGHT", "1"))
    sizes = [_count(path, "PCD header SIZE", v) for v in fields.get("SIZE", "").split()]
    repeats = [_count(path, "PCD header COUNT", v) for v in fields.get("COUNT", "").split()]
    point_bytes = sum(s * c for s, c in zip(sizes, repeats or [1] * len(sizes), strict=False))
    if point_bytes > HEADER_BYTES:
        raise MapError(
            f"{path}: the PCD header declares {point_bytes:,} bytes a point (SIZE x COUNT): "
            "it is corrupt"
        )
    n = max(points, width * height)
    # Binary data is SIZE x COUNT bytes a point; ascii at least a digit and a space a value.
    data = fields["DATA"].strip().lower()
    least = point_bytes if data == "binary" else 2 * sum(repeats or [1] * len(sizes))
    if n * least > size:
        raise MapError(
            f"{path}: the PCD header declares {n:,} points of {least:,} bytes or more "
            f"({data} data), more than the file's {size:,} bytes hold: it is corrupt"
        )
    return Declared(points=n)


def _lines(path: Path, size: int) -> Declared:
    """A point a line: the newlines, and a last line without one."""
    ends_open = size > 0 and _tail(path) != b"\n"
    return Declared(points=_occurrences(path, b"\n") + int(ends_open))


def _tail(path: Path) -> bytes:
    try:
        with path.open("rb") as fh:
            fh.seek(-1, 2)
            return fh.read(1)
    except OSError as exc:
        raise MapError(f"{path}: cannot read: {exc.strerror or exc}") from exc


def _gltf(path: Path, size: int) -> Declared:
    head = _head(path, 20)
    try:
        if head[:4] == b"glTF":
            json_bytes = struct.unpack("<I", head[12:16])[0]
            if json_bytes > min(size, 1 << 28):
                raise MapError(f"{path}: the GLB header declares a {json_bytes:,}-byte JSON chunk")
            doc = json.loads(_head(path, 20 + json_bytes)[20:])
        else:
            if size > 1 << 28:
                raise MapError(f"{path}: a .gltf of {size:,} bytes is too large to read")
            doc = json.loads(path.read_bytes())
        accessors = doc.get("accessors", [])
        triangles = vertices = 0
        for mesh in doc.get("meshes", []):
            for prim in mesh.get("primitives", []):
                position = int(accessors[prim["attributes"]["POSITION"]]["count"])
                indices = prim.get("indices")
                corners = int(accessors[indices]["count"]) if indices is not None else position
                triangles += corners // 3
                vertices += position
    except (ValueError, KeyError, IndexError, TypeError, AttributeError, struct.error) as exc:
        raise MapError(f"{path}: not a glTF file ({type(exc).__name__}: {exc})") from exc
    return Declared(triangles=triangles, vertices=vertices)


def declared_counts(path: Path, size: int, *, as_points: bool = False) -> Declared:
    """The counts a mesh (or, with ``as_points``, a cloud) file's header declares.

    Raises
    ------
    MapError
        If the header is malformed or declares more than the file's ``size`` bytes can hold.
    """
    suffix = path.suffix.lower()
    if suffix == ".stl":
        found = _stl(path, size)
    elif suffix == ".ply":
        found = _ply(path, as_points)
    elif suffix == ".off":
        found = _off(path)
    elif suffix == ".pcd":
        found = _pcd(path, size)
    elif suffix in (".gltf", ".glb"):
        found = _gltf(path, size)
    elif as_points:  # .xyz, .xyzn, .xyzrgb, .pts: a point a line
        found = _lines(path, size)
    else:
        found = Declared()
    # Any element takes at least a byte, in text or binary; glTF keeps its data elsewhere.
    if suffix not in (".gltf", ".glb"):
        for what, n in (
            ("triangles", found.triangles),
            ("vertices", found.vertices),
            ("points", found.points),
        ):
            if n is not None and n > size:
                raise MapError(
                    f"{path}: the header declares {n:,} {what}, more than the file's {size:,} "
                    "bytes can hold: it is corrupt"
                )
    return found


DOWNSAMPLE = "downsample it (for example open3d's voxel_down_sample at the map's resolution)"


def check_declared(path: Path, found: Declared) -> None:
    """Refuse a file whose declared triangles, vertices or points pass the budget."""
    for count, limit, what, unit, fix in (
        (found.triangles, MAX_TRIANGLES, "mesh", "triangles", DECIMATE),
        (found.vertices, MAX_VERTICES, "mesh", "vertices", DECIMATE),
        (found.points, MAX_POINTS, "point cloud", "points", DOWNSAMPLE),
    ):
        if count is not None:
            check_count(count, limit, subject=f"{path}: the {what} has", unit=unit, fix=fix)


#: The most bytes an ``.npz`` map's small members (origin, resolution, labelling) may hold.
NPZ_SMALL_BYTES = 1 << 20


def _npy_header(
    path: Path, archive: zipfile.ZipFile, member: str
) -> tuple[tuple[int, ...], np.dtype]:
    """Shape and dtype of one ``.npy`` member of an ``.npz``, from its header alone."""
    try:
        with archive.open(member) as fh:
            version = np.lib.format.read_magic(fh)
            if version == (1, 0):
                shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
            elif version == (2, 0):
                shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
            else:
                raise ValueError(f".npy format version {version[0]}.{version[1]} is not supported")
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        name = member.removesuffix(".npy")
        raise MapError(f"{path}: cannot read voxel map: '{name}': {exc}") from exc
    return tuple(int(n) for n in shape), np.dtype(dtype)


def check_npz(path: Path, grids: tuple[str, ...], small: tuple[str, ...]) -> None:
    """Refuse an ``.npz`` whose ``grids`` members pass the voxel budget (or hold more than a
    byte a voxel past it), or whose ``small`` members are larger than a small value can be,
    from the members' headers, before any is read. Members it does not hold are left for the
    reader to name; members it does not ask about are never read.
    """
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as exc:
        raise MapError(f"{path}: cannot read voxel map: {exc}") from exc
    with archive:
        names = set(archive.namelist())
        for key in grids + small:
            if f"{key}.npy" not in names:
                continue
            shape, dtype = _npy_header(path, archive, f"{key}.npy")
            voxels = math.prod(float(n) for n in shape)
            sizes = " x ".join(f"{n:,}" for n in shape)
            if dtype.hasobject or dtype.kind not in ("b", "i", "u", "f", "U", "S"):
                raise MapError(f"{path}: '{key}' holds {dtype} values, not numbers")
            if key in grids:
                check_voxels(
                    voxels,
                    subject=f"{path}: '{key}' ({sizes}) has",
                    fix="voxelize the map again at a coarser resolution, or crop it",
                )
                if voxels * dtype.itemsize > MAX_VOXELS:
                    raise MapError(
                        f"{path}: '{key}' ({sizes}) holds {dtype} values, {dtype.itemsize} bytes "
                        f"a voxel ({voxels * dtype.itemsize:,.0f} bytes; limit "
                        f"{MAX_VOXELS:,}); save it as bool"
                    )
            elif voxels * dtype.itemsize > NPZ_SMALL_BYTES:
                raise MapError(
                    f"{path}: '{key}' ({sizes}, {dtype}) holds {voxels * dtype.itemsize:,.0f} "
                    f"bytes, more than such a value can (limit {NPZ_SMALL_BYTES:,}): it is corrupt"
                )
