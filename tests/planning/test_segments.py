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


@settings(max_examples=100, deadline=None)
@given(a=points, b=points)
def test_segment_voxels_cover_every_touched_voxel(a: tuple, b: tuple) -> None:
    pa, pb = np.array(a), np.array(b)
    got = {tuple(c) for c in segment_voxels(pa, pb).tolist()}
    t = np.linspace(0, 1, 1601)[:, None]
    samples = pa + t * (pb - pa) + 0.5
    lo, hi = np.floor(samples - 1e-9), np.floor(samples + 1e-9)
    for pick in itertools.product((0, 1), repeat=3):
        cells = np.where(np.array(pick, bool), hi, lo).astype(int)
        assert {tuple(c) for c in cells.tolist()} <= got
    # And nothing far away: every reported voxel is within one voxel of the segment.
    cells = np.array(sorted(got), dtype=float)
    d = pb - pa
    s = np.clip(((cells - pa) @ d) / max(float(d @ d), 1e-12), 0, 1)
    dist = np.linalg.norm(cells - (pa + s[:, None] * d), axis=1)
    assert np.all(dist <= np.sqrt(3) / 2 + 1e-6)
