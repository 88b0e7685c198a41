"""Helpers for the simulation tests: robots with changed data, settling runs."""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources

import numpy as np

from kinematics import default_robot, parse_robot

DEFAULT_TEXT = resources.files("kinematics").joinpath("data").joinpath("scorbot_er_vplus.toml").read_text()


def default_data() -> dict:
    return tomllib.loads(DEFAULT_TEXT)


def robot_without_dynamics():
    data = default_data()
    for joint in data["joints"]:
        for table in ("dynamics", "motor", "pid"):
            joint.pop(table, None)
    return parse_robot(data, "arm-without-dynamics.toml")


def with_joints(robot=None, *, friction: float | None = None, **pid_changes):
    """The robot with every joint's friction and/or PID gains replaced."""
    robot = robot or default_robot()
    joints = []
    for joint in robot.joints:
        dyn = joint.dynamics if friction is None else dataclasses.replace(joint.dynamics, friction=friction)
        pid = dataclasses.replace(joint.pid, **pid_changes) if pid_changes else joint.pid
        joints.append(dataclasses.replace(joint, dynamics=dyn, pid=pid))
    return dataclasses.replace(robot, joints=tuple(joints))


def hold(sim, q_ref, seconds: float, gripper: float = 0.075):
    """Step a constant setpoint; the measured joints at every step (n, 5)."""
    zero = (0.0,) * len(q_ref)
    out = []
    for _ in range(round(seconds / sim.period)):
        out.append(sim.step(q_ref, zero, zero, gripper).q)
    return np.array(out)
