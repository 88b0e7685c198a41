"""`PathMotion.at` (runtime/motion/path_sampling.py) gives, bit for bit, what the step-by-step
evaluation it replaced gives: `PathTiming.at`, the grid interval, the interpolated row and
`solve_on_branch` of the path point, kept here as the reference (`reference_at`, with the
branch IK as it was). The batch of a window (`sample_many`), the setpoint stream and the new
arithmetic shortcuts (the timing table's rest columns, the elbow test, the base-axis clearance)
are held to it too, on named edge cases and on random times (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from kinematics.inverse import (AXIS_EPS, ELBOW_SNAP, REACH_EPS, TWO_PI, Solver, branch_raw, branch_rows,
                                elbow_cosine, elbow_cosine_reached)
from runtime.motion.check import check_source
from runtime.motion.motions import PathMotion, Stretched, at_ticks
from runtime.motion.path_sampling import _axis_distance, sample_many, timing_table
from runtime.motion.setpoints import _batchable, collect

ROBOT = default_robot()


# --- the reference: the evaluation as it was before path_sampling, step by step -------------

def reference_elbow_cosine(c3):
    np.minimum(np.maximum(c3, -1.0, out=c3), 1.0, out=c3)
    nan = np.isnan(c3)
    if nan.any():
        c3[nan] = 1.0
    near = np.abs(c3) > 1.0 - ELBOW_SNAP
    if near.any():
        c3[near] = np.sign(c3[near])
    return c3


def reference_branch_raw(s: Solver, positions, pitch, roll, branch, seed_base):
    back, down = divmod(branch, 2)
    x, y, z = positions[:, 0], positions[:, 1], positions[:, 2]
    rho = np.hypot(x, y)
    base = np.where(rho < AXIS_EPS, seed_base, np.arctan2(y, x))
    cp, sp = np.cos(pitch), np.sin(pitch)
    zw = z - s.d1 - s.d5 * sp
    xw = (-rho - s.a1 + s.d5 * cp) if back else (rho - s.a1 - s.d5 * cp)
    dist = np.hypot(xw, zw)
    excess = np.maximum(dist - (s.a2 + s.a3), abs(s.a2 - s.a3) - dist)
    with np.errstate(over="ignore", invalid="ignore"):
        c3 = reference_elbow_cosine((dist * dist - (s.a2 * s.a2 + s.a3 * s.a3)) / (2.0 * s.a2 * s.a3))
    q3 = np.arccos(c3) * (1.0 if down else -1.0)
    q2 = np.arctan2(zw, xw) - np.arctan2(s.a3 * np.sin(q3), s.a2 + s.a3 * c3)
    raw = np.empty((5, positions.shape[0]))
    raw[0] = base + math.pi * back
    raw[1] = q2
    raw[2] = q3
    raw[3] = (math.pi - pitch if back else pitch) - q2 - q3
    raw[4] = roll + math.pi * back
    return raw, excess


def reference_at(m: PathMotion, t):
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s, sd, sdd = m.timing.at(t)
    s = np.minimum(np.maximum(s, 0.0), m.scale)
    u = s / m.scale if m.scale > 0 else np.ones_like(s)
    if m.s.size < 2:
        q = np.broadcast_to(m.joints[-1], (t.size, 5)).copy()
        return q, np.zeros_like(q), np.zeros_like(q)
    right = np.minimum(np.maximum(np.searchsorted(m.s, s, side="right"), 1), m.s.size - 1)
    left = right - 1
    width = m.s[right] - m.s[left]
    w = np.divide(s - m.s[left], width, out=np.zeros_like(s), where=width > 0)
    w = np.minimum(np.maximum(w, 0.0), 1.0)
    row = m.interval_table()[left]
    w = w[:, None]
    values = row[:, :15] + row[:, 15:30] * w
    seeds, d1, d2 = values[:, 0:5], values[:, 5:10], values[:, 10:15]
    angles = ((row[:, 36:38] * w + row[:, 34:36]) * w + row[:, 32:34]) * w + row[:, 30:32]
    raw, _ = reference_branch_raw(m.solver, m.path.positions(u), angles[:, 0], angles[:, 1], m.branch, seeds[:, 0])
    joints = raw.T + TWO_PI * np.round((seeds - raw.T) / TWO_PI)
    joints[u >= 1.0] = m.joints[-1]
    joints[u <= 0.0] = m.joints[0]
    return joints, d1 * sd[:, None], d2 * (sd * sd)[:, None] + d1 * sdd[:, None]


def reference_motion_at(motion, t):
    """`Stretched.at` around `reference_at`."""
    if isinstance(motion, Stretched):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = reference_at(motion.motion, np.minimum(t * motion.factor, motion.motion.duration))
        return q, qd * motion.factor, qdd * (motion.factor * motion.factor)
    return reference_at(motion, t)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


def assert_same_sample(got, want):
    for a, b in zip(got, want):
        assert same_bits(a, b), float(np.nanmax(np.abs(a - b))) if a.shape == b.shape else (a.shape, b.shape)


# --- programs: random MOVES and MOVEC, and the named edge cases ------------------------------

def random_moves(count: int, seed: int) -> str:
    rng = np.random.default_rng(seed)
    lines = ["SPEED 50", "MOVEJ XYZPR(350, 0, 200, -90, 0)"]
    for i in range(count):
        x, y, z = rng.uniform(280, 420), rng.uniform(-120, 120), rng.uniform(120, 280)
        pitch, roll = rng.uniform(-90, -75), rng.uniform(-60, 60)
        speed = rng.choice(["SPEED 100 mm/s", "SPEED 250 mm/s", "SPEED 30%", ""])
        lines.append(f"MOVES XYZPR({x:.1f}, {y:.1f}, {z:.1f}, {pitch:.1f}, {roll:.1f}) {speed}")
        if i % 4 == 3:
            side = 1 if i % 8 == 3 else -1
            lines.append("MOVES XYZPR(300, 0, 200, -90, 0)")
            lines.append(f"MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, {50 * side}, 200, -90, 0) SPEED 100 mm/s")
    return "\n".join(lines) + "\n"


EDGE_CASES = {
    "pure rotation": "MOVEJ XYZPR(330, 150, 250, -90, 30)\nMOVES XYZPR(330, 150, 250, -60, 75)\n",
    "zero-length MOVES": "MOVEJ XYZPR(330, 150, 250, -90, 30)\nMOVES XYZPR(330, 150, 250, -90, 30)\n"
                         "MOVES OFFS(XYZPR(330, 150, 250, -90, 30), 0, 0, 0.0004)\n",
    "tiny move": "MOVEJ XYZPR(330, 150, 250, -90, 30)\nMOVES XYZPR(330, 150, 250.05, -90, 30)\n",
    # along the base axis, from the stretched arm (the elbow snapped onto q3 = 0) downwards
    "on the base axis, stretched": "MOVEJ XYZRPY(0, 0, 755.52, 0, 0, 60)\n"
                                   "MOVES XYZRPY(0, 0, 730, 0, 10, 80) SPEED 20 mm/s\n",
    "near full stretch": "MOVEJ XYZPR(590, 0, 300, 0, 0)\nMOVES XYZPR(600.3, 0, 300, 0, 0) SPEED 5 mm/s\n",
    "arc and fast line": "SPEED 40\nMOVEJ XYZPR(300, -150, 200, -90, 0)\n"
                         "MOVES XYZPR(330, 150, 250, -90, 30) SPEED 120 mm/s\n"
                         "MOVEC XYZPR(300, -150, 200, -90, 0) VIA XYZPR(380, 0, 230, -90, 0)\n"
                         "MOVES XYZPR(400, 0, 120, -90, -45) SPEED 300 mm/s\n",
}


def plan_of(text: str):
    checked = check_source(text, "t.robot", ROBOT)
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    return checked.plan


def path_segments(plan):
    out = []
    for segment in plan.segments:
        motion = segment.motion
        inner = motion.motion if isinstance(motion, Stretched) else motion
        if isinstance(inner, PathMotion):
            out.append((segment, motion, inner))
    return out


def probe_times(m: PathMotion, seed: int) -> np.ndarray:
    """Before, at and after the ends, on every timing grid time (and its neighbours), random."""
    rng = np.random.default_rng(seed)
    d = m.duration
    grid = m.timing.times
    return np.concatenate(([-1.0, -0.0, 0.0, 5e-324, 1e-300, d, d + 1e-12, d + 1.0, 1e6], grid,
                           np.nextafter(grid, -np.inf), np.nextafter(grid, np.inf),
                           rng.uniform(0.0, max(d, 1e-9), 300)))


@pytest.fixture(scope="module")
def plans():
    texts = {f"random {k}": random_moves(12, k) for k in range(3)} | EDGE_CASES
    return {name: plan_of(text) for name, text in texts.items()}


def test_at_equals_the_step_by_step_evaluation_bit_for_bit(plans):
    checked = 0
    for name, plan in plans.items():
        for k, (segment, motion, inner) in enumerate(path_segments(plan)):
            t = probe_times(inner, k)
            assert_same_sample(inner.at(t), reference_at(inner, t))
            ticks = np.arange(0, segment.ticks + 2)
            assert_same_sample(at_ticks(motion, ticks, plan.period),
                               reference_motion_at(motion, ticks * plan.period))
            checked += 1
    assert checked > 40


@pytest.mark.parametrize("name", sorted(EDGE_CASES))
def test_named_edge_cases_are_sampled_as_before(plans, name):
    plan = plans[name]
    segments = path_segments(plan)
    if name == "zero-length MOVES":  # nothing to time: no path motion, or one that holds
        for segment, motion, inner in segments:
            t = probe_times(inner, 0)
            assert_same_sample(inner.at(t), reference_at(inner, t))
        return
    assert segments, name
    for segment, motion, inner in segments:
        t = probe_times(inner, 1)
        assert_same_sample(inner.at(t), reference_at(inner, t))
        if name == "pure rotation":
            assert inner.path.length < 1e-12 and inner.scale > 1e-3  # timed by its angle
        if name == "on the base axis, stretched":
            assert not inner.sampler.axis_free
            tips = inner.path.positions(np.linspace(0, 1, 9))
            assert np.hypot(tips[:, 0], tips[:, 1]).max() < AXIS_EPS


def test_scalar_empty_and_bad_times(plans):
    _, _, inner = path_segments(plans["random 0"])[0]
    q, qd, qdd = inner.at(0.3 * inner.duration)
    assert q.shape == qd.shape == qdd.shape == (1, 5)
    assert_same_sample((q, qd, qdd), reference_at(inner, 0.3 * inner.duration))
    assert [a.shape for a in inner.at(np.array([]))] == [(0, 5)] * 3
    for bad in ([0.1, math.nan], [math.inf], [-math.inf, 0.0]):
        with pytest.raises(ValueError, match="finite"):
            inner.at(np.array(bad))
    with pytest.raises(ValueError, match="1-D"):
        inner.at(np.zeros((2, 2)))
    huge = np.array([1e308, -1e308, 1e300])  # far outside, still finite: at rest at either end
    assert_same_sample(inner.at(huge), reference_at(inner, huge))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(min_value=-2.0, max_value=30.0, allow_nan=False), min_size=1, max_size=40),
       st.integers(min_value=0, max_value=200))
def test_random_times_bit_for_bit(plans, times, pick):
    segments = [s for name, plan in plans.items() for s in path_segments(plan)]
    _, motion, inner = segments[pick % len(segments)]
    t = np.array(times) * inner.duration / 10.0
    assert_same_sample(inner.at(t), reference_at(inner, t))
    assert_same_sample(motion.at(t), reference_motion_at(motion, t))


def test_timing_table_gives_path_timing_at(plans):
    for plan in plans.values():
        for _, _, inner in path_segments(plan):
            timing = inner.timing
            table = timing_table(timing)
            if table is None:
                assert timing.s_ddot.size == 0 or timing.duration <= 0.0
                continue
            bounds, rows = table
            assert np.all(np.diff(bounds) >= 0.0)
            t = probe_times(inner, 3)
            want = timing.at(t)
            got = inner.sampler.at(t)  # through the table
            assert got[0].shape == (t.size, 5)
            from runtime.motion.path_sampling import _timing_values
            for a, b in zip(_timing_values(rows.take(bounds.searchsorted(t, "right"), axis=1), t), want):
                assert same_bits(a, b)


def test_window_batch_equals_each_motion_alone(plans):
    for plan in plans.values():
        items, alone = [], []
        for segment, motion, _ in path_segments(plan):
            found = _batchable(motion)
            if found is None:
                continue
            ticks = np.concatenate(([-3, 0], np.arange(1, segment.ticks + 1), [segment.ticks + 5]))
            items.append((found, ticks * plan.period, motion))
        groups: dict[tuple[int, int], list] = {}
        for item in items:
            groups.setdefault((id(item[0][0].solver), item[0][0].branch), []).append(item)
        for members in groups.values():
            got = sample_many([(*found, t) for found, t, _ in members])
            assert got is not None
            for sample, (_, t, motion) in zip(got, members):
                assert_same_sample(sample, reference_motion_at(motion, t))
                assert sample[0].shape == (t.size, 5)
    nan_item = [(*found, np.array([0.1, math.nan])) for found, _, _ in items[:1]]
    assert sample_many(nan_item) is None  # each motion then reports its own bad time


def test_the_stream_is_every_segment_sampled_alone(plans):
    for plan in plans.values():
        data = collect(plan)
        for segment in plan.segments:
            if segment.motion is None or not segment.ticks:
                continue
            local = np.arange(1, segment.ticks + 1)
            rows = segment.start_tick + local
            want = reference_motion_at(segment.motion, local * plan.period) if path_segments_of(segment) \
                else at_ticks(segment.motion, local, plan.period)
            assert_same_sample((data.q[rows], data.qd[rows], data.qdd[rows]), want)


def path_segments_of(segment) -> bool:
    inner = segment.motion.motion if isinstance(segment.motion, Stretched) else segment.motion
    return isinstance(inner, PathMotion)


# --- the new shortcuts, on their own ----------------------------------------------------------

@settings(max_examples=200, deadline=None)
@given(st.lists(st.one_of(st.floats(min_value=-1.5, max_value=1.5),
                          st.sampled_from([1.0, -1.0, 1.0 - ELBOW_SNAP, -1.0 + ELBOW_SNAP, 1.0 - 0.5 * ELBOW_SNAP,
                                           math.nan, 0.0, -0.0])), max_size=20))
def test_elbow_cosine_equals_the_clip_and_snap(values):
    c3 = np.array(values, dtype=float)
    assert same_bits(elbow_cosine(c3.copy()), reference_elbow_cosine(c3.copy()))
    assert same_bits(elbow_cosine_reached(c3.copy()), reference_elbow_cosine(c3.copy()))


POSE = st.tuples(st.floats(-0.8, 0.8), st.floats(-0.8, 0.8), st.floats(-0.4, 1.0), st.floats(-4.0, 4.0),
                 st.floats(-4.0, 4.0), st.floats(-4.0, 4.0))


@settings(max_examples=150, deadline=None)
@given(st.lists(st.one_of(POSE, st.tuples(st.just(0.0), st.just(0.0), st.floats(-0.4, 1.0), st.floats(-4, 4),
                                          st.floats(-4, 4), st.floats(-4, 4))), min_size=1, max_size=12),
       st.integers(0, 3))
def test_branch_ik_equals_the_previous_branch_raw(poses, branch):
    """Reachable or not, on the base axis or off it: the same raw joints and reach excess."""
    solver = Solver.from_model(ROBOT)
    p = np.array(poses, dtype=float)
    positions, pitch, roll, seed = p[:, :3], p[:, 3].copy(), p[:, 4].copy(), p[:, 5].copy()
    got, excess = branch_raw(solver, positions, pitch, roll, branch, seed)
    want, want_excess = reference_branch_raw(solver, positions, pitch, roll, branch, seed)
    assert same_bits(got, want) and same_bits(excess, want_excess)
    off_axis = np.hypot(positions[:, 0], positions[:, 1]) >= AXIS_EPS
    if off_axis.all():  # no seed needed
        rows, _ = branch_rows(solver, *positions.T.copy(), pitch, roll, branch, None)
        assert same_bits(rows, want)


def test_branch_raw_keeps_nan_and_huge_input_quiet():
    solver = Solver.from_model(ROBOT)
    positions = np.array([[math.nan, 0.0, 0.3], [1e200, 1e200, 1e200], [0.3, 0.0, 0.3]])
    pitch, roll = np.array([0.0, 0.0, math.inf]), np.zeros(3)
    with np.errstate(all="raise"):
        got, excess = branch_raw(solver, positions, pitch, roll, 0, np.zeros(3))
    with np.errstate(invalid="ignore"):  # the previous version warned on cos(inf)
        want, want_excess = reference_branch_raw(solver, positions, pitch, roll, 0, np.zeros(3))
    assert np.array_equal(got, want, equal_nan=True) and np.array_equal(excess, want_excess, equal_nan=True)
    assert REACH_EPS > 0


@settings(max_examples=200, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
def test_axis_distance_is_the_least_distance_along_the_segment(start, delta):
    start, delta = np.array(start), np.array(delta)
    u = np.linspace(0.0, 1.0, 2001)
    dense = np.hypot(*(start[:, None] + u * delta[:, None])).min()
    got = _axis_distance(start, delta)
    assert got <= dense + 1e-12  # never more than any sampled point's distance
    assert got >= dense - np.hypot(*delta) / 2000  # within the samples' spacing


def test_axis_clearance_is_only_claimed_far_from_the_axis(plans):
    for plan in plans.values():
        for _, _, inner in path_segments(plan):
            sampler = inner.sampler
            if sampler.axis_free:
                tips = inner.path.positions(np.linspace(0.0, 1.0, 401))
                assert np.hypot(tips[:, 0], tips[:, 1]).min() > 1e-6


SEGMENT = st.tuples(st.one_of(st.floats(0.0, 2.0), st.just(0.0)), st.floats(0.0, 0.05), st.floats(0.0, 3.0),
                    st.floats(-40.0, 40.0))


@settings(max_examples=200, deadline=None)
@given(st.lists(SEGMENT, min_size=1, max_size=8), st.floats(0.0, 3.0), st.sampled_from([0.0, 0.0, 0.0, 0.1]),
       st.lists(st.floats(-0.5, 1.5), max_size=30))
def test_timing_table_equals_path_timing_at_on_any_time_scaling(segments, last_speed, start_time, fractions):
    """Synthetic time scalings (zero-length segments, any s̈ sign, a first segment of no duration,
    a start after t = 0): the table gives `PathTiming.at` bit for bit, or declines (None)."""
    from runtime.motion.path_sampling import _timing_values
    from runtime.motion.path_timing import PathTiming

    durations, ds, speeds, accels = (np.array(v, dtype=float) for v in zip(*segments))
    times = np.concatenate(([start_time], start_time + np.cumsum(durations)))
    s = np.concatenate(([0.0], np.cumsum(ds)))
    timing = PathTiming(s, np.concatenate((speeds, [last_speed])), accels, times,
                        np.zeros(times.size, dtype=int), 5)
    table = timing_table(timing)
    if table is None:
        assert timing.duration <= 0.0 or times[0] != 0.0 or not times[1] > 0.0
        return
    bounds, rows = table
    t = np.concatenate((times, np.nextafter(times, -np.inf), np.nextafter(times, np.inf), [-0.0, -1.0, 5e-324],
                        np.array(fractions) * timing.duration))
    for got, want in zip(_timing_values(rows.take(bounds.searchsorted(t, "right"), axis=1), t), timing.at(t)):
        assert same_bits(got, want)



def test_window_batch_mixes_stretched_and_unstretched_motions(plans):
    """factor None rows (t * 1.0, min(t, inf): t itself) beside stretched ones, arcs among lines."""
    plan = plans["arc and fast line"]
    items, want = [], []
    for k, (segment, motion, inner) in enumerate(path_segments(plan)):
        t = np.arange(0, segment.ticks + 3) * plan.period
        sampler = inner.sampler
        if k % 2 == 0:  # the path motion itself, not stretched
            items.append((sampler, None, inner.duration, t))
            want.append(reference_at(inner, t))
        else:
            assert isinstance(motion, Stretched)
            items.append((sampler, motion.factor, inner.duration, t))
            want.append(reference_motion_at(motion, t))
    assert any(p.path.arc is not None for p, _, _, _ in items) and len(items) >= 3
    by_branch: dict[int, list[int]] = {}
    for k, (p, _, _, _) in enumerate(items):
        by_branch.setdefault(p.branch, []).append(k)
    for members in by_branch.values():
        got = sample_many([items[k] for k in members])
        assert got is not None
        for k, sample in zip(members, got):
            assert_same_sample(sample, want[k])


def test_window_batch_of_unstretched_motions_only(plans):
    """A window without a stretched motion skips the stretch (t * 1.0, min(t, inf), rates * 1.0):
    the values are the motions' own, bit for bit."""
    checked = 0
    for plan in plans.values():
        by_branch: dict[tuple[int, int], list] = {}
        for segment, _, inner in path_segments(plan):
            if not inner.sampler.batchable:
                continue
            t = np.arange(0, segment.ticks + 3) * plan.period
            by_branch.setdefault((id(inner.solver), inner.branch), []).append((inner, t))
        for members in by_branch.values():
            got = sample_many([(inner.sampler, None, inner.duration, t) for inner, t in members])
            assert got is not None
            for sample, (inner, t) in zip(got, members):
                assert_same_sample(sample, reference_at(inner, t))
                checked += 1
    assert checked > 20


GRIPPER_WINDOW = """MOVEJ XYZPR(350, 0, 200, -90, 0)
MOVES XYZPR(330, 60, 180, -90, 10) SPEED 150 mm/s
CLOSE
MOVES XYZPR(360, -40, 220, -90, 0) SPEED 150 mm/s
OPEN
DELAY 0.1
MOVES XYZPR(340, 20, 200, -90, 0) SPEED 150 mm/s
"""


def test_stream_gripper_ticks_and_instructions_per_window_are_each_segments():
    """The window's gripper openings, ticks, times and instruction indices, made once for all its
    blocks, are each segment's own (`_block`'s values), ramps (OPEN, CLOSE) among holds and moves."""
    from runtime.motion.setpoints import _block, iter_blocks

    plan = plan_of(GRIPPER_WINDOW)
    blocks = [b for b in iter_blocks(plan)][1:]
    segments = [s for s in plan.segments if s.ticks and s.motion is not None]
    assert len(blocks) == len(segments) and any(s.gripper_start != s.gripper_end for s in segments)
    for block, segment in zip(blocks, segments):
        local = np.arange(1, segment.ticks + 1, dtype=np.int64)
        want = _block(plan, segment, local, (block.q, block.qd, block.qdd))
        for name in ("tick", "time", "gripper", "instruction"):
            got, expected = getattr(block, name), getattr(want, name)
            assert got.dtype == expected.dtype and same_bits(got, expected), name


def test_window_temporaries_stay_under_twice_the_gathered_block(plans):
    """`sample_many`'s peak (with the previous window's results still held) stays below twice
    its largest block, the bound under which glibc's malloc keeps freed memory for reuse
    instead of handing it back and page-faulting it in again (setpoints.BATCH_TICKS relies on
    it). Counted by tracemalloc, which sees numpy's allocations."""
    import tracemalloc

    from runtime.motion.path_sampling import GRID_ROWS, PER_ROW, TIMING_ROWS

    plan = plan_of(random_moves(24, 7))
    items: list = []
    for segment, motion, _ in path_segments(plan):
        found = _batchable(motion)
        if found is not None and (not items or found[0].branch == items[0][0].branch):
            items.append((*found, np.arange(1, segment.ticks + 1) * plan.period))
    n = sum(t.size for _, _, _, t in items)
    assert n > 1000 and len(items) > 5
    previous = sample_many(items)  # a window's results, held while the next is sampled
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        got = sample_many(items)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    assert got is not None and previous is not None
    held = sum(q.nbytes + qd.nbytes + qdd.nbytes for q, qd, qdd in previous)
    largest = 8 * (PER_ROW + TIMING_ROWS + GRID_ROWS) * n
    assert peak + held < 2 * largest
