"""Inputs that must never raise, by name: each returns diagnostics (or a clean program)."""

from __future__ import annotations

import math

import pytest

from lang import ir
from lang.compiler import compile_file, compile_source

from langtest_support import assert_spans_inside, codes, compile_text

PARK = "MOVEJ 0, 90, -90, -90, 0\n"


def test_empty_file_is_an_empty_program():
    result = compile_text("")
    assert result.diagnostics == () and result.program.instructions == ()


def test_only_comments_and_blank_lines():
    result = compile_text("# hello\n\n; ACL-style comment\n   \n")
    assert result.diagnostics == () and result.program.instructions == ()


def test_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.robot"
    path.write_bytes(b"\xef\xbb\xbf" + PARK.encode())
    result = compile_file(str(path))
    assert result.diagnostics == ()
    assert result.program.instructions[0].origin.span.column == 1


def test_bom_in_text_is_accepted():
    assert compile_text("\ufeff" + PARK).diagnostics == ()


def test_binary_garbage(tmp_path):
    path = tmp_path / "garbage.robot"
    path.write_bytes(bytes(range(256)) * 4)
    assert codes(compile_file(str(path))) == ["E002"]


def test_printable_garbage_is_a_syntax_error():
    result = compile_text("\x01\x02 ~~~ }{ \x7f\n" * 3)
    assert set(codes(result)) == {"E001"}
    assert_spans_inside(result)


def test_missing_file():
    assert codes(compile_file("/nonexistent/dir/x.robot")) == ["E002"]


def test_directory_is_unreadable(tmp_path):
    assert codes(compile_file(str(tmp_path))) == ["E002"]


def test_1e999_is_not_finite():
    assert codes(compile_text("MOVEJ 1e999, 0, 0, 0, 0\n")) == ["E003"]


def test_nan_and_inf_names():
    assert codes(compile_text("MOVEJ nan, 0, 0, 0, 0\nDELAY Infinity\n")) == ["E003", "E003"]


def test_huge_but_finite_number():
    assert codes(compile_text("DELAY 1e300\n")) == ["E003"]


@pytest.mark.parametrize("digit", ["٣", "３", "३"])
def test_unicode_digits(digit):
    result = compile_text(f"DELAY {digit}\n")
    assert codes(result) == ["E003"]
    assert "ASCII digit" in result.diagnostics[0].help


def test_200000_argument_command():
    text = "MOVEJ " + ", ".join(["1"] * 200_000) + "\n"
    result = compile_text(text)
    assert codes(result) == ["E012"]
    assert "200000" in result.diagnostics[0].message


def test_1000_deep_repeat_nesting():
    text = "REPEAT 1\n" * 1000 + "OPEN\n" + "END\n" * 1000
    result = compile_text(text)
    assert codes(result) == ["E016"]
    assert_spans_inside(result)


def test_100_deep_nesting_is_fine():
    text = "REPEAT 1\n" * 100 + "OPEN\n" + "END\n" * 100
    result = compile_text(text)
    assert result.diagnostics == ()
    assert len(result.program.instructions[0].origin.chain) == 100


def test_deep_call_chain():
    procs = "".join(f"PROC p{i}()\n  CALL p{i + 1}()\nEND\n" for i in range(300))
    result = compile_text(procs + "PROC p300()\n  OPEN\nEND\nCALL p0()\n")
    assert codes(result) == ["E016"]


def test_exponential_calls_are_bounded():
    procs = "".join(f"PROC p{i}()\n  CALL p{i + 1}()\n  CALL p{i + 1}()\nEND\n" for i in range(60))
    result = compile_text(procs + "PROC p60()\n  OPEN\nEND\nCALL p0()\n")
    assert codes(result) == ["E016"]


def test_huge_loop_counts_are_bounded():
    result = compile_text("REPEAT 1000000000\n  REPEAT 1000000000\n    OPEN\n  END\nEND\n")
    assert codes(result) == ["E016"]


def test_direct_recursion():
    result = compile_text("PROC f()\n  CALL f()\nEND\nCALL f()\n")
    assert codes(result) == ["E014"]


def test_indirect_recursion_reported_once():
    text = "PROC a()\n CALL b()\nEND\nPROC b()\n CALL c()\nEND\nPROC c()\n CALL a()\nEND\nCALL a()\n"
    assert codes(compile_text(text)) == ["E014"]


def test_tabs_and_crlf():
    result = compile_text("REPEAT 2\r\n\tMOVEJ\t0,\t90, -90, -90, 0\r\nEND\r\n")
    assert result.diagnostics == ()
    assert len(result.program.instructions) == 2


def test_no_trailing_newline():
    assert compile_text("HOME").program.instructions[0] == \
        ir.Home(compile_text("HOME").program.instructions[0].origin)


def test_error_at_end_of_file_without_newline():
    result = compile_text("MOVEJ 1,")
    assert codes(result) == ["E001"]
    assert_spans_inside(result)


def test_internal_errors_become_E999_once_at_the_check(monkeypatch):
    """The language phase lets a bug of ours raise; the one check (the command boundary)
    turns it into a single E999 that shows the file it was reading."""
    import lang.compiler as compiler
    from kinematics import default_robot
    from runtime.motion.check import check_source

    def boom(*args, **kwargs):
        raise RuntimeError("simulated bug")

    monkeypatch.setattr(compiler, "explore", boom)
    with pytest.raises(RuntimeError, match="simulated bug"):
        compile_source(PARK, "x.robot")
    result = check_source(PARK, "x.robot", default_robot())
    assert codes(result) == ["E999"] and "bug" in result.diagnostics[0].message
    assert result.sources["x.robot"].text == PARK


def test_many_syntax_errors_are_capped():
    result = compile_text("MOVEJ ,\n" * 100)
    assert len(result.diagnostics) == 25
    assert "stopped after" in result.diagnostics[-1].notes[-1]


def test_include_of_binary_file():
    result = compile_source('INCLUDE "b.robot"\n', "m.robot", loader=lambda p: b"\x00\x01")
    assert codes(result) == ["E002"]


def test_include_twice():
    files = {"lib.robot": "POS p = XYZPR(350, 0, 100, -90, 0)\n"}
    result = compile_text('INCLUDE "lib.robot"\nINCLUDE "lib.robot"\nMOVEJ p\n', files)
    assert codes(result) == ["E015"]
    assert result.diagnostics[0].secondary


def test_include_defines_positions_and_procs():
    files = {"sub/lib.robot": "POS p = XYZPR(350, 0, 100, -90, 0)\nINCLUDE \"more.robot\"\n",
             "sub/more.robot": "PROC go(t)\n  MOVES t\nEND\n"}
    result = compile_text('INCLUDE "sub/lib.robot"\nCALL go(p)\n', files)
    assert result.diagnostics == ()
    assert set(result.sources) == {"t.robot", "sub/lib.robot", "sub/more.robot"}
    move = result.program.instructions[0]
    assert move.origin.span.file == "sub/more.robot"
    assert move.origin.chain[0].span.file == "t.robot"


def test_syntax_error_in_included_file_is_reported_there():
    result = compile_text('INCLUDE "lib.robot"\n', {"lib.robot": "MOVEJ ,\n"})
    assert codes(result) == ["E001"]
    assert result.diagnostics[0].primary.span.file == "lib.robot"


def test_values_survive_conversion_exactly():
    program = compile_text("MOVES 350, 0, 100, 0, 90, 0\n").program
    assert program.instructions[0].target.position == (0.35, 0.0, 0.1)
    assert program.instructions[0].target.orientation.pitch == math.pi / 2


def test_a_position_whose_definition_is_an_error_is_not_also_never_used():
    """Audit: `POS bad = XYZPR(1, 2)` got E012 and a W010 "never used" on top of it."""
    codes = [d.code for d in compile_text("POS bad = XYZPR(350, 0, 50, -90)\nHOME\n").diagnostics]
    assert codes == ["E012"]
    codes = [d.code for d in compile_text("POS ok = XYZPR(350, 0, 50, -90, 0)\nHOME\n").diagnostics]
    assert codes == ["W010"]  # a good, unused definition still warns


def test_a_huge_but_finite_number_is_called_too_large_not_not_finite():
    """Audit: 1e12 read "too large or not finite" with the help "write a plain decimal"."""
    (diagnostic,) = compile_text("DELAY 1e12\n").diagnostics
    assert diagnostic.code == "E003" and diagnostic.message == "number 1e+12 is too large"
    assert diagnostic.primary.message == "beyond ±1e9" and "at most 1e9" in diagnostic.help
