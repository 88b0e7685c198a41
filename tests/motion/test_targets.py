"""Motion checks by name: what passes, what fails, and the fix values carried as data."""

import math

import pytest

from kinematics import default_robot
from runtime.motion.check import check_source

ROBOT = default_robot()


def codes(text: str) -> list[str]:
    return [d.code for d in check_source(text, "t.robot", ROBOT).diagnostics]


def diagnostics(text: str):
    return check_source(text, "t.robot", ROBOT).diagnostics


def test_a_two_millimetre_circle_is_fine():
    text = ("MOVEJ XYZPR(350, 0, 200, -90, 0)\n"
            "MOVEC XYZPR(352, 0, 200, -90, 0) VIA XYZPR(351, 1, 200, -90, 0)\n")
    assert codes(text) == []


def test_full_circle_in_two_arcs_is_fine():
    text = ("MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
            "MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, 50, 200, -90, 0)\n"
            "MOVEC XYZPR(300, 0, 200, -90, 0) VIA XYZPR(350, -50, 200, -90, 0)\n")
    assert codes(text) == []


def test_large_arc_angle_warns():
    text = ("MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
            "MOVEC XYZPR(300.5, -5, 200, -90, 0) VIA XYZPR(350, 50, 200, -90, 0)\n")
    assert codes(text) == ["W042"]


def test_large_arc_warning_says_what_to_do():
    """Audit: W042 had a note but no help line, though diagnostics.md gives the fix."""
    text = ("MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
            "MOVEC XYZPR(300.5, -5, 200, -90, 0) VIA XYZPR(350, 50, 200, -90, 0)\n")
    (d,) = diagnostics(text)
    assert d.help == "check the via point, or split the arc into two MOVECs"


def test_joint_limit_fix_is_machine_readable():
    (d,) = diagnostics("MOVEJ 0, 90, -90, -140, 0\n")
    assert d.code == "E023"
    assert dict(d.fix) == {"joint": 4, "value_deg": -130.0}


def test_out_of_reach_fix_point_is_reachable():
    (d,) = diagnostics("MOVEJ XYZPR(800, 100, 300, -90, 0)\n")
    assert d.code == "E020"
    x, y, z = dict(d.fix)["position_mm"]
    # at the edge of reach the elbow is nearly stretched: a singularity warning, no error
    assert codes(f"MOVEJ XYZPR({x}, {y}, {z}, -90, 0)\n") == ["W032"]


def test_orientation_fix_is_reachable():
    (d,) = diagnostics("MOVES 400, 100, 300, 0, 20, 40\n")
    assert d.code == "E024"
    fix = dict(d.fix)
    # reachable; the one check then times it, and the planner says the path from home is slowed
    assert codes(f"MOVES 400, 100, 300, {fix['roll_deg']}, {fix['pitch_deg']}, {fix['yaw_deg']}\n") == ["W033"]


def test_orientation_within_tolerance_is_projected():
    yaw = math.degrees(math.atan2(100, 400))
    assert codes(f"MOVES 400, 100, 300, 0, 0, {yaw + 0.3:.3f}\n") == ["W033"]  # planner: slowed
    assert codes(f"MOVES 400, 100, 300, 0, 0, {yaw + 1.0:.3f}\n") == ["E024"]


def test_home_at_the_start_is_not_a_zero_length_move():
    assert codes("HOME\nMOVEJ 0, 90, -90, -90, 0\nHOME\n") == []


def test_moves_after_a_joint_move_to_the_same_pose_warns_once():
    assert codes("MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 200, -90, 0)\n") == ["W060"]


def test_unreachable_via_point():
    text = ("MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
            "MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, 0, 900, -90, 0)\n")
    assert codes(text) == ["E020"]


def test_a_cartesian_target_uses_the_branch_nearest_the_current_joints():
    from kinematics import Arm
    from lang.compiler import compile_source
    from runtime.motion.targets import CheckOptions, _Walker

    elbow_down = tuple(math.radians(v) for v in (0, 20, 60, -100, 0))
    pose = Arm.from_model(ROBOT).forward(elbow_down)
    x, y, z = (float(v) * 1000 for v in pose.positions[0])
    pitch = math.degrees(pose.pitch[0])
    program = compile_source(f"MOVEJ XYZPR({x!r}, {y!r}, {z!r}, {pitch!r}, 0)\n", "t.robot").program
    move = program.instructions[0]
    walker = _Walker(ROBOT, CheckOptions())
    from_home = walker.solve(move.target, move.origin)
    assert from_home is not None and from_home.joints[2] < 0  # home is elbow up
    walker.joints = elbow_down
    from_elbow_down = walker.solve(move.target, move.origin)
    assert from_elbow_down.joints == pytest.approx(elbow_down, abs=1e-9)


@pytest.mark.parametrize("start, end, pitch", [
    ((150, -300, 150), (150, 300, 150), -90),  # the line passes where the elbow hits its limit
    ((-69.3, 40, 700), (69.3, -40, 700), 90),  # the line crosses the base axis: a branch jump
])
def test_a_path_that_cannot_be_followed_comes_with_a_detour_that_can(start, end, pitch):
    def xyzpr(p):
        return f"XYZPR({p[0]}, {p[1]}, {p[2]}, {pitch}, 0)"

    first = f"MOVEJ {xyzpr(start)}\n"
    (d,) = diagnostics(first + f"MOVES {xyzpr(end)} SPEED 50 mm/s\n")
    assert d.code in ("E021", "E022")
    via = dict(d.fix)["via_mm"]
    assert "add `MOVES XYZPR(" in d.help
    repaired = first + f"MOVES {xyzpr(via)} SPEED 50 mm/s\nMOVES {xyzpr(end)} SPEED 50 mm/s\n"
    assert [c for c in codes(repaired) if c.startswith("E")] == []


def test_path_following_takes_data_and_returns_findings():
    """runtime.motion.follow is handed a PathStart (arm, robot, joints), not the program walker,
    and gives back what failed as data; the walker reports it at the move."""
    from kinematics import Arm
    from kinematics.cartesian_path import PLAN_RESOLUTION
    from lang.compiler import compile_source
    from runtime.motion.follow import Followed, PathStart, follow

    text = "MOVEJ XYZPR(150, -300, 150, -90, 0)\nMOVES XYZPR(150, 300, 150, -90, 0) SPEED 50 mm/s\n"
    program = compile_source(text, "t.robot").program
    arm = Arm.from_model(ROBOT)
    first, move = program.instructions
    start = arm.solve(first.target.position, math.radians(-90), 0.0, ROBOT.home)
    assert start.ok
    outcome = follow(PathStart(arm, ROBOT, tuple(start.joints)), move, None, math.radians(-90), 0.0,
                     PLAN_RESOLUTION)
    assert isinstance(outcome, Followed) and outcome.path is None
    assert [f.code for f in outcome.findings] in (["E021"], ["E022"])
    assert [d.code for d in diagnostics(text)] == [f.code for f in outcome.findings]
