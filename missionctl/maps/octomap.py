"""OctoMap ``.bt`` (binary) and ``.ot`` (full) octree files, read with numpy.

Both store the tree depth-first (pre-order), 16 levels deep:

- ``.bt``: one 2-byte record per *inner* node, 2 bits per child (0 none, 1 free leaf, 2 occupied
  leaf, 3 inner node, whose record follows later in pre-order);
- ``.ot`` (``OcTree``): one record per node, a float32 log-odds value and a byte whose bit ``i``
  says child ``i`` exists; a node without children is a leaf, occupied if its log-odds > 0.

Child ``i`` of a node sits at offset ``(i & 1, (i >> 1) & 1, (i >> 2) & 1)`` of half its size.
The pre-order is parsed without a per-node loop: each record's parent is found from the running
count of open child slots (a "previous smaller or equal" search, one vectorized pass per
stack height), then keys and depths follow level by level.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.budget import MAX_OCTREE_NODES, check_count, grid_shape
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, Labelling, VoxelMap

__all__ = ["OctoLeaves", "octomap_to_map", "read_octomap"]

#: Leaves expanded at a time, and voxels set at a time, by :func:`octomap_to_map`.
CHUNK_LEAVES = 1_000_000
CHUNK_CELLS = 1_000_000
#: Header bytes read before the file: its few text lines.
HEADER_BYTES = 1 << 16

TREE_DEPTH = 16
TREE_MAX_KEY = 32768
#: The most child slots open at once in a tree of 16 levels: seven pending siblings a level.
MAX_OPEN_SLOTS = 1 + 7 * TREE_DEPTH
CHILD_OFFSETS = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], dtype=np.int32)


@dataclass(frozen=True)
class OctoLeaves:
    """The leaves of an octree: cube corners in key units, sizes and occupancy.

    ``key_lo`` (L, 3) is the lowest key of each leaf cube, ``size`` (L,) its edge in keys (a power
    of two); world coordinates are ``(key - 32768) * resolution_m`` at the cube's low corner.
    """

    resolution_m: float
    n_nodes: int
    key_lo: npt.NDArray[np.int32]
    size: npt.NDArray[np.int32]
    occupied: npt.NDArray[np.bool_]


def _header(path: Path, data: bytes) -> tuple[str, float, int, int]:
    """Tree id, resolution, node count (``size``) and the byte offset of the tree data."""
    pos = 0
    fields: dict[str, str] = {}
    while True:
        end = data.find(b"\n", pos)
        if end < 0:
            raise MapError(f"{path}: OctoMap header has no 'data' line")
        line = data[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if line.startswith("#") or not line:
            continue
        if line == "data":
            break
        key, _, value = line.partition(" ")
        fields[key] = value.strip()
    try:
        res = float(fields["res"])
    except (KeyError, ValueError):
        res = math.nan
    if not 0 < res < math.inf:
        raise MapError(f"{path}: OctoMap header lacks a valid 'res' line (a resolution > 0)")
    size_text = fields.get("size", "0")
    if not size_text.isdigit() or len(size_text) > 30:
        raise MapError(f"{path}: OctoMap header 'size {size_text[:40]}' is not a count")
    return fields.get("id", ""), res, int(size_text), pos


def _parents(arity: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Parent of every record of a pre-order sequence given each record's child count.

    Before record k, ``h[k]`` child slots are open; record k fills the top slot, which the last
    record j < k with ``h[j] <= h[k]`` opened. One vectorized pass per stack height: at most
    :data:`MAX_OPEN_SLOTS` of them in a tree of 16 levels, so the parse is linear in the
    records (a crafted tree whose open slots grow without end is refused first, not searched).
    """
    n = len(arity)
    h = np.empty(n, dtype=np.int64)
    h[0] = 1
    np.cumsum(arity[:-1] - 1, out=h[1:])
    h[1:] += 1
    if n > 1 and h[1:].min() < 1:
        raise ValueError("tree data ends early or is corrupt")
    if int(h.max()) > MAX_OPEN_SLOTS:
        raise ValueError(f"the tree is deeper than {TREE_DEPTH} levels")
    parent = np.full(n, -1, dtype=np.int64)
    idx = np.arange(n, dtype=np.int64)
    for level in range(1, int(h.max()) + 1):
        at = np.flatnonzero(h[1:] == level) + 1
        if len(at) == 0:
            continue
        last = np.maximum.accumulate(np.where(h <= level, idx, -1))
        parent[at] = last[at - 1]
    return parent


def _slots(parent: npt.NDArray[np.int64], inner: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """The child slot each record fills in its parent: record k is its parent's inner child of
    rank r (earlier siblings come first in pre-order), so it sits in the slot of the parent's
    (r + 1)-th inner child. ``inner`` (R, 8) says which slots of each record hold inner nodes."""
    n = len(parent)
    slot = np.zeros(n, dtype=np.int64)
    if n <= 1:
        return slot
    kids = np.arange(1, n)
    order = np.argsort(parent[kids], kind="stable")
    sorted_parent = parent[kids][order]
    rank = np.empty(n - 1, dtype=np.int64)
    rank[order] = np.arange(n - 1) - np.searchsorted(sorted_parent, sorted_parent)
    del order, sorted_parent
    before = np.cumsum(inner, axis=1, dtype=np.int8)  # inner slots up to each slot
    slot[1:] = (before[parent[1:]] <= rank[:, None]).sum(axis=1)
    return slot


def _depth_and_keys(
    parent: npt.NDArray[np.int64], slot: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int8], npt.NDArray[np.int32]]:
    """Depth and lowest key of every record, from parents and child slots (level by level).

    Raises ValueError for a record deeper than the tree's 16 levels.
    """
    n = len(parent)
    depth = np.full(n, -1, dtype=np.int8)
    keys = np.zeros((n, 3), dtype=np.int32)
    depth[0] = 0
    placed = 1
    for d in range(1, TREE_DEPTH + 1):
        kids = np.flatnonzero(depth[np.maximum(parent, 0)] == d - 1)
        kids = kids[kids > 0]
        if len(kids) == 0:
            break
        depth[kids] = d
        placed += len(kids)
        half = 1 << (TREE_DEPTH - d)
        keys[kids] = keys[parent[kids]] + CHILD_OFFSETS[slot[kids]] * half
    if placed < n:
        raise ValueError(f"the tree is deeper than {TREE_DEPTH} levels")
    return depth, keys


def _tree_data(path: Path) -> tuple[bytes, str, float, int, int]:
    """The file's bytes, its tree id, resolution, declared node count and data offset, with
    the nodes the data can hold checked against the budget before the file is read whole."""
    try:
        with path.open("rb") as fh:
            head = fh.read(HEADER_BYTES)
            if not head.startswith(b"# Octomap OcTree"):
                raise MapError(
                    f"{path}: not an OctoMap file (first line must start '# Octomap OcTree')"
                )
            tree_id, res, declared, pos = _header(path, head)
            binary = path.suffix.lower() == ".bt" or head.startswith(b"# Octomap OcTree binary")
            record = 2 if binary else 5
            size = os.fstat(fh.fileno()).st_size
            # A .bt record is an inner node (2 bytes); an .ot record any node (5 bytes or more).
            fix = "prune the tree, or convert it at a coarser resolution"
            check_count(
                declared,
                MAX_OCTREE_NODES,
                subject=f"{path}: the OctoMap header declares",
                unit="nodes",
                fix=fix,
            )
            check_count(
                (size - pos) // record,
                MAX_OCTREE_NODES,
                subject=f"{path}: the OctoMap's tree data holds up to",
                unit="nodes",
                fix=fix,
            )
            fh.seek(0)
            data = fh.read()
    except OSError as exc:
        raise MapError(f"{path}: cannot read OctoMap file: {exc.strerror or exc}") from exc
    return data, ("binary" if binary else tree_id), res, declared, pos


def read_octomap(path: Path) -> OctoLeaves:
    """The leaves of an OctoMap ``.bt`` or ``.ot`` file.

    Raises
    ------
    MapError
        If the file is missing, not an OctoMap, over the budget, or its tree data is truncated
        or corrupt (deeper than 16 levels included).
    """
    path = Path(path)
    data, tree_id, res, size, pos = _tree_data(path)
    try:
        if tree_id == "binary":
            leaves = _leaves_bt(path, data, pos, res)
        elif tree_id in ("OcTree", "ColorOcTree", "OcTreeStamped"):
            leaves = _leaves_ot(path, data, pos, res, tree_id)
        else:
            raise MapError(f"{path}: OctoMap tree type '{tree_id}' is not supported (use OcTree)")
    except ValueError as exc:
        raise MapError(f"{path}: OctoMap tree data is corrupt: {exc}") from exc
    if size and leaves.n_nodes != size:
        raise MapError(
            f"{path}: the header says {size:,} nodes but the tree has {leaves.n_nodes:,}"
        )
    return leaves


def _check_nodes(path: Path, n_nodes: int) -> None:
    check_count(
        n_nodes,
        MAX_OCTREE_NODES,
        subject=f"{path}: the OctoMap has",
        unit="nodes",
        fix="prune the tree, or convert it at a coarser resolution",
    )


def _leaves_bt(path: Path, data: bytes, pos: int, res: float) -> OctoLeaves:
    raw = np.frombuffer(data, dtype=np.uint8, offset=pos)
    raw = raw[: len(raw) // 2 * 2]
    # (R, 8) child codes of every inner-node record, one byte each.
    codes = ((raw[:, None] >> np.arange(0, 8, 2, dtype=np.uint8)) & 3).reshape(-1, 8)
    inner = codes == 3
    arity = inner.sum(axis=1, dtype=np.int64)
    # The tree ends at the first record after which no child slot is open.
    done = np.flatnonzero(1 + np.cumsum(arity - 1) == 0)
    if len(done) == 0:
        raise ValueError("tree data ends early")
    n = int(done[0]) + 1
    codes, inner, arity = codes[:n], inner[:n], arity[:n]
    n_nodes = 1 + int(np.count_nonzero(codes))
    _check_nodes(path, n_nodes)
    parent = _parents(arity)
    depth, keys = _depth_and_keys(parent, _slots(parent, inner))
    del parent, inner
    if int(depth.max()) >= TREE_DEPTH:
        raise ValueError(f"an inner node is at depth {TREE_DEPTH}, where only leaves can be")
    rec, child = np.nonzero((codes == 1) | (codes == 2))
    child_size = np.left_shift(np.int32(1), (TREE_DEPTH - 1 - depth[rec]).astype(np.int32))
    leaf_keys = keys[rec] + CHILD_OFFSETS[child] * child_size[:, None]
    return OctoLeaves(res, n_nodes, leaf_keys, child_size, codes[rec, child] == 2)


def _leaves_ot(path: Path, data: bytes, pos: int, res: float, tree_id: str) -> OctoLeaves:
    # OcTree: float32 log-odds + 1 child byte; ColorOcTree adds 3 colour bytes, Stamped 4 time.
    extra = {"OcTree": 0, "ColorOcTree": 3, "OcTreeStamped": 4}[tree_id]
    rec = 5 + extra
    raw = np.frombuffer(data, dtype=np.uint8, offset=pos)
    n_max = len(raw) // rec
    table = raw[: n_max * rec].reshape(n_max, rec)
    bits = table[:, rec - 1]
    present = np.unpackbits(bits[:, None], axis=1, bitorder="little").astype(bool)
    arity = present.sum(axis=1, dtype=np.int64)
    open_slots = 1 + np.cumsum(arity - 1)
    done = np.flatnonzero(open_slots == 0)
    if len(done) == 0:
        raise ValueError("tree data ends early")
    n = int(done[0]) + 1
    _check_nodes(path, n)
    table, present, arity = table[:n], present[:n], arity[:n]
    logodds = table[:, :4].copy().view("<f4").reshape(-1)
    parent = _parents(arity)
    depth, keys = _depth_and_keys(parent, _slots(parent, present))
    del parent
    leaf = arity == 0
    if int(depth[~leaf].max(initial=0)) >= TREE_DEPTH:
        raise ValueError(f"an inner node is at depth {TREE_DEPTH}, where only leaves can be")
    size = np.left_shift(np.int32(1), (TREE_DEPTH - depth[leaf]).astype(np.int32))
    return OctoLeaves(res, n, keys[leaf], size, logodds[leaf] > 0.0)


def octomap_to_map(
    leaves: OctoLeaves, resolution_m: float | None = None, *, source: str = "the OctoMap"
) -> VoxelMap:
    """A :class:`VoxelMap` of an octree's leaves, at ``resolution_m`` (default: the tree's).

    A leaf is expanded into every voxel whose centre lies in its cube; a leaf smaller than a voxel
    marks the voxel that holds its centre. A voxel touched by an occupied leaf is OCCUPIED, else
    FREE if a free leaf touches it, else UNKNOWN. The grid's size is known from the leaves' keys
    (their depths) and the resolution, and is checked against the budget before any voxel is
    made; leaves are then expanded a chunk at a time, a large one as a box, so no index array
    grows with the grid. Errors start with ``source`` (the file).
    """
    # Not ``resolution_m or ...``: an explicit 0 must be refused, not read as "the tree's".
    res = leaves.resolution_m if resolution_m is None else float(resolution_m)
    if not 0 < res < np.inf:
        raise MapError(f"{source}: resolution_m must be > 0, got {resolution_m}")
    if len(leaves.size) == 0:
        raise MapError(f"{source}: the OctoMap has no leaves")
    tree_res = leaves.resolution_m
    key_lo = leaves.key_lo.min(axis=0).astype(np.float64)
    key_hi = (leaves.key_lo + leaves.size[:, None].astype(leaves.key_lo.dtype)).max(axis=0)
    corner = (key_lo - TREE_MAX_KEY) * tree_res
    extent = (key_hi.astype(np.float64) - key_lo) * tree_res
    shape = np.array(
        grid_shape(
            lambda r: np.maximum(np.ceil(extent / r - 1e-9), 1.0),
            res,
            what=source,
            grid="the OctoMap's grid",
        ),
        dtype=np.int64,
    )
    origin = corner + res / 2
    occupied = np.zeros(tuple(shape), dtype=bool)
    free = np.zeros(tuple(shape), dtype=bool)
    for lo in range(0, len(leaves.size), CHUNK_LEAVES):
        pick = slice(lo, lo + CHUNK_LEAVES)
        _expand(
            leaves.key_lo[pick],
            leaves.size[pick],
            leaves.occupied[pick],
            tree_res,
            origin,
            res,
            shape,
            (occupied, free),
        )
    state = np.full(tuple(shape), UNKNOWN, dtype=np.uint8)
    state[free] = FREE
    del free
    state[occupied] = OCCUPIED
    del occupied
    labelling = Labelling("octomap", "free space: the OctoMap's own free leaves")
    return VoxelMap(state, origin_m=origin, resolution_m=res, labelling=labelling)


def _expand(
    key_lo: npt.NDArray[np.integer],
    size: npt.NDArray[np.integer],
    is_occupied: npt.NDArray[np.bool_],
    tree_res: float,
    origin: npt.NDArray[np.float64],
    res: float,
    shape: npt.NDArray[np.int64],
    grids: tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_]],
) -> None:
    """Mark the voxels of some leaves in ``grids`` (occupied, free)."""
    lo = (key_lo - TREE_MAX_KEY) * tree_res
    hi = lo + size[:, None] * tree_res
    i_lo = np.ceil((lo - origin) / res - 1e-9).astype(np.int64)
    i_hi = np.ceil((hi - origin) / res - 1e-9).astype(np.int64)
    small = np.any(i_hi <= i_lo, axis=1)
    centre = np.floor(((lo + hi) / 2 - origin) / res + 0.5).astype(np.int64)
    del lo, hi
    i_lo[small] = centre[small]
    i_hi[small] = centre[small] + 1
    i_lo = np.clip(i_lo, 0, shape - 1)
    i_hi = np.clip(i_hi, i_lo + 1, shape)
    counts = i_hi - i_lo
    strides = np.array([shape[1] * shape[2], shape[2], 1], dtype=np.int64)
    flat_grids = [g.reshape(-1) for g in grids]
    # Leaves of equal voxel counts per axis are expanded together: one broadcast per group, a
    # group a chunk of cells at a time; a leaf of more cells than a chunk is set as a box.
    top = int(counts.max()) + 1
    code = (counts[:, 0] * top + counts[:, 1]) * top + counts[:, 2]
    for value in np.unique(code):
        pick = np.flatnonzero(code == value)
        nx, ny, nz = (int(c) for c in counts[pick[0]])
        cells = nx * ny * nz
        if cells > CHUNK_CELLS:
            for leaf in pick:
                box = tuple(
                    slice(int(a), int(b)) for a, b in zip(i_lo[leaf], i_hi[leaf], strict=True)
                )
                grids[0 if is_occupied[leaf] else 1][box] = True
            continue
        offsets = (
            np.arange(nx)[:, None, None] * strides[0]
            + np.arange(ny)[None, :, None] * strides[1]
            + np.arange(nz)[None, None, :]
        ).reshape(-1)
        per = max(1, CHUNK_CELLS // cells)
        for first in range(0, len(pick), per):
            sub = pick[first : first + per]
            base = i_lo[sub] @ strides
            flat = (base[:, None] + offsets[None, :]).reshape(-1)
            occ = np.repeat(is_occupied[sub], cells)
            flat_grids[0][flat[occ]] = True
            flat_grids[1][flat[~occ]] = True
