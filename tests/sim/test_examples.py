"""Every example program, simulated: plain PID stays within the paper's tolerance (the 32.5 mm
gripper radius), feedforward within about a millimetre, and feedforward always does better.
The error is the tool tip's distance between FK(measured joints) and FK(planned joints)."""

from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot, tip_positions
from runtime.motion.check import check_file
from runtime.motion.setpoints import sample_count
from runtime.sim import SimOptions, simulate

EXAMPLES = sorted((Path(__file__).parents[2] / "examples").glob("*.robot"))
PAPER_TOLERANCE = 0.0325  # m
FEEDFORWARD_TOLERANCE = 0.001  # m


def tip_error(robot, run) -> float:
    return float(np.linalg.norm(tip_positions(robot.geometry, run.q) - tip_positions(robot.geometry, run.q_ref),
                                axis=1).max())


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_feedforward_lowers_the_tracking_error(path):
    robot = default_robot()
    plan = check_file(str(path), robot).plan
    assert plan is not None
    pid = simulate(plan, robot, SimOptions())
    ff = simulate(plan, robot, SimOptions(feedforward=True))
    assert len(pid) == len(ff) == sample_count(plan)
    assert np.array_equal(pid.q_ref, ff.q_ref)
    e_pid, e_ff = tip_error(robot, pid), tip_error(robot, ff)
    assert e_pid < PAPER_TOLERANCE
    assert e_ff < FEEDFORWARD_TOLERANCE
    assert e_ff < 0.5 * e_pid
    # the fingers follow OPEN/CLOSE: where the setpoint rests, they have arrived
    settled = np.abs(np.diff(pid.gripper_ref, prepend=pid.gripper_ref[0])) == 0
    late = np.abs(pid.gripper - pid.gripper_ref)[settled]
    assert late.max() < 0.5 * robot.gripper.max_opening
    assert abs(pid.gripper[-1] - pid.gripper_ref[-1]) < 1e-4
