"""Incremental parsing gives exactly the whole-file parse, edit after edit."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from lang.incremental import ParseCache, split
from lang.parser import parse
from lang.source import SourceFile

from test_lang_properties import programs

EDITS = st.sampled_from([
    ("insert", "MOVEJ c0\n"), ("insert", "# a comment\n"), ("insert", "\n"),
    ("insert", "REPEAT 2\n  HOME\nEND\n"), ("insert", "MOVEJ (\n"), ("insert", "END\n"),
    ("insert", "REPEAT 3\n"), ("delete", ""), ("append", "  "), ("append", "x"),
    ("insert", "POS c9 = OFFS(c0, 1, 2, 3)\n"), ("insert", "\r\n"), ("insert", "\f\n"),
])


def _apply(text: str, edit, where: int) -> str:
    lines = text.split("\n")
    k = where % (len(lines) + 1)
    kind, piece = edit
    if kind == "insert":
        return "\n".join(lines[:k]) + ("\n" if k else "") + piece + "\n".join(lines[k:])
    if kind == "delete" and k < len(lines):
        return "\n".join(lines[:k] + lines[k + 1:])
    if kind == "append" and k < len(lines):
        lines[k] += piece
        return "\n".join(lines)
    return text


@settings(max_examples=60)
@given(programs(), st.lists(st.tuples(EDITS, st.integers(0, 10_000)), min_size=1, max_size=6))
def test_incremental_parse_equals_the_whole_file_parse(text, edits):
    cache = ParseCache()
    for edit, where in [(None, 0)] + edits:
        if edit is not None:
            text = _apply(text, edit, where)
        source = SourceFile.from_text("t.robot", text)
        assert cache.parse(source) == parse(source), text


def test_split_keeps_blocks_whole_and_refuses_unbalanced_ones():
    text = "POS a = XYZPR(1, 2, 3, 4, 5)\nREPEAT 2\n  MOVEJ a\nEND\n# c\nHOME"
    assert [c[0] for c in split(text)] == ["POS a = XYZPR(1, 2, 3, 4, 5)\n",
                                           "REPEAT 2\n  MOVEJ a\nEND\n", "# c\n", "HOME"]
    assert [c[2] for c in split(text)] == [1, 2, 5, 6]
    assert split("REPEAT 2\nHOME\n") is None
    assert split("END\n") is None


def test_an_edit_reparses_only_its_chunk():
    import lang.incremental as incremental

    calls = []
    real = incremental.parse

    def counting(source):
        calls.append(source.text)
        return real(source)
    cache = ParseCache()
    text = "".join(f"MOVEJ {k}, 90, -90, -90, 0\n" for k in range(50))
    incremental.parse = counting
    try:
        cache.parse(SourceFile.from_text("t.robot", text))
        calls.clear()
        edited = text.replace("MOVEJ 7,", "MOVEJ 77,")
        module, _ = cache.parse(SourceFile.from_text("t.robot", edited))
    finally:
        incremental.parse = real
    assert calls == ["MOVEJ 77, 90, -90, -90, 0\n"]
    assert module == parse(SourceFile.from_text("t.robot", edited))[0]


def test_a_1000_deep_repeat_nest_parses_incrementally_like_the_whole_file():
    # Fuzzing found the editor's check give E999 (RecursionError while moving cached trees)
    # for nests of about 300 levels and more; deep chunks now take the whole-file parse.
    from kinematics import default_robot
    from runtime.motion.check import check_source

    text = "OPEN\n" + "REPEAT 2\n" * 1000 + "OPEN\n" + "END\n" * 1000
    cache = ParseCache()
    for version in (text, "CLOSE\n" + text):
        assert cache.parse(SourceFile.from_text("f", version))[0] is not None
    checked = check_source(text, "f", default_robot(), parser=ParseCache().parse)
    assert [d.code for d in checked.diagnostics] == ["E016"]
