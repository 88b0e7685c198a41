"""Many paths timed at once (`plan_path_timings`) give exactly what timing each alone gives."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runtime.motion.path_timing import PathTimingProblem, plan_path_timing, plan_path_timings

VMAX = np.array([0.35, 0.46, 0.46, 1.45, 1.85])
AMAX = np.array([1.4, 1.8, 1.8, 5.8, 7.4])


def random_problem(rng, K: int, cap: float, ap=None) -> PathTimingProblem:
    L = rng.uniform(1e-3, 0.6)
    s = np.linspace(0.0, L, K + 1)
    amp, freq = rng.uniform(-1, 1, (3, 5)), rng.uniform(0.5, 8, (3, 5))
    q = (amp[None] * np.sin(freq[None] * s[:, None, None])).sum(axis=1) + s[:, None] * rng.uniform(-2, 2, 5)
    order = 2 if K >= 2 else 1
    dq = np.gradient(q, s, axis=0, edge_order=order)
    d2q = np.gradient(dq, s, axis=0, edge_order=order)
    return PathTimingProblem(s=s, q=q, dq_ds=dq, d2q_ds2=d2q, max_velocity=VMAX,
                             max_acceleration=AMAX, max_path_speed=cap, max_path_accel=ap)


def assert_same(a, b):
    for name in ("s", "s_dot", "s_ddot", "times", "limiting"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


@settings(max_examples=30)
@given(st.lists(st.integers(1, 120), min_size=1, max_size=12), st.integers(0, 2**31),
       st.sampled_from([0.05, 0.3, 1e6]))
def test_batch_equals_one_by_one(lengths, seed, cap):
    rng = np.random.default_rng(seed)
    problems = [random_problem(rng, K, cap) for K in lengths]
    for one, many in zip((plan_path_timing(p) for p in problems), plan_path_timings(problems)):
        assert_same(one, many)


def test_batch_with_zero_length_paths_and_a_path_acceleration_cap():
    rng = np.random.default_rng(1)
    zero = PathTimingProblem(s=np.zeros(3), q=np.zeros((3, 5)), dq_ds=np.zeros((3, 5)),
                             d2q_ds2=np.zeros((3, 5)), max_velocity=VMAX, max_acceleration=AMAX,
                             max_path_speed=1.0)
    problems = [random_problem(rng, 40, 0.2), zero, random_problem(rng, 7, 0.2, ap=0.5),
                random_problem(rng, 90, 0.2, ap=0.5), random_problem(rng, 1, 0.2)]
    batch = plan_path_timings(problems)
    for p, many in zip(problems, batch):
        assert_same(plan_path_timing(p), many)
    assert batch[1].duration == 0.0


def test_batch_of_nothing():
    assert plan_path_timings([]) == []


def test_invalid_problem_in_a_batch_raises_like_alone():
    bad = PathTimingProblem(s=np.array([0.0, 1.0, 0.5]), q=np.zeros((3, 5)), dq_ds=np.zeros((3, 5)),
                            d2q_ds2=np.zeros((3, 5)), max_velocity=VMAX, max_acceleration=AMAX,
                            max_path_speed=1.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        plan_path_timings([bad])


@pytest.mark.parametrize("rows", [1, 50, 400])
def test_batch_in_bounded_chunks_equals_one_by_one(monkeypatch, rows):
    """Chunks of at most `rows` stages (a longer path alone): the same timings as one by one."""
    import runtime.motion.path_timing as pt

    rng = np.random.default_rng(17)
    problems = [random_problem(rng, K, 0.3) for K in (120, 3, 60, 60, 1, 45, 200, 7, 7, 7, 90)]
    problems.append(random_problem(rng, 30, 0.2, ap=0.5))
    alone = [plan_path_timing(p) for p in problems]
    monkeypatch.setattr(pt, "BATCH_ROWS", rows)
    monkeypatch.setattr(pt, "STAGE_ROWS", max(1, rows // 3))  # constraint rows built in groups too
    for one, many in zip(alone, plan_path_timings(problems)):
        assert_same(one, many)


def test_batch_memory_follows_the_stage_count_not_longest_times_paths():
    """One 2,000-stage path among 300 four-stage ones: padding every path to the longest (the
    former layout) held 2,000 x 301 stage rows, about 200 MB; the packed, chunked batch stays
    within a few times the paths' own 3,200 stages."""
    import tracemalloc

    rng = np.random.default_rng(3)
    problems = [random_problem(rng, 2000, 0.3)] + [random_problem(rng, 4, 0.3) for _ in range(300)]
    tracemalloc.start()
    try:
        plan_path_timings(problems, refine=False)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 30e6, f"peak {peak / 1e6:.0f} MB"


@pytest.mark.parametrize("stage_rows", [1, 5, 23, 4096])
def test_backward_pass_by_blocks_of_stage_rows_equals_one_by_one(monkeypatch, stage_rows):
    """The backward pass walks each block of stage rows as soon as it is built (a block: whole
    stages of every path, at most `STAGE_ROWS` rows, or one stage alone when the paths running
    there are more): blocks smaller than one stage, splitting a path's stages anywhere, or all
    of them, give the timings of one by one, deceleration labels at the paths' ends included."""
    import runtime.motion.path_timing as pt

    rng = np.random.default_rng(29)
    problems = [random_problem(rng, K, cap) for K, cap in
                zip((150, 3, 64, 64, 2, 45, 9, 9, 9, 90, 31, 17), (0.3, 0.05, 1e6) * 4)]
    problems.append(random_problem(rng, 40, 0.2, ap=0.5))
    s = np.linspace(0.0, 0.05, 12)  # joints at rest along s: no deceleration row binds at its end
    still = PathTimingProblem(s=s, q=np.zeros((12, 5)), dq_ds=np.zeros((12, 5)), d2q_ds2=np.zeros((12, 5)),
                              max_velocity=VMAX, max_acceleration=AMAX, max_path_speed=0.1)
    problems.insert(5, still)
    alone = [plan_path_timing(p) for p in problems]
    monkeypatch.setattr(pt, "STAGE_ROWS", stage_rows)
    for one, many in zip(alone, plan_path_timings(problems)):
        assert_same(one, many)


def test_batch_of_column_views_equals_one_by_one():
    """The planner's paths come as column views (their joints, and so their derivatives, in
    Fortran order or strided): the batch gathers their rows into contiguous arrays and gives the
    timings of one by one."""
    rng = np.random.default_rng(41)
    problems = []
    for K, cap in ((80, 0.3), (35, 0.05), (120, 1e6), (6, 0.3)):
        p = random_problem(rng, K, cap)
        wide = np.asfortranarray(np.concatenate([p.dq_ds, p.d2q_ds2, p.q], axis=1))  # (K+1, 15), columns contiguous
        problems.append(PathTimingProblem(s=p.s, q=wide[:, 10:], dq_ds=wide[:, :5], d2q_ds2=wide[:, 5:10],
                                          max_velocity=VMAX, max_acceleration=AMAX, max_path_speed=cap))
        assert not problems[-1].dq_ds.flags.c_contiguous
    for one, many in zip((plan_path_timing(p) for p in problems), plan_path_timings(problems)):
        assert_same(one, many)
