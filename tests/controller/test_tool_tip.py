"""The controller measures the tip error where the program put its tool (`TOOL`), as the plan
was made for it: a longer tool turns the same wrist error into a larger tip error."""

from __future__ import annotations

import math

import pytest

from runtime.arm_state import ArmState
from runtime.controller.client import Client

from ctl_helpers import wait_status

PITCH_ERROR = 0.002  # rad: the arm lags its wrist-pitch reference by this much at every sample
PROGRAM = "MOVEJ JOINTS(30, 90, -90, -60, 0)\nHOME\n"


def _lagging(arm):
    """The ideal arm, measured with its wrist pitch (joint 4) off by PITCH_ERROR."""
    ideal = arm.sample

    def sample(q_ref, gripper_ref) -> ArmState:
        state = ideal(q_ref, gripper_ref)
        q = list(state.q)
        q[3] += PITCH_ERROR
        return ArmState(state.time, tuple(q), state.qd, state.torque, state.gripper)
    return sample


@pytest.mark.parametrize("tool_mm", [None, 300.0])
def test_the_tip_error_is_measured_at_the_programs_tool_centre_point(make_controller, robot,
                                                                     tool_mm):
    ctl = make_controller()
    ctl.runner.arm.sample = _lagging(ctl.runner.arm)
    text = (f"TOOL {tool_mm:g} mm\n" if tool_mm else "") + PROGRAM
    with Client(*ctl.address) as client:
        run = client.request("submit", source=text, filename="tool.robot", bind=False)["run_id"]
        done = wait_status(ctl.db_path, run)
    assert done["status"] == "completed"
    # a pure rotation about the wrist-pitch axis moves a point at distance L from it along
    # the tool axis by the chord 2 L sin(e / 2); L is the last DH d (the TCP's distance)
    length = tool_mm / 1e3 if tool_mm else robot.joints[-1].dh.d
    expected = 2 * length * math.sin(PITCH_ERROR / 2) * 1e3
    assert done["max_tip_error_mm"] == pytest.approx(expected, rel=1e-3)
