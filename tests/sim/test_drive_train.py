"""The motors through their gears can do what the robot file asks: its speeds, and holding the
arm against gravity at the worst pose (stretched horizontally, the largest lever arm)."""

import math

import mujoco
import numpy as np
import pytest

from kinematics import default_robot
from runtime.sim.mjcf import load_model


def _gravity_torque(robot, q):
    model = load_model(robot)
    data = mujoco.MjData(model)
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    return data.qfrc_bias.copy()  # at rest: the torque that holds the pose


def test_motors_reach_the_files_joint_speeds_under_the_worst_gravity_load():
    robot = default_robot()
    hold = np.abs(_gravity_torque(robot, [0.0] * 5))
    for joint, load in zip(robot.joints, hold):
        m = joint.motor
        # speed at full voltage while giving the holding torque plus friction
        speed = (m.voltage * m.joint_torque_per_volt - load - joint.dynamics.friction) / m.joint_emf_damping
        assert speed > 1.2 * joint.max_speed, joint.name


def test_motors_hold_the_stretched_arm_against_gravity():
    robot = default_robot()
    hold = np.abs(_gravity_torque(robot, [0.0] * 5))
    # the shoulder carries the whole arm: ~1.23 kg·m of first moment, 12 N·m
    assert hold[1] == pytest.approx(12.05, abs=0.1)
    for joint, load in zip(robot.joints, hold):
        stall = joint.motor.joint_stall_torque
        assert load + joint.dynamics.friction < 0.5 * stall, joint.name


def test_drive_train_figures():
    robot = default_robot()
    base, shoulder, _, wrist, _ = (j.motor for j in robot.joints)
    assert base.gear_ratio == pytest.approx(635.5)
    assert shoulder.gear_ratio == pytest.approx(508.4)
    assert wrist.gear_ratio == pytest.approx(65.5 * 23 / 12, rel=1e-6)
    assert math.degrees(shoulder.joint_no_load_speed) == pytest.approx(72.6, abs=0.1)
    assert shoulder.joint_stall_torque == pytest.approx(32.3, abs=0.1)
    assert shoulder.max_joint_torque(shoulder.joint_no_load_speed) == pytest.approx(0.0, abs=1e-9)
    # one encoder count, in joint degrees, from the vendor scaling
    assert 1 / math.degrees(1 / base.encoder_counts_per_rad) == pytest.approx(141.89)
