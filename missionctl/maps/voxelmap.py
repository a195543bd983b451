"""The occupancy voxel map: a uint8 state grid, its origin and its resolution.

The centre of voxel ``(i, j, k)`` is ``origin_m + (i, j, k) * resolution_m`` (ENU metres, z up);
voxel ``(i, j, k)`` covers the cube of side ``resolution_m`` around that centre. Index order is
x, y, z. The ``.npz`` format is the one of the real maps in ``tests/data``: boolean arrays
``occupied`` and ``free``, ``origin`` (m) and ``resolution`` (m); a voxel in neither array is
unknown. Maps written here add ``labelling``, a JSON string saying how the free space was
labelled (readers that do not know the key ignore it).
"""

from __future__ import annotations

import json
import math
import zipfile
import zlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from missionctl.errors import MapError
from missionctl.files import atomic_output, require_input
from missionctl.maps.headers import check_npz

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "Labelling", "VoxelMap", "count_values", "format_point"]

#: State of a voxel that is known to be empty.
FREE = 0
#: State of a voxel that is rock (or any obstacle); never traversed.
OCCUPIED = 1
#: State of a voxel nobody observed; traversable at the extra cost ``c_u`` (see docs/planning.md).
UNKNOWN = 2

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class Labelling:
    """How a map's free space was labelled, and what the user should know about it.

    Attributes
    ----------
    rule : str
        ``closed`` or ``open-top`` (free-space rules of an imported scan, docs/planning.md),
        ``octomap`` (the tree's own free leaves) or ``generator``.
    note : str
        One line for the user: the rule used and, under ``auto``, why.
    open_top_height_m : float or None
        The open-top rule's height above the floor [m]; the map's default flight ceiling.
    warnings : tuple of str
        Problems with the result (for example too little free space), each saying what to try.
    """

    rule: str
    note: str = ""
    open_top_height_m: float | None = None
    warnings: tuple[str, ...] = ()

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "warnings": list(self.warnings)}

    @classmethod
    def from_json(cls, data: Any) -> Labelling:
        """The labelling stored in a map file; raises ValueError or TypeError if malformed."""
        if not isinstance(data, dict) or not isinstance(data.get("rule"), str):
            raise ValueError("labelling is not an object with a 'rule'")
        height = data.get("open_top_height_m")
        return cls(
            rule=data["rule"],
            note=str(data.get("note", "")),
            open_top_height_m=None if height is None else float(height),
            warnings=tuple(str(w) for w in data.get("warnings", ())),
        )


#: Values counted at a time by :func:`count_values`.
CHUNK_VALUES = 1 << 23


def count_values(values: npt.NDArray[np.integer], n: int) -> npt.NDArray[np.int64]:
    """How many of ``values`` (a grid of labels or states) are 0, 1, ... n - 1, a chunk at a
    time: ``np.bincount`` casts its whole input to int64, which for a grid at the voxel budget
    is an 800 MB copy."""
    flat = values.reshape(-1)
    tally = np.zeros(n, dtype=np.int64)
    for lo in range(0, len(flat), CHUNK_VALUES):
        tally += np.bincount(flat[lo : lo + CHUNK_VALUES], minlength=n)
    return tally


def format_point(point: Any) -> str:
    """A point as ``(x, y, z)`` with two decimals, the way every error message names a point."""
    p = np.asarray(point, dtype=float).reshape(-1)
    return "(" + ", ".join(f"{v:.2f}" for v in p) + ")"


class VoxelMap:
    """An occupancy grid of FREE / OCCUPIED / UNKNOWN voxels.

    Parameters
    ----------
    state : ndarray of uint8, shape (nx, ny, nz)
        Voxel states, index order x, y, z. The array is copied and made read-only.
    origin_m : array-like, shape (3,)
        World position [m] of the centre of voxel (0, 0, 0).
    resolution_m : float
        Voxel edge length [m].
    labelling : Labelling, optional
        How the free space was labelled (set by the importers and generators).

    Examples
    --------
    >>> import numpy as np
    >>> m = VoxelMap(np.zeros((4, 4, 2), np.uint8), origin_m=(0, 0, 0), resolution_m=0.5)
    >>> m.world_to_index((1.0, 0.2, 0.0)).tolist()
    [2, 0, 0]
    >>> m.is_free((1.0, 0.2, 0.0))
    True
    """

    def __init__(
        self,
        state: npt.ArrayLike,
        *,
        origin_m: npt.ArrayLike,
        resolution_m: float,
        labelling: Labelling | None = None,
    ) -> None:
        grid = np.array(state, dtype=np.uint8, copy=True)
        if grid.ndim != 3:
            raise MapError(f"voxel map state must be 3-D, got shape {grid.shape}")
        if grid.size and int(grid.max()) > UNKNOWN:
            raise MapError(f"voxel map state has value {int(grid.max())}; allowed: 0, 1, 2")
        origin = np.array(origin_m, dtype=float).reshape(-1)
        if origin.shape != (3,):
            raise MapError(f"voxel map origin_m must have 3 values, got {origin.tolist()}")
        if not resolution_m > 0:
            raise MapError(f"voxel map resolution_m must be > 0, got {resolution_m}")
        # An infinite resolution or origin would put every voxel centre at inf or NaN.
        if not np.isfinite(resolution_m) or not np.all(np.isfinite(origin)):
            raise MapError(
                f"voxel map resolution_m and origin_m must be finite, got {resolution_m} and "
                f"{origin.tolist()}"
            )
        grid.flags.writeable = False
        origin.flags.writeable = False
        self._state = grid
        self._origin = origin
        self._resolution = float(resolution_m)
        self.labelling = labelling
        # Lazily built helpers (a KD-tree of free voxel centres); the map itself never changes.
        self._cache: dict[str, Any] = {}

    # -- basic properties -------------------------------------------------------------------
    @property
    def state(self) -> npt.NDArray[np.uint8]:
        """The read-only uint8 state grid, index order x, y, z."""
        return self._state

    @property
    def origin_m(self) -> FloatArray:
        """World position [m] of the centre of voxel (0, 0, 0)."""
        return self._origin

    @property
    def resolution_m(self) -> float:
        """Voxel edge length [m]."""
        return self._resolution

    @property
    def shape(self) -> tuple[int, int, int]:
        nx, ny, nz = self._state.shape
        return (int(nx), int(ny), int(nz))

    @property
    def bounds_min_m(self) -> FloatArray:
        """The lower corner [m] of the volume the voxels cover."""
        return self._origin - 0.5 * self._resolution

    @property
    def bounds_max_m(self) -> FloatArray:
        """The upper corner [m] of the volume the voxels cover."""
        return self._origin + (np.array(self.shape, dtype=float) - 0.5) * self._resolution

    def counts(self) -> dict[str, int]:
        """Number of free, occupied and unknown voxels."""
        tally = count_values(self._state, 3)
        return {
            "free": int(tally[FREE]),
            "occupied": int(tally[OCCUPIED]),
            "unknown": int(tally[UNKNOWN]),
        }

    def info(self) -> dict[str, object]:
        """Shape, resolution, origin, bounds and counts, as plain JSON-ready values."""
        return {
            "shape": list(self.shape),
            "resolution_m": self._resolution,
            "origin_m": [round(float(v), 9) for v in self._origin],
            "bounds_min_m": [round(float(v), 9) for v in self.bounds_min_m],
            "bounds_max_m": [round(float(v), 9) for v in self.bounds_max_m],
            **self.counts(),
        }

    # -- coordinates ------------------------------------------------------------------------
    def world_to_index(self, point_m: npt.ArrayLike) -> IntArray:
        """Index of the voxel containing each point, shape (3,) or (N, 3); may lie outside."""
        p = np.asarray(point_m, dtype=float)
        with np.errstate(invalid="ignore"):  # NaN becomes a far-outside index, never a voxel
            return np.floor((p - self._origin) / self._resolution + 0.5).astype(np.int64)

    def index_to_world(self, index: npt.ArrayLike) -> FloatArray:
        """Centre [m] of each voxel index, shape (3,) or (N, 3)."""
        return self._origin + np.asarray(index, dtype=float) * self._resolution

    def index_in_bounds(self, index: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each index lies in the grid."""
        ijk = np.asarray(index)
        return np.all((ijk >= 0) & (ijk < np.array(self.shape)), axis=-1)

    def contains(self, point_m: npt.ArrayLike) -> bool:
        """Whether a point lies inside the map's bounds."""
        return bool(self.index_in_bounds(self.world_to_index(point_m)))

    def clamp_index(self, index: npt.ArrayLike) -> IntArray:
        """Indices clipped into the grid."""
        return np.clip(np.asarray(index, dtype=np.int64), 0, np.array(self.shape) - 1)

    def states_at(self, points_m: npt.ArrayLike) -> npt.NDArray[np.int16]:
        """State of the voxel containing each point of (N, 3); -1 outside the map."""
        ijk = np.atleast_2d(self.world_to_index(points_m))
        inside = self.index_in_bounds(ijk)
        out = np.full(len(ijk), -1, dtype=np.int16)
        c = ijk[inside]
        out[inside] = self._state[c[:, 0], c[:, 1], c[:, 2]]
        return out

    def state_at(self, point_m: npt.ArrayLike) -> int:
        """State of the voxel containing a point, or -1 outside the map."""
        return int(self.states_at(np.reshape(np.asarray(point_m, dtype=float), (1, 3)))[0])

    def is_free(self, point_m: npt.ArrayLike) -> bool:
        """Whether the point lies in a FREE voxel of the map."""
        return self.state_at(point_m) == FREE

    def nearest_free(self, point_m: npt.ArrayLike) -> tuple[FloatArray, float]:
        """The centre of the FREE voxel nearest to a point, and its distance [m].

        Raises
        ------
        MapError
            If the map has no free voxel.
        """
        from scipy.spatial import cKDTree

        tree = self._cache.get("free_tree")
        if tree is None:
            free = np.argwhere(self._state == FREE)
            if len(free) == 0:
                raise MapError("the map has no free voxel")
            tree = cKDTree(self.index_to_world(free))
            self._cache["free_tree"] = tree
        point = np.asarray(point_m, dtype=float).reshape(3)
        dist, i = tree.query(point)
        if not np.isfinite(dist):
            # So far away that the squared distance overflows (the tree then answers no index):
            # the nearest free voxel is found from the point brought to the map's box.
            _, i = tree.query(np.clip(point, self.bounds_min_m, self.bounds_max_m))
            dist = math.dist(point, tree.data[int(i)])
        return np.asarray(tree.data[int(i)], dtype=float), float(dist)

    # -- files ------------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write the map as ``.npz`` (keys occupied, free, origin, resolution).

        Raises
        ------
        MapError
            If the file cannot be written, or is not named ``*.npz``.
        """
        path = Path(path)
        # numpy would silently append ".npz" to any other name, and the map be written elsewhere.
        if path.suffix.lower() != ".npz":
            raise MapError(f"{path}: a voxel map is saved as .npz; name the file *.npz")
        arrays: dict[str, Any] = {
            "occupied": self._state == OCCUPIED,
            "free": self._state == FREE,
            "origin": self._origin,
            "resolution": np.float64(self._resolution),
        }
        if self.labelling is not None:
            arrays["labelling"] = np.array(json.dumps(self.labelling.to_json()))
        try:
            with atomic_output(path) as handle:
                np.savez_compressed(handle, **arrays)
        except OSError as exc:
            raise MapError(f"{path}: cannot write voxel map: {exc.strerror or exc}") from exc

    @classmethod
    def load(cls, path: str | Path) -> VoxelMap:
        """Read a map written by :meth:`save`, or one of the shared ``*_0p5m.npz`` maps.

        Raises
        ------
        MapError
            If the file is missing, not an ``.npz`` or lacks a key.
        """
        path = Path(path)
        require_input(path, error=MapError, missing="map file not found")
        # np.load takes anything that is not a zip for a pickle or a bare .npy, and its errors
        # then speak of those; an empty or truncated file is no zip archive at all.
        if not zipfile.is_zipfile(path):
            raise MapError(f"{path}: cannot read voxel map: not an .npz (zip) archive")
        # The arrays' sizes from their headers, before numpy allocates them.
        check_npz(path, ("occupied", "free"), ("origin", "resolution", "labelling"))
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [k for k in ("occupied", "free", "origin", "resolution") if k not in data]
                if missing:
                    raise MapError(f"{path}: not a voxel map; missing key(s) {', '.join(missing)}")
                occupied = np.asarray(data["occupied"], dtype=bool)
                free = np.asarray(data["free"], dtype=bool)
                origin = np.asarray(data["origin"], dtype=float)
                resolution = float(data["resolution"])
                labelling = (
                    Labelling.from_json(json.loads(str(data["labelling"])))
                    if "labelling" in data
                    else None
                )
        except (OSError, ValueError, TypeError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            # A member that is cut short or corrupt surfaces only when it is read.
            raise MapError(f"{path}: cannot read voxel map: {exc}") from exc
        if occupied.shape != free.shape:
            raise MapError(
                f"{path}: 'occupied' {occupied.shape} and 'free' {free.shape} differ in shape"
            )
        if np.any(occupied & free):
            raise MapError(
                f"{path}: {int(np.sum(occupied & free))} voxels are both free and occupied"
            )
        state = np.full(occupied.shape, UNKNOWN, dtype=np.uint8)
        state[free] = FREE
        state[occupied] = OCCUPIED
        try:
            return cls(state, origin_m=origin, resolution_m=resolution, labelling=labelling)
        except MapError as exc:
            raise MapError(f"{path}: {exc}") from exc

    def __repr__(self) -> str:
        c = self.counts()
        return (
            f"VoxelMap(shape={self.shape}, resolution_m={self._resolution:g}, "
            f"origin_m={format_point(self._origin)}, free={c['free']}, "
            f"occupied={c['occupied']}, unknown={c['unknown']})"
        )
