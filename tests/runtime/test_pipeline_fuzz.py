"""The whole pipeline (compile, motion checks, planning) on mutated examples: every outcome is
diagnostics or a plan, never an exception and never an internal error (E999)."""

from __future__ import annotations

import re
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from kinematics import default_robot
from runtime.motion.check import check_source

ROBOT = default_robot()
EXAMPLES = {p.name: p.read_text() for p in sorted((Path(__file__).resolve().parents[2] / "examples").glob("*.robot"))}
NUMBER = re.compile(r"(?<![A-Za-z_])-?\d+(\.\d+)?")
VALUES = st.one_of(
    st.floats(-2000, 2000, allow_nan=False).map(lambda v: f"{v:.3f}"),
    st.sampled_from(["0", "-0", "1e-12", "999", "-999", "180", "-180", "90.0001", "1e8", "0.0001"]),
)


@settings(max_examples=60)
@given(st.sampled_from(sorted(EXAMPLES)), st.data())
def test_mutated_numbers_never_break_the_pipeline(name, data):
    text = EXAMPLES[name]
    spans = [m.span() for m in NUMBER.finditer(text)]
    picks = data.draw(st.lists(st.integers(0, len(spans) - 1), min_size=1, max_size=4, unique=True))
    for index in sorted(picks, reverse=True):
        start, end = spans[index]
        text = text[:start] + data.draw(VALUES) + text[end:]
    checked = check_source(text, name, ROBOT)
    assert not [d for d in checked.diagnostics if d.code == "E999"], [d.message for d in checked.diagnostics]
    if checked.plan is None:
        assert any(d.is_error for d in checked.diagnostics)


@settings(max_examples=10, deadline=None)
@given(st.integers(1, 600), st.sampled_from(["REPEAT 2", "PROC p{}"]))
def test_deep_block_nests_never_break_the_check_or_the_formatter(depth, opener):
    # The class of input that fuzzing found E999s with (formatter, incremental parse): the
    # parser takes deep nests, so every later phase must too.
    from lang.format import format_source
    from lang.incremental import ParseCache

    text = "".join(opener.format(i) + "\n" for i in range(depth)) + "OPEN\n" + "END\n" * depth
    for parser in (None, ParseCache().parse):
        checked = check_source(text, "deep.robot", ROBOT, **({"parser": parser} if parser else {}))
        assert not [d for d in checked.diagnostics if d.code == "E999"], [d.message for d in checked.diagnostics]
    formatted = format_source(text, "deep.robot")
    assert not [d for d in formatted.diagnostics if d.code == "E999"]
