"""The risk field: equations (3) and (4) of DESIGN.md, and the cropped distance transform."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import distance_transform_edt

from missionctl.maps import OCCUPIED, UNKNOWN, VoxelMap, clearance_m, generate_cave, risk_field
from missionctl.spec.model import RiskParams


def test_clearance_equals_the_full_distance_transform() -> None:
    vm = generate_cave(seed=2, size_m=(50, 40, 14))
    full = distance_transform_edt(vm.state != OCCUPIED, sampling=vm.resolution_m)
    assert np.array_equal(clearance_m(vm), full.astype(np.float32))


@settings(max_examples=30, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    radius=st.floats(0, 4),
    c_u=st.floats(0, 20),
)
def test_risk_field_formula(seed: int, radius: float, c_u: float) -> None:
    rng = np.random.default_rng(seed)
    state = rng.choice([0, 1, 2], size=(9, 7, 5), p=[0.6, 0.25, 0.15]).astype(np.uint8)
    vm = VoxelMap(state, origin_m=(0, 0, 0), resolution_m=0.5)
    k = risk_field(vm, RiskParams(radius_m=radius, unknown_cost=c_u, distance_cost=1.0))
    d = distance_transform_edt(state != OCCUPIED, sampling=0.5)
    if not (state == OCCUPIED).any():
        d = np.full(state.shape, np.inf)
    expected = np.where(d < radius, c_u / (d + 1), 0.0) + c_u * (state == UNKNOWN)
    expected[state == OCCUPIED] = np.inf
    assert np.allclose(k, expected, rtol=1e-6)
    assert k.dtype == np.float32


def test_map_without_rock_has_no_risk() -> None:
    vm = VoxelMap(np.zeros((3, 3, 3), np.uint8), origin_m=(0, 0, 0), resolution_m=1.0)
    assert np.all(np.isinf(clearance_m(vm)))
    assert np.all(risk_field(vm, RiskParams()) == 0)
