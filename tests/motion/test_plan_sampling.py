"""One plan, sampled the same way by everyone: the setpoint writer, Plan.at_ticks, Plan.at and
the controller's trajectory read the same motions and agree exactly."""

from __future__ import annotations

import math

import numpy as np

from kinematics import default_robot
from runtime.controller.trajectory import from_plan, home_move
from runtime.motion.check import check_source
from runtime.motion.motions import JointMotion, Motion, at_ticks
from runtime.motion.planner import joint_motion
from runtime.motion.setpoints import collect

ROBOT = default_robot()
SCRIPT = ("SPEED 50\nMOVEJ 0, 90, -90, -90, 0\nMOVES XYZPR(300, 0, 200, -90, 0)\nCLOSE\n"
          "MOVES XYZPR(300, 100, 250, -90, 0)\nDELAY 0.1\nOPEN\nHOME\n")


def plan():
    checked = check_source(SCRIPT, "t.robot", ROBOT)
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    return checked.plan


def test_plan_at_ticks_is_the_setpoint_writer():
    p = plan()
    written = collect(p)
    sampled = p.at_ticks(np.arange(p.ticks + 1))
    for name in ("tick", "q", "qd", "qdd", "gripper", "instruction"):
        assert np.array_equal(getattr(sampled, name), getattr(written, name)), name


def test_plan_at_times_is_the_setpoint_at_that_tick():
    p = plan()
    written = collect(p)
    ticks = np.array([0, 1, p.ticks // 3, p.ticks // 2, p.ticks])
    sampled = p.at(ticks * p.period)
    assert np.array_equal(sampled.q, written.q[ticks])
    assert np.array_equal(p.at([-1.0, p.duration + 5.0]).q, written.q[[0, -1]])  # clamped


def test_the_controller_samples_the_same_plan():
    p = plan()
    written = collect(p)
    trajectory = from_plan(p)
    for tick in (0, 1, p.ticks // 4, p.ticks // 2, p.ticks - 1, p.ticks):
        point = trajectory.at_tick(tick)
        assert np.array_equal(point.q, written.q[tick]), tick
        assert np.array_equal(point.dq, written.qd[tick]), tick


def test_every_motion_is_a_motion_sampled_by_ticks():
    p = plan()
    for segment in p.segments:
        if segment.motion is None:
            continue
        motion: Motion = segment.motion
        q, _, _ = at_ticks(motion, [segment.ticks], p.period)
        assert math.isclose(motion.duration, segment.ticks * p.period, rel_tol=1e-12)
        assert q.shape == (1, ROBOT.dof)


def test_the_controllers_home_move_is_the_planners():
    start = tuple(math.radians(v) for v in (10, 100, -80, -70, 5))
    trajectory = home_move(ROBOT, start, 0.0)
    planned = joint_motion(ROBOT, start, ROBOT.home, 0.5)
    assert isinstance(planned, JointMotion)
    (piece,) = trajectory.pieces
    t = np.linspace(0.0, piece.ticks * ROBOT.controller_period, 7)
    q_home, _, _ = piece.motion.at(t)
    factor = planned.duration / (piece.ticks * ROBOT.controller_period)
    q_plan, _, _ = planned.at(np.minimum(t * factor, planned.duration))
    assert np.allclose(q_home, q_plan, atol=0.0, rtol=0.0)
    assert np.allclose(q_home[-1], ROBOT.home, atol=1e-12)
