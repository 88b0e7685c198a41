"""The three output forms and the details of the code frame."""

from __future__ import annotations

import json

from lang.diagnostics import Label, error
from lang.render import render, render_human, summary_line
from lang.source import SourceFile

from langtest_support import compile_text


def _one(text: str, start: int, end: int, **extra):
    source = SourceFile.from_text("f.robot", text)
    return error("E010", "message", source.span(start, end), "label", **extra), {"f.robot": source}


def test_concise_form():
    result = compile_text("MOVES pikc\n")
    assert render(result.diagnostics, result.sources, format="concise") == \
        "t.robot:1:7: error[E010]: undefined name `pikc`\n"


def test_json_form_has_summary():
    result = compile_text("POS unused = XYZPR(1, 2, 3, 4, 5)\nMOVES pikc\n")
    doc = json.loads(render(result.diagnostics, result.sources, format="json", files=1))
    assert doc["summary"] == {"errors": 1, "warnings": 1, "notes": 0, "files": 1}
    assert [d["code"] for d in doc["diagnostics"]] == ["W010", "E010"]
    assert doc["diagnostics"][1]["span"]["line"] == 2


def test_human_form_with_tab_keeps_caret_aligned():
    d, sources = _one("\tMOVES x\n", 7, 8)
    lines = render_human(d, sources).splitlines()
    assert lines[3] == "1 |     MOVES x"
    assert lines[4].index("^") == lines[3].index("x")


def test_span_at_end_of_file():
    d, sources = _one("HOME\n", 5, 5)
    text = render_human(d, sources)
    assert " --> f.robot:2:1" in text and "^ label" in text


def test_long_line_is_cut_around_the_span():
    line = "MOVEJ " + "1, " * 200 + "oops"
    d, sources = _one(line + "\n", len(line) - 4, len(line))
    rendered = render_human(d, sources).splitlines()
    shown, carets = rendered[3], rendered[4]
    assert len(shown) < 130 and shown.endswith("oops") and "..." in shown
    assert carets.index("^") == shown.index("oops")


def test_secondary_label_in_another_file():
    a = SourceFile.from_text("a.robot", "POS p = XYZPR(1, 2, 3, 4, 5)\n")
    b = SourceFile.from_text("b.robot", "\n\nPOS p = XYZPR(1, 2, 3, 4, 5)\n")
    d = error("E011", "position `p` is defined twice", b.span(6, 7), "again",
              secondary=(Label(a.span(4, 5), "first"),))
    text = render_human(d, {"a.robot": a, "b.robot": b})
    assert " --> b.robot:3:5" in text and " ::: a.robot:1:5" in text and "- first" in text


def test_color_only_when_asked():
    result = compile_text("MOVES pikc\n")
    assert "\x1b[" not in render(result.diagnostics, result.sources)
    assert "\x1b[" in render(result.diagnostics, result.sources, color=True)


def test_control_characters_are_made_visible():
    d, sources = _one("MOVES \x01x\n", 7, 8)
    assert "\x01" not in render_human(d, sources)


def test_summary_line():
    result = compile_text("POS unused = XYZPR(1, 2, 3, 4, 5)\nMOVES a\nMOVES b\n")
    assert summary_line(result.diagnostics, 3) == "2 errors, 1 warning in 3 files"
    assert summary_line((), 1) == "no problems in 1 file"
