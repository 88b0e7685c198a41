"""I/O scenario files (runtime/io_scenario.py, docs/io.md): the format, its errors at the
file:line:col of the bad key or value, and the inputs a scenario gives a run."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lang.source import SourceFile
from runtime.interpreter.inputs import CHANNELS, Inputs, NoInputs
from runtime.io_scenario import CODES, ScenarioInputs, load_scenario, parse_scenario, read_scenario


def parse(text: str):
    return parse_scenario(SourceFile.from_text("s.toml", text))


def only(text: str, code: str):
    """The one diagnostic of `text`, which must have `code`; returns it."""
    scenario, found = parse(text)
    assert [d.code for d in found] == [code], [(d.code, d.message) for d in found]
    if code.startswith("E"):
        assert scenario is None
    return found[0]


def at(d, text: str) -> str:
    """The text the diagnostic's primary label covers."""
    span = d.primary.span
    return text[span.start:span.end]


def inputs(text: str) -> ScenarioInputs:
    scenario, found = parse(text)
    assert scenario is not None and not [d for d in found if d.is_error], found
    return ScenarioInputs(scenario)


SENSOR = """\
description = "part sensor on IN[3], gripper feedback on IN[4]"

[[input]]
channel = 3
initial = false
changes = [[2.5, true], [6.0, false]]

[[rule]]
when = "OUT[1] ON"
then = "IN[4] ON"
after = 0.4

[[rule]]
when = "OUT[1] OFF"
then = "IN[4] OFF"
"""


def test_a_scenario_is_an_inputs_source():
    source: Inputs = inputs(SENSOR)
    assert "2 rule(s)" in source.description and "1 input timeline(s)" in source.description
    for name in ("description", "value", "met_at", "output_changed"):  # the protocol's members
        assert hasattr(source, name) and hasattr(NoInputs(), name)


def test_timeline_values_and_waits():
    s = inputs(SENSOR)
    assert [s.value(3, t) for t in (0.0, 2.4999, 2.5, 5.9, 6.0, 100.0)] == \
        [False, False, True, True, False, False]
    assert s.met_at(3, True, 0.0, None) == 2.5
    assert s.met_at(3, True, 3.0, None) == 3.0  # already ON: met at once
    assert s.met_at(3, True, 0.0, 2.0) is None  # 2.5 s is past the 2 s timeout
    assert s.met_at(3, True, 0.5, 2.0) == 2.5  # exactly at the timeout counts
    assert s.met_at(3, True, 7.0, None) is None  # never again
    assert s.met_at(3, False, 3.0, None) == 6.0
    assert s.value(9, 1.0) is False and s.met_at(9, False, 1.0, 0.0) == 1.0  # not in the file


def test_rules_answer_output_edges():
    s = inputs(SENSOR)
    assert s.met_at(4, True, 1.0, 5.0) is None  # nothing has set OUT[1] yet
    s.output_changed(1, True, 1.0)
    assert s.value(4, 1.39) is False and s.value(4, 1.4) is True
    assert s.met_at(4, True, 1.0, 5.0) == pytest.approx(1.4)
    s.output_changed(1, True, 2.0)  # not an edge: no second event
    s.output_changed(1, False, 3.0)  # OFF at once (after defaults to 0)
    assert s.value(4, 3.0) is False
    assert s.fresh().value(4, 1.5) is False  # a new run starts from the file alone


def test_no_inputs_is_the_stated_default():
    none = NoInputs()
    assert none.value(3, 10.0) is False
    assert none.met_at(3, True, 4.0, 1.0) == 4.0
    assert "every WAIT is satisfied at once" in none.description


def test_on_off_words_and_empty_file():
    s = inputs('[[input]]\nchannel = 2\ninitial = "ON"\nchanges = [[1, "off"]]\n')
    assert s.value(2, 0.5) is True and s.value(2, 1.0) is False
    empty = inputs("")
    assert empty.value(1, 0.0) is False and empty.met_at(1, False, 0.0, None) == 0.0


# -- bad files: each error at its key or value, with a help line -------------------------------


def test_toml_syntax_error_points_at_tomllibs_line_and_column():
    text = "[[input]]\nchannel = 3\nchanges = [[1.0, true]\n"
    d = only(text, "E090")
    assert d.primary.span.line >= 3 and d.help and "docs/io.md" in d.help


def test_unknown_keys_suggest_the_known_one():
    text = "[[inputs]]\nchannel = 3\n[[rule]]\nwhen = \"OUT[1] ON\"\nthen = \"IN[3] ON\"\naftr = 1\n"
    scenario, found = parse(text)
    assert scenario is None
    assert [d.code for d in found] == ["E091", "E091"]
    assert found[0].help == "did you mean `input`?" and at(found[0], text) == "[[inputs]]"
    assert found[1].help == "did you mean `after`?" and at(found[1], text) == "aftr"
    assert found[1].primary.span.line == 6 and found[1].primary.span.column == 1


def test_unsorted_times_are_an_error_with_the_sorted_order():
    text = "[[input]]\nchannel = 3\nchanges = [[2.5, true], [1.0, false]]\n"
    d = only(text, "E092")
    assert at(d, text) == "1.0" and (d.primary.span.line, d.primary.span.column) == (3, 26)
    assert "[1, false], [2.5, true]" in d.notes[0]


def test_two_changes_at_one_time():
    text = "[[input]]\nchannel = 3\nchanges = [[1.0, true], [1.0, false]]\n"
    assert "same time" in only(text, "E092").primary.message


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "+nan", "2e400"])
def test_nan_and_inf_times(value):
    text = f"[[input]]\nchannel = 3\nchanges = [\n  [{value}, true],\n]\n"
    d = only(text, "E092")
    assert "finite" in d.message and at(d, text) == value and d.primary.span.line == 4


def test_negative_times_and_after():
    text = "[[input]]\nchannel = 3\nchanges = [[-0.5, true]]\n"
    assert "negative" in only(text, "E092").message
    text = '[[rule]]\nwhen = "OUT[1] ON"\nthen = "IN[3] ON"\nafter = -1\n'
    d = only(text, "E092")
    assert at(d, text) == "-1"


@pytest.mark.parametrize("channel", [0, -1, 17, 10**18, 2**63])
def test_channels_outside_the_controllers(channel):
    text = f"[[input]]\nchannel = {channel}\n"
    d = only(text, "E092")
    assert at(d, text) == str(channel) and "IN[1] to IN[16]" in d.message


def test_huge_channel_in_a_rule():
    text = '[[rule]]\nwhen = "OUT[99999999999999999999] ON"\nthen = "IN[3] ON"\n'
    d = only(text, "E092")
    assert at(d, text) == '"OUT[99999999999999999999] ON"'


@pytest.mark.parametrize("text, key", [
    ("[[input]]\nchannel = true\n", "channel"),
    ("[[input]]\nchannel = 3.0\n", "channel"),
    ("[[input]]\nchannel = 3\ninitial = 1\n", "initial"),
    ("[[input]]\nchannel = 3\nchanges = 5\n", "changes"),
    ("[[input]]\nchannel = 3\nchanges = [[1.0]]\n", "changes"),
    ("[[input]]\nchannel = 3\nchanges = [[\"soon\", true]]\n", "changes"),
    ("[[rule]]\nwhen = 1\nthen = \"IN[3] ON\"\n", "when"),
    ("input = 3\n", "input"),
    ("description = 3\n", "description"),
])
def test_wrong_types(text, key):
    d = only(text, "E091")
    assert d.help and d.primary.span.line >= 1
    assert key in d.message or "number of seconds" in d.message


def test_missing_channel_and_rule_parts():
    assert "needs a `channel`" in only("[[input]]\ninitial = true\n", "E091").message
    scenario, found = parse("[[rule]]\nafter = 1\n")
    assert [d.code for d in found] == ["E091", "E091"] and scenario is None


def test_rule_with_the_signals_swapped():
    text = '[[rule]]\nwhen = "IN[3] ON"\nthen = "OUT[1] ON"\n'
    scenario, found = parse(text)
    assert [d.code for d in found] == ["E092", "E092"]
    assert "output" in found[0].message and "input" in found[1].message


def test_duplicate_rule_warns_and_conflicting_rules_are_an_error():
    rule = '[[rule]]\nwhen = "OUT[1] ON"\nthen = "IN[3] {}"\nafter = 0.4\n'
    scenario, found = parse(rule.format("ON") + rule.format("ON"))
    assert [d.code for d in found] == ["W090"] and scenario is not None
    assert len(scenario.rules) == 1 and found[0].secondary[0].message == "first given here"
    d = only(rule.format("ON") + rule.format("OFF"), "E093")
    assert d.primary.span.line == 5 and d.secondary[0].span.line == 1
    # a pulse (ON, then OFF later) is two different rules, not a conflict
    pulse = rule.format("ON") + rule.format("OFF").replace("0.4", "0.9")
    assert inputs(pulse).scenario.rules[1].after == 0.9


def test_two_timelines_for_one_input():
    text = "[[input]]\nchannel = 3\n[[input]]\nchannel = 3\n"
    d = only(text, "E093")
    assert d.primary.span.line == 4 and d.secondary[0].span.line == 2


def test_a_change_to_the_same_value_warns():
    text = "[[input]]\nchannel = 3\nchanges = [[1.0, false]]\n"
    scenario, found = parse(text)
    assert [d.code for d in found] == ["W091"] and scenario is not None


def test_files_that_cannot_be_read(tmp_path):
    inputs_, found = load_scenario(tmp_path / "missing.toml")
    assert inputs_ is None and found[0].code == "E090"
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe\x00")
    assert load_scenario(tmp_path / "bin.toml")[1][0].code == "E090"
    assert load_scenario(tmp_path)[1][0].code == "E090"  # a folder
    (tmp_path / "ok.toml").write_text(SENSOR)
    good, found = load_scenario(tmp_path / "ok.toml")
    assert good is not None and found == []
    _, _, source = read_scenario(tmp_path / "ok.toml")
    assert source is not None and source.text == SENSOR


def test_every_span_lies_inside_the_file():
    text = ('[[input]]\nchannel = 40\nchanges = [[nan, true], [1, 2]]\n[[rule]]\nwhen = "x"\n'
            'then = "IN[0] ON"\nafter = "soon"\n[[wat]]\n')
    source = SourceFile.from_text("s.toml", text)
    _, found = parse_scenario(source)
    assert found
    for d in found:
        for label in (d.primary, *d.secondary):
            s = label.span
            assert 0 <= s.start <= s.end <= len(text)
            assert (s.line, s.column) == source.position(s.start)


# -- properties ---------------------------------------------------------------------------------

_times = st.lists(st.floats(min_value=0, max_value=1e4, allow_nan=False), min_size=0, max_size=12,
                  unique=True)


@settings(max_examples=60, deadline=None)
@given(_times, st.booleans())
def test_property_sorted_timelines_load_and_read_back(times, initial):
    times = sorted(times)
    values, value = [], initial
    for _ in times:
        value = not value
        values.append(value)
    pairs = ", ".join(f"[{t!r}, {str(v).lower()}]" for t, v in zip(times, values))
    s = inputs(f"[[input]]\nchannel = 5\ninitial = {str(initial).lower()}\nchanges = [{pairs}]\n")

    def reference(t):  # the last change at or before t, else the initial value
        return next((v for a, v in reversed(list(zip(times, values))) if a <= t), initial)

    expected = initial
    for t, v in zip(times, values):
        assert s.value(5, t) == v == reference(t)
        first = min(a for a in [0.0, *times] if reference(a) == v)
        assert s.met_at(5, v, 0.0, None) == first
        assert s.met_at(5, v, 0.0, max(first - 1e-3, 0.0)) == (first if first == 0.0 else None)
        expected = v
    assert s.value(5, math.inf) == expected


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=2, max_size=8))
def test_property_any_times_load_or_fail_at_a_time_value(times):
    pairs = ", ".join(f"[{_toml_float(t)}, {'true' if k % 2 == 0 else 'false'}]"
                      for k, t in enumerate(times))
    text = f"[[input]]\nchannel = 1\nchanges = [{pairs}]\n"
    scenario, found = parse(text)
    finite = all(math.isfinite(t) and t >= 0 for t in times)
    increasing = all(b > a for a, b in zip(times, times[1:]))
    assert (scenario is not None) == (finite and increasing)
    for d in found:
        if d.is_error:
            assert d.code == "E092" and d.primary.span.line == 3
            assert at(d, text) in {_toml_float(t) for t in times}


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=-10**20, max_value=10**20))
def test_property_channels(channel):
    scenario, found = parse(f"[[input]]\nchannel = {channel}\n")
    assert (scenario is not None) == (channel in CHANNELS)


def _toml_float(t: float) -> str:
    if math.isnan(t):
        return "nan"
    if math.isinf(t):
        return "inf" if t > 0 else "-inf"
    return repr(t)


@pytest.mark.parametrize("code", sorted(CODES))
def test_every_code_is_documented(code):
    from pathlib import Path

    docs = Path(__file__).resolve().parents[2] / "docs"
    assert f"| {code} |" in (docs / "diagnostics.md").read_text(encoding="utf-8")
    assert f"| {code} |" in (docs / "io.md").read_text(encoding="utf-8")


# -- the locator on TOML a person may write, and on anything at all ---------------------------


def test_locator_finds_keys_past_comments_strings_and_multiline_arrays():
    from runtime.io_toml import Locator

    text = ('# a comment with [[brackets]] and = signs\n'
            'description = """two\nlines [x] = 1"""\n'
            '[[input]]  # IN[3]\n'
            '"channel" = 3\n'
            "changes = [ # ON, then OFF\n"
            "  [1.5, 'ON'],  # a string with ] in it: ']'\n"
            "  [2.5, \"OFF\"],\n"
            "]\n"
            '[[input]]\n'
            'channel = 4\n')
    where = Locator(text)
    assert text[where.key(("input", 0, "channel")).start:].startswith('"channel"')
    change = where.value(("input", 0, "changes", 1, 0))
    assert text[change.start:change.end] == "2.5"
    value = where.value(("input", 0, "changes", 0, 1))
    assert text[value.start:value.end] == "'ON'"
    second = where.value(("input", 1, "channel"))
    assert text[second.start:second.end] == "4"
    missing = where.key(("input", 1, "missing"))  # a missing key: its table's header
    assert text[missing.start:missing.end] == "[[input]]" and text[missing.end:] == "\nchannel = 4\n"


_PIECES = st.sampled_from(["[[input]]", "[[rule]]", "channel = ", "changes = [", "[", "]", ",",
                           "1", "-2.5", "nan", "inf", "true", "\"ON\"", "'x'", "\"OUT[1] ON\"",
                           "when = ", "then = ", "after = ", "# c", "\n", " ", "=", "{", "}",
                           "\"\"\"", "initial = ", "17", "99999999999999999999", "é", "\\"])


@settings(max_examples=300, deadline=None)
@given(st.lists(_PIECES, max_size=40))
def test_property_any_text_gives_diagnostics_inside_the_file_never_an_exception(pieces):
    text = "".join(pieces)
    source = SourceFile.from_text("f.toml", text)
    scenario, found = parse_scenario(source)
    assert scenario is not None or any(d.is_error for d in found)
    for d in found:
        assert d.code in CODES and d.help
        for label in (d.primary, *d.secondary):
            s = label.span
            assert 0 <= s.start <= s.end <= len(text)
            assert (s.line, s.column) == source.position(s.start)
