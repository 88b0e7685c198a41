"""The shape of the fast parser: spans taken from tokens, one shared parser, thread safety.

The parser builds the AST during the LALR parse (an embedded transformer, no parse tree and no
propagate_positions) and takes every span's line and column from Lark's tokens instead of
SourceFile.span. These tests pin that the two agree everywhere (CRLF, tabs, multi-line blocks),
that each node still spans what it did, and that the shared parser is safe to use from threads.
No test here measures time.
"""

from __future__ import annotations

import dataclasses
import threading

import pytest

from lang import ast, parser
from lang.source import Span, SourceFile, fast_constructor, make_span

TEXTS = {
    "plain": "SPEED 50\nPOS p = XYZPR(300, 0, 200, -90, 0)\nMOVEJ p\n"
             "MOVES OFFS(p, 0, 0, 5) SPEED 30%\n",
    "crlf": "POS p = XYZPR(300, 0, 200, -90, 0)\r\nREPEAT 2\r\n  MOVEJ p\r\n  DELAY 1 s\r\nEND\r\n",
    "tabs": "\tPOS p = XYZPR(\t300,\t0, 200, -90, 0)\t# note\n\tMOVEJ\tp\n",
    "signs": "MOVEJ +1, -2, + 3, -4, +5\nMOVES +XYZPR(1, 2, +3, -4, 5) SPEED +50%\n"
             "REPEAT +3\nOPEN\nEND\n",
    "blocks": "PROC pick(a, b)\n  MOVEJ a\n  REPEAT 2\n    CLOSE\n  END\nEND\nPROC none()\nEND\n"
              "PROC bare\nEND\nCALL pick(1, +2)\nCALL none()\nCALL bare\nHOME\nHOME SPEED 5\n",
    "misc": "JPOS j = JOINTS(0, 90 deg, -1.5 rad, 0, 0)\nMOVEC a VIA -b SPEED 10 mm/s\n"
            "INCLUDE \"lib.robot\"\nDELAY 5ms\nSPEED 10\u00b0\nMOVEJ XYZPR()\n",
    "no final newline": "REPEAT 2\n\tMOVEJ q\nEND",
    "unicode": "# \u00e9\u00e8 \u4e2d\u6587\n  MOVEJ 1\u00b0, 2, 3, 4, 5  ; \u00e9\n"
               "POS pe = XYZPR(1, 2, 3, 4, 5)\n",
}


def _spans(node):
    """Every Span in an AST, depth first."""
    stack = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, Span):
            yield item
        elif isinstance(item, tuple):
            stack.extend(item)
        elif dataclasses.is_dataclass(item):
            stack.extend(getattr(item, f.name) for f in dataclasses.fields(item))


def _parse(name: str, text: str):
    source = SourceFile.from_text(name, text)
    module, diagnostics = parser.parse(source)
    assert diagnostics == [], diagnostics
    return source, module


@pytest.mark.parametrize("key", sorted(TEXTS))
def test_token_spans_agree_with_source_file(key):
    source, module = _parse(f"{key}.robot", TEXTS[key])
    spans = list(_spans(module))
    assert spans
    for span in spans:
        assert span == source.span(span.start, span.end), (span, source.text[span.start:span.end])


def _text(source: SourceFile, span: Span) -> str:
    return source.text[span.start:span.end]


def test_nodes_span_from_first_to_last_token():
    text = TEXTS["signs"] + TEXTS["blocks"] + "MOVEJ XYZPR(1, 2, 3, 4, 5)\n"
    source, module = _parse("t.robot", text)
    movej, moves, repeat, pick, none, bare, call, call_none, call_bare, home, home_speed, last = \
        module.body
    assert _text(source, movej.target.span) == "+1, -2, + 3, -4, +5"
    assert _text(source, movej.target.values[1].span) == "-2"
    assert _text(source, movej.target.values[2].span) == "3"
    assert _text(source, moves.target.span) == "+XYZPR(1, 2, +3, -4, 5)"
    assert _text(source, moves.target.values[0].span) == "XYZPR(1, 2, +3, -4, 5)"
    assert _text(source, moves.span) == "MOVES +XYZPR(1, 2, +3, -4, 5) SPEED +50%"
    assert _text(source, moves.speed.span) == "50%"
    assert _text(source, repeat.header) == "REPEAT +3"
    assert _text(source, repeat.span) == "REPEAT +3\nOPEN\nEND"
    assert (repeat.span.line, repeat.span.end_line, repeat.span.end_column) == (3, 5, 4)
    assert _text(source, pick.header) == "PROC pick(a, b)"
    assert [p.name for p in pick.params] == ["a", "b"]
    assert _text(source, none.header) == "PROC none()" and none.params == ()
    assert _text(source, bare.header) == "PROC bare"
    assert _text(source, call.span) == "CALL pick(1, +2)"
    assert [_text(source, a.span) for a in call.args] == ["1", "2"]
    assert _text(source, call_none.span) == "CALL none()" and call_none.args == ()
    assert _text(source, call_bare.span) == "CALL bare"
    assert _text(source, home.span) == "HOME"
    assert _text(source, home_speed.span) == "HOME SPEED 5"
    assert _text(source, last.target.span) == "XYZPR(1, 2, 3, 4, 5)"
    assert last.target.span is last.target.values[0].span  # one value: the span is shared


def test_units_and_numbers():
    source, module = _parse("u.robot", "DELAY 5 ms\nSPEED 10\u00b0\n")
    delay, speed = module.body
    assert (delay.value.text, delay.value.unit, _text(source, delay.value.span)) == \
        ("5", "ms", "5 ms")
    assert speed.value.unit == "deg"


def test_nodes_are_ordinary_frozen_dataclasses():
    _, module = _parse("f.robot", "MOVEJ 1, 2, 3, 4, 5\n")
    move = module.body[0]
    assert type(move) is ast.MoveJ and dataclasses.is_dataclass(move)
    with pytest.raises(dataclasses.FrozenInstanceError):
        move.speed = None  # type: ignore[misc]
    span = move.span
    assert span == Span(span.file, span.start, span.end, span.line, span.column, span.end_line,
                        span.end_column)
    assert hash(span) == hash(dataclasses.replace(span))
    assert span.to_json()["end_column"] == 20


def test_fast_constructor_matches_the_dataclass_constructor():
    made = make_span("f", 1, 2, 3, 4, 5, 6)
    normal = Span("f", 1, 2, 3, 4, 5, 6)
    assert made == normal and hash(made) == hash(normal) and repr(made) == repr(normal)
    name = fast_constructor(ast.Name)("x", made)
    assert name == ast.Name("x", normal)
    with pytest.raises(dataclasses.FrozenInstanceError):
        made.line = 9  # type: ignore[misc]

    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        a: int

    with pytest.raises(TypeError):
        fast_constructor(NoSlots)


def test_one_parser_per_process_with_embedded_transformer():
    lark = parser._lark()
    assert parser._lark() is lark
    assert not lark.options.propagate_positions


def _builders(conf) -> dict:
    """The _ToAst objects the compiled steps' callbacks call (bound directly or in a closure)."""
    from lang.lalr import Reduction

    found = {}
    for row in conf.steps.values():
        for step in row.values():
            if not isinstance(step, Reduction) or step.callback is None:
                continue
            cells = [c.cell_contents for c in getattr(step.callback, "__closure__", None) or ()]
            for f in [step.callback] + cells:
                owner = getattr(f, "__self__", None)
                if owner.__class__ is parser._ToAst:
                    found[id(owner)] = owner
    return found


def test_each_parse_builds_its_tree_with_its_own_immutable_callbacks():
    """Issue 12: no transformer is shared and mutated under a lock. The callbacks of a parse
    are bound to a frozen context for its file name; the shared parser's own are never used."""
    import dataclasses as dc

    a = parser._conf("a.robot", True)
    b = parser._conf("b.robot", True)
    assert a is not b and a.steps is not b.steps
    owners = _builders(a)
    assert len(owners) == 1  # one builder object for the whole parse
    builder = next(iter(owners.values()))
    assert builder.file == "a.robot"
    assert not hasattr(builder, "lock")
    prototype = parser._lark().parser.parser.parser.callbacks
    assert all(id(getattr(c, "node_builder", c).__self__) not in owners for c in prototype.values()
               if hasattr(getattr(c, "node_builder", c), "__self__"))
    with pytest.raises(dc.FrozenInstanceError):
        parser._Context("x", True).file = "y"  # type: ignore[misc]
    module, _ = parser.parse(SourceFile.from_text("b.robot", "MOVEJ 1, 2, 3, 4, 5\n"))
    assert module is not None and module.body[0].span.file == "b.robot"


def test_parses_from_threads_keep_their_own_file_names():
    texts = {f"file{i}.robot": f"POS p{i} = XYZPR({i}, 0, 0, 0, 0)\n" * (20 + i) + "MOVEJ 1, 2\n"
             for i in range(8)}
    results: dict[str, object] = {}
    barrier = threading.Barrier(len(texts))

    def work(name: str, text: str) -> None:
        barrier.wait()
        for _ in range(5):
            results[name] = parser.parse(SourceFile.from_text(name, text))

    threads = [threading.Thread(target=work, args=item) for item in texts.items()]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for name, (module, diagnostics) in results.items():
        assert diagnostics == [] and module.file == name
        assert {span.file for span in _spans(module)} == {name}


def test_syntax_errors_after_a_good_parse_still_recover():
    # The embedded transformer runs while the parser reduces, also on text that later fails.
    source = SourceFile.from_text("bad.robot", "MOVEJ p\nMOVEJ (\nOPEN\nMOVE q\n")
    module, diagnostics = parser.parse(source)
    assert module is None
    assert [(d.code, d.primary.span.line) for d in diagnostics] == [("E001", 2), ("E001", 4)]
