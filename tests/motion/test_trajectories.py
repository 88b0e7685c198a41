"""Trajectories from scripts: limits, exact ends, straight lines, circles, edge cases by name."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation, Slerp

from kinematics import Arm, default_robot
from kinematics.cartesian_path import line
from lang import ir
from runtime.motion.motions import PathMotion, Stretched
from runtime.motion.check import check_file, check_source
from runtime.motion.planner import LIMIT_MARGIN
from runtime.motion.setpoints import collect

ROBOT = default_robot()
ARM = Arm.from_model(ROBOT)
EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.robot"))
VMAX = np.array(ROBOT.max_speeds)
AMAX = np.array(ROBOT.max_accels)
# Sampled values may exceed what the planner aimed at (99.5 % of each limit) by interpolation
# error between grid samples; they must never exceed the limits themselves.
TOLERANCE = 1e-9


def plan_of(text: str):
    checked = check_source(text, "t.robot", ROBOT)
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    return checked.plan


def base_motion(segment):
    motion = segment.motion
    while isinstance(motion, Stretched):
        motion = motion.motion
    return motion


def rows_of(data, segment):
    return (data.tick > segment.start_tick) & (data.tick <= segment.end_tick)


def assert_plan_properties(plan):
    data = collect(plan)
    assert np.isfinite(data.q).all() and np.isfinite(data.qd).all() and np.isfinite(data.qdd).all()
    # time strictly increases at the controller period
    assert np.array_equal(data.tick, np.arange(data.tick.size))
    assert np.allclose(np.diff(data.time), plan.period, rtol=0, atol=1e-12)
    # positions, velocities, accelerations inside the limits
    assert (data.q >= np.array(ROBOT.lower) - TOLERANCE).all()
    assert (data.q <= np.array(ROBOT.upper) + TOLERANCE).all()
    assert (np.abs(data.qd) <= VMAX * (1 + TOLERANCE)).all()
    assert (np.abs(data.qdd) <= AMAX * (1 + TOLERANCE)).all()
    # no jumps between consecutive setpoints: a step is at most what the speed limit allows
    steps = np.abs(np.diff(data.q, axis=0))
    assert (steps <= VMAX * plan.period * (1 + 1e-6) + 1e-12).all()
    # every move ends exactly at its target, at rest (but where it flies by into a blend:
    # ends_at_rest is False only for the parts of a fly-by zone, issue 14)
    for segment in plan.segments:
        if segment.ticks == 0 or not segment.ends_at_rest:
            continue
        last = np.flatnonzero(data.tick == segment.end_tick)[0]
        motion = base_motion(segment)
        if isinstance(motion, PathMotion):
            assert np.array_equal(data.q[last], motion.joints[-1])
            arm = Arm.from_model(plan.robot)  # the program's tool (TOOL 160 mm in work_frame)
            assert np.abs(arm.tip(data.q[last])[0] - motion.path.end).max() < 1e-12
        assert np.abs(data.qd[last]).max() < 1e-9
    return data


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_respect_limits_and_end_exactly(path):
    checked = check_file(str(path), ROBOT)
    assert checked.plan is not None
    assert_plan_properties(checked.plan)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_moves_are_straight_and_movec_on_its_circle(path):
    plan = check_file(str(path), ROBOT).plan
    data = collect(plan)
    for segment in plan.segments:
        motion = base_motion(segment)
        if not isinstance(motion, PathMotion) or segment.ticks == 0:
            continue
        tips = Arm.from_model(plan.robot).tip(data.q[rows_of(data, segment)])
        if motion.path.arc is None:
            a, b = motion.path.start, motion.path.end
            direction = (b - a) / np.linalg.norm(b - a)
            deviation = np.linalg.norm(np.cross(tips - a, direction), axis=1)
        else:
            arc = motion.path.arc
            deviation = np.abs(np.linalg.norm(tips - np.array(arc.center), axis=1) - arc.radius)
            assert np.abs(arc.point(arc.via_angle)[0] - np.array(arc.via)).max() < 1e-12
            assert 0 < arc.via_angle < arc.sweep
        assert deviation.max() < 1e-9  # metres: under 1e-6 mm


def test_movej_duration_is_the_time_optimal_synchronised_trapezoid():
    plan = plan_of("SPEED 50\nMOVEJ 30, 80, -80, -60, 90\nMOVEJ -10, 100, -60, -90, -45\n")
    for segment in plan.segments[1:]:
        motion = base_motion(segment)
        start, goal = np.array(motion.move.start), np.array(motion.move.goal)
        v = VMAX * 0.5 * LIMIT_MARGIN
        a = AMAX * LIMIT_MARGIN
        d = np.abs(goal - start)
        # each joint alone: trapezoid if it reaches v, else triangle; the slowest sets the time
        alone = np.where(d > v * v / a, d / v + v / a, 2 * np.sqrt(d / a))
        assert motion.duration == pytest.approx(alone.max(), rel=1e-12)
        assert segment.ticks == math.ceil(alone.max() / plan.period - 1e-9)


def test_slerp_is_scipys():
    rng = np.random.default_rng(0)
    r0, r1 = Rotation.random(2, random_state=1).as_matrix()
    path = line([0.3, 0, 0.2], [0.4, 0.1, 0.2], r0, r1)
    u = rng.random(50)
    expected = Slerp([0, 1], Rotation.from_matrix([r0, r1]))(u).as_matrix()
    assert np.abs(path.rotations(u) - expected).max() < 1e-12


def test_unreachable_slerp_is_projected_and_the_residual_reported():
    plan = plan_of("MOVEJ XYZRPY(350, 0, 250, 0, 0, 0)\nMOVES 250, 250, 200, 0, 80, 45 SPEED 100 mm/s\n")
    segment = plan.segments[-1]
    assert math.degrees(segment.max_residual) == pytest.approx(5.9, abs=0.1)
    assert_plan_properties(plan)


def test_zero_length_move_takes_no_time_and_no_nan():
    plan = plan_of("MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 200, -90, 0)\n")
    assert plan.segments[-1].ticks == 0
    assert_plan_properties(plan)


def test_orientation_only_move_keeps_the_tip_still():
    plan = plan_of("MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 200, -90, 90)\n")
    segment = plan.segments[-1]
    assert segment.ticks > 0
    data = assert_plan_properties(plan)
    tips = ARM.tip(data.q[rows_of(data, segment)])
    assert np.abs(tips - [0.3, 0.0, 0.2]).max() < 1e-12
    assert data.q[-1, 4] == pytest.approx(math.pi / 2)


def test_very_short_move():
    plan = plan_of("MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300.001, 0, 200, -90, 0)\n")
    assert plan.segments[-1].ticks >= 1
    assert_plan_properties(plan)


def test_delay_and_gripper_hold_the_arm():
    plan = plan_of("MOVEJ 0, 90, -90, -90, 0\nCLOSE\nDELAY 0.25 s\nOPEN\n")
    data = assert_plan_properties(plan)
    close, delay, opening = plan.segments[1:]
    assert close.ticks == round(ROBOT.gripper.close_time / plan.period)
    assert delay.ticks == 25
    held = data.q[data.tick > close.start_tick]
    assert np.abs(held - held[0]).max() == 0
    assert data.gripper[close.end_tick] == 0.0
    assert data.gripper[-1] == pytest.approx(ROBOT.gripper.max_opening)


def test_per_move_speed_does_not_change_the_global_speed():
    plan = plan_of("SPEED 10\nMOVEJ XYZPR(300, 0, 200, -90, 0)\n"
                   "MOVES XYZPR(300, 0, 150, -90, 0) SPEED 50 mm/s\nMOVES XYZPR(300, 0, 200, -90, 0)\n")
    slow, fast = plan.segments[-2], plan.segments[-1]
    assert slow.requested_speed == pytest.approx(0.05)
    assert fast.requested_speed == pytest.approx(0.1 * ROBOT.max_cartesian_speed)


def test_slowed_path_is_reported_with_the_joint_and_a_speed_that_works():
    checked = check_source("SPEED 50\nMOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 100, -90, 0)\n",
                           "t.robot", ROBOT)
    (warning,) = [d for d in checked.diagnostics if d.code == "W033"]
    fix = dict(warning.fix)["speed_mm_s"]
    assert "velocity limit" in warning.message
    again = check_source(f"MOVEJ XYZPR(300, 0, 200, -90, 0)\nMOVES XYZPR(300, 0, 100, -90, 0) "
                         f"SPEED {math.floor(fix)} mm/s\n", "t.robot", ROBOT)
    assert not [d for d in again.diagnostics if d.code == "W033"]


def test_loop_passes_report_a_slowed_line_once():
    checked = check_source("SPEED 50\nREPEAT 3\n  MOVEJ XYZPR(300, 0, 200, -90, 0)\n"
                           "  MOVES XYZPR(300, 0, 100, -90, 0)\nEND\n", "t.robot", ROBOT)
    (warning,) = [d for d in checked.diagnostics if d.code == "W033"]
    assert any("2 more execution" in note for note in warning.notes)


corner = st.tuples(st.floats(260, 420), st.floats(-120, 120), st.floats(110, 300), st.floats(-60, 60))


@settings(max_examples=25)
@given(st.lists(st.one_of(
    corner.map(lambda c: f"MOVES XYZPR({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}, -90, {c[3]:.1f}) SPEED 80 mm/s"),
    corner.map(lambda c: f"MOVEJ XYZPR({c[0]:.2f}, {c[1]:.2f}, {c[2]:.2f}, -90, {c[3]:.1f})"),
    st.tuples(st.floats(-40, 40), st.floats(60, 100), st.floats(-100, -70)).map(
        lambda j: f"MOVEJ {j[0]:.1f}, {j[1]:.1f}, {j[2]:.1f}, -80, 0"),
    st.integers(1, 100).map(lambda n: f"SPEED {n}"),
    st.sampled_from(["OPEN", "CLOSE", "DELAY 0.05 s", "HOME"]),
), min_size=1, max_size=6))
def test_random_programs_keep_every_property(statements):
    text = "MOVEJ XYZPR(350, 0, 200, -90, 0)\n" + "\n".join(statements) + "\n"
    checked = check_source(text, "t.robot", ROBOT)
    if checked.plan is None:  # a random path may be unreachable: then it must say so
        assert any(d.is_error for d in checked.diagnostics)
        return
    data = assert_plan_properties(checked.plan)
    # the instruction column maps every setpoint to a real instruction, in program order
    assert (np.diff(data.instruction) >= 0).all()
    moves = [s for s in checked.plan.segments if isinstance(s.instruction, (ir.MoveJ, ir.MoveS))]
    assert all(s.ticks >= 0 for s in moves)


# -- issue 9 -----------------------------------------------------------------------------------

def _frame_error(joints, roll, pitch, yaw):
    from kinematics import Orientation, rotation_angles

    frame = Orientation.from_rpy(math.radians(roll), math.radians(pitch), math.radians(yaw)).as_matrix()
    return math.degrees(rotation_angles(ARM.forward(joints).rotations, frame[None])[0])


@pytest.mark.parametrize("yaw", [60.0, -100.0, 0.0, 135.0])
def test_on_axis_xyzrpy_target_dry_run_ends_in_the_requested_frame(yaw):
    # MOVEJ onto the axis, then a MOVES along it that turns the frame about the axis
    text = (f"MOVEJ XYZRPY(0, 0, 755.52, 0, 0, {yaw})\n"
            f"MOVES XYZRPY(0, 0, 730, 0, 10, {yaw + 20}) SPEED 20 mm/s\n")
    plan = plan_of(text)
    data = assert_plan_properties(plan)
    first_end = np.flatnonzero(data.tick == plan.segments[0].end_tick)[0]
    assert _frame_error(data.q[first_end], 0, 0, yaw) < 1e-9
    assert _frame_error(data.q[-1], 0, 10, yaw + 20) < 1e-6
    assert np.abs(ARM.tip(data.q[-1])[0] - [0, 0, 0.730]).max() < 1e-12
    assert plan.segments[1].max_residual < 1e-6  # measured on the joints: the path is reachable


def test_moves_from_off_axis_onto_an_axis_frame_is_a_jump_not_a_wrong_frame():
    text = "MOVEJ 20, 110, -16, -94, 0\nMOVES XYZRPY(0, 0, 755.52, 0, 0, 60) SPEED 50 mm/s\n"
    checked = check_source(text, "t.robot", ROBOT)
    assert checked.plan is None
    assert [d.code for d in checked.diagnostics if d.severity.name == "ERROR"] == ["E022"]


def test_joint_target_exactly_on_limits_passes_and_past_is_never_by_zero():
    at_limit = check_source("MOVEJ XYZPR(365.4167264094805, 0, 240.0519706934022, 95, 0)\n", "t.robot", ROBOT)
    assert at_limit.plan is not None, [d.message for d in at_limit.diagnostics]
    end = collect(at_limit.plan).q[-1]
    assert end[2] == 0.0 and end[3] == ROBOT.upper[3]
    past = check_source("MOVEJ 0, -35, 0, 130.00001, 0\n", "t.robot", ROBOT)
    texts = [d.message + " " + d.primary.message for d in past.diagnostics if d.code == "E023"]
    assert texts and not any("by 0.0 deg" in t for t in texts)
    assert any("by 1e-05 deg" in t and "130.00001 deg is outside" in t for t in texts)


# Issue 9 item 3: a drive following the position setpoints sees their finite differences, not
# the qd/qdd columns. Stated tolerances (fractions of each joint's limit):
FD_VELOCITY_AGREEMENT = 2e-3  # beyond the a*h/4 a velocity can turn between two samples
FD_ACCELERATION_AGREEMENT = 1e-3  # beyond what the exported qd itself says changed unseen


def finite_difference_report(data, period):
    """(FD velocity / limit, FD acceleration / limit, velocity disagreement, acceleration
    disagreement), each the worst over the run, per joint limit.

    Velocity: (q[k+1] - q[k]) / h is the mean of qd over the period, so it lies between qd[k]
    and qd[k+1] up to the a*h/4 by which qd can turn inside the period. Acceleration: the second
    difference is a weighted mean of qdd over [t_{k-1}, t_{k+1}], so it lies within the qdd
    samples there, up to the changes of qd in its two periods that their qdd samples do not
    explain (ramps shorter than a period, hidden between samples): measured from the columns."""
    h = period
    v = np.diff(data.q, axis=0) / h
    a = (data.q[2:] - 2.0 * data.q[1:-1] + data.q[:-2]) / h ** 2
    turn = 0.25 * h * np.maximum(np.abs(data.qdd[:-1]), np.abs(data.qdd[1:]))
    low, high = np.minimum(data.qd[:-1], data.qd[1:]), np.maximum(data.qd[:-1], data.qd[1:])
    v_off = np.maximum(low - v, v - high) - turn
    unseen = np.abs(np.diff(data.qd, axis=0) - 0.5 * h * (data.qdd[:-1] + data.qdd[1:])) / h
    window = np.stack((data.qdd[:-2], data.qdd[1:-1], data.qdd[2:]))
    a_off = np.maximum(window.min(axis=0) - a, a - window.max(axis=0)) - (unseen[:-1] + unseen[1:])
    return ((np.abs(v) / VMAX).max(), (np.abs(a) / AMAX).max(),
            (v_off / VMAX).max(initial=0.0), (a_off / AMAX).max(initial=0.0))


coordinate_x = st.floats(280, 420)
coordinate_y = st.floats(-150, 150)
coordinate_z = st.floats(100, 300)
acl_pitch = st.floats(-90, -30)
acl_roll = st.floats(-90, 90)
speed = st.sampled_from(["SPEED 5 mm/s", "SPEED 20 mm/s", "SPEED 100 mm/s", "SPEED 300 mm/s",
                         "SPEED 1", "SPEED 20", "SPEED 100", ""])
pose = st.tuples(coordinate_x, coordinate_y, coordinate_z, acl_pitch, acl_roll)


@settings(max_examples=25, deadline=None)
@given(pose, st.lists(st.tuples(pose, speed, st.booleans()), min_size=1, max_size=3))
def test_setpoint_positions_finite_differences_stay_within_limits_and_agree_with_qd_qdd(start, moves):
    lines = ["MOVEJ XYZPR({:.1f}, {:.1f}, {:.1f}, {:.1f}, {:.1f})".format(*start)]
    for target, move_speed, joint_move in moves:
        kind = "MOVEJ" if joint_move else "MOVES"
        lines.append("{} XYZPR({:.1f}, {:.1f}, {:.1f}, {:.1f}, {:.1f}) {}".format(kind, *target, move_speed))
    checked = check_source("\n".join(lines) + "\n", "random.robot", ROBOT)
    assume(checked.plan is not None)
    data = collect(checked.plan)
    v_ratio, a_ratio, v_off, a_off = finite_difference_report(data, checked.plan.period)
    assert v_ratio <= 1.0 + 1e-9 and a_ratio <= 1.0 + 1e-9
    assert v_off <= FD_VELOCITY_AGREEMENT
    assert a_off <= FD_ACCELERATION_AGREEMENT


def test_setpoint_finite_differences_on_the_issues_orientation_change():
    # MOVES that turn pitch and roll: with pitch/roll interpolated linearly between grid samples
    # the second differences reached 1.043 x a joint's limit here while qdd said 0.995
    checked = check_source("MOVEJ XYZPR(288.7, 84.9, 271.1, -76.9, 57.1)\n"
                           "MOVES XYZPR(407.4, 10.3, 236.1, -88.4, 24.3) SPEED 100\n"
                           "MOVES XYZPR(396.2, -114.1, 118.3, -40.0, -69.1) SPEED 50\n"
                           "MOVES XYZPR(283.0, 138.3, 137.0, -82.6, -52.1) SPEED 50\n", "t.robot", ROBOT)
    data = collect(checked.plan)
    v_ratio, a_ratio, v_off, a_off = finite_difference_report(data, checked.plan.period)
    assert a_ratio <= 1.0 and v_ratio <= 1.0
    assert a_off <= FD_ACCELERATION_AGREEMENT and v_off <= FD_VELOCITY_AGREEMENT


def _exact_path_optimum(motion, cap, segments=8000):
    """The move's duration optimum on a fine uniform grid of its exact path (IK of every fine
    point of the line and its SLERP frame), same joint limits and tool-speed cap."""
    from kinematics import Solver, project
    from kinematics.path_ik import solve_on_branch, unwrap
    from runtime.motion.path_timing import PathTimingProblem, plan_path_timing

    u = np.linspace(0.0, 1.0, segments + 1)
    s = u * motion.scale
    positions = motion.path.positions(u)
    frame = project(positions, motion.path.rotations(u), motion.joints[0, 0])
    seeds = np.column_stack([np.interp(s, motion.s, motion.joints[:, j]) for j in range(5)])
    q, ok = solve_on_branch(Solver.from_model(ROBOT), positions, unwrap(frame.pitch),
                            unwrap(frame.roll), motion.branch, seeds)
    assert ok.all()
    dq = np.gradient(q, s, axis=0, edge_order=2)
    d2q = np.gradient(dq, s, axis=0, edge_order=2)
    problem = PathTimingProblem(s, q, dq, d2q, VMAX * LIMIT_MARGIN, AMAX * LIMIT_MARGIN, cap)
    return plan_path_timing(problem, refine=False).duration


@pytest.mark.parametrize("move", ["MOVES XYZPR(366, 0, 200, -90, 0) SPEED 5 mm/s",
                                  "MOVES XYZPR(350, 20, 200, -90, 0) SPEED 20 mm/s",
                                  "MOVES XYZPR(350, 0, 220, -90, 0) SPEED 1",
                                  "MOVES XYZPR(352, 1, 199, -80, 10) SPEED 1 mm/s",
                                  "MOVES XYZPR(380, -30, 240, -70, 30) SPEED 300 mm/s"])
def test_short_slow_moves_are_within_1_percent_of_the_exact_paths_optimum(move):
    plan = plan_of(f"MOVEJ XYZPR(350, 0, 200, -90, 0)\n{move}\n")
    segment = plan.segments[1]
    motion = base_motion(segment)
    cap = segment.requested_speed * motion.scale / motion.path.length
    optimum = _exact_path_optimum(motion, cap)
    assert 0.995 * optimum <= motion.duration <= 1.01 * optimum
