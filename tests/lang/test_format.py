"""The formatter: one canonical layout, idempotent, never changing what a program means."""

from __future__ import annotations

import re
import subprocess
import sys
from dataclasses import fields, is_dataclass
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from lang.compiler import compile_source
from lang.format import format_source, layout
from lang.source import Span

from test_lang_properties import programs

ROOT = Path(__file__).resolve().parents[2]


def meaning(program) -> object:
    """The IR without positions: what a layout change must leave identical."""
    if isinstance(program, Span):
        return None
    if is_dataclass(program):
        return tuple((f.name, meaning(getattr(program, f.name))) for f in fields(program))
    if isinstance(program, (tuple, list)):
        return tuple(meaning(v) for v in program)
    return program


@st.composite
def messy(draw) -> str:
    """A valid program with its layout scrambled: case, spaces, indentation, blank lines."""
    text = draw(programs())
    out = []
    for line in text.splitlines():
        line = line.strip() if draw(st.booleans()) else "   " + line
        if draw(st.booleans()):
            line = re.sub(r", ", lambda _: draw(st.sampled_from([",", " , ", ",\t"])), line)
        if draw(st.booleans()):
            line = re.sub(r"\b(MOVEJ|MOVES|MOVEC|VIA|SPEED|DELAY|REPEAT|END|PROC|CALL|POS|JPOS|XYZPR|OFFS)\b",
                          lambda m: m.group().lower(), line)
        if draw(st.booleans()):
            line += draw(st.sampled_from(["  ", "\t", "   # note, with (parens)", " ; semi"]))
        out.append(line)
        if draw(st.integers(0, 5)) == 0:
            out.append("")
    return "\n".join(out) + "\n"


@settings(max_examples=80)
@given(messy())
def test_formatting_keeps_the_ir_identical_and_is_idempotent(text):
    before = compile_source(text, "t.robot")
    result = format_source(text, "t.robot")
    assert result.text is not None, result.diagnostics
    after = compile_source(result.text, "t.robot")
    assert [d.code for d in after.diagnostics] == [d.code for d in before.diagnostics]
    assert meaning(after.program) == meaning(before.program)
    assert format_source(result.text, "t.robot").text == result.text


def test_canonical_layout_of_keywords_commas_blocks_and_comments():
    text = ("# header comment\n\n\n\npos a=xyzpr(350,0,120 , -90,0)  ; trailing\n"
            "repeat 2\n# inside\nmovej a speed 20 %\n  end\n")
    assert layout(text) == ("# header comment\n\nPOS a = XYZPR(350, 0, 120, -90, 0)  ; trailing\n"
                            "REPEAT 2\n  # inside\n  MOVEJ a SPEED 20%\nEND\n")


def test_units_are_lower_case_and_signs_stay_on_their_numbers():
    assert layout("DELAY 500 MS\nMOVEJ 0,-90 DEG,+ 10,0,0\n") == \
        "DELAY 500 ms\nMOVEJ 0, -90 deg, +10, 0, 0\n"


def test_a_procedure_named_like_a_builtin_keeps_its_case():
    text = "PROC offs(p)\n  MOVEJ p\nEND\nPOS q = XYZPR(350, 0, 100, -90, 0)\nCALL offs(q)\n"
    assert format_source(text).text == text


def test_crlf_line_endings_are_kept():
    assert layout("home\r\nopen\r\n") == "HOME\r\nOPEN\r\n"


def test_empty_and_blank_files_format_to_empty():
    assert format_source("").text == ""
    assert format_source("\n\n  \n").text == ""


def test_a_file_with_syntax_errors_is_not_formatted():
    result = format_source("MOVEJ (\nhome\n", "bad.robot")
    assert result.text is None
    assert [d.code for d in result.diagnostics] == ["E001"]


def test_examples_are_stable_under_formatting():
    for path in sorted((ROOT / "examples").glob("*.robot")):
        text = path.read_text()
        once = format_source(text, str(path)).text
        assert once is not None and format_source(once, str(path)).text == once


def _fmt(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "runtime.cli.main", "fmt", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=120)


def test_fmt_check_exits_1_and_writes_nothing(tmp_path):
    path = tmp_path / "a.robot"
    path.write_text("home\n")
    run = _fmt("--check", str(path))
    assert run.returncode == 1 and f"would reformat {path}" in run.stdout
    assert path.read_text() == "home\n"
    diff = _fmt("--diff", str(path))
    assert diff.returncode == 0 and "-home\n+HOME\n" in diff.stdout
    assert path.read_text() == "home\n"


def test_fmt_rewrites_then_check_passes(tmp_path):
    path = tmp_path / "a.robot"
    path.write_bytes(b"\xef\xbb\xbfhome  # hi\n")
    assert _fmt(str(path)).returncode == 0
    assert path.read_bytes() == b"\xef\xbb\xbfHOME  # hi\n"  # the BOM is kept
    assert _fmt("--check", str(path)).returncode == 0


def test_fmt_on_bad_files_reports_and_leaves_them(tmp_path):
    broken = tmp_path / "broken.robot"
    broken.write_text("MOVEJ (\n")
    latin = tmp_path / "latin.robot"
    latin.write_bytes(b"HOME # caf\xe9\n")
    run = _fmt(str(broken), str(latin), str(tmp_path / "missing.robot"))
    assert run.returncode == 1
    assert "error[E001]" in run.stderr and "error[E002]" in run.stderr
    assert "Traceback" not in run.stderr
    assert broken.read_text() == "MOVEJ (\n"


def test_formatting_a_1000_deep_repeat_nest_is_not_an_internal_error():
    # Fuzzing found `robolang fmt` exit 2 (E999, RecursionError in the shape comparison) from
    # about 300 nested REPEATs, which the parser itself takes.
    text = "REPEAT 2\n" * 1000 + "OPEN\n" + "END\n" * 1000
    result = format_source(text, "deep.robot")
    assert result.diagnostics == ()
    assert result.text is not None and result.text.splitlines()[1] == "  REPEAT 2"
    assert format_source(result.text, "deep.robot").text == result.text
