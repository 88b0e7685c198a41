"""The scripts in examples/ compile with no diagnostics at all (front end)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lang.compiler import compile_file

EXAMPLES = sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.robot"))
REQUIRED = {"pick_and_place", "square_moves", "circle_movec", "paper_movements"}


def test_required_examples_exist():
    assert REQUIRED <= {p.stem for p in EXAMPLES}


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_compiles_clean(path):
    result = compile_file(str(path))
    assert result.diagnostics == ()
    assert result.program.instructions


def test_example_with_structure_uses_proc_repeat_offs():
    text = (Path(EXAMPLES[0]).parent / "palletize.robot").read_text()
    assert all(word in text for word in ("PROC", "REPEAT", "OFFS", "CALL"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_checks_clean_exactly_as_robolang_check_runs(path):
    # the same pipeline as `robolang check`: targets, paths and their timing (W033)
    from kinematics import load_robot
    from runtime.motion.check import check_file

    checked = check_file(str(path), load_robot(None))
    assert checked.diagnostics == ()
    assert checked.plan is not None
