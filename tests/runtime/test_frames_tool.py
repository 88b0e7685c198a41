"""TOOL and FRAME through the motion check: the program's tool is the one solved for, targets
in a work frame land where the frame puts them, and the 5-DOF limits are still checked."""

from __future__ import annotations

import math

import pytest

from kinematics import Arm, load_robot
from runtime.motion.check import check_source


@pytest.fixture(scope="module")
def robot():
    return load_robot(None)


def test_with_tool_changes_only_the_tool_length(robot):
    longer = robot.with_tool(0.2)
    assert longer.tool_length == 0.2 and robot.tool_length == pytest.approx(0.145125)
    assert longer.joints[:-1] == robot.joints[:-1] and longer.home == robot.home


def test_the_program_tool_puts_its_centre_point_on_the_target(robot):
    text = "TOOL 200 mm\nMOVEJ XYZPR(320, 0, 70, -90, 0)\n"
    checked = check_source(text, "t.robot", robot)
    assert not checked.has_errors, checked.render()
    joints = checked.steps[0].end
    tip = Arm.from_model(robot.with_tool(0.2)).forward(joints).positions[0]
    assert tip == pytest.approx([0.32, 0.0, 0.07], abs=1e-6)
    flange = Arm.from_model(robot).forward(joints).positions[0]  # the default tool ends higher
    assert flange[2] == pytest.approx(0.07 + 0.2 - 0.145125, abs=1e-6)


def test_a_frame_moves_and_turns_its_targets(robot):
    text = ("FRAME table = 300, -100, 50, 30\nPOS slot = XYZPR(40, 30, 60, -90, 0)\n"
            "MOVEJ slot IN table\n")
    checked = check_source(text, "t.robot", robot)
    target = checked.result.program.instructions[0].target
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    assert target.position == pytest.approx((0.3 + 0.04 * c - 0.03 * s, -0.1 + 0.04 * s + 0.03 * c,
                                             0.11))


def test_the_5dof_limits_still_apply_in_a_frame(robot):
    """An RPY target is reachable only with its yaw toward the base axis: turning the frame
    turns the yaw too, and a frame that moves the point sideways makes it E024."""
    ok = "FRAME f = 0, 0, 0, 20\nMOVEJ XYZRPY(350, 0, 250, 0, 0, 0) IN f\n"
    assert not check_source(ok, "t.robot", robot).has_errors
    sideways = "FRAME f = 0, 150, 0, 0\nMOVEJ XYZRPY(350, 0, 250, 0, 0, 0) IN f\n"
    found = check_source(sideways, "t.robot", robot)
    assert [d.code for d in found.diagnostics if d.is_error] == ["E024"]


def test_out_of_reach_in_a_frame_is_reported_at_the_target(robot):
    text = "FRAME far = 800, 0, 0, 0\nMOVEJ XYZPR(0, 0, 100, -90, 0) IN far\n"
    found = check_source(text, "t.robot", robot)
    assert [(d.code, d.primary.span.line) for d in found.diagnostics if d.is_error] == [("E020", 2)]
