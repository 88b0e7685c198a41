"""The MuJoCo model is built from the robot file: its tool site is where the planner puts the tip."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from kinematics import default_robot, forward
from runtime.sim.mjcf import build_mjcf, load_model


def _site_poses(robot, q):
    model = load_model(robot)
    data = mujoco.MjData(model)
    site = model.site("tool").id
    pos, rot = [], []
    for row in q:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)
        pos.append(data.site_xpos[site].copy())
        rot.append(data.site_xmat[site].reshape(3, 3).copy())
    return np.array(pos), np.array(rot)


def _random_joints(robot, n, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.lower, robot.upper, size=(n, robot.dof))


def test_mujoco_tool_site_equals_forward_kinematics():
    robot = default_robot()
    q = _random_joints(robot, 500, 1)
    pos, rot = _site_poses(robot, q)
    poses = forward(robot.geometry, q)
    assert np.abs(pos - poses.positions).max() < 1e-9
    assert np.abs(rot - poses.rotations).max() < 1e-9


def test_a_users_own_arm_gives_its_own_model():
    robot = default_robot()
    joints = list(robot.joints)
    joints[0] = dataclasses.replace(joints[0], dh=dataclasses.replace(joints[0].dh, d=0.30, a=0.03))
    joints[1] = dataclasses.replace(joints[1], dh=dataclasses.replace(joints[1].dh, a=0.25))
    joints[4] = dataclasses.replace(joints[4], dh=dataclasses.replace(joints[4].dh, d=0.12))
    other = dataclasses.replace(robot, joints=tuple(joints))
    q = _random_joints(other, 200, 2)
    pos, _ = _site_poses(other, q)
    assert np.abs(pos - forward(other.geometry, q).positions).max() < 1e-9
    assert np.abs(pos - forward(robot.geometry, q).positions).max() > 1e-3


def test_model_carries_the_files_masses_motors_and_limits():
    robot = default_robot()
    model = load_model(robot)
    assert model.nq == model.nv == model.nu == 5
    for i, joint in enumerate(robot.joints):
        assert model.body_mass[i + 1] == pytest.approx(joint.dynamics.mass)
        assert model.dof_armature[i] == pytest.approx(joint.motor.rotor_inertia * joint.motor.gear_ratio ** 2)
        assert model.dof_damping[i] == pytest.approx(joint.dynamics.damping)
        assert model.dof_frictionloss[i] == pytest.approx(joint.dynamics.friction)
        assert tuple(model.jnt_range[i]) == pytest.approx((joint.lower, joint.upper))
        assert tuple(model.actuator_ctrlrange[i]) == pytest.approx((-joint.motor.voltage, joint.motor.voltage))
    assert model.opt.gravity[2] == pytest.approx(-9.81)
    assert load_model(robot, gravity=False).opt.gravity[2] == 0.0


def test_motor_actuator_is_the_torque_speed_line():
    robot = default_robot()
    model = load_model(robot, gravity=False)
    data = mujoco.MjData(model)
    motor = robot.joints[1].motor
    data.qvel[:] = [0.0, 0.5, 0.0, 0.0, 0.0]
    data.ctrl[:] = [0.0, 12.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(model, data)
    expected = motor.gear_ratio * motor.efficiency * motor.stall_torque / motor.voltage * (
        12.0 - motor.voltage / motor.no_load_speed * motor.gear_ratio * 0.5)
    assert data.actuator_force[1] == pytest.approx(expected)
    assert data.actuator_force[1] == pytest.approx(motor.max_joint_torque(0.5))
    data.ctrl[:] = [0.0, 50.0, 0.0, 0.0, 0.0]  # beyond the supply: clamped at 12 V
    mujoco.mj_forward(model, data)
    assert data.actuator_force[1] == pytest.approx(expected)


def test_xml_names_joints_after_the_robot_file():
    xml = build_mjcf(default_robot())
    for name in ("base", "shoulder", "elbow", "wrist_pitch", "wrist_roll"):
        assert f'name="{name}"' in xml
    assert 'integrator="implicitfast"' in xml and math.isfinite(len(xml))
