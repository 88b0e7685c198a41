"""Issue 13's language: expressions with units, variables, FOR/WHILE/IF, BREAK/CONTINUE, ZONE,
FRAME/TOOL, I/O. Bad forms give one clear diagnostic at the span (never a traceback); edge
cases by name; random programs with the new constructs format, re-parse and incrementally
parse to the same tree and IR."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lang import ir
from lang.format import _shape, format_source
from lang.incremental import ParseCache
from lang.parser import parse
from lang.source import SourceFile
from langtest_support import compile_text

P = "POS p = XYZPR(330, 20, 100, -90, 0)\n"


def _trace(text: str) -> tuple[ir.Instruction, ...]:
    result = compile_text(text)
    assert result.program is not None, [d.message for d in result.diagnostics]
    return result.program.instructions


def _moves(text: str) -> list[tuple[float, ...]]:
    return [tuple(round(v * 1000, 6) for v in i.target.position) for i in _trace(text)
            if isinstance(i, (ir.MoveJ, ir.MoveS))]


def _errors(text: str) -> list[tuple[str, int, int]]:
    result = compile_text(text)
    return [(d.code, d.primary.span.line, d.primary.span.column) for d in result.diagnostics
            if d.is_error]


# --- values and expressions ---------------------------------------------------------------------

def test_precedence_parentheses_and_units():
    moves = _moves(P + "VAR h = 50 mm\nMOVEJ OFFS(p, 2 + 3 * 4, (2 + 3) * 4, h / 2 - 1 mm)\n")
    assert moves == [(344.0, 40.0, 124.0)]


def test_mixed_lengths_add_in_si_and_slots_convert():
    assert _moves(P + "MOVEJ OFFS(p, 0.01 m + 10 mm, 0, 0)\n") == [(350.0, 20.0, 100.0)]


def test_functions():
    text = P + ("MOVEJ OFFS(p, ABS(-5) + MIN(3, 1, 2) + MAX(1, 4), SQRT(16) + ROUND(2.5), "
                "ATAN2(1, 1) / 1 deg * 0 + SIN(90) * 10 + COS(0 deg))\n")
    assert _moves(text) == [(340.0, 27.0, 111.0)]


def test_comparisons_and_logic():
    text = P + "VAR n = 3\nIF n >= 3 AND NOT n == 4 OR n < 0 THEN\n  MOVEJ p\nELSE\n  HOME\nEND\n"
    assert [type(i).__name__ for i in _trace(text)] == ["MoveJ"]


@pytest.mark.parametrize("text, code, line, col", [
    ("VAR a = 10 mm + 5 deg\n", "E070", 1, 9),
    ("VAR a = 10 mm + 5\n", "E070", 1, 9),
    ("VAR a = 10 mm * 5 mm\n", "E070", 1, 9),
    ("VAR a = SQRT(4 mm)\n", "E070", 1, 9),
    ("VAR a = 1\nIF a THEN\nEND\n", "E071", 2, 4),
    ("IF NOT 3 THEN\nEND\n", "E071", 1, 8),
    ("x = 3\n", "E072", 1, 1),
    (P + "p = 3\n", "E072", 2, 1),
    ("VAR n = m + 1\nVAR m = 1\n", "E072", 1, 9),
    (P + "VAR p = 3\n", "E073", 2, 5),
    ("BREAK\n", "E075", 1, 1),
    ("PROC f\n  CONTINUE\nEND\nCALL f\n", "E075", 2, 3),
    ("FOR i = 0 TO 2\n  i = 5\nEND\n", "E078", 2, 3),
    ("FOR i = 0 TO 2 mm\nEND\n", "E070", 1, 1),
    ("VAR h = 1 mm\nh = 2 deg\n", "E070", 2, 5),
    ("ON TIMEOUT\nEND\n", "E080", 1, 1),
    ("WAIT IN[1] ON\nON TIMEOUT\nEND\n", "E080", 2, 1),
    ("MOVEJ 0, 90, -90, -90, 0 SPEED 5 SPEED 6\n", "E074", 1, 34),
    ("HOME ZONE 1 ZONE 2\n", "E074", 1, 13),
    ("ZONE -1\n", "E058", 1, 6),
    ("ZONE 10 deg\n", "E058", 1, 6),
    ("HOME ZONE 5 s\n", "E058", 1, 11),
    ("VAR z = -2 mm\nHOME ZONE z\n", "E058", 2, 11),
    ("SET IN[1] ON\n", "E079", 1, 5),
    ("WAIT OUT[1] ON\n", "E079", 1, 6),
    ("SET OUT[0] ON\n", "E079", 1, 9),
    ("SET OUT[1.5] ON\n", "E079", 1, 9),
    ("SET valve ON\n", "E010", 1, 5),
    ("INPUT a = OUT[1]\n", "E079", 1, 11),
    ("INPUT a = IN[1]\nINPUT a = IN[2]\n", "E079", 2, 7),
    ("FRAME t = 1, 2, 3\n", "E082", 1, 1),
    (P + "MOVEJ p IN nowhere\n", "E010", 2, 12),
    ("FRAME t = 0, 0, 0, 0\nHOME IN t\n", "E074", 2, 9),
    ("HOME\nTOOL 100 mm\n", "E081", 2, 1),
    ("TOOL 100 mm\nTOOL 90 mm\n", "E081", 2, 1),
    ("TOOL -5 mm\n", "E081", 1, 6),
    ("WAIT IN[1] ON TIMEOUT -1 s\n", "E051", 1, 23),
])
def test_bad_forms_are_one_diagnostic_at_the_span(text, code, line, col):
    found = _errors(text)
    assert found and found[0] == (code, line, col), found


@pytest.mark.parametrize("text, expected", [
    ("FOR i = 0 TO\nEND\n", "write e.g. `FOR i = 0 TO 2`"),
    ("IF 1 > 0\nEND\n", "write e.g. `IF n > 2 THEN`"),
    ("WAIT 2\n", "to pause for a time, write `DELAY 2`"),
    ("SET OUT[1]\n", "write e.g. `SET OUT[1] ON`"),
    ("ZONE\n", "write e.g. `ZONE 10 mm` or `ZONE FINE`"),
])
def test_syntax_errors_of_new_statements_say_how_to_write_them(text, expected):
    result = compile_text(text)
    assert [d.code for d in result.diagnostics] == ["E001"]
    assert expected in (result.diagnostics[0].help or "")


def test_unclosed_for_names_its_header():
    result = compile_text("FOR i = 0 TO 2\n  HOME\n")
    assert "FOR block is never closed" in result.diagnostics[0].message


def test_old_unknown_command_message_stays():
    result = compile_text("MOVE p\n")
    assert result.diagnostics[0].message == "unknown command `MOVE`"
    assert result.diagnostics[0].help == "did you mean `MOVEJ`?"


# --- control flow -------------------------------------------------------------------------------

def test_for_inclusive_bounds_negative_step_and_units():
    assert len(_moves(P + "FOR i = 0 TO 2\n  MOVEJ OFFS(p, i, 0, 0)\nEND\n")) == 3
    assert _moves(P + "FOR i = 2 TO 0 STEP -1\n  MOVEJ OFFS(p, i, 0, 0)\nEND\n") == \
        [(332.0, 20.0, 100.0), (331.0, 20.0, 100.0), (330.0, 20.0, 100.0)]
    assert _moves(P + "FOR z = 0 mm TO 0.02 m STEP 10 mm\n  MOVEJ OFFS(p, 0, 0, z)\nEND\n") == \
        [(330.0, 20.0, 100.0), (330.0, 20.0, 110.0), (330.0, 20.0, 120.0)]


def test_for_step_zero_is_an_error_at_run_time():
    assert _errors("FOR i = 0 TO 2 STEP 0\nEND\n")[0][0] == "E076"


def test_empty_range_runs_zero_times_with_a_warning():
    result = compile_text(P + "FOR i = 3 TO 0\n  MOVEJ p\nEND\nHOME\n")
    assert [d.code for d in result.diagnostics] == ["W070"]
    assert [type(i).__name__ for i in result.program.instructions] == ["Home"]


def test_break_and_continue():
    text = P + ("FOR i = 0 TO 9\n  IF i == 1 THEN\n    CONTINUE\n  END\n  IF i == 3 THEN\n"
                "    BREAK\n  END\n  MOVEJ OFFS(p, i, 0, 0)\nEND\n")
    assert [m[0] for m in _moves(text)] == [330.0, 332.0]


def test_while_with_a_counter_and_its_guard():
    assert len(_moves(P + "VAR n = 0\nWHILE n < 4\n  MOVEJ OFFS(p, n, 0, 0)\n  n = n + 1\nEND\n")) == 4
    result = compile_text("VAR n = 0\nWHILE n < 1\nEND\n")
    d = result.diagnostics[0]
    assert d.code == "E077" and d.primary.span.line == 2


def test_elseif_chain_takes_the_first_true_branch():
    text = P + ("VAR n = 2\nIF n == 1 THEN\n  HOME\nELSEIF n == 2 THEN\n  MOVEJ p\n"
                "ELSEIF n > 0 THEN\n  OPEN\nELSE\n  CLOSE\nEND\n")
    assert [type(i).__name__ for i in _trace(text)] == ["MoveJ"]


def test_proc_params_are_values_and_locals_are_local():
    text = P + ("VAR n = 1\nPROC f(k)\n  VAR local = k * 2\n  k = k + 100\n  n = n + local\nEND\n"
                "VAR a = 5\nCALL f(a)\nMOVEJ OFFS(p, a, n, 0)\n")
    assert _moves(text) == [(335.0, 31.0, 100.0)]


def test_run_time_error_carries_the_loop_chain():
    result = compile_text("FOR i = 0 TO 3\n  VAR q = 10 / (2 - i)\nEND\n")
    d = result.diagnostics[0]
    assert d.code == "E054" and d.primary.span.line == 2
    assert d.chain[0].name == "FOR i = 2" and d.chain[0].iteration == 3
    from lang.render import render
    assert "in pass i = 2 of FOR at t.robot:1:1" in render(result.diagnostics, result.sources)


def test_sqrt_of_a_negative_is_e055():
    assert _errors("VAR a = SQRT(0 - 4)\n") == [("E055", 1, 14)]


def test_division_by_zero_is_e054():
    assert _errors("VAR z = 0\nVAR a = 1 / z\n") == [("E054", 2, 13)]


@pytest.mark.parametrize("text", [
    "VAR a = 1e308 * 10\n",
    "VAR a = 1e200 * 1e200\n",
])
def test_overflow_is_not_finite(text):
    assert _errors(text)[0][0] == "E003"


def test_nan_is_not_a_name():
    assert _errors("VAR a = nan\n")[0][0] == "E003"


def test_huge_offsets_are_reported_not_raised():
    result = compile_text(P + "MOVEJ OFFS(p, 1e8 * 100, 0, 0)\n")
    assert any(d.is_error for d in result.diagnostics)


def test_deep_nesting_of_new_blocks_is_e016_not_a_crash():
    depth = 150
    text = "".join("  " * k + "IF 1 > 0 THEN\n" for k in range(depth)) + \
        "".join("  " * k + "END\n" for k in reversed(range(depth)))
    assert _errors(text)[0][0] == "E016"


def test_deep_expression_is_not_a_crash():
    text = "VAR a = " + "(" * 200 + "1" + ")" * 200 + "\n" + "VAR b = " + " + ".join(["1"] * 2000) + "\n"
    result = compile_text(text)
    assert [(d.code, d.primary.span.line) for d in result.diagnostics] == [("E016", 2)]
    cache = ParseCache()
    source = SourceFile.from_text("t.robot", text)
    assert _shape(cache.parse(source)[0]) == _shape(parse(source)[0])


@pytest.mark.parametrize("header", ["FOR i = 1 TO 2000000", "FOR i = 0 TO 1e300 STEP 1e-300",
                                    "FOR i = 0 TO 1e9 STEP 1e-9", "FOR i = 1e308 TO -1e308 STEP -1"])
def test_a_big_loop_is_refused_as_too_many_steps(header):
    result = compile_text(header + "\n  OPEN\nEND\n")
    assert [d.code for d in result.diagnostics] == ["E016"]


# --- zones, frames, tool -----------------------------------------------------------------------

def test_zone_statement_and_options():
    text = P + ("MOVEJ p\nZONE 10 mm\nMOVEJ p\nMOVES p ZONE FINE SPEED 20%\n"
                "MOVES p SPEED 20% ZONE 0.02 m\nHOME ZONE 5\nZONE FINE\nHOME\n")
    zones = [i.zone for i in _trace(text) if hasattr(i, "zone")]
    assert zones == [0.0, 0.01, 0.0, 0.02, 0.005, 0.0]


def test_zone_from_a_variable():
    text = P + "VAR r = 3 mm\nFOR k = 1 TO 2\n  MOVEJ p ZONE r * k\nEND\n"
    assert [i.zone for i in _trace(text)] == [0.003, 0.006]


def test_frame_moves_targets_and_yaw():
    text = ("FRAME t = 100, 50, 10, 90\n"
            "MOVES XYZPR(200, 0, 100, -90, 0) IN t\nMOVEJ XYZRPY(0, 10, 0, 0, 0, 0) IN t\n")
    a, b = _trace(text)
    assert [round(v * 1000, 6) for v in a.target.position] == [100.0, 250.0, 110.0]
    assert a.target.orientation == ir.PitchRoll(-math.pi / 2, 0.0)
    assert [round(v * 1000, 6) for v in b.target.position] == [90.0, 50.0, 10.0]
    assert math.isclose(b.target.orientation.yaw, math.pi / 2)


# --- I/O ----------------------------------------------------------------------------------------

def test_outputs_and_waits_in_the_trace_with_no_inputs():
    text = "OUTPUT valve = OUT[2]\nINPUT part = IN[3]\nSET valve ON\nWAIT part ON TIMEOUT 5 s\n" \
           "SET OUT[1] OFF\n"
    trace = _trace(text)
    assert trace[0] == ir.SetOutput(2, True, trace[0].origin, "valve")
    wait = trace[1]
    assert isinstance(wait, ir.WaitInput) and (wait.channel, wait.on, wait.timeout) == (3, True, 5.0)
    assert wait.outcome == "assumed" and wait.seconds == 0.0
    assert trace[2].channel == 1 and not trace[2].on


def test_if_on_an_input_reads_off_without_a_source():
    text = P + "INPUT part = IN[3]\nIF part THEN\n  MOVEJ p\nELSE\n  HOME\nEND\nIF IN[1] THEN\nEND\n"
    assert [type(i).__name__ for i in _trace(text)] == ["Home"]


def _oracle(reads, waits):
    from lang.interpret import Offline

    class Scripted(Offline):
        def read(self, channel, span, emitted):
            return reads.pop(0)

        def wait(self, channel, on, timeout, span, emitted):
            return waits.pop(0)
    return Scripted()


def _run(text, reads=(), waits=()):
    from lang.compiler import _Includer
    from lang.interpret import execute

    body = _Includer(lambda p: b"", {}, []).expand(SourceFile.from_text("t.robot", text))
    return execute(body, ("t.robot",), oracle=_oracle(list(reads), list(waits)))


@pytest.mark.parametrize("prefix", ["", "  DELAY 0.1\n"])
def test_a_wait_with_its_handler_nested_in_an_on_timeout_block(prefix):
    """ON TIMEOUT folds onto its WAIT inside an ON TIMEOUT body too (it was E080 there)."""
    text = ("WAIT IN[3] ON TIMEOUT 1 s\nON TIMEOUT\n" + prefix +
            "  WAIT IN[1] ON TIMEOUT 1 s\n  ON TIMEOUT\n    DELAY 0.5\n  END\nEND\nHOME\n")
    assert _errors(text) == []
    run = _run(text, waits=[("timeout", 1.0), ("timeout", 1.0)])
    assert [type(i).__name__ for i in run.program.instructions][-2:] == ["Delay", "Home"]
    assert run.program.instructions[-2].seconds == 0.5  # the inner handler ran


def test_timeout_without_handler_is_e056_at_the_wait():
    run = _run("WAIT IN[3] ON TIMEOUT 2 s\nHOME\n", waits=[("timeout", 2.0)])
    assert run.program is None
    d = run.diagnostics[0]
    assert d.code == "E056" and d.primary.span.line == 1


def test_timeout_handler_runs_and_the_program_goes_on():
    run = _run("WAIT IN[3] ON TIMEOUT 2 s\nON TIMEOUT\n  SET OUT[1] ON\nEND\nHOME\n",
               waits=[("timeout", 2.0)])
    kinds = [type(i).__name__ for i in run.program.instructions]
    assert kinds == ["WaitInput", "SetOutput", "Home"]
    assert run.program.instructions[0].outcome == "timeout"
    assert run.program.instructions[0].seconds == 2.0


def test_polling_loop_ends_when_the_input_comes():
    run = _run("VAR n = 0\nWHILE NOT IN[2]\n  n = n + 1\n  DELAY 0.1\nEND\n",
               reads=[False, False, True])
    assert [type(i).__name__ for i in run.program.instructions] == ["Delay", "Delay"]


# --- properties: format, re-parse, incremental --------------------------------------------------

_EXPR = st.sampled_from(["i * 50", "(j + 1) * -60", "n", "MAX(i, 2) - 1", "ABS(-3) / 2",
                         "10 mm * i", "0"])
_COND = st.sampled_from(["i > 1", "NOT n == 2", "IN[2] AND i <= 1", "part OR n <> 3", "(i < 2)"])


@st.composite
def new_programs(draw) -> str:
    lines = ["POS p = XYZPR(330, 20, 100, -90, 0)", "INPUT part = IN[3]",
             "OUTPUT valve = OUT[1]", "FRAME t = 10, 0, 0, 5", "VAR n = 0"]
    statement = st.one_of(
        _EXPR.map(lambda e: f"MOVEJ OFFS(p, {e}, 0, 0)"),
        st.tuples(_EXPR, st.sampled_from(["", " ZONE 5 mm", " SPEED 20% ZONE FINE",
                                          " ZONE 1 SPEED 50 mm/s", " IN t"])).map(
            lambda t: f"MOVES OFFS(p, 0, {t[0]}, 0){t[1]}"),
        st.sampled_from(["n = n + 1", "SET valve ON", "SET OUT[2] OFF", "ZONE 10 mm",
                         "ZONE FINE", "WAIT part ON TIMEOUT 2 s", "HOME ZONE 3",
                         # a handler with a handled WAIT inside it (one statement of 7 lines)
                         "WAIT IN[1] ON TIMEOUT 1 s\nON TIMEOUT\n  SET valve OFF\n"
                         "  WAIT part OFF TIMEOUT 1 s\n  ON TIMEOUT\n    n = n + 1\n  END\nEND"]),
    ).map(lambda s: s.split("\n"))
    body = draw(st.lists(statement, min_size=1, max_size=4))
    kind = draw(st.sampled_from(["for", "if", "while"]))
    lines.append("FOR i = 0 TO 2")
    lines.append("  FOR j = 0 TO 1 STEP 1")
    if kind == "if":
        lines.append(f"    IF {draw(_COND)} THEN")
        lines += ["      " + s for block in body for s in block]
        lines.append(f"    ELSEIF {draw(_COND)} THEN")
        lines.append("      CONTINUE")
        lines.append("    ELSE")
        lines.append("      BREAK")
        lines.append("    END")
    elif kind == "while":
        lines.append("    WHILE n < 2")
        lines += ["      " + s for block in body for s in block]
        lines.append("      n = n + 1")
        lines.append("    END")
    else:
        lines += ["    " + s for block in body for s in block]
    lines += ["  END", "END"]
    text = "\n".join(lines) + "\n"
    if draw(st.booleans()):  # messy spacing and case: what the formatter must undo
        text = text.replace(" = ", "=").replace("FOR", "for").replace("  ", "\t")
    return text


@settings(max_examples=40, deadline=None)
@given(new_programs())
def test_new_programs_format_reparse_and_compile_to_the_same_ir(text):
    first = compile_text(text)
    formatted = format_source(text, "t.robot")
    assert formatted.text is not None, formatted.diagnostics
    assert format_source(formatted.text, "t.robot").text == formatted.text  # idempotent
    again = compile_text(formatted.text)
    assert [d.code for d in again.diagnostics] == [d.code for d in first.diagnostics]
    if first.program is not None:
        assert [(type(a).__name__, getattr(a, "target", None) and a.target.position,
                 getattr(a, "zone", None)) for a in first.program.instructions] == \
            [(type(a).__name__, getattr(a, "target", None) and a.target.position,
              getattr(a, "zone", None)) for a in again.program.instructions]


@settings(max_examples=30, deadline=None)
@given(new_programs(), st.integers(0, 3))
def test_incremental_parse_equals_a_whole_parse_on_new_blocks(text, cut):
    cache = ParseCache()
    extra = "WAIT IN[1] ON TIMEOUT 1 s\nON TIMEOUT\n  HOME\nEND\n"
    for version in (text, text + extra, extra + text[cut:] if cut else text):
        source = SourceFile.from_text("t.robot", version)
        whole, whole_d = parse(source)
        inc, inc_d = cache.parse(source)
        assert whole_d == inc_d
        if whole is not None:
            assert inc == whole
            assert _shape(inc) == _shape(whole)


@st.composite
def broken_new_programs(draw) -> str:
    """New-construct programs with a token dropped, doubled or swapped: any text gets
    diagnostics, never an internal error."""
    words = draw(new_programs()).replace("\n", " \n ").split(" ")
    for _ in range(draw(st.integers(1, 3))):
        i = draw(st.integers(0, len(words) - 1))
        how = draw(st.sampled_from(["drop", "double", "swap", "junk"]))
        if how == "drop":
            del words[i]
        elif how == "double":
            words.insert(i, words[i])
        elif how == "swap" and i + 1 < len(words):
            words[i], words[i + 1] = words[i + 1], words[i]
        else:
            words[i] = draw(st.sampled_from(["0", "-", "*", "(", "]", "END", "ON", "IN[0]",
                                             "1e999", "mm", "TO", "THEN", "NOT", "/ 0"]))
    return " ".join(words).replace(" \n ", "\n")


@settings(max_examples=80, deadline=None)
@given(broken_new_programs())
def test_broken_new_programs_never_raise(text):
    result = compile_text(text)
    assert not [d for d in result.diagnostics if d.code == "E999"], (text, result.diagnostics)
    formatted = format_source(text, "t.robot")
    assert not [d for d in formatted.diagnostics if d.code == "E999"], text


def test_emit_ir_code_has_the_control_flow_and_folds_constants():
    from lang.code import code_to_json, fold

    module, _ = parse(SourceFile.from_text("t.robot", P + "FOR i = 0 TO 2\n  MOVEJ OFFS(p, i * 50, "
                                                     "2 * 25 mm, 0)\nEND\n"))
    code = code_to_json(module.body)
    loop = code["main"][1]
    assert loop["node"] == "for" and loop["var"] == "i" and loop["line"] == 2
    args = loop["body"][0]["target"]["values"][0]["args"]
    assert args[1]["node"] == "binop" and args[1]["op"] == "*"  # i * 50 needs the loop
    assert args[2] == {"const": 50.0, "unit": "mm"}  # folded
    assert fold(parse(SourceFile.from_text("t", "VAR a = 1 / 0\n"))[0].body[0].value) is None


def test_a_branch_no_story_takes_is_noted_not_skipped():
    result = compile_text("VAR n = 3\nIF n > 5 THEN\n  HOME\nELSEIF n == 3 THEN\n  OPEN\n"
                          "ELSE\n  CLOSE\nEND\n")
    assert [(d.code, d.primary.span.line) for d in result.diagnostics] == [("I071", 2),
                                                                        ("I071", 6)]
    both = compile_text("IF IN[1] THEN\n  OPEN\nELSE\n  CLOSE\nEND\n")  # each story takes one
    assert not both.diagnostics


_ATOMS = st.sampled_from(["0", "1", "-1", "1e308", "1e-308", "2 mm", "3 m", "90 deg", "1 rad",
                          "5 s", "20%", "10 mm/s", "n", "p", "j", "IN[1]", "OUT[2]", "(1 > 2)",
                          "k"])
_ANY_EXPR = st.recursive(_ATOMS, lambda inner: st.one_of(
    st.tuples(inner, st.sampled_from(["+", "-", "*", "/", "==", "<>", "<", ">=", "AND", "OR"]),
              inner).map(" ".join),
    inner.map(lambda e: f"NOT {e}"), inner.map(lambda e: f"-({e})"),
    st.tuples(st.sampled_from(["ABS", "MIN", "MAX", "SQRT", "SIN", "COS", "ATAN2", "ROUND",
                               "OFFS", "XYZPR", "JOINTS"]),
              st.lists(inner, max_size=5)).map(lambda t: f"{t[0]}({', '.join(t[1])})")),
    max_leaves=8)
_SLOTS = ["VAR x = {e}", "n = {e}", "IF {e} THEN\n  OPEN\nEND", "MOVEJ {e}", "MOVES {e} ZONE {e}",
          "MOVEC {e} VIA {e}", "ZONE {e}", "FOR i = {e} TO {e}\nEND", "WHILE {e}\n  BREAK\nEND",
          "SET OUT[{e}] ON", "WAIT IN[1] ON TIMEOUT {e}\nON TIMEOUT\nEND", "DELAY {e}",
          "SPEED {e}", "REPEAT {e}\nEND", "MOVEJ p SPEED {e}", "CALL g({e})", "POS q = {e}"]


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(_SLOTS), _ANY_EXPR, _ANY_EXPR), min_size=1,
                max_size=3))
def test_any_expression_in_any_slot_gives_diagnostics_not_a_crash(parts):
    body = "\n".join(slot.replace("{e}", a, 1).replace("{e}", b) for slot, a, b in parts)
    text = ("POS p = XYZPR(300, 0, 200, -90, 0)\nJPOS j = JOINTS(0, 90, -90, -90, 0)\nVAR n = 1\n"
            "PROC g(k)\n  MOVEJ OFFS(p, 0, 0, k)\n  IF k THEN\n  END\nEND\n" + body + "\n")
    result = compile_text(text)
    assert not [d for d in result.diagnostics if d.code == "E999"], text


def test_a_missing_comma_before_a_negative_number_is_pointed_out():
    result = compile_text("MOVEJ 0, 90 -90, -90, 0\n")
    assert [(d.code, d.primary.span.column) for d in result.diagnostics] == \
        [("E012", 7), ("W071", 13)]  # in source order
    assert not compile_text("VAR a = 90 - 90\nVAR b = 90-90\nVAR c = -90\n").diagnostics
