"""MOVEJ planning on Python floats (issue 17) gives the very floats of the numpy form it replaced."""

import math

import numpy as np
from hypothesis import given, strategies as st

from runtime.motion.profiles import JointMoveProblem, plan_joint_move


def numpy_reference(p: JointMoveProblem):
    """The former numpy implementation of both synchronisations (duration, accel times, peaks)."""
    start, goal = np.asarray(p.start, float), np.asarray(p.goal, float)
    vmax, amax = np.asarray(p.max_velocity, float), np.asarray(p.max_acceleration, float)
    disp = goal - start
    dist = np.abs(disp)
    moving = dist > 0.0
    zeros = np.zeros(start.size)
    if not np.any(moving):
        return 0.0, zeros, zeros
    if p.synchronization == "phase":
        tv, ta2 = float(np.max(dist / vmax)), float(np.max(dist / amax))
        if tv * tv <= ta2:
            t_acc = math.sqrt(ta2)
            T = 2.0 * t_acc
        else:
            t_acc = ta2 / tv
            T = tv + t_acc
        if not (T > 0.0 and t_acc > 0.0 and math.isfinite(T)):  # sub-denormal displacements
            return 0.0, zeros, zeros
        return T, np.where(moving, t_acc, 0.0), disp / (T - t_acc)
    times = []
    for d, v, a in zip(dist, vmax, amax):
        tv, ta2 = d / v, d / a
        times.append(0.0 if d <= 0.0 else (2.0 * math.sqrt(ta2) if tv * tv <= ta2 else tv + ta2 / tv))
    T = max(times)
    if not (T > 0.0 and math.isfinite(T)):
        return 0.0, zeros, zeros
    ta, vp = np.zeros(start.size), np.zeros(start.size)
    for k in np.flatnonzero(moving):
        d, a = float(dist[k]), float(amax[k])
        w = min(2.0 * d / (T + math.sqrt(max(T * T - 4.0 * (d / a), 0.0))), float(vmax[k]))
        if w / a > 0.0:
            ta[k] = w / a
            vp[k] = math.copysign(d / (T - w / a), disp[k])
    return T, ta, vp


joint = st.one_of(st.floats(-5.0, 5.0), st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324]))
limit = st.one_of(st.floats(0.01, 20.0), st.sampled_from([1e-6, 1e6]))


@given(st.integers(1, 6).flatmap(lambda n: st.tuples(
    st.lists(joint, min_size=n, max_size=n), st.lists(joint, min_size=n, max_size=n),
    st.lists(limit, min_size=n, max_size=n), st.lists(limit, min_size=n, max_size=n),
    st.sampled_from(["phase", "time"]))))
def test_float_path_equals_the_numpy_form_bit_for_bit(case):
    start, goal, v, a, sync = case
    problem = JointMoveProblem(tuple(start), tuple(goal), tuple(v), tuple(a), sync)
    move = plan_joint_move(problem)
    T, ta, vp = numpy_reference(problem)
    assert repr((move.duration, move.accel_time, move.peak_velocity)) == repr(
        (float(T), tuple(float(x) for x in ta), tuple(float(x) for x in vp)))
    assert all(type(x) is float for x in move.accel_time + move.peak_velocity + move.start)
