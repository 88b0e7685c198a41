"""Path-constrained time-optimal time scaling: analytic cases, limits, brute force, edge cases.

Tolerances: at grid points every limit holds to 1e-9 relative (rounding only). Between grid
points the exact geometry can differ from what the grid shows by O(Δs²); for the curved test
path with K = 2000 that stays below 1e-5 relative, which the dense test checks.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from runtime.motion.path_timing import (
    LIMIT_PATH_SPEED,
    PathTiming,
    PathTimingProblem,
    describe_limit,
    plan_path_timing,
)
from runtime.motion.profiles import JointMoveProblem, plan_joint_move

GRID_REL = 1e-9

VMAX = np.array([1.0, 2.0, 3.0])
AMAX = np.array([4.0, 1.0, 2.0])


def line_problem(d, s, vmax=VMAX, amax=AMAX, cap=100.0, ap=None):
    """q(s) = s * d / |d| on the given grid: a straight line in joint space, s = joint distance."""
    d = np.asarray(d, float)
    dirn = d / np.linalg.norm(d)
    q = s[:, None] * dirn
    return PathTimingProblem(s, q, np.broadcast_to(dirn, q.shape).copy(), np.zeros_like(q), vmax, amax, cap, ap)


def sine_path(s, A=(0.5, 1.0, 0.3), w=(1.0, 2.0, 3.0)):
    """q_k(s) = A_k sin(w_k s) and its exact derivatives at s (any shape)."""
    A, w = np.asarray(A), np.asarray(w)
    ss = np.asarray(s)[..., None]
    return A * np.sin(w * ss), A * w * np.cos(w * ss), -A * w * w * np.sin(w * ss)


def sine_problem(K, L=3.0, cap=1.0, ap=None, vmax=VMAX, amax=AMAX):
    s = np.linspace(0.0, L, K + 1)
    q, dq, d2q = sine_path(s)
    return PathTimingProblem(s, q, dq, d2q, vmax, amax, cap, ap)


def trapezoid_time(L, v, a):
    return L / v + v / a if L >= v * v / a else 2 * math.sqrt(L / a)


def on_timing_grid(p: PathTimingProblem, timing: PathTiming):
    """dq/ds and d2q/ds2 at the timing's grid points (which may refine p's), linearly
    interpolated as the planner and the sampler interpolate them."""
    def at(m):
        return np.column_stack([np.interp(timing.s, p.s, m[:, k]) for k in range(m.shape[1])])
    if timing.s.size == p.s.size and np.array_equal(timing.s, p.s):
        return p.dq_ds, p.d2q_ds2
    return at(p.dq_ds), at(p.d2q_ds2)


def grid_excess(p: PathTimingProblem, timing: PathTiming) -> float:
    """Largest relative excess over any limit at the timing's grid points, both sides of each."""
    sd, u = timing.s_dot, timing.s_ddot
    x = sd**2
    a, b = on_timing_grid(p, timing)
    excess = [
        np.abs(a * sd[:, None]) / p.max_velocity,
        np.abs(a[:-1] * u[:, None] + b[:-1] * x[:-1, None]) / p.max_acceleration,
        np.abs(a[1:] * u[:, None] + b[1:] * x[1:, None]) / p.max_acceleration,
        (sd / p.max_path_speed)[:, None],
    ]
    if p.max_path_accel is not None:
        excess.append((np.abs(u) / p.max_path_accel)[:, None])
    return max(float(e.max()) for e in excess) - 1.0


def check_monotone_and_ends(timing: PathTiming, n=20001):
    t = np.linspace(0.0, timing.duration, n)
    s, sd, sdd = timing.at(t)
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(sd)) and np.all(np.isfinite(sdd))
    assert np.all(np.diff(s) >= 0.0)
    assert np.all(sd >= 0.0)
    assert s[0] == timing.s[0] and s[-1] == timing.s[-1]
    assert sd[0] == 0.0 and sd[-1] == 0.0
    assert timing.s_dot[0] == 0.0 and timing.s_dot[-1] == 0.0
    return t, s, sd, sdd


# --- (a) straight line in joint space: the analytic trapezoid ----------------------------------


@pytest.mark.parametrize("K", [2, 10, 1000])
def test_straight_line_matches_phase_synchronised_movej(K):
    d = np.array([1.0, -2.0, 0.5])
    L = float(np.linalg.norm(d))
    p = line_problem(d, np.linspace(0.0, L, K + 1))  # triangle: the peak is at the midpoint
    timing = plan_path_timing(p)
    movej = plan_joint_move(JointMoveProblem((0, 0, 0), tuple(d), tuple(VMAX), tuple(AMAX)))
    assert timing.duration == pytest.approx(movej.duration, rel=1e-12)
    check_monotone_and_ends(timing)


def test_straight_line_trapezoid_with_breakpoints_on_the_grid():
    # Path speed cap 0.5 binds: along the line the path accel limit is min_k a_k / |dir_k|.
    d = np.array([3.0, 0.0, 4.0])
    L = 5.0
    a_path = float(np.min(AMAX / np.abs(d / L)[None, :].clip(1e-300)))
    v = 0.5
    s_acc = v * v / (2 * a_path)
    s = np.unique(np.concatenate([np.linspace(0, L, 501), [s_acc, L - s_acc]]))
    timing = plan_path_timing(line_problem(d, s, cap=v))
    assert timing.duration == pytest.approx(trapezoid_time(L, v, a_path), rel=1e-12)
    mid = (timing.s > s_acc + 1e-9) & (timing.s < L - s_acc - 1e-9)
    assert np.all(timing.limiting[mid] == LIMIT_PATH_SPEED)
    np.testing.assert_allclose(timing.s_dot[mid], v, rtol=1e-12)


def test_straight_line_on_irregular_grid_is_close_to_analytic():
    rng = np.random.default_rng(3)
    d = np.array([1.0, 2.0, -1.0])
    L = float(np.linalg.norm(d))
    s = np.concatenate([[0.0], np.sort(rng.uniform(0, L, 2000)), [L]])
    timing = plan_path_timing(line_problem(d, s, cap=1.0))
    a_path = float(np.min(AMAX / np.abs(d / L)))
    v_path = min(1.0, float(np.min(VMAX / np.abs(d / L))))
    exact = trapezoid_time(L, v_path, a_path)
    assert exact <= timing.duration <= exact * (1 + 1e-4)  # never faster than the limits allow


def test_joint_velocity_limit_is_reported():
    d = np.array([0.0, 1.0, 0.0])  # joint 2 alone moves; its velocity (2 rad/s) is the ceiling
    vmax = np.array([1.0, 0.2, 3.0])
    amax = np.array([4.0, 0.1, 2.0])
    timing = plan_path_timing(line_problem(d, np.linspace(0, 2.0, 401), vmax, amax, cap=1.0))
    mid = slice(100, 300)
    assert np.all(timing.limiting[mid] == 2)
    assert describe_limit(2, 3) == "joint 2 velocity limit"
    assert np.all(timing.limiting[:3] == -2)  # leaving rest on joint 2's acceleration limit
    assert timing.duration == pytest.approx(trapezoid_time(2.0, 0.2, 0.1), rel=1e-12)


def test_path_acceleration_cap():
    d = np.array([1.0, 0.0, 0.0])
    timing = plan_path_timing(line_problem(d, np.linspace(0, 1.0, 201), cap=0.5, ap=0.25))
    assert timing.duration == pytest.approx(trapezoid_time(1.0, 0.5, 0.25), rel=1e-12)
    assert timing.limiting[1] == 4 and describe_limit(4, 3) == "path acceleration limit"
    assert np.max(np.abs(timing.s_ddot)) <= 0.25 * (1 + GRID_REL)


# --- (b, c) limits and shape of s(t) ---------------------------------------------------------


def test_curved_path_limits_at_grid_points_and_densely():
    p = sine_problem(2000)
    timing = plan_path_timing(p)
    assert grid_excess(p, timing) <= GRID_REL
    t, s, sd, sdd = check_monotone_and_ends(timing, 200001)
    _, dq, d2q = sine_path(s)  # the exact geometry, between grid points too
    vel = np.abs(dq * sd[:, None]) / VMAX
    acc = np.abs(dq * sdd[:, None] + d2q * (sd**2)[:, None]) / AMAX
    assert vel.max() <= 1 + 1e-5 and acc.max() <= 1 + 1e-5
    assert acc.max() > 0.999  # and it is actually using the limits


def test_straight_line_limits_hold_densely():
    d = np.array([0.3, -1.0, 0.7])
    p = line_problem(d, np.linspace(0, float(np.linalg.norm(d)), 777), cap=0.4)
    timing = plan_path_timing(p)
    _, s, sd, sdd = check_monotone_and_ends(timing, 100001)
    dq = p.dq_ds[0]
    assert np.max(np.abs(dq * sd[:, None]) / VMAX) <= 1 + GRID_REL
    assert np.max(np.abs(dq * sdd[:, None]) / AMAX) <= 1 + GRID_REL
    assert sd.max() <= 0.4 * (1 + GRID_REL)


def test_at_is_consistent_and_clamped():
    timing = plan_path_timing(sine_problem(300))
    t = np.linspace(0, timing.duration, 100001)
    s, sd, sdd = timing.at(t)
    dt = t[1] - t[0]
    np.testing.assert_allclose(np.diff(s) / dt, 0.5 * (sd[1:] + sd[:-1]), atol=np.abs(sdd).max() * dt)
    np.testing.assert_allclose(timing.at(timing.times)[0], timing.s, atol=1e-12)
    s2, sd2, sdd2 = timing.at(np.array([-1.0, timing.duration + 1.0]))
    np.testing.assert_array_equal(s2, [timing.s[0], timing.s[-1]])
    assert np.all(sd2 == 0) and np.all(sdd2 == 0)


# --- (d) curved path against a brute-force LP ------------------------------------------------


def lp_reference(p: PathTimingProblem) -> np.ndarray:
    """The same discrete constraints as dense linear inequalities in x = ṡ², maximising Σx."""
    s, a, b = p.s, p.dq_ds, p.d2q_ds2
    K, n = s.size - 1, a.shape[1]
    ds = np.diff(s)
    rows, rhs = [], []
    for i in range(K):
        for k in range(n):
            for ak, bk, at in ((a[i, k], b[i, k], i), (a[i + 1, k], b[i + 1, k], i + 1)):
                r = np.zeros(K + 1)
                r[i + 1] += ak / (2 * ds[i])
                r[i] -= ak / (2 * ds[i])
                r[at] += bk
                rows += [r, -r]
                rhs += [p.max_acceleration[k]] * 2
        if p.max_path_accel is not None:
            r = np.zeros(K + 1)
            r[i + 1], r[i] = 1 / (2 * ds[i]), -1 / (2 * ds[i])
            rows += [r, -r]
            rhs += [p.max_path_accel] * 2
    with np.errstate(divide="ignore"):
        xv = np.min(np.where(a != 0, (p.max_velocity / np.abs(a)) ** 2, np.inf), axis=1)
    xv = np.minimum(xv, p.max_path_speed**2)
    bounds = [(0.0, float(v)) for v in xv]
    bounds[0] = bounds[-1] = (0.0, 0.0)
    res = linprog(-np.ones(K + 1), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds, method="highs")
    assert res.status == 0
    return res.x


def duration_of(s, x):
    r = np.sqrt(np.maximum(x, 0.0))
    return float(np.sum(2 * np.diff(s) / (r[:-1] + r[1:])))


@pytest.mark.parametrize("cap,ap", [(1.0, None), (0.3, None), (1.0, 0.8)])
def test_curved_path_matches_lp_brute_force(cap, ap):
    p = sine_problem(150, cap=cap, ap=ap)
    timing = plan_path_timing(p, refine=False)  # the LP is on p's own grid
    x_lp = lp_reference(p)
    T_lp = duration_of(p.s, x_lp)
    assert timing.duration == pytest.approx(T_lp, rel=1e-4)
    assert grid_excess(p, timing) <= GRID_REL
    # the greedy profile is (to rounding) as high as the LP's almost everywhere
    assert np.median(timing.s_dot**2 - x_lp) >= -1e-9


def test_curved_path_converges_under_refinement():
    T = [plan_path_timing(sine_problem(K)).duration for K in (500, 4000, 16000)]
    assert abs(T[1] - T[2]) < abs(T[0] - T[2])
    assert T[1] == pytest.approx(T[2], rel=2e-3)


# --- (e) degenerate and tiny paths -----------------------------------------------------------


@pytest.mark.parametrize("s", [np.array([0.0]), np.array([0.0, 0.0, 0.0])])
def test_zero_length_path(s):
    n = 3
    z = np.zeros((s.size, n))
    timing = plan_path_timing(PathTimingProblem(s, z, z, z, VMAX, AMAX, 1.0))
    assert timing.duration == 0.0
    ss, sd, sdd = timing.at(np.array([0.0, 1.0]))
    assert np.all(ss == 0.0) and np.all(sd == 0.0) and np.all(sdd == 0.0)


@pytest.mark.parametrize("L", [1e-12, 1e-9, 1e-6])
def test_tiny_paths(L):
    p = line_problem([1.0, 1.0, 0.0], np.linspace(0.0, L, 11))
    timing = plan_path_timing(p)
    a_path = float(np.min(AMAX[:2] * math.sqrt(2)))
    assert timing.duration == pytest.approx(2 * math.sqrt(L / a_path), rel=1e-9)
    assert grid_excess(p, timing) <= GRID_REL
    check_monotone_and_ends(timing, 101)


def test_single_segment_path_is_subdivided():
    p = line_problem([1.0, 0.0, 0.0], np.array([0.0, 0.5]))
    timing = plan_path_timing(p)
    assert timing.s.size > 2 and timing.s[-1] == 0.5
    assert timing.duration == pytest.approx(trapezoid_time(0.5, 1.0, 4.0), rel=1e-12)


def test_joint_with_zero_derivative_and_stationary_point():
    s = np.linspace(0.0, 2.0, 401)
    q = np.column_stack([np.zeros_like(s), (s - 1.0) ** 3, np.zeros_like(s)])
    dq = np.column_stack([np.zeros_like(s), 3 * (s - 1.0) ** 2, np.zeros_like(s)])
    d2q = np.column_stack([np.zeros_like(s), 6 * (s - 1.0), np.zeros_like(s)])
    p = PathTimingProblem(s, q, dq, d2q, VMAX, AMAX, 0.5)  # at s = 1 every dq/ds is 0
    timing = plan_path_timing(p)
    assert math.isfinite(timing.duration) and timing.duration > 0
    assert grid_excess(p, timing) <= GRID_REL
    assert timing.s_dot[200] == pytest.approx(0.5)  # only the path speed cap binds there
    assert timing.limiting[200] == LIMIT_PATH_SPEED
    check_monotone_and_ends(timing)


# --- input validation ------------------------------------------------------------------------


def _sine_with(**kw):
    p = sine_problem(10)
    fields = dict(
        s=p.s, q=p.q, dq_ds=p.dq_ds, d2q_ds2=p.d2q_ds2, max_velocity=p.max_velocity,
        max_acceleration=p.max_acceleration, max_path_speed=p.max_path_speed, max_path_accel=None,
    )
    fields.update(kw)
    return PathTimingProblem(**fields)


@pytest.mark.parametrize(
    "kw,match",
    [
        (dict(s=np.r_[np.linspace(0, 1, 10), 0.5]), "strictly increasing"),
        (dict(dq_ds=np.full((11, 3), np.nan)), r"dq_ds\[0, 0\]"),
        (dict(d2q_ds2=np.zeros((11, 2))), "shape"),
        (dict(max_velocity=np.array([1.0, 0.0, 1.0])), "max_velocity"),
        (dict(max_path_speed=math.inf), "max_path_speed"),
        (dict(max_path_accel=-1.0), "max_path_accel"),
    ],
)
def test_bad_input_raises(kw, match):
    with pytest.raises(ValueError, match=match):
        plan_path_timing(_sine_with(**kw))


def test_describe_limit():
    assert describe_limit(0, 5) == "requested path speed"
    assert describe_limit(-3, 5) == "joint 3 acceleration limit"
    with pytest.raises(ValueError):
        describe_limit(7, 5)


# --- (f) random smooth paths -----------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(1, 5),
    seed=st.integers(0, 2**32 - 1),
    L=st.floats(1e-4, 5.0),
    K=st.integers(2, 300),
    cap=st.floats(0.01, 5.0),
    use_ap=st.booleans(),
)
def test_random_smooth_paths(n, seed, L, K, cap, use_ap):
    rng = np.random.default_rng(seed)
    s = np.linspace(0.0, L, K + 1)
    A = rng.uniform(-2, 2, (2, n))
    w = rng.uniform(0.1, 5.0, (2, n)) / max(L, 0.1)
    ph = rng.uniform(0, 2 * np.pi, (2, n))
    arg = w[None] * s[:, None, None] + ph[None]
    q = np.sum(A * np.sin(arg), axis=1)
    dq = np.sum(A * w * np.cos(arg), axis=1)
    d2q = np.sum(-A * w * w * np.sin(arg), axis=1)
    vmax = rng.uniform(0.1, 3.0, n)
    amax = rng.uniform(0.1, 10.0, n)
    p = PathTimingProblem(s, q, dq, d2q, vmax, amax, cap, rng.uniform(0.1, 5) if use_ap else None)
    timing = plan_path_timing(p)
    assert math.isfinite(timing.duration) and timing.duration > 0
    assert grid_excess(p, timing) <= GRID_REL
    assert timing.limiting.shape == timing.s.shape
    assert np.all(np.isin(s, timing.s))  # refinement only adds grid points
    for code in np.unique(timing.limiting):
        describe_limit(int(code), n)
    check_monotone_and_ends(timing, 2001)


# -- issue 9: short, slow moves within 1 % of the exact path's optimum ---------------------------

@pytest.mark.parametrize("length, cap, segments", [(0.016, 0.005, 16), (0.020, 0.020, 20),
                                                   (0.020, 0.006, 16), (0.3, 0.01, 16),
                                                   (0.002, 0.5, 16), (1.0, 2.0, 100)])
def test_short_slow_moves_are_within_1_percent_of_the_exact_optimum(length, cap, segments):
    # a straight line in joint space: the exact optimum is the trapezoid (or triangle) in s
    s = np.linspace(0.0, length, segments + 1)
    direction = np.array([3.0, 4.0, 0.0]) / 5.0
    problem = line_problem(direction, s, cap=cap)
    path_accel = min(a / abs(d) for a, d in zip(AMAX, direction) if d != 0)
    v = min([cap] + [vm / abs(d) for vm, d in zip(VMAX, direction) if d != 0])
    if v * v / path_accel >= length:  # never reaches v: triangle
        optimum = 2.0 * math.sqrt(length / path_accel)
    else:
        optimum = length / v + v / path_accel
    timing = plan_path_timing(problem)
    assert optimum * (1 - 1e-9) <= timing.duration <= 1.01 * optimum


def test_refined_timing_grid_keeps_the_limits_at_every_grid_point():
    s = np.linspace(0.0, 0.016, 17)
    problem = line_problem([1.0, 1.0, 0.5], s, cap=0.005)
    timing = plan_path_timing(problem)
    assert timing.s.size > s.size  # the end ramps were refined
    assert np.all(np.isin(s, timing.s))  # every original grid point is kept
    direction = np.array([1.0, 1.0, 0.5]) / 1.5
    x = timing.s_dot ** 2
    assert np.all(np.abs(direction) * timing.s_dot[:, None] <= VMAX * (1 + GRID_REL))
    assert np.all(timing.s_dot <= 0.005 * (1 + GRID_REL))
    for side in (timing.s_ddot[:, None] * direction,):
        assert np.all(np.abs(side) <= AMAX * (1 + GRID_REL))
    assert x[0] == 0.0 and x[-1] == 0.0
