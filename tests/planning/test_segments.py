"""segment_voxels finds every voxel a segment touches (closed cubes), against dense sampling."""

from __future__ import annotations

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from missionctl.planning import segment_voxels

coord = st.one_of(
    st.floats(-5, 5), st.integers(-5, 5).map(float), st.integers(-10, 10).map(lambda v: v / 2)
)
points = st.tuples(coord, coord, coord)


def _keys(cells: np.ndarray) -> np.ndarray:
    """One integer per voxel (coordinates here stay within +-8), for vectorized set tests."""
    c = np.asarray(cells, dtype=np.int64) + 16
    return (c[:, 0] * 64 + c[:, 1]) * 64 + c[:, 2]


@settings(max_examples=200, deadline=None)
@given(a=points, b=points)
def test_segment_voxels_cover_every_touched_voxel(a: tuple, b: tuple) -> None:
    pa, pb = np.array(a), np.array(b)
    got = segment_voxels(pa, pb)
    t = np.linspace(0, 1, 4001)[:, None]
    samples = pa + t * (pb - pa) + 0.5
    lo, hi = np.floor(samples - 1e-9), np.floor(samples + 1e-9)
    for pick in itertools.product((0, 1), repeat=3):
        cells = np.where(np.array(pick, bool), hi, lo)
        missed = ~np.isin(_keys(cells), _keys(got))
        assert not missed.any(), cells[missed][:3]
    # And nothing far away: every reported voxel is within one voxel of the segment.
    cells = np.unique(got, axis=0).astype(float)
    d = pb - pa
    s = np.clip(((cells - pa) @ d) / max(float(d @ d), 1e-12), 0, 1)
    dist = np.linalg.norm(cells - (pa + s[:, None] * d), axis=1)
    assert np.all(dist <= np.sqrt(3) / 2 + 1e-6)
