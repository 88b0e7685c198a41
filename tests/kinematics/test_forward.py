"""Forward kinematics: published values, the DH product, and the orientation convention."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from kinematics import Orientation, default_robot, forward, forward_dh, tip_positions

ROBOT = default_robot()
GEOMETRY = ROBOT.geometry


def random_joints(n, seed=0, margin=0.0):
    rng = np.random.default_rng(seed)
    return rng.uniform(np.array(ROBOT.lower) - margin, np.array(ROBOT.upper) + margin, (n, 5))


def test_home_pose_matches_published_value():
    # kutzer/ScorBotToolbox ScorGoHome.m: XYZPR = 169.300, 0, 504.328 mm, -1.10912 rad, 0.
    # The published home joints are rounded to 0.01 deg, hence the 0.5 mm tolerance.
    pose = forward(GEOMETRY, ROBOT.home)
    assert pose.positions[0] * 1000 == pytest.approx([169.3, 0.0, 504.3], abs=0.5)
    assert math.degrees(pose.pitch[0]) == pytest.approx(-63.5, abs=0.1)
    assert pose.roll[0] == 0.0


def test_zero_pose_is_the_stretched_arm():
    pose = forward(GEOMETRY, [0, 0, 0, 0, 0])
    assert pose.positions[0] * 1000 == pytest.approx([603.125, 0.0, 349.0])
    assert pose.rotations[0] == pytest.approx(np.eye(3))


def test_closed_form_equals_dh_product():
    q = random_joints(10_000, margin=1.0)
    transforms = forward_dh(ROBOT, q)
    pose = forward(GEOMETRY, q)
    assert np.abs(transforms[:, :3, 3] - pose.positions).max() < 1e-12
    assert np.abs(transforms[:, :3, :3] - pose.rotations).max() < 1e-12


def test_position_only_path_equals_full_path():
    q = random_joints(1000, seed=1)
    assert np.array_equal(tip_positions(GEOMETRY, q), forward(GEOMETRY, q).positions)


def test_rpy_convention_is_scipy_extrinsic_xyz():
    rng = np.random.default_rng(2)
    rpy = rng.uniform(-math.pi, math.pi, (1000, 3))
    expected = Rotation.from_euler("xyz", rpy).as_matrix()
    assert np.abs(Orientation.from_rpy(rpy[:, 0], rpy[:, 1], rpy[:, 2]).as_matrix() - expected).max() < 1e-14


def test_pointing_down_is_rpy_pitch_plus_90_and_acl_pitch_minus_90():
    q = np.radians([0, 60, -90, -60, 0])  # pitch sum -90
    pose = forward(GEOMETRY, q)
    assert math.degrees(pose.pitch[0]) == pytest.approx(-90)
    assert pose.rotations[0][:, 0] == pytest.approx([0, 0, -1], abs=1e-12)  # approach axis down
    assert pose.rotations[0] == pytest.approx(Orientation.from_rpy(0.0, math.pi / 2, 0.0).as_matrix(), abs=1e-12)


def test_reaching_back_reports_pitch_and_roll_facing_the_tip():
    q = np.radians([10, 100, 80, 0, 20])  # forearm folded back over the base
    pose = forward(GEOMETRY, q)
    tip = pose.positions[0]
    facing = np.arctan2(tip[1], tip[0])
    expected = Orientation.from_rpy(pose.roll[0], -pose.pitch[0], facing).as_matrix()
    assert np.abs(pose.rotations[0] - expected).max() < 1e-12


def test_rejects_wrong_shape():
    with pytest.raises(ValueError):
        forward(GEOMETRY, [0, 0, 0])
