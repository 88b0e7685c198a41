"""lang/lalr.py's driver gives exactly what Lark's own parser loop gives with the same builder:
the same AST (spans included) and the same syntax errors, on valid, mutated and random text."""

from __future__ import annotations

import copy

from hypothesis import given, settings
from hypothesis import strategies as st

from lang import parser
from lang.lalr import Reduction
from lang.source import SourceFile

from test_lang_properties import mutated, programs


def _lark_callbacks(file: str, plus: bool) -> dict:
    """Lark's own callbacks (child filters, Trees for inlined rules) rebound to a fresh builder:
    how the parser ran before lang/lalr.py."""
    lark = parser._lark()
    builder = parser._ToAst(parser._Context(file, plus))
    out = {}
    for rule, callback in lark.parser.parser.parser.callbacks.items():
        target = getattr(callback, "node_builder", callback)
        owner = getattr(target, "__self__", None)
        if owner is None or owner.__class__ is not parser._ToAst:
            out[rule] = callback
            continue
        rebound = getattr(builder, target.__name__)
        if target is callback:
            out[rule] = rebound
        else:
            wrapper = copy.copy(callback)
            wrapper.node_builder = rebound
            out[rule] = wrapper
    return out


def _lark_parse(source: SourceFile):
    """`parser.parse` driven by Lark's own parser state and callbacks instead of lang.lalr's."""
    from lark.parsers.lalr_parser_state import ParseConf, ParserState

    lark = parser._lark()
    tables = lark.parser.parser.parser.parse_table
    conf = ParseConf(tables, _lark_callbacks(source.name, "+" in source.text), "start")
    return parser._parse(lark, source, conf, ParserState)  # type: ignore[arg-type]


def _same(text: str) -> None:
    source = SourceFile.from_text("t.robot", text)
    assert repr(parser.parse(source)) == repr(_lark_parse(source))


@settings(max_examples=150, deadline=None)
@given(programs())
def test_valid_programs_parse_as_with_lark(text):
    _same(text)


@settings(max_examples=150, deadline=None)
@given(mutated())
def test_mutated_programs_parse_and_fail_as_with_lark(text):
    _same(text)


@settings(max_examples=100, deadline=None)
@given(st.text(alphabet="MOVEJSPDLAYXZRPOF()+-,*/=<>[]\n 0123456789.abc#\"", max_size=120))
def test_random_text_fails_as_with_lark(text):
    _same(text)


def test_every_construct_parses_as_with_lark():
    _same("# all of it\nSPEED 50\nPOS a = XYZPR(300, 0, +200, -90, 0)\nJPOS j = JOINTS(0, 90, -90, -90, 0)\n"
          "VAR n = 2 * (3 + -1) / 2\nINPUT part = IN[3]\nOUTPUT valve = OUT[1]\nTOOL 160 mm\n"
          "FRAME table = 400, 0, 50, 30\nPROC pick(p, q)\n  MOVEJ OFFS(p, 0, 0, 60) SPEED 20 ZONE 5 mm\n"
          "  MOVES p SPEED 30% ZONE FINE\n  MOVEC OFFS(p, 10, 10, 0) VIA OFFS(p, 5, 20, 0)\nEND\n"
          "PROC nothing()\n  HOME\nEND\nFOR i = 0 TO 4 STEP 2\n  IF i == 1 AND NOT n > 3 OR i < 0 THEN\n"
          "    CALL pick(a, a)\n  ELSEIF i >= 2 THEN\n    BREAK\n  ELSE\n    CONTINUE\n  END\nEND\n"
          "WHILE n < 3\n  n = n + 1\nEND\nREPEAT 2\n  OPEN\n  CLOSE\n  DELAY 0.5 s\nEND\n"
          "SET OUT[1] ON\nWAIT IN[3] ON TIMEOUT 5 s\nON TIMEOUT\n  HOME\nEND\nZONE 10 mm\n"
          "MOVEJ a IN table\nCALL nothing\nMOVEJ +1, +2, -3, 4, 5\n")
    _same("MOVEJ p\nMOVEJ (\nOPEN\nMOVE q\nREPEAT 3\n  HOME\n")  # errors, recovery, unclosed block


def test_inlined_rules_cost_no_call_and_unit_rules_pass_their_child_on():
    conf = parser._conf("u.robot", False)
    reductions = {id(s): s for row in conf.steps.values() for s in row.values() if isinstance(s, Reduction)}
    goals = {s.goal: s for s in reductions.values()}
    assert goals["_atom"].callback is None  # `_atom: number`: the children list as it is
    assert goals["_or"].callback is not None and goals["_or"].callback([["x"]]) == ["x"]


def test_every_rule_filters_its_children_as_lark_does():
    """Each rule's callback on made-up children: inlined children as lists (ours) or Trees
    (Lark's), builders that record what they were given; the same records, rule by rule."""
    from lark.tree import Tree

    from lang.lalr import list_callbacks

    def recorder(method):
        return lambda children: ("node", method.__name__, list(children))

    lark_callbacks = parser._lark().parser.parser.parser.callbacks
    ours = list_callbacks(lark_callbacks, recorder)
    theirs = {}
    for rule, callback in lark_callbacks.items():
        if hasattr(callback, "node_builder") and hasattr(callback.node_builder, "__self__"):
            wrapper = copy.copy(callback)
            wrapper.node_builder = recorder(callback.node_builder)
            theirs[rule] = wrapper
        elif hasattr(callback, "__self__"):
            theirs[rule] = recorder(callback)
        else:
            theirs[rule] = callback
    checked = 0
    for rule in lark_callbacks:
        inlined = [not s.is_term and s.name.startswith("_") for s in rule.expansion]
        for width in (0, 1, 3):  # inlined children with no, one or three values
            lark_children = [Tree(s.name, [f"{k}.{j}" for j in range(width)]) if inline else f"t{k}"
                             for k, (s, inline) in enumerate(zip(rule.expansion, inlined))]
            our_children = [list(c.children) if isinstance(c, Tree) else c for c in lark_children]
            expected = theirs[rule](lark_children)
            if isinstance(expected, Tree):  # an inlined rule: its children, which we give as a list
                assert rule.origin.name.startswith("_")
                expected = expected.children
            got = our_children if ours[rule] is None else ours[rule](our_children)
            assert got == expected, (rule, width)
            checked += 1
    assert checked == 3 * len(lark_callbacks) > 300
