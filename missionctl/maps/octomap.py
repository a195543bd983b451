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
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.maps.voxelmap import FREE, OCCUPIED, UNKNOWN, Labelling, VoxelMap

__all__ = ["MAX_VOXELS", "OctoLeaves", "octomap_to_map", "read_octomap"]

#: The largest grid an import builds (about 200 MB of uint8 state).
MAX_VOXELS = 200_000_000

TREE_DEPTH = 16
TREE_MAX_KEY = 32768
CHILD_OFFSETS = np.array([[(i >> a) & 1 for a in range(3)] for i in range(8)], dtype=np.int64)


@dataclass(frozen=True)
class OctoLeaves:
    """The leaves of an octree: cube corners in key units, sizes and occupancy.

    ``key_lo`` (L, 3) is the lowest key of each leaf cube, ``size`` (L,) its edge in keys (a power
    of two); world coordinates are ``(key - 32768) * resolution_m`` at the cube's low corner.
    """

    resolution_m: float
    n_nodes: int
    key_lo: npt.NDArray[np.int64]
    size: npt.NDArray[np.int64]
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
    try:
        size = int(fields.get("size", "0"))
    except ValueError:
        raise MapError(f"{path}: OctoMap header 'size {fields['size']}' is not a count") from None
    return fields.get("id", ""), res, size, pos


def _parents(arity: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Parent of every record of a pre-order sequence given each record's child count.

    Before record k, ``h[k]`` child slots are open; record k fills the top slot, which the last
    record j < k with ``h[j] <= h[k]`` opened.
    """
    n = len(arity)
    h = np.empty(n, dtype=np.int64)
    h[0] = 1
    np.cumsum(arity[:-1] - 1, out=h[1:])
    h[1:] += 1
    if n > 1 and h[1:].min() < 1:
        raise ValueError("tree data ends early or is corrupt")
    parent = np.full(n, -1, dtype=np.int64)
    idx = np.arange(n, dtype=np.int64)
    for level in range(1, int(h.max()) + 1):
        last = np.maximum.accumulate(np.where(h <= level, idx, -1))
        at = np.flatnonzero(h[1:] == level) + 1
        parent[at] = last[at - 1]
    return parent


def _depth_and_keys(
    parent: npt.NDArray[np.int64], slot: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """Depth and lowest key of every record, from parents and child slots (level by level)."""
    n = len(parent)
    depth = np.full(n, -1, dtype=np.int64)
    keys = np.zeros((n, 3), dtype=np.int64)
    depth[0] = 0
    for d in range(1, TREE_DEPTH + 1):
        kids = np.flatnonzero(depth[np.maximum(parent, 0)] == d - 1)
        kids = kids[kids > 0]
        if len(kids) == 0:
            break
        depth[kids] = d
        half = 1 << (TREE_DEPTH - d)
        keys[kids] = keys[parent[kids]] + CHILD_OFFSETS[slot[kids]] * half
    return depth, keys


def _read_bt(data: bytes, pos: int) -> npt.NDArray[np.int64]:
    """(R, 8) child codes of every inner-node record of a ``.bt`` tree."""
    raw = np.frombuffer(data, dtype=np.uint8, offset=pos)
    raw = raw[: len(raw) // 2 * 2]
    codes = ((raw[:, None] >> np.arange(0, 8, 2)) & 3).reshape(-1, 8).astype(np.int64)
    arity = (codes == 3).sum(axis=1)
    # The tree ends at the first record after which no child slot is open.
    done = np.flatnonzero(1 + np.cumsum(arity - 1) == 0)
    if len(done) == 0:
        raise ValueError("tree data ends early")
    return codes[: int(done[0]) + 1]


def read_octomap(path: Path) -> OctoLeaves:
    """The leaves of an OctoMap ``.bt`` or ``.ot`` file.

    Raises
    ------
    MapError
        If the file is missing, not an OctoMap, or its tree data is truncated.
    """
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MapError(f"{path}: cannot read OctoMap file: {exc}") from exc
    if not data.startswith(b"# Octomap OcTree"):
        raise MapError(f"{path}: not an OctoMap file (first line must start '# Octomap OcTree')")
    tree_id, res, size, pos = _header(path, data)
    try:
        if path.suffix.lower() == ".bt" or data.startswith(b"# Octomap OcTree binary"):
            leaves = _leaves_bt(data, pos, res)
        elif tree_id in ("OcTree", "ColorOcTree", "OcTreeStamped"):
            leaves = _leaves_ot(data, pos, res, tree_id)
        else:
            raise MapError(f"{path}: OctoMap tree type '{tree_id}' is not supported (use OcTree)")
    except ValueError as exc:
        raise MapError(f"{path}: OctoMap tree data is corrupt: {exc}") from exc
    if size and leaves.n_nodes != size:
        raise MapError(
            f"{path}: the header says {size:,} nodes but the tree has {leaves.n_nodes:,}"
        )
    return leaves


def _leaves_bt(data: bytes, pos: int, res: float) -> OctoLeaves:
    codes = _read_bt(data, pos)
    arity = (codes == 3).sum(axis=1)
    parent = _parents(arity)
    # Record k (k > 0) is the inner child of its parent in the i-th slot coded 3, in slot order.
    rank = np.zeros(len(codes), dtype=np.int64)
    if len(codes) > 1:
        kids = np.arange(1, len(codes))
        order = np.argsort(parent[kids], kind="stable")
        sorted_parent = parent[kids][order]
        first = np.searchsorted(sorted_parent, sorted_parent)
        rank[kids[order]] = np.arange(len(kids)) - first
    inner_slots = np.argsort(codes != 3, axis=1, kind="stable")  # slots coded 3 first, in order
    slot = np.zeros(len(codes), dtype=np.int64)
    slot[1:] = inner_slots[parent[1:], rank[1:]]
    depth, keys = _depth_and_keys(parent, slot)
    rec, child = np.nonzero((codes == 1) | (codes == 2))
    child_size = np.left_shift(1, TREE_DEPTH - depth[rec] - 1)
    leaf_keys = keys[rec] + CHILD_OFFSETS[child] * child_size[:, None]
    n_nodes = 1 + int(np.count_nonzero(codes))
    return OctoLeaves(res, n_nodes, leaf_keys, child_size, codes[rec, child] == 2)


def _leaves_ot(data: bytes, pos: int, res: float, tree_id: str) -> OctoLeaves:
    # OcTree: float32 log-odds + 1 child byte; ColorOcTree adds 3 colour bytes, Stamped 4 time.
    extra = {"OcTree": 0, "ColorOcTree": 3, "OcTreeStamped": 4}[tree_id]
    rec = 5 + extra
    raw = np.frombuffer(data, dtype=np.uint8, offset=pos)
    n_max = len(raw) // rec
    table = raw[: n_max * rec].reshape(n_max, rec)
    bits = table[:, rec - 1]
    arity = np.unpackbits(bits[:, None], axis=1, bitorder="little").sum(axis=1).astype(np.int64)
    open_slots = 1 + np.cumsum(arity - 1)
    done = np.flatnonzero(open_slots == 0)
    if len(done) == 0:
        raise ValueError("tree data ends early")
    n = int(done[0]) + 1
    table, bits, arity = table[:n], bits[:n], arity[:n]
    logodds = table[:, :4].copy().view("<f4").reshape(-1)
    parent = _parents(arity)
    present = np.unpackbits(bits[:, None], axis=1, bitorder="little").astype(bool)
    rank = np.zeros(n, dtype=np.int64)
    if n > 1:
        kids = np.arange(1, n)
        order = np.argsort(parent[kids], kind="stable")
        sorted_parent = parent[kids][order]
        first = np.searchsorted(sorted_parent, sorted_parent)
        rank[kids[order]] = np.arange(len(kids)) - first
    slots = np.argsort(~present, axis=1, kind="stable")
    slot = np.zeros(n, dtype=np.int64)
    slot[1:] = slots[parent[1:], rank[1:]]
    depth, keys = _depth_and_keys(parent, slot)
    leaf = arity == 0
    size = np.left_shift(1, TREE_DEPTH - depth[leaf])
    return OctoLeaves(res, n, keys[leaf], size, logodds[leaf] > 0.0)


def octomap_to_map(leaves: OctoLeaves, resolution_m: float | None = None) -> VoxelMap:
    """A :class:`VoxelMap` of an octree's leaves, at ``resolution_m`` (default: the tree's).

    A leaf is expanded into every voxel whose centre lies in its cube; a leaf smaller than a voxel
    marks the voxel that holds its centre. A voxel touched by an occupied leaf is OCCUPIED, else
    FREE if a free leaf touches it, else UNKNOWN.
    """
    # Not ``resolution_m or ...``: an explicit 0 must be refused, not read as "the tree's".
    res = leaves.resolution_m if resolution_m is None else float(resolution_m)
    if not 0 < res < np.inf:
        raise MapError(f"resolution_m must be > 0, got {resolution_m}")
    if len(leaves.size) == 0:
        raise MapError("the OctoMap has no leaves")
    lo = (leaves.key_lo - TREE_MAX_KEY) * leaves.resolution_m
    hi = lo + leaves.size[:, None] * leaves.resolution_m
    corner = lo.min(axis=0)
    origin = corner + res / 2
    shape = np.ceil((hi.max(axis=0) - corner) / res - 1e-9).astype(np.int64)
    shape = np.maximum(shape, 1)
    if int(np.prod(shape)) > MAX_VOXELS:
        raise MapError(
            f"at {res:g} m the OctoMap's grid would have {int(np.prod(shape)):,} voxels "
            f"(limit {MAX_VOXELS:,}); use a coarser resolution"
        )
    i_lo = np.ceil((lo - origin) / res - 1e-9).astype(np.int64)
    i_hi = np.ceil((hi - origin) / res - 1e-9).astype(np.int64)
    small = np.any(i_hi <= i_lo, axis=1)
    centre = np.floor(((lo + hi) / 2 - origin) / res + 0.5).astype(np.int64)
    i_lo[small] = centre[small]
    i_hi[small] = centre[small] + 1
    counts = i_hi - i_lo
    occupied = np.zeros(tuple(shape), dtype=bool)
    free = np.zeros(tuple(shape), dtype=bool)
    # Expand leaves group by group of equal voxel counts per axis: one broadcast per group.
    top = int(counts.max()) + 1
    code = (counts[:, 0] * top + counts[:, 1]) * top + counts[:, 2]
    for value in np.unique(code):
        pick = np.flatnonzero(code == value)
        nx, ny, nz = (int(c) for c in counts[pick[0]])
        offsets = np.stack(
            np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"), axis=-1
        ).reshape(-1, 3)
        cells = (i_lo[pick][:, None, :] + offsets[None, :, :]).reshape(-1, 3)
        cells = np.clip(cells, 0, shape - 1)
        occ = np.repeat(leaves.occupied[pick], len(offsets))
        occupied[tuple(cells[occ].T)] = True
        free[tuple(cells[~occ].T)] = True
    state = np.full(tuple(shape), UNKNOWN, dtype=np.uint8)
    state[free] = FREE
    state[occupied] = OCCUPIED
    labelling = Labelling("octomap", "free space: the OctoMap's own free leaves")
    return VoxelMap(state, origin_m=origin, resolution_m=res, labelling=labelling)
