"""Issue 17's batched plan phase gives what the one-at-a-time forms give, float for float:
MOVEJ profiles (`plan_joint_moves` against `plan_joint_move`), path timings with limits of their
own per path and inputs the batch does not take (against `plan_path_timing`), and the facts the
planner now finds once per timed path (top speed, W033) against the per-step formulas."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from lang import ir
from runtime.motion.check import check_source
from runtime.motion.motions import JointMotion, PathMotion, Stretched
from runtime.motion.path_timing import PathTimingProblem, plan_path_timing, plan_path_timings
from runtime.motion.planner import SLOWED, ZERO_PATH, joint_motion
from runtime.motion.profiles import JointMoveProblem, plan_joint_move, plan_joint_moves
from test_path_timing_batch import AMAX, VMAX, assert_same, random_problem

ROBOT = default_robot()

# a joint displacement: none, a denormal, small, or large (each joint drawn on its own)
STEP = st.one_of(st.just(0.0), st.just(5e-324), st.floats(-1e-6, 1e-6), st.floats(-3.0, 3.0))


@st.composite
def joint_moves(draw):
    """(starts, goals, vmax (N, 5), amax (5,)): moves of the SCORBOT's limits at SPEED-like fractions."""
    count = draw(st.integers(1, 30))
    starts = [tuple(draw(st.floats(-2.0, 2.0)) for _ in range(5)) for _ in range(count)]
    goals = [tuple(s + draw(STEP) for s in start) for start in starts]
    fractions = [draw(st.sampled_from([1e-3, 0.05, 0.5, 1.0])) for _ in range(count)]
    vmax = np.array(ROBOT.max_speeds) * np.array(fractions)[:, None] * 0.995
    return starts, goals, vmax, np.array(ROBOT.max_accels) * 0.995


@settings(max_examples=80, deadline=None)
@given(joint_moves(), st.sampled_from(["phase", "time"]))
def test_batched_joint_moves_are_plan_joint_move_bit_for_bit(moves, sync):
    starts, goals, vmax, amax = moves
    batch = plan_joint_moves(starts, goals, vmax, amax, sync)
    for start, goal, v, move in zip(starts, goals, vmax.tolist(), batch):
        alone = plan_joint_move(JointMoveProblem(start, goal, tuple(v), tuple(amax.tolist()), sync))
        assert repr(move) == repr(alone)  # repr: every float exactly, signed zeros included


def test_joint_moves_in_bounded_groups_are_the_same(monkeypatch):
    import runtime.motion.profiles as profiles

    rng = np.random.default_rng(3)
    starts = [tuple(rng.uniform(-2, 2, 5).tolist()) for _ in range(11)]
    goals = [tuple(rng.uniform(-2, 2, 5).tolist()) for _ in range(11)]
    vmax, amax = rng.uniform(0.1, 1.0, (11, 5)), rng.uniform(1.0, 3.0, (11, 5))
    whole = plan_joint_moves(starts, goals, vmax, amax, "time")
    monkeypatch.setattr(profiles, "MOVES_AT_ONCE", 4)
    assert [repr(m) for m in plan_joint_moves(starts, goals, vmax, amax, "time")] == [repr(m) for m in whole]
    alone = [plan_joint_move(JointMoveProblem(s, g, tuple(v), tuple(a), "time"))
             for s, g, v, a in zip(starts, goals, vmax.tolist(), amax.tolist())]
    assert [repr(m) for m in alone] == [repr(m) for m in whole]


def test_batched_joint_moves_take_arrays_and_ints_as_the_scalar_form_does():
    starts = np.array([[0, 0, 0, 0, 0], [0.1, 0.2, -0.3, 0.0, 1.0]])
    goals = [(1, 0, 0, 0, 0), (0.1, 0.2, -0.3, 0.0, 1.0)]  # the second does not move
    vmax, amax = np.ones((2, 5)), (2.0,) * 5
    batch = plan_joint_moves(starts, goals, vmax, amax, "time")
    for start, goal, move in zip(starts.tolist(), goals, batch):
        alone = plan_joint_move(JointMoveProblem(tuple(start), goal, (1.0,) * 5, amax, "time"))
        assert repr(move) == repr(alone)
    assert batch[1].duration == 0.0 and all(type(x) is float for x in batch[0].start + batch[0].goal)
    assert plan_joint_moves(np.zeros((0, 5)), np.zeros((0, 5)), np.ones((0, 5)), amax) == []


@pytest.mark.parametrize("bad, match", [
    ({"start": (math.nan, 0, 0, 0, 0)}, r"start\[0\] is nan"),
    ({"goal": (0, 0, math.inf, 0, 0)}, r"goal\[2\] is inf"),
    ({"vmax": (1, 1, 0, 1, 1)}, r"max_velocity\[2\] is 0.0; limits must be positive"),
    ({"goal": (1e308, 0, 0, 0, 0), "start": (-1e308, 0, 0, 0, 0)}, "overflows"),
])
def test_a_bad_move_in_a_batch_raises_what_it_raises_alone(bad, match):
    good = ((0.0,) * 5, (0.5,) * 5, (1.0,) * 5)
    start, goal, vmax = (tuple(float(x) for x in bad.get(k, d)) for k, d in zip(("start", "goal", "vmax"), good))
    with pytest.raises(ValueError, match=match):
        plan_joint_move(JointMoveProblem(start, goal, vmax, (2.0,) * 5, "time"))
    with pytest.raises(ValueError, match=match):
        plan_joint_moves([good[0], start], [good[1], goal], [good[2], vmax], (2.0,) * 5, "time")
    with pytest.raises(ValueError, match="synchronization"):
        plan_joint_moves([good[0]], [good[1]], [good[2]], (2.0,) * 5, "straight")  # type: ignore[arg-type]


@settings(max_examples=25, deadline=None)
@given(st.lists(st.tuples(st.integers(2, 150), st.floats(0.05, 1.0), st.floats(0.05, 1.0)),
                min_size=2, max_size=10),
       st.integers(0, 2**31), st.sampled_from([0.05, 0.3, 1e6]), st.sampled_from([None, 0.5]))
def test_paths_with_limits_of_their_own_in_one_batch_equal_one_by_one(paths, seed, cap, ap):
    """Each path its own joint limits (the batch's per-path rows, not the shared ones), with and
    without a path acceleration cap, refinement included: each timing as alone."""
    rng = np.random.default_rng(seed)
    problems = []
    for K, fv, fa in paths:
        p = random_problem(rng, K, cap, ap)
        problems.append(PathTimingProblem(p.s, p.q, p.dq_ds, p.d2q_ds2, VMAX * fv, AMAX * fa, cap, ap))
    for one, many in zip((plan_path_timing(p) for p in problems), plan_path_timings(problems)):
        assert_same(one, many)


def test_inputs_the_batch_does_not_take_are_timed_as_alone():
    """Lists, float32 arrays, an int cap, a two-point grid and a zero-length path go through
    `_prepare` one by one, among usual problems batched together: the same timings."""
    rng = np.random.default_rng(5)
    usual = [random_problem(rng, K, 0.3) for K in (40, 12, 25)]
    p = random_problem(rng, 30, 0.3)
    as_lists = PathTimingProblem(p.s.tolist(), p.q.tolist(), p.dq_ds.tolist(), p.d2q_ds2.tolist(),
                                 VMAX.tolist(), AMAX.tolist(), 0.3)
    single = np.float32
    as_f32 = PathTimingProblem(p.s.astype(single), p.q.astype(single), p.dq_ds.astype(single),
                               p.d2q_ds2.astype(single), VMAX, AMAX, 0.3)
    int_cap = PathTimingProblem(p.s, p.q, p.dq_ds, p.d2q_ds2, VMAX, AMAX, 1)  # type: ignore[arg-type]
    two = random_problem(rng, 1, 0.3)
    zero = PathTimingProblem(np.zeros(4), np.zeros((4, 5)), np.zeros((4, 5)), np.zeros((4, 5)), VMAX, AMAX, 1.0)
    problems = [usual[0], as_lists, usual[1], as_f32, int_cap, two, zero, usual[2]]
    for one, many in zip((plan_path_timing(p) for p in problems), plan_path_timings(problems)):
        assert_same(one, many)


def test_the_first_bad_problem_of_a_batch_raises_its_own_message():
    rng = np.random.default_rng(2)
    fine = random_problem(rng, 20, 0.3)
    nan_q = PathTimingProblem(fine.s, np.where(np.arange(21)[:, None] == 7, np.nan, fine.q), fine.dq_ds,
                              fine.d2q_ds2, VMAX, AMAX, 0.3)
    back = PathTimingProblem(fine.s[::-1].copy(), fine.q, fine.dq_ds, fine.d2q_ds2, VMAX, AMAX, 0.3)
    with pytest.raises(ValueError, match=r"q\[7, 0\] is nan"):
        plan_path_timings([fine, nan_q, back])
    with pytest.raises(ValueError, match="strictly increasing"):
        plan_path_timings([fine, back, nan_q])
    with pytest.raises(ValueError, match="max_path_speed"):
        plan_path_timings([fine, PathTimingProblem(fine.s, fine.q, fine.dq_ds, fine.d2q_ds2, VMAX, AMAX, -1.0)])


def _program(seed: int) -> str:
    """Loops that run MOVES lines many times (at speeds the joints cut short, and not), MOVEC,
    MOVEJ at several SPEEDs, HOME, DELAY and the gripper: what the per-path facts are shared by."""
    rng = np.random.default_rng(seed)
    out = ["POS c = XYZPR(330, 0, 180, -90, 0)"]
    for k in range(12):
        x, y, z = rng.uniform(280, 380), rng.uniform(-100, 100), rng.uniform(130, 250)
        speed = rng.choice(["SPEED 600 mm/s", "SPEED 40%", "SPEED 30 mm/s", ""])
        out += [f"SPEED {rng.integers(5, 100)}", f"REPEAT {rng.integers(1, 4)}",
                f"  MOVEJ XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, 0)",
                f"  MOVES XYZPR({x:.1f}, {y + 40:.1f}, {z - 30:.1f}, -90, 0) {speed}",
                "  MOVES c\n  MOVEC OFFS(c, 0, 30, 0) VIA OFFS(c, 20, 15, 0) SPEED 200 mm/s" if k % 3 == 0
                else "  OPEN",
                f"  MOVEJ {rng.uniform(-30, 30):.1f}, 90, -90, -80, 0", "  DELAY 0.1 s", "  CLOSE", "END"]
    out.append("HOME")
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("seed, group", [(0, 256), (1, 3), (2, 1)])
def test_per_path_facts_are_each_steps_own(seed, group, monkeypatch):
    """Every MOVEJ/HOME segment moves as `joint_motion` plans it alone; every MOVES/MOVEC segment
    reached the top speed of its own timing; W033 is raised for exactly the lines whose top speed
    a joint velocity limit capped, with the count of their slowed executions and the first one's
    place on the path, as the per-step test wrote them (top speeds found and joint moves planned
    in groups of `group`)."""
    import runtime.motion.planner as planner

    monkeypatch.setattr(planner, "TOP_SPEED_GROUP", group)
    monkeypatch.setattr(planner, "JOINT_GROUP", group)
    checked = check_source(_program(seed), "t.robot", ROBOT)
    assert checked.plan is not None, checked.render()
    slowed: dict = {}
    for segment in checked.plan.segments:
        step = checked.steps[segment.index]
        motion = segment.motion.motion if isinstance(segment.motion, Stretched) else segment.motion
        if isinstance(step.instruction, (ir.MoveJ, ir.Home)) and segment.ticks:
            override = step.instruction.speed
            fraction = override.fraction if override is not None and override.fraction is not None else step.speed
            assert isinstance(motion, JointMotion)
            assert repr(motion.move) == repr(joint_motion(ROBOT, step.start, step.end, fraction).move)
        if isinstance(motion, PathMotion):
            top = float(np.max(motion.timing.s_dot))
            assert segment.reached_speed == top * motion.path.length / motion.scale
            peak = int(np.argmax(motion.timing.s_dot))
            code = int(motion.timing.limiting[peak])
            requested = segment.requested_speed
            assert requested is not None
            if motion.path.length >= ZERO_PATH and segment.reached_speed < SLOWED * requested \
                    and 1 <= code <= ROBOT.dof:
                where = float(motion.timing.s[peak] / motion.scale * 100)
                found = slowed.setdefault(step.instruction.target.span, [where, 0])
                found[1] += 1
    warnings = {d.primary.span: d for d in checked.diagnostics if d.code == "W033"}
    assert set(warnings) == set(slowed) and slowed, "the program should slow some lines"
    for span, (where, count) in slowed.items():
        w = warnings[span]
        assert w.primary.message == f"top speed at {where:.0f}% of the path"
        more = [int(m.group(1)) for n in w.notes if (m := re.search(r"in (\d+) more execution", n))]
        assert more == ([count - 1] if count > 1 else [])


def test_a_program_cut_off_by_e053_plans_its_joint_moves_up_to_the_cut(monkeypatch):
    """Past the 8-hour limit the plan stops (E053); the MOVEJ after the cut are not planned."""
    import runtime.motion.planner as planner
    import runtime.motion.profiles as profiles

    planned: list[int] = []
    original = profiles.plan_joint_moves

    def counting(starts, *args):
        planned.append(len(starts))
        return original(starts, *args)
    monkeypatch.setattr(planner, "plan_joint_moves", counting)
    monkeypatch.setattr(planner, "JOINT_GROUP", 4)
    text = "".join(f"MOVEJ {10 + k % 2 * 20}, 90, -90, -80, 0\nDELAY 3000 s\n" for k in range(40))
    checked = check_source(text, "t.robot", ROBOT)
    assert [d.code for d in checked.diagnostics if d.is_error] == ["E053"]
    assert sum(planned) == 12  # the cut comes at the 10th move (10 x 3000 s > 8 h): three groups of 4


def test_objects_made_without_their_dataclass_init_have_exactly_its_fields():
    """The plan phase makes segments, stretched and joint motions, path motions and timings
    without the frozen dataclasses' per-field setattr (`lang.construct.dict_constructor`, in
    planner, motions, profiles and path_timing): each such object of a checked program holds
    exactly its dataclass's fields, equal to `cls(**fields)`'s."""
    import dataclasses

    from runtime.motion import planner as planner_module
    from runtime.motion.path_timing import PathTiming
    from runtime.motion.profiles import JointMove

    text = ("MOVEJ XYZPR(350, 0, 200, -90, 0)\nMOVES XYZPR(350, 40, 200, -90, 0)\n"
            "MOVES XYZPR(350, 40, 240, -90, 0) SPEED 50 mm/s\nMOVEJ XYZPR(300, 0, 250, -90, 0)\n"
            "DELAY 0.25\nMOVEC XYZPR(300, 50, 250, -90, 0) VIA XYZPR(335, 35, 250, -90, 0)\n")
    checked = check_source(text, "fields.robot", ROBOT)
    assert checked.plan is not None
    objects: list[object] = list(checked.plan.segments)
    for segment in checked.plan.segments:
        motion = segment.motion
        objects.append(motion)
        if isinstance(motion, Stretched):
            motion = motion.motion
            objects.append(motion)
        if isinstance(motion, PathMotion):
            objects.append(motion.timing)
        if isinstance(motion, JointMotion):
            objects.append(motion.move)
    kinds = {type(o) for o in objects}
    assert {JointMotion, JointMove, PathMotion, Stretched, PathTiming, planner_module.Segment} <= kinds
    for o in objects:
        if o is None or not dataclasses.is_dataclass(o):
            continue
        names = [f.name for f in dataclasses.fields(o)]
        state = {k: v for k, v in vars(o).items() if k != "sampler"}  # PathMotion's cached sampler
        assert list(state) == names, type(o)
        again = type(o)(**state)  # what the dataclass's own __init__ makes of the same fields
        assert list(vars(again)) == names and all(vars(again)[k] is state[k] for k in names)
