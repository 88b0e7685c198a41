"""Property tests: valid programs compile clean and round-trip; any text returns diagnostics."""

from __future__ import annotations

import json
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from lang import ir
from lang.ir_json import program_from_json, program_to_json, program_to_source

from langtest_support import assert_spans_inside, compile_text

FEW = settings(max_examples=60)


def _number(low: float, high: float):
    return st.one_of(st.integers(int(math.ceil(low)), int(high)).map(str),
                     st.floats(low, high, allow_nan=False).map(lambda v: f"{v:.6g}"))


def _case(word: str):
    return st.sampled_from([word, word.lower(), word.capitalize()])


def _values(n: int, unit: str = ""):
    return st.lists(_number(-500, 500), min_size=n, max_size=n).map(
        lambda vs: ", ".join(v + unit for v in vs))


CART_DEFS = st.one_of(
    _values(5).map(lambda v: f"XYZPR({v})"),
    _values(6).map(lambda v: f"XYZRPY({v})"),
)


@st.composite
def programs(draw) -> str:
    """Positions c0.. (Cartesian) and j0.. (joints), then random statements using them."""
    lines = []
    n_cart = draw(st.integers(1, 3))
    for i in range(n_cart):
        lines.append(f"POS c{i} = {draw(CART_DEFS)}")
    lines.append(f"POS c{n_cart} = OFFS(c0, {draw(_values(3, ' mm'))})")
    lines.append(f"JPOS j0 = JOINTS({draw(_values(5, ' deg'))})")
    cart = [f"c{i}" for i in range(n_cart + 1)]
    statement = st.one_of(
        st.tuples(_case("MOVEJ"), _values(5)).map(" ".join),
        st.tuples(_case("MOVEJ"), st.sampled_from(cart + ["j0"])).map(" ".join),
        st.tuples(_case("MOVES"), _values(6)).map(" ".join),
        st.tuples(_case("MOVES"), st.sampled_from(cart),
                  st.sampled_from(["", " SPEED 20%", " SPEED 100 mm/s", " speed 0.2 m/s"])
                  ).map("".join if False else lambda t: f"{t[0]} {t[1]}{t[2]}"),
        st.tuples(st.sampled_from(cart), st.sampled_from(cart)).map(
            lambda t: f"MOVEC {t[0]} VIA OFFS({t[1]}, 0, 0, 10)"),
        st.tuples(_case("SPEED"), st.integers(1, 100).map(str),
                  st.sampled_from(["", "%", " %"])).map(lambda t: f"{t[0]} {t[1]}{t[2]}"),
        st.tuples(_case("DELAY"), _number(0, 10), st.sampled_from(["", " s", "ms"])).map(
            lambda t: f"{t[0]} {t[1]}{t[2]}"),
        st.sampled_from(["OPEN", "CLOSE", "HOME", "home SPEED 50", "# a comment", "",
                         "CALL go(c0, 2)"]),
    )
    body = draw(st.lists(statement, min_size=0, max_size=8))
    if draw(st.booleans()):
        inner = draw(st.lists(statement, min_size=1, max_size=3))
        body.append(f"REPEAT {draw(st.integers(1, 3))}")
        body.extend("  " + s for s in inner)
        body.append("END")
    lines.extend(body)
    lines.append("PROC go(t, n)\n  REPEAT n\n    MOVES OFFS(t, 0, 0, 5)\n  END\nEND")
    return "\n".join(lines) + "\n"


@FEW
@given(programs())
def test_valid_programs_compile_without_errors(text):
    result = compile_text(text)
    assert not [d for d in result.diagnostics if d.is_error], text
    assert result.program is not None


@FEW
@given(programs())
def test_ir_json_round_trip(text):
    program = compile_text(text).program
    document = json.loads(json.dumps(program_to_json(program)))
    assert program_from_json(document) == program


def _motion(instruction) -> tuple:
    """An instruction without its spans and names, floats kept."""
    def target(t):
        if isinstance(t, ir.JointTarget):
            return ("joints", t.joints)
        o = t.orientation
        return ("pose", t.position, type(o).__name__, tuple(vars(o).values()))
    fields = [type(instruction).__name__]
    for key in ("target", "via"):
        if hasattr(instruction, key):
            fields.append(target(getattr(instruction, key)))
    for key in ("speed", "fraction", "seconds", "close"):
        if hasattr(instruction, key):
            fields.append(getattr(instruction, key))
    return tuple(fields)


def _close(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
    if isinstance(a, ir.Speed) and isinstance(b, ir.Speed):
        return _close((a.fraction, a.linear), (b.fraction, b.linear))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_close(x, y) for x, y in zip(a, b))
    return a == b


@FEW
@given(programs())
def test_printed_ir_compiles_to_the_same_ir(text):
    program = compile_text(text).program
    again = compile_text(program_to_source(program), name="printed.robot")
    assert again.diagnostics == ()
    assert _close(tuple(map(_motion, again.program.instructions)),
                  tuple(map(_motion, program.instructions)))


@st.composite
def mutated(draw) -> str:
    text = draw(programs())
    for _ in range(draw(st.integers(1, 4))):
        if not text:
            break
        i = draw(st.integers(0, len(text) - 1))
        op = draw(st.sampled_from(["delete", "insert", "duplicate"]))
        if op == "delete":
            text = text[:i] + text[i + 1:]
        elif op == "insert":
            ch = draw(st.sampled_from(list(",()=-+%#;\n\t \"x9.eE") + ["٣", "\x00", "\ufeff"]))
            text = text[:i] + ch + text[i:]
        else:
            j = draw(st.integers(i, min(len(text), i + 12)))
            text = text[:j] + text[i:j] + text[j:]
    return text


@settings(max_examples=120)
@given(mutated())
def test_mutated_programs_never_raise(text):
    result = compile_text(text)
    assert not [d for d in result.diagnostics if d.code == "E999"], text
    assert_spans_inside(result)


@FEW
@given(st.text(max_size=200))
def test_random_text_never_raises(text):
    result = compile_text(text)
    assert not [d for d in result.diagnostics if d.code == "E999"], text
    assert_spans_inside(result)


@FEW
@given(st.lists(st.sampled_from(["MOVEJ", "MOVES", "MOVEC", "VIA", "REPEAT", "END", "PROC",
                                 "CALL", "POS", "p", "=", "(", ")", ",", "1", "-", "\n",
                                 "SPEED", "mm", "%", "XYZPR", "OFFS", "INCLUDE", '"x"']),
                max_size=40))
def test_random_token_soup_never_raises(tokens):
    result = compile_text(" ".join(tokens))
    assert not [d for d in result.diagnostics if d.code == "E999"]
    assert_spans_inside(result)
