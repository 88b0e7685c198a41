"""Orientation: projection onto what a 5-DOF arm reaches, and the residual it leaves."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from kinematics import Arm, FailureKind, Orientation, default_robot, project, rotation_angles

ARM = Arm.from_model(default_robot())
angles = st.floats(-math.pi, math.pi, allow_nan=False)
coordinate = st.floats(-0.6, 0.6, allow_nan=False)


def brute_force_residual(position, rotation, steps=241):
    azimuth = math.atan2(position[1], position[0])
    grid = np.linspace(-math.pi, math.pi, steps)
    pitch, roll = np.meshgrid(grid, grid)
    frames = Orientation.from_acl(pitch.ravel(), roll.ravel(), np.full(pitch.size, azimuth)).as_matrix()
    return rotation_angles(frames, np.broadcast_to(rotation, frames.shape)).min()


@settings(max_examples=60)
@given(st.tuples(coordinate, coordinate, coordinate).filter(lambda p: math.hypot(p[0], p[1]) > 1e-3),
       angles, angles, angles)
def test_projection_is_no_worse_than_a_fine_grid(position, roll, pitch, yaw):
    rotation = Orientation.from_rpy(roll, pitch, yaw).as_matrix()
    result = project(np.array(position), rotation)
    # the exact optimum can only beat the grid, never lose to it
    assert result.residual[0] <= brute_force_residual(position, rotation) + 1e-9
    reached = Orientation.from_acl(result.pitch, result.roll, result.azimuth).as_matrix()
    assert rotation_angles(reached, rotation[None])[0] == pytest.approx(result.residual[0], abs=1e-12)


def test_residual_equals_scipy_rotation_magnitude():
    rng = np.random.default_rng(0)
    positions = rng.uniform(-0.5, 0.5, (2000, 3))
    rotations = Rotation.random(2000, random_state=1)
    result = project(positions, rotations.as_matrix())
    reached = Rotation.from_matrix(Orientation.from_acl(result.pitch, result.roll, result.azimuth).as_matrix())
    assert np.abs((reached.inv() * rotations).magnitude() - result.residual).max() < 1e-12


def test_reachable_orientations_project_onto_themselves():
    rng = np.random.default_rng(2)
    positions = rng.uniform(-0.5, 0.5, (5000, 3))
    azimuth = np.arctan2(positions[:, 1], positions[:, 0])
    pitch, roll = rng.uniform(-math.pi, math.pi, (2, 5000))
    result = project(positions, Orientation.from_acl(pitch, roll, azimuth).as_matrix())
    assert result.residual.max() < 1e-12
    assert np.abs(np.angle(np.exp(1j * (result.pitch - pitch)))).max() < 1e-12
    assert np.abs(np.angle(np.exp(1j * (result.roll - roll)))).max() < 1e-12


def test_yaw_off_the_arm_plane_leaves_that_angle():
    # horizontal tool at y = 0 asked to point 30 deg sideways: 30 deg residual, pitch 0
    result = ARM.project_rpy(np.array([0.4, 0.0, 0.3]), 0.0, 0.0, math.radians(30))
    assert math.degrees(result.residual[0]) == pytest.approx(30)
    assert result.pitch[0] == pytest.approx(0.0, abs=1e-12)


def test_pointing_down_is_reachable_anywhere():
    result = ARM.project_rpy(np.array([0.3, 0.2, 0.1]), 0.4, math.pi / 2, 1.0)
    assert result.residual[0] < 1e-12
    assert result.pitch[0] == pytest.approx(-math.pi / 2)


def test_tool_axis_normal_to_the_arm_plane_is_deterministic():
    result = ARM.project_rpy(np.array([0.4, 0.0, 0.3]), 0.0, 0.0, math.pi / 2)
    assert math.degrees(result.residual[0]) == pytest.approx(90)
    assert result.pitch[0] == pytest.approx(0.0)
    assert np.isfinite(result.roll).all()


def test_on_the_base_axis_the_plane_follows_the_tool():
    result = ARM.project_rpy(np.array([0.0, 0.0, 0.9]), 0.0, -0.3, 0.8)
    assert result.residual[0] < 1e-12 and result.azimuth[0] == pytest.approx(0.8)


def test_back_branch_frame_identity():
    # Rz(q1 + pi) Ry(-(pi - P)) Rx(R + pi) = Rz(q1) Ry(-P) Rx(R): the two base branches agree
    rng = np.random.default_rng(3)
    q1, p, r = rng.uniform(-math.pi, math.pi, (3, 100))
    assert np.allclose(Orientation.from_acl(math.pi - p, r + math.pi, q1 + math.pi).as_matrix(),
                       Orientation.from_acl(p, r, q1).as_matrix())


def test_solve_rpy_rejects_or_projects_by_tolerance():
    position = (0.4, 0.0, 0.3)
    projected = ARM.solve_rpy(position, 0.0, 0.0, math.radians(10))
    assert projected.ok and math.degrees(projected.residual) == pytest.approx(10)
    rejected = ARM.solve_rpy(position, 0.0, 0.0, math.radians(10), tolerance=math.radians(1))
    assert not rejected.ok
    assert rejected.solution.failure.kind is FailureKind.ORIENTATION
    assert "10.00 deg" in rejected.solution.failure.describe(ARM.model)
    exact = ARM.solve_rpy(position, 0.0, 0.0, 0.0, tolerance=1e-9)
    assert exact.ok


def test_solve_rpy_with_nan_fails_cleanly():
    result = ARM.solve_rpy((math.nan, 0, 0), 0, 0, 0)
    assert result.solution.failure.kind is FailureKind.NON_FINITE


@pytest.mark.parametrize("angle", [1e-12, 1e-6, 0.5, 2.99, 3.01, math.pi - 1e-7])
def test_closed_form_slerp_equals_scipys_from_tiny_to_half_turns(angle):
    from scipy.spatial.transform import Slerp

    from kinematics.cartesian_path import line

    r0 = Rotation.random(random_state=3).as_matrix()
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    r1 = r0 @ Rotation.from_rotvec(axis * angle).as_matrix()
    u = np.linspace(0.0, 1.0, 21)
    expected = Slerp([0, 1], Rotation.from_matrix([r0, r1]))(u).as_matrix()
    assert np.abs(line([0, 0, 0], [0.1, 0, 0], r0, r1).rotations(u) - expected).max() < 1e-12


def test_slerp_of_a_turn_too_small_for_its_skew_part_is_no_turn():
    """Two frames 2.5e-65 rad apart (a generated program's MOVES) gave a zero axis and NaN
    setpoints (an E999 in `check`); such a turn is none: every rotation is the start frame."""
    from kinematics.cartesian_path import line

    r0 = np.array([[5.96360975e-17, 2.26842812e-01, 9.73931383e-01],
                   [-1.38901162e-17, 9.73931383e-01, -2.26842812e-01],
                   [-1.00000000e+00, -4.95478405e-65, 6.12323400e-17]])
    r1 = r0.copy()
    r1[2, 1] = 0.0
    path = line([0, 0, 0], [0.1, 0, 0], r0, r1)
    assert path.angle > 0.0
    rotations = path.rotations(np.linspace(0.0, 1.0, 5))
    assert np.all(np.isfinite(rotations))
    assert np.array_equal(rotations, np.broadcast_to(r0, rotations.shape))


# --- the Orientation value type -------------------------------------------------------------

from hypothesis import given as _given  # noqa: E402
from hypothesis import strategies as _st  # noqa: E402

_ANGLE = _st.floats(-3.0, 3.0)
_PITCH = _st.floats(-1.5, 1.5)  # away from the RPY gimbal lock at +-90 deg


@_given(_ANGLE, _PITCH, _ANGLE)
def test_orientation_from_rpy_is_scipys_xyz_euler(roll, pitch, yaw):
    from scipy.spatial.transform import Rotation

    from kinematics import Orientation

    expected = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()
    assert np.allclose(Orientation.from_rpy(roll, pitch, yaw).as_matrix(), expected, atol=1e-12)


@_given(_PITCH, _ANGLE, _ANGLE)
def test_orientation_acl_and_rpy_name_the_same_frame(pitch, roll, azimuth):
    from kinematics import Orientation

    acl = Orientation.from_acl(pitch, roll, azimuth)
    assert np.allclose(acl.as_matrix(), Orientation.from_rpy(roll, -pitch, azimuth).as_matrix(), atol=1e-12)
    assert tuple(acl.as_rpy()) == (roll, -pitch, azimuth)  # the exact identity, no round trip
    # read back from the matrix alone (scipy), the same angles to rounding
    again = Orientation.from_matrix(acl.as_matrix())
    assert np.allclose(again.as_acl(), (pitch, roll, azimuth), atol=1e-9)


def test_rotation_angles_equal_the_einsum_formula_bit_for_bit_short_and_long():
    """Both ways `rotation_angles` forms aT b (one broadcast product for few matrices, one 1-D
    operation per entry for many) sum as einsum does."""
    import numpy as np
    from scipy.spatial.transform import Rotation

    from kinematics.orientation import rotation_angles

    for n in (1, 7, 255, 256, 3000):
        a = Rotation.random(n, random_state=n).as_matrix()
        b = Rotation.random(n, random_state=n + 1).as_matrix()
        rel = np.einsum("...ji,...jk->...ik", a, b)
        sin = 0.5 * np.sqrt((rel[..., 2, 1] - rel[..., 1, 2]) ** 2 + (rel[..., 0, 2] - rel[..., 2, 0]) ** 2
                            + (rel[..., 1, 0] - rel[..., 0, 1]) ** 2)
        cos = 0.5 * (rel[..., 0, 0] + rel[..., 1, 1] + rel[..., 2, 2] - 1.0)
        assert np.array_equal(rotation_angles(a, b), np.arctan2(sin, cos))
        want = Rotation.from_matrix(a).inv() * Rotation.from_matrix(b)
        assert np.allclose(rotation_angles(a, b), want.magnitude(), atol=1e-12)
