"""Issue 17's check-speed changes give the same floats as what they replace."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import runtime.motion.path_timing as pt
from kinematics import cartesian_path
from runtime.motion.planner import _path_angles
from test_path_timing_batch import assert_same, random_problem

ROTATIONS = st.integers(0, 2**32 - 1).map(lambda seed: Rotation.random(random_state=seed).as_matrix())


def _followed(r0: np.ndarray, r1: np.ndarray) -> SimpleNamespace:
    return SimpleNamespace(path=cartesian_path.line([0.3, 0.0, 0.2], [0.3, 0.1, 0.2], r0, r1))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(ROTATIONS, ROTATIONS, st.sampled_from(["random", "same", "tiny", "half"])),
                min_size=1, max_size=300))
def test_batched_path_angles_are_each_paths_own_angle(pairs):
    """One numpy step over many paths (both of rotation_angles' layouts: under and over 256
    matrices) gives each path's `angle` bit for bit, and scipy's angle of the turn."""
    paths = []
    for r0, r1, kind in pairs:
        if kind == "same":
            r1 = r0
        elif kind == "tiny":
            r1 = r0 @ Rotation.from_rotvec([1e-9, -2e-9, 3e-10]).as_matrix()
        elif kind == "half":
            r1 = r0 @ Rotation.from_rotvec([0.0, math.pi - 1e-7, 0.0]).as_matrix()
        paths.append(_followed(r0, r1))
    angles = _path_angles(paths)  # type: ignore[arg-type]
    assert angles == [p.path.angle for p in paths]
    for p, angle in zip(paths, angles):
        turn = Rotation.from_matrix(p.path.start_rotation.T @ p.path.end_rotation).magnitude()
        assert abs(angle - turn) < 1e-7


def test_no_paths_no_angles():
    assert _path_angles([]) == []


def _stage_lines(seed: int, rows: int, m: int, curvature: float):
    """Stage constraint lines as `_stage_rows` makes them: α >= 0 (some exactly 0), β of both
    signs (some 0, large where the path curves hard), γ > 0, and 2Δ."""
    rng = np.random.default_rng(seed)
    al = np.abs(rng.normal(size=(rows, m))) * 10.0 ** rng.uniform(-3, 1, size=(rows, 1))
    al[rng.random((rows, m)) < 0.1] = 0.0
    be = rng.normal(size=(rows, m)) * curvature * 10.0 ** rng.uniform(-2, 2, size=(rows, 1))
    be[rng.random((rows, m)) < 0.1] = 0.0
    ga = np.abs(rng.normal(size=(rows, m))) + 0.05
    ga[:, m // 2:2 * (m // 2)] = ga[:, :m // 2]  # the same limit at both ends of a stage, as in the planner
    two_ds = np.full((rows, 1), 2.0 * 10.0 ** rng.uniform(-4, -2))
    xv = 10.0 ** rng.uniform(-3, 2, size=rows)
    return al, be, ga, two_ds, xv


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 300), st.sampled_from([4, 10, 11]),
       st.sampled_from([1e-3, 1.0, 1e3]))
def test_pair_bounds_left_out_only_where_they_cannot_bind(seed, rows, m, curvature):
    """`_pair_bounds` computes the pairs only where their floor is below the velocity ceiling:
    wherever a pair bound is below the ceiling it gives the same value and pair as all pairs;
    elsewhere it gives inf, and the true bound is not below the ceiling either."""
    al, be, ga, two_ds, xv = _stage_lines(seed, rows, m, curvature)
    full, full_jl = pt._tightest_pairs(al, be, ga, np.concatenate([al, two_ds], axis=1),
                                    np.concatenate([be, np.ones((rows, 1))], axis=1),
                                    np.concatenate([ga, np.zeros((rows, 1))], axis=1))
    pruned, pruned_jl = pt._pair_bounds(al, be, ga, two_ds, xv)
    binds = full < xv
    assert np.array_equal(pruned[binds], full[binds]) and np.array_equal(pruned_jl[binds], full_jl[binds])
    computed = np.isfinite(pruned)
    assert np.array_equal(pruned[computed], full[computed])
    assert np.all(~(full[~computed] < xv[~computed]))
    with np.errstate(divide="ignore"):  # the floor itself is never undercut
        floor = np.min(np.where(be != 0.0, ga / np.abs(be), np.inf), axis=1)
    assert np.all(~(full < floor * (1.0 - 1e-12)))


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 150), min_size=1, max_size=10), st.integers(0, 2**31),
       st.sampled_from([0.05, 0.3, 1e6]), st.sampled_from([None, 0.5]))
def test_timings_with_pruned_pairs_equal_timings_with_all_pairs(lengths, seed, cap, ap):
    """Whole time scalings (refinement included) are the same floats whether the pairwise
    bounds are pruned by their floor or computed for every stage."""
    rng = np.random.default_rng(seed)
    problems = [random_problem(rng, K, cap, ap) for K in lengths]
    pruned = pt.plan_path_timings(problems)

    def all_pairs(al, be, ga, two_ds, xv):
        rows = al.shape[0]
        return pt._tightest_pairs(al, be, ga, np.concatenate([al, two_ds], axis=1),
                                  np.concatenate([be, np.ones((rows, 1))], axis=1),
                                  np.concatenate([ga, np.zeros((rows, 1))], axis=1))
    original = pt._pair_bounds
    pt._pair_bounds = all_pairs
    try:
        full = pt.plan_path_timings(problems)
    finally:
        pt._pair_bounds = original
    for a, b in zip(pruned, full):
        assert_same(a, b)
