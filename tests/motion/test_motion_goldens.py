"""The one check (runtime/motion/check.py: language, motion, planner) on the corpus in motion_bad/: diagnostics against goldens.

`NAME.expected` holds the human code-frame form, so the numbers and fixes are reviewed too.
Regenerate after an intended change with ROBOLANG_UPDATE_GOLDENS=1 and review the diff.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from kinematics import default_robot
from runtime.motion.check import check_file
from lang.render import render

from langtest_support import assert_spans_inside

CORPUS = Path(__file__).parent / "motion_bad"
UPDATE = os.environ.get("ROBOLANG_UPDATE_GOLDENS") == "1"
SCRIPTS = sorted(p.stem for p in CORPUS.glob("*.robot"))


@pytest.mark.parametrize("name", SCRIPTS)
def test_motion_golden(name, monkeypatch):
    monkeypatch.chdir(CORPUS)
    result = check_file(f"{name}.robot", default_robot())
    assert result.diagnostics, "every script in motion_bad/ must produce a diagnostic"
    assert not any(d.code == "E999" for d in result.diagnostics)
    assert_spans_inside(result)
    actual = render(result.diagnostics, result.sources, format="human")
    golden = CORPUS / f"{name}.expected"
    if UPDATE:
        golden.write_text(actual, encoding="utf-8")
    assert golden.exists(), f"missing golden {golden.name}; run with ROBOLANG_UPDATE_GOLDENS=1"
    assert actual == golden.read_text(encoding="utf-8")
