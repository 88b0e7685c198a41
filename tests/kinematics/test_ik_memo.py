"""`solve_one` with a memo of each pose's raw candidates gives what it gives without one, bit for
bit (signs of zeros too), whatever seed came first: on and off the base axis, in and out of reach."""

from __future__ import annotations

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from kinematics.inverse import Solver
from kinematics.inverse_scalar import solve_one

SOLVER = Solver.from_model(default_robot())
_coordinate = st.one_of(st.floats(-0.6, 0.6, allow_nan=False), st.sampled_from([0.0, -0.0]))
_angle = st.one_of(st.floats(-7, 7, allow_nan=False), st.sampled_from([0.0, -0.0, math.pi / 2]))
_seed = st.tuples(*[st.floats(-3.2, 3.2, allow_nan=False)] * 5)


def _bits(solution):
    return (solution.joints, tuple(math.copysign(1.0, v) for v in solution.joints), solution.branch,
            solution.failure)


@settings(max_examples=400, deadline=None)
@given(st.tuples(_coordinate, _coordinate, _coordinate), _angle, _angle, _seed, _seed,
       st.one_of(st.none(), _angle))
def test_a_memo_changes_no_bit(position, pitch, roll, first_seed, seed, axis_base):
    memo: dict = {}
    solve_one(SOLVER, *position, pitch, roll, first_seed, axis_base, memo)
    assert _bits(solve_one(SOLVER, *position, pitch, roll, seed, axis_base, memo)) == \
        _bits(solve_one(SOLVER, *position, pitch, roll, seed, axis_base))
