"""Fly-by zones (issue 14): blends are continuous, inside their zones and the limits; the checks
E057/W058/W059 by name; numerical edge cases by name; goldens for every blend pair."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from kinematics import Arm, default_robot
from runtime.motion.check import check_source
from runtime.motion.setpoints import collect

ROBOT = default_robot()
ARM = Arm.from_model(ROBOT)
VMAX = np.array(ROBOT.max_speeds)
AMAX = np.array(ROBOT.max_accels)
GOLDEN = Path(__file__).parent / "blend_golden"
UPDATE = os.environ.get("ROBOLANG_UPDATE_GOLDENS") == "1"
POINTS = ("POS a = XYZPR(300, -80, 200, -90, 0)\nPOS b = XYZPR(360, 0, 200, -90, 0)\n"
          "POS c = XYZPR(300, 80, 220, -90, 0)\nPOS v = XYZPR(335, -45, 200, -90, 0)\n"
          "POS w = XYZPR(335, 45, 210, -90, 0)\n")


def check(text: str):
    return check_source(POINTS + text, "t.robot", ROBOT)


def plan_of(text: str):
    checked = check(text)
    assert checked.plan is not None, [(d.code, d.message) for d in checked.diagnostics]
    return checked.plan


def codes(text: str) -> list[str]:
    return [d.code for d in check(text).diagnostics]


def assert_smooth(plan):
    """No NaN; inside the velocity and acceleration limits at every setpoint; positions follow
    the velocities and velocities the accelerations from tick to tick (continuity: a jump in q
    or qd anywhere, blend boundaries included, would break these)."""
    data = collect(plan)
    assert np.isfinite(data.q).all() and np.isfinite(data.qd).all() and np.isfinite(data.qdd).all()
    assert (np.abs(data.qd) <= VMAX * (1 + 1e-9)).all()
    assert (np.abs(data.qdd) <= AMAX * (1 + 1e-9)).all()
    period = plan.period
    step_q = np.abs(np.diff(data.q, axis=0))
    assert (step_q <= VMAX * period * (1 + 1e-6) + 1e-12).all()
    step_qd = np.abs(np.diff(data.qd, axis=0))
    # The timing holds the accelerations at its grid points (every setpoint's qdd is inside, as
    # asserted above); the mean acceleration over one period may exceed them a little where the
    # geometry turns fast between grid points (`benchmarks/bench_zones.py`: 1.021 at most).
    assert (step_qd <= AMAX * period * 1.05 + 1e-9).all()
    mid = 0.5 * (data.qd[1:] + data.qd[:-1])
    assert np.abs(np.diff(data.q, axis=0) / period - mid).max() < 0.05
    return data


def assert_in_zone(plan, data):
    """Every setpoint of every blend is within its zone of the corner (forward kinematics of
    the setpoints, not the planner's own figure)."""
    for blend in plan.blends:
        assert blend.max_distance <= blend.used + 1e-9
        rows = slice(blend.start_tick, blend.end_tick + 1)
        tips = ARM.tip(data.q[rows])
        distance = np.linalg.norm(tips - np.array(blend.corner), axis=1)
        assert distance.max() <= blend.used + 1e-6, (blend, distance.max())


# -- properties -----------------------------------------------------------------------------------

corner = st.tuples(st.floats(290, 400), st.floats(-100, 100), st.floats(150, 260))
zone = st.one_of(st.just("ZONE FINE"), st.integers(1, 40).map(lambda z: f"ZONE {z} mm"))


def _move(kind, c, z):
    where = f"XYZPR({c[0]:.1f}, {c[1]:.1f}, {c[2]:.1f}, -90, 0)"
    return f"{kind} {where} {z}"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(["MOVES", "MOVEJ", "MOVES SPEED 100 mm/s"]), corner,
                          zone), min_size=2, max_size=5))
# tiny moves with 1 mm zones at sharp corners: sampled accelerations passed the limits until the
# blends were sampled by the angle they turn and the chain's grid was graded
@example([("MOVES", (290.0, 0.0, 150.0), "ZONE FINE"), ("MOVES", (293.0, 0.0, 150.0), "ZONE 1 mm"),
          ("MOVEJ", (290.0, 0.0, 153.0), "ZONE FINE")])
@example([("MOVES", (290.0, 0.0, 150.0), "ZONE FINE"), ("MOVES", (292.0, 0.0, 150.0), "ZONE 1 mm"),
          ("MOVES", (290.0, 0.0, 151.0), "ZONE FINE")])
@example([("MOVES", (290.0, 0.0, 150.0), "ZONE 1 mm"),
          ("MOVES SPEED 100 mm/s", (290.0, 0.0, 160.0), "ZONE FINE")])
@example([("MOVES", (290.0, 0.0, 150.0), "ZONE 1 mm"), ("MOVEJ", (290.0, 0.0, 157.0), "ZONE FINE")])
# a 150 deg corner at 300 mm/s: the curvature gathers at the blend's apex (sampled accelerations
# passed the limits by 6.6 % until the blend was sampled by turning angle, not evenly by length)
@example([("MOVES", (375.4, 76.9, 219.0), "ZONE 33 mm"),
          ("MOVES SPEED 100 mm/s", (323.6, -77.3, 196.9), "ZONE 37 mm"),
          ("MOVES", (392.9, -16.9, 160.9), "ZONE FINE")])
def test_random_programs_with_zones_are_continuous_in_zone_and_in_limits(moves):
    lines = [_move(kind.split()[0], c, z) + (" SPEED 100 mm/s" if "mm/s" in kind else "")
             for kind, c, z in moves]
    checked = check("MOVEJ XYZPR(350, 0, 200, -90, 0)\n" + "\n".join(lines) + "\n")
    if checked.plan is None:  # an overlap or an unreachable path: it must say so
        assert any(d.is_error for d in checked.diagnostics)
        return
    plan = checked.plan
    data = assert_smooth(plan)
    assert_in_zone(plan, data)
    # nothing is silently not blended: every zone is a blend or a W058/W059 at its line
    zoned = [i for i, line in enumerate(lines) if "FINE" not in line]
    flagged = {d.primary.span.line for d in checked.diagnostics if d.code in ("W058", "W059")}
    blended = {s.instruction.origin.span.line for s in plan.segments if s.blend is not None}
    for i in zoned:
        line = i + 7  # 5 POS lines, the first MOVEJ, then 1-based
        assert line in blended or line in flagged, (line, lines)


# -- every pair -----------------------------------------------------------------------------------

PAIRS = {
    "moves_moves": "MOVES a\nMOVES b ZONE 20 mm\nMOVES c\n",
    "moves_movec": "MOVES a\nMOVES b ZONE 20 mm\nMOVEC c VIA w\n",
    "movec_moves": "MOVES a\nMOVEC b VIA v ZONE 20 mm\nMOVES c\n",
    "movec_movec": "MOVES a\nMOVEC b VIA v ZONE 20 mm\nMOVEC c VIA w\n",
    "moves_movej": "MOVES a\nMOVES b ZONE 20 mm\nMOVEJ c\n",
    "movej_moves": "MOVES a\nMOVEJ b ZONE 20 mm\nMOVES c\n",
    "movej_movej": "MOVES a\nMOVEJ b ZONE 20 mm\nMOVEJ c\n",
    "movec_movej": "MOVES a\nMOVEC b VIA v ZONE 20 mm\nMOVEJ c\n",
    "movej_movec": "MOVES a\nMOVEJ b ZONE 20 mm\nMOVEC c VIA w\n",
    "moves_home": "MOVES a\nMOVES b ZONE 20 mm\nHOME\n",
    "home_movej": "MOVES a\nHOME ZONE 20 mm\nMOVEJ c\n",
    "home_moves": "MOVES a\nHOME ZONE 20 mm\nMOVES c\n",
}


def _setpoint_text(plan) -> str:
    """The setpoints through every blend (every 5th, and the blend's first and last)."""
    data = collect(plan)
    out = ["tick,line," + ",".join(f"q{k}" for k in range(5)) + "," + ",".join(f"qd{k}" for k in range(5))]
    for blend in plan.blends:
        ticks = sorted(set(range(blend.start_tick, blend.end_tick + 1, 5)) | {blend.end_tick})
        for t in ticks:
            line = [s.instruction.origin.span.line for s in plan.segments
                    if s.start_tick < t <= s.end_tick and s.ticks][0]
            out.append(f"{t},{line}," + ",".join(f"{v:.9f}" for v in np.r_[data.q[t], data.qd[t]]))
    return "\n".join(out) + "\n"


def _compare(name: str, text: str, numeric: bool) -> None:
    path = GOLDEN / name
    if UPDATE:
        GOLDEN.mkdir(exist_ok=True)
        path.write_text(text, encoding="utf-8")
    want = path.read_text(encoding="utf-8")
    if not numeric:
        assert text == want
        return
    got_rows, want_rows = text.splitlines(), want.splitlines()
    assert len(got_rows) == len(want_rows) and got_rows[0] == want_rows[0]
    for g, w in zip(got_rows[1:], want_rows[1:]):
        g, w = g.split(","), w.split(",")
        assert g[:2] == w[:2]
        assert np.allclose([float(x) for x in g[2:]], [float(x) for x in w[2:]], rtol=0, atol=1e-7)


@pytest.mark.parametrize("name", sorted(PAIRS))
def test_every_blend_pair(name):
    plan = plan_of(PAIRS[name])
    assert len(plan.blends) == 1
    blend = plan.blends[0]
    kinds = tuple(k.lower() for k in blend.kinds)
    assert "_".join(kinds) == name
    data = assert_smooth(plan)
    assert_in_zone(plan, data)
    assert blend.saved > 0  # flying by is faster than stopping
    # the blend's setpoints carry the line of the move whose zone it is
    segment = [s for s in plan.segments if s.blend is not None][0]
    assert segment.instruction.origin.span.line == 7
    _compare(f"{name}.csv", _setpoint_text(plan), numeric=True)


def _diagnostic_text(text: str) -> str:
    return check(text).render(format="concise")


DIAGNOSTICS = {
    "overlap_e057": "MOVES a\nMOVES b ZONE 200 mm\nMOVES c\n",
    "ignored_w058": "MOVES a ZONE 10 mm\nDELAY 0.1\nMOVES b ZONE 10 mm\nCLOSE\nMOVES c ZONE 5 mm\n",
    "reversal_w059": "MOVES a\nMOVES b ZONE 10 mm\nMOVES a\n",
}


@pytest.mark.parametrize("name", sorted(DIAGNOSTICS))
def test_diagnostic_goldens(name):
    _compare(f"{name}.expected", _diagnostic_text(DIAGNOSTICS[name]), numeric=False)


# -- the checks by name ---------------------------------------------------------------------------

def test_overlap_is_e057_with_the_largest_zone_that_works():
    checked = check("MOVES a\nMOVES b ZONE 80 mm\nMOVES XYZPR(360, 0, 260, -90, 0)\n")
    [d] = [d for d in checked.diagnostics if d.code == "E057"]
    assert dict(d.fix)["zone_mm"] == 30.0  # the next move is 60 mm long
    assert "ZONE 30 mm" in d.help
    assert checked.plan is None
    fixed = check("MOVES a\nMOVES b ZONE 30 mm\nMOVES XYZPR(360, 0, 260, -90, 0)\n")
    assert fixed.plan is not None and len(fixed.plan.blends) == 1


def test_zone_bigger_than_the_move_is_e057():
    assert "E057" in codes("MOVES b\nMOVES XYZPR(360, 0, 205, -90, 0) ZONE 10 mm\nMOVES c\n")


def test_zero_length_move_around_a_zone_is_e057_with_fine_as_the_fix():
    checked = check("MOVES b\nMOVES a ZONE 10 mm\nMOVES a\nMOVES c\n")
    [d] = [d for d in checked.diagnostics if d.code == "E057"]
    assert dict(d.fix)["zone_mm"] == 0.0 and "ZONE FINE" in d.help


@pytest.mark.parametrize("stop", ["DELAY 0.2", "OPEN", "CLOSE", ""])
def test_zone_before_a_stop_is_w058_and_the_move_ends_at_rest(stop):
    checked = check(f"MOVES a\nMOVES b ZONE 10 mm\n{stop}\n")
    assert [d.code for d in checked.diagnostics].count("W058") == 1
    assert checked.plan is not None and not checked.plan.blends
    move = [s for s in checked.plan.segments if s.instruction.origin.span.line == 7][0]
    assert move.ends_at_rest


def test_zone_in_a_loop_is_reported_once():
    checked = check("REPEAT 3\n  MOVES a\n  MOVES b ZONE 10 mm\n  DELAY 0.1\nEND\n")
    found = [d for d in checked.diagnostics if d.code == "W058"]
    assert len(found) == 1 and "2 more" in found[0].notes[-1]


def test_reversal_is_w059_and_the_arm_stops_at_the_corner():
    checked = check("MOVES a\nMOVES b ZONE 10 mm\nMOVES a\n")
    assert "W059" in [d.code for d in checked.diagnostics]
    assert checked.plan is not None and not checked.plan.blends
    assert_smooth(checked.plan)


def test_colinear_corner_blends_straight_through_the_corner():
    plan = plan_of("MOVES a\nMOVES XYZPR(330, -40, 200, -90, 0) ZONE 20 mm\nMOVES b\n")
    [blend] = plan.blends
    assert blend.closest < 1e-3  # no turn: the blend passes through the corner
    data = assert_smooth(plan)
    assert_in_zone(plan, data)


def test_zone_keeps_the_tool_speed_on_a_gentle_corner():
    plan = plan_of("MOVES a\nMOVES b SPEED 50 mm/s ZONE 20 mm\nMOVES c SPEED 50 mm/s\n")
    [blend] = plan.blends
    assert blend.min_tool_speed is not None and blend.min_tool_speed > 0.5 * 0.05


def test_no_zone_means_no_blend_and_the_same_plan():
    a = plan_of("MOVES a\nMOVES b\nMOVES c\n")
    b = plan_of("MOVES a\nMOVES b ZONE FINE\nZONE FINE\nMOVES c ZONE 0 mm\n")
    assert not a.blends and not b.blends
    assert np.array_equal(collect(a).q, collect(b).q)


def test_blended_program_is_faster_and_ends_at_its_target():
    fine = plan_of("MOVES a\nMOVES b\nMOVES c\n")
    zoned = plan_of("ZONE 15 mm\nMOVES a\nMOVES b\nZONE FINE\nMOVES c\n")
    assert zoned.duration < fine.duration
    assert np.allclose(collect(zoned).q[-1], collect(fine).q[-1], atol=1e-12)


def test_plan_stays_time_queryable_through_a_blend():
    plan = plan_of(PAIRS["moves_moves"])
    blend = plan.blends[0]
    middle = (blend.start_tick + blend.end_tick) // 2
    by_time = plan.at(middle * plan.period)
    by_tick = plan.at_ticks(middle)
    assert np.array_equal(by_time.q, by_tick.q)
    assert np.array_equal(collect(plan).q[middle], by_tick.q[0])


# -- FINE: in-position waits -------------------------------------------------------------------

def test_simulated_fine_stops_wait_until_in_position_or_timeout():
    from runtime.sim.simulator import SimOptions, simulate

    plan = plan_of("MOVES a\nMOVES b ZONE 20 mm\nMOVES c\nDELAY 0.1\n")
    run = simulate(plan, ROBOT, SimOptions(in_position=True))
    plain = simulate(plan, ROBOT, SimOptions())
    assert len(plain) == plan.ticks + 1
    assert len(run) == plan.ticks + 1 + sum(w.ticks for w in run.waits)
    band, timeout = ROBOT.in_position.band, ROBOT.in_position.timeout
    lines = [w.line for w in run.waits]
    assert lines == [6, 8]  # the moves that stop (at `a`, and at `c` before the DELAY), not line 7
    for w in run.waits:
        assert w.in_position == (w.error <= band)
        assert w.in_position or w.seconds >= timeout - 1e-9
        tip = ARM.tip(run.q[w.row + w.ticks])[0]
        goal = ARM.tip(run.q_ref[w.row])[0]
        assert np.linalg.norm(tip - goal) == pytest.approx(w.error)
    report = run.report()
    assert any(s.wait is not None for s in report.stops)
    assert "FINE wait" in report.render()


def test_robot_file_in_position_is_validated():
    from kinematics import RobotFileError, parse_robot
    import tomllib

    text = (Path(__file__).resolve().parents[2] / "kinematics" / "data" / "scorbot_er_vplus.toml").read_text()
    data = tomllib.loads(text)
    data["in_position"] = {"band_mm": -1, "timeout_s": 2, "extra": 1}
    with pytest.raises(RobotFileError) as info:
        parse_robot(data, "bad.toml")
    keys = [p.key for p in info.value.problems]
    assert "in_position.band_mm" in keys and "in_position.extra" in keys
    data["in_position"] = {"band_mm": 0.2, "timeout_s": 1.5}
    robot = parse_robot(data, "good.toml")
    assert robot.in_position.band == pytest.approx(0.0002) and robot.in_position.timeout == 1.5
    del data["in_position"]
    assert parse_robot(data, "default.toml").in_position.band == pytest.approx(0.0005)


def test_controller_trajectory_marks_fine_pieces_only():
    from runtime.controller.trajectory import from_plan

    plan = plan_of(PAIRS["moves_moves"])
    trajectory = from_plan(plan)
    fine = sorted(trajectory.fine_ticks)
    ends = [s.end_tick for s in plan.segments if s.ticks and s.ends_at_rest and s.blend is None]
    assert fine == ends and plan.blends[0].start_tick not in fine
    assert math.isclose(trajectory.duration, plan.duration)


def test_exports_carry_the_blend_with_its_source_line(tmp_path):
    import json

    from runtime.export import export

    checked = check(PAIRS["moves_movej"])
    plan = checked.plan
    [blend] = plan.blends
    export(str(tmp_path / "p.json"), plan, checked.result.program)
    extras = json.loads((tmp_path / "p.json").read_text())["robolang"]
    [row] = extras["blends"]
    assert (row["first_tick"], row["last_tick"]) == (blend.start_tick, blend.end_tick)
    assert row["line"] == 7 and row["next_line"] == 8 and row["moves"] == "MOVES -> MOVEJ"
    assert set(extras["line"][blend.start_tick + 1:blend.end_tick + 1]) == {7}
    export(str(tmp_path / "p.npz"), plan, checked.result.program)
    with np.load(tmp_path / "p.npz") as data:
        inside = np.flatnonzero(data["blend"])
        assert inside[0] == blend.start_tick + 1 and inside[-1] == blend.end_tick
        assert set(data["line"][inside].tolist()) == {7}
    export(str(tmp_path / "p.csv"), plan, checked.result.program)
    rows = (tmp_path / "p.csv").read_text().splitlines()[1:]
    assert {r.split(",")[2] for r in rows[blend.start_tick + 1:blend.end_tick + 1]} == {"7"}


def test_summary_lists_each_blend_and_its_saving():
    from runtime.summary import render_summary, summarize, summary_json

    checked = check(PAIRS["movej_moves"])
    summary = summarize(checked.plan, checked.sources)
    [row] = summary.blends
    assert row.line == 7 and row.next_line == 8 and row.saved > 0 and row.max_distance <= row.used
    text = render_summary(summary)
    assert "~ blend (ZONE 20 mm)" in text and "1 blend(s)" in text
    assert summary_json(summary)["blends"][0]["saved_s"] == pytest.approx(row.saved)
    assert sum(r.duration for r in summary.rows) == pytest.approx(summary.cycle_time)


def test_a_blend_that_fails_its_path_check_is_halved_with_w059(monkeypatch):
    """The blended path is checked like every path; here the full zone's path is made to fail
    (as a joint limit would), so the zone is halved and said so, with the zone that works."""
    import runtime.motion.blend as blend

    real = blend.cartesian_blend

    def fails_when_wide(a, ia, b, ib, corner, solver, geometry):
        if np.linalg.norm(a.tips[ia] - corner) > 0.012:
            return blend.BlendFailure("joint limit")
        return real(a, ia, b, ib, corner, solver, geometry)

    monkeypatch.setattr(blend, "cartesian_blend", fails_when_wide)
    checked = check("MOVES a\nMOVES b ZONE 20 mm\nMOVES c\n")
    [d] = [d for d in checked.diagnostics if d.code == "W059"]
    assert "shortened to 10.0 mm" in d.message and "joint outside its limits" in d.message
    assert dict(d.fix)["zone_mm"] == 10.0
    [made] = checked.plan.blends
    assert made.zone == 0.02 and made.used == 0.01 and made.max_distance <= 0.01 + 1e-9


def test_a_blend_that_never_passes_is_prevented_with_w059(monkeypatch):
    import runtime.motion.blend as blend

    monkeypatch.setattr(blend, "cartesian_blend",
                        lambda *args: blend.BlendFailure("unreachable"))
    checked = check("MOVES a\nMOVES b ZONE 20 mm\nMOVES c\n")
    [d] = [d for d in checked.diagnostics if d.code == "W059"]
    assert "prevented" in d.message and "out of reach" in d.message
    assert checked.plan is not None and not checked.plan.blends
    stop = [s for s in checked.plan.segments if s.instruction.origin.span.line == 7][0]
    assert stop.ends_at_rest  # the arm stops at the corner, as FINE


def test_a_speed_between_two_moves_does_not_stop_the_blend():
    plan = plan_of("MOVES a\nMOVES b ZONE 20 mm\nSPEED 30\nMOVEJ c\n")
    [blend] = plan.blends
    assert blend.kinds == ("MOVES", "MOVEJ")
    ticks = [(s.start_tick, s.end_tick) for s in plan.segments]
    assert all(a[1] <= b[0] or b[1] == b[0] for a, b in zip(ticks, ticks[1:]))  # in time order
    assert_smooth(plan)


@pytest.mark.parametrize("stop", ["output", "wait"])
def test_a_zone_before_set_out_or_wait_is_w058(stop):
    """SET OUT and WAIT (issue 13's IR) stop the arm like DELAY: the zone before them is ignored."""
    from dataclasses import replace

    from lang import ir
    from runtime.motion.planner import build_plan
    from runtime.motion.targets import resolve_motion

    checked = check("MOVES a\nMOVES b ZONE 20 mm\nMOVES c\n")
    program = checked.result.program
    origin = program.instructions[1].origin
    extra = ir.SetOutput(1, True, origin) if stop == "output" else ir.WaitInput(1, True, 0.5, origin)
    instructions = program.instructions[:2] + (extra,) + program.instructions[2:]
    program = replace(program, instructions=instructions)
    resolution = resolve_motion(program, ROBOT)
    plan = build_plan(program, resolution.steps, ROBOT)
    codes = [d.code for d in plan.diagnostics]
    assert "W058" in codes and not plan.blends
    word = "SET OUT" if stop == "output" else "a WAIT"
    assert word in [d for d in plan.diagnostics if d.code == "W058"][0].message


def test_a_chained_move_slowed_by_a_joint_is_w033_as_on_its_own():
    text = ("MOVEJ XYZPR(300, 0, 150, -90, 0)\nMOVES XYZPR(300, 20, 150, -90, 0) SPEED 150 mm/s{}\n"
            "MOVES XYZPR(330, 20, 150, -90, 0) SPEED 150 mm/s\n")
    alone = [d for d in check(text.format("")).diagnostics if d.code == "W033"]
    chained = [d for d in check(text.format(" ZONE 5 mm")).diagnostics if d.code == "W033"]
    assert [d.primary.span.line for d in alone] == [d.primary.span.line for d in chained] == [8]
    assert chained[0].message == alone[0].message


def test_zones_survive_the_ir_json_and_the_flat_source():
    from lang.ir_json import program_from_json, program_to_json, program_to_source

    program = check(PAIRS["movec_movej"]).result.program
    again = program_from_json(program_to_json(program))
    assert [getattr(i, "zone", 0.0) for i in again.instructions] == \
        [getattr(i, "zone", 0.0) for i in program.instructions]
    flat = check_source(program_to_source(program), "flat.robot", ROBOT)
    assert flat.plan is not None and len(flat.plan.blends) == 1
    assert flat.plan.blends[0].kinds == ("MOVEC", "MOVEJ")
