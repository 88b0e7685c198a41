"""The paths' jump tests and residuals run in one batch after the walk (`resolve_motion`): the
result is exactly what checking each path in turn gives (diagnostics, order, paths)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from kinematics import default_robot
from lang.compiler import compile_source
from runtime.motion.targets import CheckOptions, _resolve, resolve_motion

BAD = Path(__file__).parent / "motion_bad"
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
from bench_check import generate  # noqa: E402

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
    one_by_one = _resolve(program, robot, CheckOptions(), defer=False)
    assert one_by_one is not None
    return resolve_motion(program, robot), one_by_one, _resolve(program, robot, CheckOptions(), defer=True)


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


@pytest.mark.parametrize("pending", [50_000, 1, 300])  # held to the end, or finished every few paths
@pytest.mark.parametrize("text", [WARNINGS, (BAD / "path_orientation.robot").read_text(),
                                  generate(600, seed=2)], ids=["warnings", "path_orientation", "generated"])
def test_deferred_checks_equal_checking_each_path_in_turn(text, pending, monkeypatch):
    import runtime.motion.targets as targets

    monkeypatch.setattr(targets, "PENDING_SAMPLES", pending)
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
