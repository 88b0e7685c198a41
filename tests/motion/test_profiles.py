"""MOVEJ profiles: durations against independent formulas, limits, edge cases."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from runtime.motion.profiles import JointMoveProblem, plan_joint_move

REL = 1e-12  # limits may be exceeded by rounding only


def single_joint_time(d, v, a):
    """Textbook rest-to-rest trapezoid / triangle time for one joint."""
    d = abs(d)
    if d == 0:
        return 0.0
    if d >= v * v / a:  # reaches cruise speed
        return d / v + v / a
    return 2 * math.sqrt(d / a)


def phase_sync_time_bruteforce(d, v, a):
    """Minimum T over phase-synchronised trapezoids, found numerically over the accel fraction
    α = t_a / T: for a given α every joint needs T >= d/(v (1-α)) and T >= sqrt(d / (a α (1-α))),
    so the optimum is where the two bounds cross (or α = 1/2, a triangle)."""
    d, v, a = (np.abs(np.asarray(x, float)) for x in (d, v, a))
    m = d > 0
    if not m.any():
        return 0.0
    d, v, a = d[m], v[m], a[m]

    def t_vel(alpha):  # increasing in alpha
        return np.max(d / (v * (1 - alpha)))

    def t_acc(alpha):  # decreasing in alpha on (0, 1/2]
        return np.max(np.sqrt(d / (a * alpha * (1 - alpha))))

    if t_vel(0.5) <= t_acc(0.5):
        return t_acc(0.5)  # triangle
    alpha = brentq(lambda x: t_vel(x) - t_acc(x), 1e-300, 0.5, xtol=1e-300, rtol=4 * np.finfo(float).eps)
    return max(t_vel(alpha), t_acc(alpha))


def sample(move, n=20001):
    t = np.linspace(0.0, move.duration, n)
    return (t, *move.at(t))


def check_limits(problem, move):
    t, q, qd, qdd = sample(move)
    v = np.asarray(problem.max_velocity)
    a = np.asarray(problem.max_acceleration)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
    assert np.all(np.abs(qd) <= v * (1 + REL))
    assert np.all(np.abs(qdd) <= a * (1 + REL))
    np.testing.assert_array_equal(q[0], problem.start)
    np.testing.assert_array_equal(q[-1], problem.goal)
    assert np.all(qd[0] == 0) and np.all(qd[-1] == 0)


def test_single_joint_trapezoid_matches_textbook():
    p = JointMoveProblem((0.0,), (2.0,), (1.0,), (2.0,))
    m = plan_joint_move(p)
    assert m.duration == pytest.approx(2.0 / 1.0 + 1.0 / 2.0, rel=1e-15)
    check_limits(p, m)


def test_single_joint_triangle_matches_textbook():
    p = JointMoveProblem((1.0,), (0.75,), (1.0,), (2.0,))
    m = plan_joint_move(p)
    assert m.duration == pytest.approx(2 * math.sqrt(0.25 / 2.0), rel=1e-15)
    check_limits(p, m)


CASES = [
    # one joint binds both limits -> phase == time sync
    ((0, 0, 0), (1.0, -0.5, 0.2), (1.0, 1.0, 1.0), (2.0, 2.0, 2.0)),
    # joint 0 velocity-bound, joint 1 acceleration-bound -> phase sync is slower
    ((0, 0), (1.0, 1.0), (1.0, 100.0), (100.0, 4.0)),
    ((0.3, -1.0, 2.0, 0.0, 0.1), (-1.2, 0.5, 2.0, 3.0, -0.4), (1.3, 1.1, 1.6, 2.5, 3.0), (3, 2.5, 4, 6, 8)),
]


@pytest.mark.parametrize("start,goal,v,a", CASES)
def test_phase_sync_duration_is_the_bruteforce_optimum(start, goal, v, a):
    p = JointMoveProblem(start, goal, v, a)
    m = plan_joint_move(p)
    d = np.subtract(goal, start)
    assert m.duration == pytest.approx(phase_sync_time_bruteforce(d, v, a), rel=1e-9)
    check_limits(p, m)


@pytest.mark.parametrize("start,goal,v,a", CASES)
def test_time_sync_duration_is_slowest_joint(start, goal, v, a):
    p = JointMoveProblem(start, goal, v, a, synchronization="time")
    m = plan_joint_move(p)
    expected = max(single_joint_time(g - s, vv, aa) for s, g, vv, aa in zip(start, goal, v, a))
    assert m.duration == pytest.approx(expected, rel=1e-12)
    check_limits(p, m)


def test_phase_sync_is_straight_line_in_joint_space():
    p = JointMoveProblem(*CASES[2])
    _, q, qd, _ = sample(plan_joint_move(p), 2001)
    d = np.subtract(p.goal, p.start)
    moving = d != 0
    frac = (q[:, moving] - np.asarray(p.start)[moving]) / d[moving]
    assert np.allclose(frac, frac[:, :1], atol=1e-12)
    assert np.all(np.diff(frac[:, 0]) >= -1e-15)  # monotone progress, no overshoot


def test_phase_sync_never_more_than_25_percent_slower():
    p = JointMoveProblem(*CASES[1])
    tp = plan_joint_move(p).duration
    tt = plan_joint_move(JointMoveProblem(*CASES[1], synchronization="time")).duration
    assert tt <= tp <= 1.25 * tt + 1e-12
    assert tp == pytest.approx(1.25, rel=1e-12)  # the worst case: 1/V + V/A with V/sqrt(A) = 1/2


def test_velocity_and_position_are_consistent():
    p = JointMoveProblem(*CASES[2])
    for sync in ("phase", "time"):
        m = plan_joint_move(JointMoveProblem(*CASES[2], synchronization=sync))
        t, q, qd, qdd = sample(m, 40001)
        dt = t[1] - t[0]
        a_max = max(p.max_acceleration)
        np.testing.assert_allclose(np.diff(q, axis=0) / dt, 0.5 * (qd[1:] + qd[:-1]), atol=a_max * dt)
        # qdd jumps at phase boundaries, so compare away from them (the trapezoid rule is exact there)
        smooth = np.all(np.diff(qdd, axis=0) == 0, axis=1)
        np.testing.assert_allclose((np.diff(qd, axis=0) / dt)[smooth], qdd[1:][smooth], atol=1e-6 * a_max)


def test_time_is_clamped_outside_the_move():
    p = JointMoveProblem((0.0, 1.0), (1.0, 0.0), (1.0, 1.0), (1.0, 1.0))
    m = plan_joint_move(p)
    q, qd, qdd = m.at(np.array([-5.0, m.duration + 5.0]))
    np.testing.assert_array_equal(q, [p.start, p.goal])
    assert np.all(qd == 0) and np.all(qdd == 0)
    q1, _, _ = m.at(0.5)  # scalar accepted
    assert q1.shape == (1, 2)


def test_zero_length_move():
    p = JointMoveProblem((0.1, 0.2), (0.1, 0.2), (1.0, 1.0), (1.0, 1.0))
    m = plan_joint_move(p)
    assert m.duration == 0.0
    q, qd, qdd = m.at(np.array([0.0, 1.0]))
    np.testing.assert_array_equal(q, [p.goal, p.goal])
    assert np.all(qd == 0) and np.all(qdd == 0)


def test_some_joints_not_moving():
    p = JointMoveProblem((0.0, 0.5, 0.0), (1.0, 0.5, 0.0), (1.0, 1.0, 1.0), (1.0, 1.0, 1.0))
    for sync in ("phase", "time"):
        m = plan_joint_move(JointMoveProblem(p.start, p.goal, p.max_velocity, p.max_acceleration, sync))
        _, q, qd, qdd = sample(m, 101)
        assert np.all(q[:, 1] == 0.5) and np.all(q[:, 2] == 0.0)
        assert np.all(qd[:, 1:] == 0) and np.all(qdd[:, 1:] == 0)


@pytest.mark.parametrize("sync", ["phase", "time"])
@pytest.mark.parametrize("d", [5e-324, 1e-300, 1e-12, 1e6])
def test_extreme_distances_stay_finite(sync, d):
    p = JointMoveProblem((0.0, 0.0), (d, -d / 3), (1.0, 2.0), (1.0, 3.0), sync)
    m = plan_joint_move(p)
    assert math.isfinite(m.duration) and m.duration > 0
    check_limits(p, m)


def test_huge_positions():
    p = JointMoveProblem((1e6,), (-1e6,), (1.0,), (1.0,))
    m = plan_joint_move(p)
    assert m.duration == pytest.approx(single_joint_time(2e6, 1.0, 1.0), rel=1e-14)
    check_limits(p, m)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(start=(0.0, math.nan), goal=(0.0, 0.0), max_velocity=(1, 1), max_acceleration=(1, 1)), r"start\[1\]"),
        (dict(start=(0.0,), goal=(math.inf,), max_velocity=(1,), max_acceleration=(1,)), r"goal\[0\]"),
        (dict(start=(0.0,), goal=(1.0,), max_velocity=(0.0,), max_acceleration=(1,)), "max_velocity"),
        (dict(start=(0.0,), goal=(1.0,), max_velocity=(1,), max_acceleration=(-1,)), "max_acceleration"),
        (dict(start=(0.0,), goal=(1.0, 2.0), max_velocity=(1,), max_acceleration=(1,)), "expected 1"),
        (dict(start=(-1e308,), goal=(1e308,), max_velocity=(1,), max_acceleration=(1,)), "overflow"),
    ],
)
def test_bad_input_raises_clear_error(kwargs, match):
    with pytest.raises(ValueError, match=match):
        plan_joint_move(JointMoveProblem(**kwargs))


finite = st.floats(-10.0, 10.0, allow_nan=False)
positive = st.floats(0.05, 20.0)


@settings(max_examples=60, deadline=None)
@given(
    st.integers(1, 6).flatmap(
        lambda n: st.tuples(*(st.lists(x, min_size=n, max_size=n) for x in (finite, finite, positive, positive)))
    ),
    st.sampled_from(["phase", "time"]),
)
def test_random_moves_respect_limits(data, sync):
    start, goal, v, a = (tuple(x) for x in data)
    p = JointMoveProblem(start, goal, v, a, sync)
    m = plan_joint_move(p)
    slowest = max(single_joint_time(g - s, vv, aa) for s, g, vv, aa in zip(start, goal, v, a))
    assert m.duration >= slowest * (1 - 1e-12)
    assert m.duration <= 1.25 * slowest * (1 + 1e-12)
    if sync == "time":
        assert m.duration == pytest.approx(slowest, rel=1e-12)
    check_limits(p, m)
