"""The batched path derivatives equal `np.gradient(..., edge_order=2)` bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.motion.gradients import gradients, path_derivatives


def grid(rng, kind: int, k: int) -> np.ndarray:
    if kind == 0:  # a planner grid: u * scale, steps equal or not by rounding
        return np.linspace(0.0, 1.0, k) * rng.uniform(1e-3, 2.0)
    if kind == 1:  # exactly uniform: numpy's scalar-spacing formulas
        return np.arange(k) * 0.25
    return np.cumsum(rng.uniform(1e-3, 1.0, k))  # irregular


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 2), st.integers(3, 80)), min_size=1, max_size=10),
       st.integers(0, 2**31))
def test_batched_gradients_equal_numpy_bit_for_bit(paths, seed):
    rng = np.random.default_rng(seed)
    grids = [grid(rng, kind, k) for kind, k in paths]
    values = [rng.normal(size=(s.size, 5)) for s in grids]
    for v, s, got in zip(values, grids, gradients(values, grids)):
        assert np.array_equal(got, np.gradient(v, s, axis=0, edge_order=2))


@pytest.mark.parametrize("group", [1, 8, 16_384])  # paths differentiated in groups of samples
def test_path_derivatives_of_two_sample_paths_are_zero_and_others_match_numpy(group, monkeypatch):
    import runtime.motion.gradients as module

    monkeypatch.setattr(module, "GROUP_SAMPLES", group)
    rng = np.random.default_rng(4)
    grids = [np.array([0.0, 0.3]), np.linspace(0.0, 0.3, 7), np.linspace(0.0, 0.2, 3)]
    joints = [rng.normal(size=(s.size, 5)) for s in grids]
    dq, d2q = path_derivatives(joints, grids)
    assert not dq[0].any() and not d2q[0].any()
    for k in (1, 2):
        first = np.gradient(joints[k], grids[k], axis=0, edge_order=2)
        assert np.array_equal(dq[k], first)
        assert np.array_equal(d2q[k], np.gradient(first, grids[k], axis=0, edge_order=2))


def test_no_paths_and_too_short_paths():
    assert gradients([], []) == []
    with pytest.raises(ValueError, match="at least 3 samples"):
        gradients([np.zeros((2, 5))], [np.array([0.0, 1.0])])
