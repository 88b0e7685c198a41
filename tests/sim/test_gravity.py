"""Gravity: the PID holds the home pose; without compensation a P+D loop sags the way gravity
pulls, by the amount the loop stiffness predicts; gravity compensation removes the sag."""

import mujoco
import numpy as np
import pytest

from kinematics import default_robot
from runtime.sim import ArmSimulator, SimOptions

from simtest_support import hold, with_joints


def _holding_torque(sim, q):
    sim.reset(q)
    data = mujoco.MjData(sim.model)
    data.qpos[:] = q
    mujoco.mj_forward(sim.model, data)
    return data.qfrc_bias.copy()


def test_default_pid_holds_home_with_bounded_error():
    robot = default_robot()
    sim = ArmSimulator(robot, SimOptions(quantize=False))
    home = np.array(robot.home)
    sim.reset(home)
    q = hold(sim, home, 3.0)
    sag = np.abs(q - home).max(axis=0)
    assert np.degrees(sag).max() < 0.5  # the integral catches gravity within a fraction of a second
    assert np.degrees(np.abs(q[-1] - home)).max() < 0.02


def test_without_compensation_the_error_has_the_sign_gravity_predicts():
    robot = with_joints(friction=0.0, ki=0.0)  # P+D, no friction: a steady-state error remains
    sim = ArmSimulator(robot, SimOptions(quantize=False))
    # reaching forward and down (home balances the upper arm over the shoulder)
    home = np.radians([0.0, 30.0, -60.0, -20.0, 0.0])
    tau = _holding_torque(sim, home)
    stiffness = np.array([j.pid.kp * j.motor.joint_torque_per_volt for j in robot.joints])
    predicted = -tau / stiffness  # q − q_ref where the loop's torque balances gravity
    sim.reset(home)
    error = hold(sim, home, 2.0)[-1] - home
    loaded = np.abs(tau) > 0.05  # shoulder, elbow, wrist pitch
    assert loaded[1] and loaded[2] and loaded[3]
    assert np.all(np.sign(error[loaded]) == np.sign(predicted[loaded]))
    assert error[loaded] == pytest.approx(predicted[loaded], rel=0.05)

    compensated = ArmSimulator(robot, SimOptions(quantize=False, feedforward=True))
    compensated.reset(home)
    residual = hold(compensated, home, 2.0)[-1] - home
    assert np.all(np.abs(residual[loaded]) < 0.02 * np.abs(error[loaded]))


def test_gravity_off_nothing_sags():
    robot = with_joints(friction=0.0, ki=0.0)
    sim = ArmSimulator(robot, SimOptions(quantize=False, gravity=False))
    home = np.array(robot.home)
    sim.reset(home)
    assert np.abs(hold(sim, home, 1.0) - home).max() < 1e-9
