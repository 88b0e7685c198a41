"""One joint's closed loop against an independent computation with python-control.

The base joint turns about the vertical, so gravity does not load it; with friction zero,
quantization off and a 1 degree step (400 V/rad · 0.0175 rad = 7 V < 12 V: nothing saturates)
the loop is linear: plant θ/V = K/(s(J s + B)) with K = gear·η·k_t/R, B = back-EMF damping +
joint damping, J = the base's entry of MuJoCo's mass matrix at the pose (link inertias plus
armature), discretised with a zero-order hold at the controller period; controller the PID's
z-transforms from runtime/sim/pid.py, derivative on the measurement (a two-degree-of-freedom
loop: Y/R = P·C_r / (1 + P·C_y)).

Tolerance: 2 % of the step over the whole response. The two differ by MuJoCo's 1 ms
integration of the continuous plant (first order in the step, ~0.5 % here), and by the other
joints, which their PIDs hold but which the base's turning slightly loads (centrifugal terms
~ω², negligible for a 1 degree step).
"""

import control
import mujoco
import numpy as np
import pytest

from kinematics import default_robot
from runtime.sim import ArmSimulator, SimOptions

from simtest_support import hold, with_joints

STEP = np.radians(1.0)


def _reference_response(robot, joint_index, q0, n):
    T = robot.controller_period
    joint = robot.joints[joint_index]
    sim = ArmSimulator(robot, SimOptions(gravity=False, quantize=False))
    sim.reset(q0)
    M = np.zeros((5, 5))
    mujoco.mj_fullM(sim.model, sim.data, M)
    J = M[joint_index, joint_index]
    m, g = joint.motor, joint.pid
    B = m.joint_emf_damping + joint.dynamics.damping
    plant = control.c2d(control.tf([m.joint_torque_per_volt], [J, B, 0.0]), T, "zoh")
    z = control.tf([1.0, 0.0], [1.0], T)
    a = g.derivative_filter / (g.derivative_filter + T)
    c_r = g.kp + g.ki * T * z / (z - 1)
    c_y = c_r + g.kd * (1 - a) / T * (z - 1) / (z - a)
    loop = control.feedback(plant, c_y) * c_r
    t = np.arange(n) * T
    _, y = control.forced_response(loop, t, np.full(n, STEP))
    return sim, np.asarray(y).ravel()


@pytest.mark.parametrize("joint_index", [0, 4])
def test_step_response_matches_python_control(joint_index):
    robot = with_joints(friction=0.0)
    q0 = np.array(robot.home)
    n = 150
    sim, expected = _reference_response(robot, joint_index, q0, n)
    target = q0.copy()
    target[joint_index] += STEP
    measured = hold(sim, target, n * sim.period)[:, joint_index] - q0[joint_index]
    # measured[k] is the state after step k+1; the reference response y[k] is at sample k
    simulated = np.concatenate([[0.0], measured[:-1]])
    assert max(abs(v) for v in sim.volts) < 12.0
    error = np.abs(simulated - expected).max()
    assert error < 0.02 * STEP, f"max deviation {error / STEP:.2%} of the step"
    assert expected.max() > 1.01 * STEP  # the comparison covers an overshooting transient


def test_loop_margins_of_the_default_gains():
    """Gain and phase margins of every joint's linear loop, at home and stretched."""
    robot = default_robot()
    T = robot.controller_period
    sim = ArmSimulator(robot, SimOptions(gravity=False, quantize=False))
    z = control.tf([1.0, 0.0], [1.0], T)
    for q in (robot.home, (0.0,) * 5):
        sim.reset(q)
        M = np.zeros((5, 5))
        mujoco.mj_fullM(sim.model, sim.data, M)
        for i, joint in enumerate(robot.joints):
            m, g = joint.motor, joint.pid
            B = m.joint_emf_damping + joint.dynamics.damping
            plant = control.c2d(control.tf([m.joint_torque_per_volt], [M[i, i], B, 0.0]), T, "zoh")
            a = g.derivative_filter / (g.derivative_filter + T)
            c_y = g.kp + g.ki * T * z / (z - 1) + g.kd * (1 - a) / T * (z - 1) / (z - a)
            gm, pm, _, _ = control.margin(c_y * plant)
            assert 20 * np.log10(gm) > 10.0 and pm > 44.0, (joint.name, gm, pm)
