"""The distance-to-singularity measure."""

import math

import numpy as np
import pytest

from kinematics import Arm, default_robot, singularity_measure

ROBOT = default_robot()


def test_stretched_elbow_is_singular():
    m = singularity_measure(ROBOT.geometry, [0.2, 0.3, 0.0, 0.1, 0])
    assert m.elbow[0] == 0.0 and m.manipulability[0] == 0.0


def test_tip_on_the_base_axis_is_singular():
    arm = Arm.from_model(ROBOT)
    solution = arm.solve((0.0, 0.0, 0.85), math.pi / 2, 0.0)  # tool pointing up, tip on the axis
    assert solution.ok
    m = singularity_measure(ROBOT.geometry, solution.joints)
    assert m.axis_distance[0] == pytest.approx(0.0, abs=1e-9)
    assert m.manipulability[0] == pytest.approx(0.0, abs=1e-9)


def test_well_conditioned_pose_scores_high():
    m = singularity_measure(ROBOT.geometry, np.radians([0, 60, -90, -60, 0]))
    assert m.manipulability[0] > 0.3


def test_scalar_elbow_and_axis_equal_the_vectorised_measure_bit_for_bit():
    import numpy as np

    from kinematics import default_robot
    from kinematics.singularity import elbow_and_axis, singularity_measure

    geometry = default_robot().geometry
    q = np.random.default_rng(5).uniform(-3.5, 3.5, (5000, 5))
    q[:10, 2] = 0.0  # stretched elbows: exactly zero
    measure = singularity_measure(geometry, q)
    scalar = np.array([elbow_and_axis(geometry, tuple(row)) for row in q.tolist()])
    assert np.array_equal(scalar[:, 0], measure.elbow)
    assert np.array_equal(scalar[:, 1], measure.axis_distance)
