"""The interpreter against the old expander (lang/resolver.py, kept as the oracle): on every
program the old language could write, the same trace and the same diagnostics."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from lang.compiler import _Includer
from lang.diagnostics import Diagnostic
from lang.interpret import execute
from lang.resolver import resolve
from lang.source import SourceFile
from test_lang_properties import mutated, programs


def _both(text: str):
    diagnostics: list[Diagnostic] = []
    sources: dict = {}
    body = _Includer(lambda p: b"", sources, diagnostics).expand(SourceFile.from_text("t.robot", text))
    if body is None:
        return None
    try:
        old_program, old = resolve(body, ("t.robot",))
    except AttributeError:  # new syntax (`1 -2` is a subtraction now): the oracle cannot say
        return None
    new = execute(body, ("t.robot",))
    return (old_program, old), (new.program, list(new.diagnostics))


@settings(max_examples=60, deadline=None)
@given(programs())
def test_interpreter_equals_the_expander_on_old_programs(text):
    pair = _both(text)
    if pair is None:
        return
    (old_program, old), (new_program, new) = pair
    assert new_program == old_program, text
    assert new == old, text


@settings(max_examples=60, deadline=None)
@given(mutated())
def test_interpreter_equals_the_expander_on_broken_old_programs(text):
    """Same diagnostics also for the mistakes (wrong units, counts, names) of old programs,
    as long as the old grammar parses them (a `-` between numbers is now a subtraction)."""
    pair = _both(text)
    if pair is None:
        return
    (old_program, old), (new_program, new) = pair
    if any(d.code == "E999" for d in old):
        return
    assert new_program == old_program, text
    assert [(d.code, d.primary.span, d.message) for d in new] == \
        [(d.code, d.primary.span, d.message) for d in old], text


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4))
def test_nested_for_is_the_expanded_repeat(n, m):
    """FOR i / FOR j with OFFS(i * 50, j * 60) runs the same moves as the hand-written grid."""
    header = "POS p = XYZPR(330, 20, 100, -90, 0)\n"
    loops = header + f"FOR i = 0 TO {n - 1}\n  FOR j = 0 TO {m - 1}\n" \
        "    MOVEJ OFFS(p, i * 50, j * 60, 0)\n  END\nEND\n"
    flat = header + "".join(f"MOVEJ OFFS(p, {i * 50}, {j * 60}, 0)\n"
                            for i in range(n) for j in range(m))
    a = _both(loops)[1][0]
    b = _both(flat)[1][0]
    assert [i.target.position for i in a.instructions] == \
        [i.target.position for i in b.instructions]
