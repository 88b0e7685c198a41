"""`Orientation` is the one way angles become frames and back: vectorised like scipy's Rotation,
equal to scipy, and equal to the hand-written conversions it replaced (kept here as references:
the old `tool_rotations`/`rpy_matrices` products, `robolang fk`'s RPY formula, the cartesian
path's half-turn axis, `follow.end_rotation`, `path_ik`'s jump-test frames, `Arm.pose_error`)."""

import contextlib
import io
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from kinematics import Arm, Orientation, default_robot, forward, rotation_angles
from kinematics.cartesian_path import line

ROBOT = default_robot()
ARM = Arm.from_model(ROBOT)
angle = st.floats(-4.0, 4.0, allow_nan=False)
angle_arrays = hnp.arrays(float, st.integers(1, 12), elements=angle)


def _rz(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rx(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def old_tool_rotation(yaw, pitch, roll):
    """The replaced `forward.tool_rotations` as the product it stood for: Rz Ry(-pitch) Rx."""
    return _rz(yaw) @ _ry(-pitch) @ _rx(roll)


def old_rpy_matrix(roll, pitch, yaw):
    """The replaced `orientation.rpy_matrices`: tool_rotations(yaw, -pitch, roll)."""
    return old_tool_rotation(yaw, -pitch, roll)


# --- the value type ----------------------------------------------------------------------------

@given(angle, angle, angle)
def test_from_rpy_is_the_old_product_and_scipys_extrinsic_xyz(roll, pitch, yaw):
    m = Orientation.from_rpy(roll, pitch, yaw).as_matrix()
    assert m.shape == (3, 3)
    assert np.abs(m - old_rpy_matrix(roll, pitch, yaw)).max() < 1e-12
    assert np.abs(m - Rotation.from_euler("xyz", [roll, pitch, yaw]).as_matrix()).max() < 1e-12


@given(angle, angle, angle)
def test_from_acl_is_the_old_tool_rotation_and_scipys_intrinsic_zyx(pitch, roll, azimuth):
    m = Orientation.from_acl(pitch, roll, azimuth).as_matrix()
    assert np.abs(m - old_tool_rotation(azimuth, pitch, roll)).max() < 1e-12
    assert np.abs(m - Rotation.from_euler("ZYX", [azimuth, -pitch, roll]).as_matrix()).max() < 1e-12


@given(angle_arrays, angle_arrays, angle_arrays)
def test_batches_broadcast_and_equal_one_at_a_time(a, b, c):
    n = min(a.size, b.size, c.size)
    a, b, c = a[:n], b[:n], c[:n]
    batch = Orientation.from_rpy(a, b, c)
    assert not batch.single and len(batch) == n and batch.as_matrix().shape == (n, 3, 3)
    for i in range(n):  # the same arithmetic element by element: bit for bit
        assert np.array_equal(batch.as_matrix()[i], Orientation.from_rpy(a[i], b[i], c[i]).as_matrix())
    assert np.array_equal(batch.as_rpy(), np.column_stack((a, b, c)))
    acl = Orientation.from_acl(a, b, 0.5)  # a scalar broadcast against arrays
    assert acl.as_matrix().shape == (n, 3, 3)
    assert np.array_equal(acl.as_acl(), np.column_stack((a, b, np.full(n, 0.5))))


@settings(max_examples=50)
@given(hnp.arrays(float, (7, 3), elements=st.floats(-3.0, 3.0)))
def test_read_from_a_matrix_is_scipys_euler_and_round_trips(rpy):
    rpy[:, 1] = np.clip(rpy[:, 1], -1.5, 1.5)  # away from the RPY gimbal lock
    matrices = Rotation.from_euler("xyz", rpy).as_matrix()
    read = Orientation.from_matrix(matrices)
    assert np.array_equal(read.as_rpy(), Rotation.from_matrix(matrices).as_euler("xyz"))
    assert np.abs(read.as_rpy() - rpy).max() < 1e-9
    acl = read.as_acl()
    again = Orientation.from_acl(acl[:, 0], acl[:, 1], acl[:, 2]).as_matrix()
    assert np.abs(again - matrices).max() < 1e-12
    single = Orientation.from_matrix(matrices[0])
    assert single.single and single.as_rpy().shape == (3,)
    assert np.array_equal(single.as_rotvec(), Rotation.from_matrix(matrices[0]).as_rotvec())


def test_matrices_are_read_only_and_bad_shapes_are_refused():
    o = Orientation.from_rpy(0.1, 0.2, 0.3)
    with pytest.raises(ValueError):
        o.as_matrix()[0, 0] = 2.0
    with pytest.raises(ValueError, match="3, 3"):
        Orientation.from_matrix(np.eye(4))
    with pytest.raises(TypeError):
        len(o)


def test_non_finite_angles_give_non_finite_frames_not_errors():
    assert np.isnan(Orientation.from_rpy(math.nan, 0.0, 0.0).as_matrix()).any()
    with np.errstate(invalid="ignore"):  # cos(inf): numpy's warning, as before
        assert np.isnan(Orientation.from_acl(0.0, math.inf, 0.0).as_matrix()).any()


def test_angle_to_is_the_rotation_between():
    a, b = Orientation.from_rpy(0.0, 0.0, 0.3), Orientation.from_rpy(0.0, 0.0, -0.2)
    assert float(a.angle_to(b)) == pytest.approx(0.5, abs=1e-15)


# --- the conversions that moved onto it, old against new ---------------------------------------

@settings(max_examples=60)
@given(hnp.arrays(float, (9, 5), elements=st.floats(-3.0, 3.0)))
def test_path_ik_jump_frames_are_the_forward_kinematics_frames_bit_for_bit(q):
    """path_ik's jump test builds frames from joint tracks as (azimuth q1, pitch q2+q3+q4, roll q5)."""
    track = q.T
    frames = Orientation.from_acl(track[1] + track[2] + track[3], track[4], track[0]).as_matrix()
    assert np.array_equal(frames, forward(ROBOT.geometry, q).rotations)


@settings(max_examples=60)
@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-1e-6, 1e-6))
def test_half_turn_axis_is_scipys_rotvec(ax, ay, az, short):
    """The cartesian path takes the axis of a turn of 3 rad or more from scipy's rotation vector."""
    axis = np.array([ax, ay, az])
    if np.linalg.norm(axis) < 1e-3:
        axis = np.array([0.0, 0.0, 1.0])
    turn = (math.pi - abs(short)) * axis / np.linalg.norm(axis)
    rel = Rotation.from_rotvec(turn).as_matrix()
    assert np.array_equal(Orientation.from_matrix(rel).as_rotvec(), Rotation.from_matrix(rel).as_rotvec())
    path = line([0.3, 0.0, 0.3], [0.3, 0.0, 0.3], np.eye(3), rel)
    assert path.angle >= 3.0
    ends = path.rotations(np.array([0.0, 1.0]))
    assert np.abs(ends[1] - rel).max() < 1e-9  # the SLERP still ends in the end frame


@given(st.floats(-1.5, 1.5), angle, st.floats(-0.6, 0.6), st.floats(-0.6, 0.6))
def test_follow_end_rotation_is_the_frame_at_the_targets_azimuth(pitch, roll, x, y):
    from lang import ir
    from runtime.motion.follow import end_rotation

    if math.hypot(x, y) < 1e-6:
        x = 0.3
    target = ir.PoseTarget((x, y, 0.2), ir.PitchRoll(pitch, roll), None)
    expected = old_tool_rotation(math.atan2(y, x), pitch, roll)
    assert np.abs(end_rotation(target, pitch, roll) - expected).max() < 1e-12


@settings(max_examples=40)
@given(hnp.arrays(float, 5, elements=st.floats(-2.5, 2.5)))
def test_pose_error_against_the_old_matrix_form(q):
    position = ARM.tip(q)[0] + 0.001
    requested = Orientation.from_rpy(0.2, -0.4, 1.1)
    angle, error = ARM.pose_error(q, position, requested)
    old = rotation_angles(ARM.forward(q).rotations, old_rpy_matrix(0.2, -0.4, 1.1)[None])[0]
    assert angle == pytest.approx(float(old), abs=1e-12)
    assert error == pytest.approx(math.sqrt(3) * 0.001, abs=1e-12)


# --- `robolang fk` ------------------------------------------------------------------------------

def _fk(joints_deg):
    from runtime.cli.main import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["fk", "--json", "--", *(repr(float(v)) for v in joints_deg)]) == 0
    return json.loads(out.getvalue())


def _rpy_frame(result):
    return Rotation.from_euler("xyz", np.radians(result["rpy_deg"])).as_matrix()


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(float, 5, elements=st.floats(-170.0, 170.0)))
def test_fk_rpy_is_the_old_formula_and_names_the_fk_frame(joints_deg):
    result = _fk(joints_deg)
    x, y = result["x_mm"], result["y_mm"]
    if math.hypot(x, y) <= 1e-9:
        return
    # the formula it replaced: [roll, -pitch, atan2(y, x)], exactly
    assert result["rpy_deg"] == [result["roll_deg"], -result["pitch_deg"], math.degrees(math.atan2(y, x))]
    frame = forward(ROBOT.geometry, np.radians(joints_deg)).rotations[0]
    assert np.abs(_rpy_frame(result) - frame).max() < 1e-9


def _on_axis_joints(q1_deg, q2_deg, q4_deg, q5_deg, side):
    """Joints (deg) that put the tip on the base axis, reaching out (side +1) or back (-1) by a
    rounding error: the elbow angle found by bisection."""
    g = ROBOT.geometry

    def r(q3):
        q2, q4 = math.radians(q2_deg), math.radians(q4_deg)
        return g.a1 + g.a2 * math.cos(q2) + g.a3 * math.cos(q2 + q3) + g.d5 * math.cos(q2 + q3 + q4)

    lo, hi = -math.pi / 2, 0.0
    assert r(lo) * r(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if (r(lo) > 0) == (r(mid) > 0) else (lo, mid)
    q3 = lo if (r(lo) > 0) == (side > 0) else hi
    return [q1_deg, q2_deg, math.degrees(q3), q4_deg, q5_deg]


@pytest.mark.parametrize("side", [1, -1])
@pytest.mark.parametrize("q1", [0.0, 37.0, -120.0])
@pytest.mark.parametrize("q2", [100.0, 110.0])
def test_fk_rpy_on_the_base_axis_names_the_fk_frame_when_reaching_back(q1, q2, side):
    """Regression: on the base axis the yaw was the base angle even when forward kinematics
    reports pitch and roll facing back over the base (pitch = 180 - P, roll + 180), so the RPY
    printed named a frame half a turn about the vertical from the real one."""
    joints = _on_axis_joints(q1, q2, -30.0, 15.0, side)
    result = _fk(joints)
    assert math.hypot(result["x_mm"], result["y_mm"]) <= 1e-9  # really on the axis
    assert (result["pitch_deg"] > 90.0) == (side < 0)  # forward's pitch faces back over the base
    frame = forward(ROBOT.geometry, np.radians(joints)).rotations[0]
    assert np.abs(_rpy_frame(result) - frame).max() < 1e-9
    # the yaw is the base angle as typed (reaching out, as before) or half a turn from it
    assert result["rpy_deg"][2] == joints[0] + (0.0 if side > 0 else 180.0)


def test_angles_kept_for_as_rpy_are_the_callers_at_construction():
    roll = np.array([0.1, 0.2])
    o = Orientation.from_rpy(roll, 0.0, 0.0)
    roll[:] = 9.0  # the caller reuses its array
    assert np.array_equal(o.as_rpy()[:, 0], [0.1, 0.2])
    assert np.abs(o.as_matrix() - Orientation.from_rpy([0.1, 0.2], 0.0, 0.0).as_matrix()).max() == 0.0
