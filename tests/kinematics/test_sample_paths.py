"""`sample_paths` samples many paths at once with the floats each path's own methods give
(`grid`, `positions`, `rotations`, the midpoints), signs of zeros too: lines, arcs, no turn,
near half turns, zero length."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics.arc import Arc, arc_through
from kinematics.cartesian_path import circular, line, sample_paths
from kinematics.orientation import Orientation

_c = st.floats(-0.5, 0.5, allow_nan=False)
_a = st.floats(-3.2, 3.2, allow_nan=False)


@st.composite
def _path(draw):
    start = np.array([draw(_c), draw(_c), draw(_c)])
    frame = Orientation.from_acl(draw(_a), draw(_a), draw(_a)).as_matrix()
    kind = draw(st.sampled_from(["line", "still", "half", "zero", "arc"]))
    end_frame = Orientation.from_acl(draw(_a), draw(_a), draw(_a)).as_matrix()
    if kind == "still":
        end_frame = frame
    if kind == "half":  # a turn of (nearly) pi about the tool axis
        end_frame = frame @ Orientation.from_acl(0.0, np.pi - draw(st.floats(0, 0.2)), 0.0).as_matrix()
    end = start if kind == "zero" else start + np.array([draw(_c), draw(_c), draw(_c)]) * 0.5
    if kind == "arc":
        via = 0.5 * (start + end) + np.array([draw(_c), draw(_c), draw(_c)]) * 0.2
        arc = arc_through(tuple(start), tuple(via), tuple(end))
        if isinstance(arc, Arc):
            return circular(arc, frame, end_frame)
    return line(start, end, frame, end_frame)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


@settings(max_examples=150, deadline=None)
@given(st.lists(_path(), min_size=1, max_size=8))
def test_many_paths_at_once_give_each_paths_floats(paths):
    alone = [type(p)(p.start, p.end, p.start_rotation, p.end_rotation, p.arc) for p in paths]  # no cache
    samples = sample_paths(paths)
    for k, path in enumerate(alone):
        a, b = int(samples.offsets[k]), int(samples.offsets[k + 1])
        u = path.grid()
        assert _same(samples.u[a:b], u)
        assert _same(samples.positions[a:b], path.positions(u))
        assert _same(samples.rotations[a:b], path.rotations(u))
        assert _same(samples.midpoints[a - k:b - k - 1], path.positions(0.5 * (u[:-1] + u[1:])))
        assert (paths[k].length, paths[k].angle) == (path.length, path.angle)
