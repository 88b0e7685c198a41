"""The tip error is measured at the tool centre point the program set (`TOOL`), not at the robot
file's tool: checked against forward kinematics written here from the DH table (independent of
`kinematics`), where the TCP is the flange (the wrist pitch axis point) plus the tool length
along the approach axis, so a longer tool adds length × the change of that axis."""

from __future__ import annotations

import json

import numpy as np
import pytest

from kinematics import default_robot
from runtime.cli.main import main
from runtime.motion.check import check_source
from runtime.report import measured_tool, tip_errors
from runtime.sim import SimOptions, simulate

# joint targets: the plan is the same whatever the TOOL, so the runs can be compared row by row
MOVES = """MOVEJ JOINTS(10, 100, -80, -80, 20) SPEED 100
MOVEJ JOINTS(-25, 75, -55, -40, -30) SPEED 100
DELAY 0.3
MOVEJ JOINTS(5, 110, -95, -60, 0) SPEED 100
"""
ROBOT = default_robot()


def _dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, :] = np.stack([ct, -st * ca, st * sa, a * ct], axis=-1)
    out[..., 1, :] = np.stack([st, ct * ca, -ct * sa, a * st], axis=-1)
    out[..., 2, 1], out[..., 2, 2], out[..., 2, 3] = sa, ca, d
    out[..., 3, 3] = 1.0
    return out


def flange_and_axis(q):
    """Per row of joint angles: the flange (wrist pitch axis point) and the unit tool axis, by
    chaining the DH rows of joints 1-4 (joint 5 only turns about that axis)."""
    q = np.asarray(q, dtype=float)
    total = np.broadcast_to(np.eye(4), (len(q), 4, 4)).copy()
    for k, joint in enumerate(ROBOT.joints[:4]):
        dh = joint.dh
        total = total @ _dh(q[:, k] + dh.theta_offset, np.full(len(q), dh.d), dh.a, dh.alpha)
    return total[:, :3, 3], total[:, :3, 2]


def tcp_errors(record, length):
    """|TCP(q) - TCP(q_ref)| with TCP = flange + length · axis."""
    (p, z), (p_ref, z_ref) = flange_and_axis(record.q), flange_and_axis(record.q_ref)
    return np.linalg.norm((p - p_ref) + length * (z - z_ref), axis=1)


def _run(text, **options):
    plan = check_source(text, "t.robot", ROBOT).plan
    assert plan is not None
    return simulate(plan, ROBOT, SimOptions(**options))  # the arm's masses: the robot file's


def test_the_independent_kinematics_agree_with_the_robot_files_tool():
    run = _run(MOVES)
    assert np.allclose(tip_errors(run, ROBOT.geometry), tcp_errors(run, ROBOT.tool_length), atol=1e-12)


def test_a_100_mm_tool_is_measured_at_its_centre_point():
    default, tooled = _run(MOVES), _run("TOOL 100 mm\n" + MOVES)
    assert np.array_equal(default.q, tooled.q)  # the same arm did the same thing...
    report, plain = tooled.report(), default.report()
    expected = tcp_errors(tooled, 0.1)
    # ...but the error is the one at the 100 mm TCP, not at the 145.125 mm tip or the flange
    assert report.max_tip_error == pytest.approx(expected.max(), rel=1e-9, abs=1e-12)
    assert report.rms_tip_error == pytest.approx(np.sqrt(np.mean(expected ** 2)), rel=1e-9)
    assert plain.max_tip_error == pytest.approx(tcp_errors(default, ROBOT.tool_length).max(), rel=1e-9)
    flange = tcp_errors(tooled, 0.0).max()
    assert abs(report.max_tip_error - plain.max_tip_error) > 1e-6
    assert abs(report.max_tip_error - flange) > 1e-6
    assert report.tool == pytest.approx(0.1) and plain.tool is None
    # the stop points' errors too
    rows = [tooled.row_of(round(s.time / tooled.plan.period)) for s in report.stops]
    assert [s.error for s in report.stops] == pytest.approx(list(expected[rows]), rel=1e-9, abs=1e-12)


def test_a_longer_tool_magnifies_the_orientation_error():
    """The same joints: the error at length L is |e_flange + L·(axis - axis_ref)|; far out, it
    grows like L times the axis' angular error."""
    run = _run(MOVES)
    (p, z), (p_ref, z_ref) = flange_and_axis(run.q), flange_and_axis(run.q_ref)
    turn = np.linalg.norm(z - z_ref, axis=1)
    assert turn.max() > 1e-4  # the arm's orientation does lag
    for length in (0.0, 0.1, 0.3, 1.0):
        measured = tip_errors(run, ROBOT.with_tool(length).geometry)
        assert measured == pytest.approx(tcp_errors(run, length), rel=1e-9, abs=1e-12)
    far, farther = (tip_errors(run, ROBOT.with_tool(length).geometry) for length in (1.0, 2.0))
    assert farther.max() - far.max() == pytest.approx(turn[np.argmax(farther)], rel=0.05)


def test_the_tolerance_applies_at_the_tcp():
    run = _run("TOOL 300 mm\n" + MOVES)
    at_tcp, at_tip = run.report().max_tip_error, tcp_errors(run, ROBOT.tool_length).max()
    assert at_tcp == pytest.approx(tcp_errors(run, 0.3).max(), rel=1e-9)
    assert at_tcp - at_tip > 1e-5
    between = (at_tcp + at_tip) / 2
    assert not run.report(between).passed  # would pass if measured at the robot file's tip


def test_fine_waits_wait_for_the_tcp():
    run = _run("TOOL 300 mm\n" + MOVES, in_position=True)
    band = ROBOT.in_position.band
    errors = tcp_errors(run, 0.3)
    assert run.waits and any(w.ticks for w in run.waits)
    for wait in run.waits:
        end = wait.row + wait.ticks
        assert wait.error == pytest.approx(errors[end], rel=1e-9, abs=1e-12)
        assert wait.in_position == (errors[end] <= band)
        if wait.ticks:
            assert errors[end - 1] > band  # it did not stop early


def test_measured_tool_keeps_the_robot_when_the_program_sets_no_tool():
    plan = check_source(MOVES, "t.robot", ROBOT).plan
    assert measured_tool(ROBOT, plan) is ROBOT
    tooled = check_source("TOOL 100 mm\n" + MOVES, "t.robot", ROBOT).plan
    measured = measured_tool(ROBOT, tooled)
    assert measured.tool_length == pytest.approx(0.1) and measured.joints[:4] == ROBOT.joints[:4]


def test_plots_draw_the_tcp(monkeypatch, tmp_path):
    import runtime.plots

    seen = []
    monkeypatch.setattr(runtime.plots, "plot_run", lambda record, robot, folder, tolerance: seen.append(robot) or [])
    _run("TOOL 100 mm\n" + MOVES).plot(tmp_path)
    assert seen[0].tool_length == pytest.approx(0.1)


def test_run_command_reports_the_tool(tmp_path, capsys):
    script = tmp_path / "tool.robot"
    script.write_text("TOOL 100 mm\n" + MOVES)
    assert main(["run", str(script), "--format", "json", "--no-in-position"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert document["tool_mm"] == pytest.approx(100.0)
    assert document["max_tip_error_mm"] == pytest.approx(_run("TOOL 100 mm\n" + MOVES).report().max_tip_error * 1000,
                                                          rel=1e-9)
    assert main(["run", str(script), "--no-in-position"]) == 0
    assert "tool tip (TOOL 100 mm): max deviation" in capsys.readouterr().out
