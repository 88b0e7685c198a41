"""The paths are followed in batches after the walk (`resolve_motion`), the walk going on from
each path's solved target meanwhile: the result is exactly what following each path in turn
gives (diagnostics, order, joints to the bit, paths)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot
from lang.compiler import compile_source
from runtime.motion.targets import CheckOptions, _resolve, _Walker, resolve_motion

BAD = Path(__file__).parent / "motion_bad"
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_check import generate, generate_structured  # noqa: E402

# W034 twice (the same move from two states, and a second move), zero-length warnings between
# them, a move replayed by a REPEAT, and a MOVEC
WARNINGS = """MOVEJ XYZRPY(350, 0, 250, 0, 0, 0)
MOVES 250, 250, 200, 0, 80, 45 SPEED 100 mm/s
MOVEJ XYZRPY(350, 0, 250, 0, 0, 0)
MOVEJ XYZRPY(350, 0, 250, 0, 0, 0)
REPEAT 2
  MOVES 250, 250, 200, 0, 80, 45 SPEED 100 mm/s
  MOVES XYZPR(300, 0, 200, -90, 0)
END
MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, 50, 200, -90, 0)
MOVES XYZRPY(300, -100, 300, 0, 60, -30)
"""


def both(text: str):
    robot = default_robot()
    program = compile_source(text, "t.robot", dof=robot.dof, max_tool_speed=robot.max_cartesian_speed).program
    assert program is not None
    in_turn = _Walker(robot, CheckOptions())
    in_turn.batch = False
    one_by_one = _resolve(program, in_turn)
    assert one_by_one is not None
    return resolve_motion(program, robot), one_by_one, _resolve(program, _Walker(robot, CheckOptions()))


def assert_same(a, b):
    assert a.diagnostics == b.diagnostics
    assert len(a.steps) == len(b.steps)
    for x, y in zip(a.steps, b.steps):
        assert (x.instruction, x.start, x.end, x.ok) == (y.instruction, y.start, y.end, y.ok)
        assert (x.path is None) == (y.path is None)
        if x.path is not None:
            assert x.path.max_residual == y.path.max_residual and not math.isnan(x.path.max_residual)
            for name in ("u", "joints", "pitch", "roll"):
                assert np.array_equal(getattr(x.path, name), getattr(y.path, name))


@pytest.mark.parametrize("chunk", [50_000, 1, 300])  # one batch, a path a batch, a few paths a batch
@pytest.mark.parametrize("text", [WARNINGS, (BAD / "path_orientation.robot").read_text(),
                                  generate(600, seed=2), generate_structured(800, seed=3)],
                         ids=["warnings", "path_orientation", "generated", "structured"])
def test_batched_paths_equal_following_each_path_in_turn(text, chunk, monkeypatch):
    import runtime.motion.follow as follow

    monkeypatch.setattr(follow, "FOLLOW_SAMPLES", chunk)
    deferred, one_by_one, optimistic = both(text)
    assert optimistic is not None  # no jump: the batch was used, not the fallback
    assert_same(deferred, one_by_one)


def test_warnings_program_reports_w034_in_walk_order():
    deferred, _, _ = both(WARNINGS)
    codes = [d.code for d in deferred.diagnostics]
    assert codes.count("W034") >= 2 and "W060" in codes
    assert codes.index("W034") < codes.index("W060")  # W034 where its path was followed


def test_a_jump_falls_back_to_checking_each_path_in_turn():
    text = (BAD / "path_branch_jump.robot").read_text() + "MOVEJ XYZPR(300, 0, 200, -90, 0)\n" \
        "MOVES 250, 250, 200, 0, 80, 45\n"
    deferred, one_by_one, optimistic = both(text)
    assert optimistic is None  # the batch found the jump
    assert_same(deferred, one_by_one)
    assert "E022" in [d.code for d in deferred.diagnostics]


# -- any program: the batch and the walk in turn agree -------------------------------------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_coord = st.floats(-450, 450, allow_nan=False).map(lambda v: round(v, 1))
_height = st.floats(-50, 500, allow_nan=False).map(lambda v: round(v, 1))
_angle = st.sampled_from([-90, -60, -30, 0, 45, 90, 180, 200])


_near = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def _pose(draw) -> str:
    if draw(st.integers(0, 4)):  # mostly in the workspace, sometimes anywhere
        x, y, z = (round(c + draw(_near) * r, 1) for c, r in ((320, 110), (0, 200), (200, 140)))
        x = draw(st.sampled_from([x, x, x, 0.0, 0.4]))  # now and then on or by the base axis
        y = 0.0 if x < 1 and draw(st.booleans()) else y
    else:
        x, y, z = draw(_coord), draw(_coord), draw(_height)
    if draw(st.integers(0, 2)):
        return f"XYZPR({x}, {y}, {z}, {draw(st.sampled_from([-90, -90, -60, -30, 0]))}, {draw(_angle)})"
    return f"XYZRPY({x}, {y}, {z}, {draw(_angle)}, {draw(_angle)}, {draw(_angle)})"


@st.composite
def _statement(draw) -> str:
    kind = draw(st.sampled_from(["movej", "moves", "moves", "moves", "movec", "home", "repeat", "joints"]))
    if kind == "movej":
        return f"MOVEJ {draw(_pose())}"
    if kind == "moves":
        return f"MOVES {draw(_pose())} SPEED 50 mm/s"
    if kind == "movec":
        return f"MOVEC {draw(_pose())} VIA {draw(_pose())}"
    if kind == "joints":
        return f"MOVEJ {draw(st.integers(-120, 120))}, 80, -80, -90, {draw(st.integers(-180, 180))}"
    if kind == "repeat":
        return f"REPEAT 2\n  MOVES {draw(_pose())}\n  MOVES {draw(_pose())}\nEND"
    return "HOME"


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_statement(), min_size=1, max_size=12))
def test_any_program_batched_equals_following_each_path_in_turn(statements):
    """Reachable or not, on the base axis or near a limit, with arcs and loops: batching the
    paths changes nothing of what the check says or plans."""
    text = "".join(s + "\n" for s in statements)
    robot = default_robot()
    program = compile_source(text, "t.robot", dof=robot.dof, max_tool_speed=robot.max_cartesian_speed).program
    if program is None:
        return
    in_turn = _Walker(robot, CheckOptions())
    in_turn.batch = False
    one_by_one = _resolve(program, in_turn)
    assert one_by_one is not None
    assert_same(resolve_motion(program, robot), one_by_one)


# -- the cases the batch settles early, or hands back to the walk in turn ----------------------

CHAINS = {
    # a zero-length MOVES inside a chain of paths (W060 decided on the stand-in joints)
    "zero_length_in_chain": ("MOVEJ XYZPR(320, 0, 200, -90, 0)\nMOVES XYZPR(320, 50, 200, -90, 0)\n"
                             "MOVES XYZPR(320, 50, 200, -90, 0)\nMOVES XYZPR(300, 0, 250, -90, 30)\n", True),
    # a MOVEC after two MOVES: its arc starts at the exact tip, so the chain is followed first
    "movec_after_moves": ("MOVES XYZPR(300, -50, 200, -90, 0)\nMOVES XYZPR(340, 0, 200, -90, 0)\n"
                          "MOVEC XYZPR(300, 50, 200, -90, 0) VIA XYZPR(330, 30, 200, -90, 0)\n"
                          "MOVES XYZPR(300, 0, 250, -90, 0)\n", True),
    # an unreachable target after a MOVES: reported from the exact joints (the chain settled)
    "unreachable_after_moves": ("MOVES XYZPR(300, 0, 200, -90, 0)\nMOVEJ XYZPR(900, 0, 200, -90, 0)\n"
                                "MOVES XYZPR(320, 40, 220, -90, 0)\n", True),
    # a loop of paths only: each pass would add to one chain; met again, the chain is followed
    # first, so the passes replay (issue 11's REPEAT 20000 case, shorter)
    "loop_of_paths": ("REPEAT 60\n  MOVES XYZPR(300, 0, 300, -90, 0)\n  MOVES XYZPR(400, 50, 250, -90, 30)\n"
                      "  MOVES XYZPR(350, -40, 280, -90, -20)\nEND\n", True),
    # a path that cannot be followed mid-chain (E021 here): the walk is done again in turn
    "jump_mid_chain": ("MOVES XYZPR(320, 0, 200, -90, 0)\n" + (BAD / "path_branch_jump.robot").read_text()
                       + "MOVES XYZPR(300, 40, 220, -90, 0)\nMOVEJ XYZPR(300, 0, 200, -90, 0)\n"
                       "MOVES XYZPR(320, 40, 220, -90, 0)\n", False),
}


@pytest.mark.parametrize("name", sorted(CHAINS))
def test_chains_of_paths_equal_following_each_path_in_turn(name):
    text, batched = CHAINS[name]
    result, one_by_one, optimistic = both(text)
    assert (optimistic is not None) is batched
    assert_same(result, one_by_one)
    assert [d.code for d in result.diagnostics] == EXPECTED[name]


EXPECTED = {"zero_length_in_chain": ["W060"], "movec_after_moves": [], "unreachable_after_moves": ["E020"],
            "jump_mid_chain": ["E021"], "loop_of_paths": []}


def test_a_loop_of_paths_follows_few_paths():
    """The loop's 180 moves are followed as a handful of paths (the passes replay), not 180."""
    import runtime.motion.follow as follow

    text, _ = CHAINS["loop_of_paths"]
    robot = default_robot()
    program = compile_source(text, "t.robot", dof=robot.dof, max_tool_speed=robot.max_cartesian_speed).program
    walker = _Walker(robot, CheckOptions())
    assert _resolve(program, walker) is not None
    assert len(program.instructions) >= 180 and len(walker.outcomes) <= 12
