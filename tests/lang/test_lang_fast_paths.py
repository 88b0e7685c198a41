"""The language's fast paths (issue 17) give exactly what the plain code gives.

lang/construct.py's constructors against the classes' own; the parser's straight-line child
filters against the loop they replace; stepping over spaces against lexing them; the walks
that skip statements holding no blocks against full walks; and the type check's passes over a
program, which must not grow with its number of variables (a scan per variable made it
quadratic). tests/lang/test_lalr.py holds the whole parse (reduction runs included) to Lark's,
and tests/lang/dump_outputs.py compares every output of two trees. No test here measures time.
"""

from __future__ import annotations

import dataclasses
import pickle

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lang import ast, ir, lalr, parser, resolver, structure, types
from lang.compiler import compile_source
from lang.construct import dict_constructor
from lang.interpret import Bool
from lang.lexer import LexerSpec, skip_space
from lang.source import SourceFile, Span

SPAN = Span("f.robot", 3, 9, 1, 4, 1, 10)
OTHER = Span("f.robot", 12, 15, 2, 1, 2, 4)

#: (class, arguments) for every class the interpreter makes with dict_constructor
SAMPLES = [
    (ir.Origin, (SPAN, (ir.Frame("loop", "REPEAT", OTHER, 2),))),
    (ir.Origin, (SPAN,)),
    (ir.Frame, ("call", "pick", SPAN)),
    (ir.PoseTarget, ((0.3, 0.0, 0.2), ir.PitchRoll(-1.5, 0.0), SPAN, "p", OTHER)),
    (ir.PoseTarget, ((0.3, 0.0, 0.2), ir.RPY(0.1, 0.2, 0.3), SPAN)),
    (ir.JointTarget, ((0.0, 1.0, -1.0, 0.5, 0.0), SPAN, None, None)),
    (ir.RPY, (0.1, 0.2, 0.3)),
    (ir.PitchRoll, (-1.5, 0.25)),
    (ir.Speed, ()),
    (ir.MoveJ, (ir.JointTarget((0.0,) * 5, SPAN), ir.Origin(SPAN), ir.Speed(fraction=0.5), 0.01)),
    (ir.MoveS, (ir.PoseTarget((0.3, 0.0, 0.2), ir.PitchRoll(-1.5, 0.0), SPAN), ir.Origin(SPAN))),
    (ir.MoveC, (ir.PoseTarget((0.3, 0.0, 0.2), ir.PitchRoll(-1.5, 0.0), SPAN),
                ir.PoseTarget((0.3, 0.1, 0.2), ir.PitchRoll(-1.5, 0.0), OTHER), ir.Origin(SPAN),
                None, 0.0)),
    (ir.Home, (ir.Origin(SPAN), ir.Speed(linear=0.1))),
    (ir.SetSpeed, (0.5, ir.Origin(SPAN))),
    (ir.Delay, (1.5, ir.Origin(SPAN))),
    (ir.Grip, (True, ir.Origin(SPAN))),
    (ir.SetOutput, (3, True, ir.Origin(SPAN), "valve")),
    (ir.WaitInput, (2, False, 5.0, ir.Origin(SPAN), None, 0.0, "assumed")),
    (resolver.Num, (12.5, "mm", SPAN)),
    (resolver.Cart, (ir.PoseTarget((0.3, 0.0, 0.2), ir.PitchRoll(-1.5, 0.0), SPAN),)),
    (resolver.Joints, (ir.JointTarget((0.0,) * 5, SPAN),)),
    (Bool, (True, SPAN)),
]


@pytest.mark.parametrize("cls, args", SAMPLES, ids=lambda x: getattr(x, "__qualname__", ""))
def test_dict_constructor_makes_the_same_object(cls, args):
    expected = cls(*args)
    made = dict_constructor(cls)(*args)
    assert type(made) is cls
    assert made == expected and hash(made) == hash(expected) and repr(made) == repr(expected)
    assert vars(made) == vars(expected) and list(vars(made)) == list(vars(expected))
    assert pickle.loads(pickle.dumps(made)) == expected
    assert dataclasses.replace(made) == expected
    if dataclasses.fields(cls):
        name = dataclasses.fields(cls)[0].name
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(made, name, None)


def test_dict_constructor_takes_keywords_and_defaults_as_the_class_does():
    make = dict_constructor(ir.Speed)
    assert make(linear=0.2) == ir.Speed(linear=0.2) and make() == ir.Speed()
    with pytest.raises(TypeError):
        make(0.1, 0.2, 0.3)


def test_dict_constructor_refuses_what_it_cannot_stand_in_for():
    @dataclasses.dataclass(frozen=True)
    class WithPostInit:
        x: int

        def __post_init__(self) -> None:
            pass

    @dataclasses.dataclass(frozen=True)
    class WithFactory:
        x: list = dataclasses.field(default_factory=list)

    for cls in (Span, WithPostInit, WithFactory, int):
        with pytest.raises(TypeError):
            dict_constructor(cls)


def _loop_filter(include, append_none, builder):
    """The child filter as a loop: what lalr._straight_filter's code must do."""
    def filtered(children):
        out = []
        for i, expand, add_none in include:
            if add_none:
                out += [None] * add_none
            if expand:
                if out:
                    out += children[i]
                else:
                    out = children[i]
            else:
                out.append(children[i])
        if append_none:
            out += [None] * append_none
        return out if builder is None else builder(out)
    return filtered


@st.composite
def _filter_cases(draw):
    size = draw(st.integers(1, 6))
    kept = sorted(draw(st.sets(st.integers(0, size - 1))))
    include = [(i, draw(st.booleans()), draw(st.integers(0, 2))) for i in kept]
    append_none = draw(st.integers(0, 2))
    # an inlined child is a list (maybe empty); a kept one any value
    children = [[f"c{i}.{k}" for k in range(draw(st.integers(0, 2)))] if any(
        j == i and expand for j, expand, _ in include) else f"c{i}" for i in range(size)]
    return include, append_none, children, draw(st.booleans())


@settings(max_examples=300, deadline=None)
@given(_filter_cases())
def test_straight_filters_do_what_the_loop_does(case):
    include, append_none, children, inlined = case
    builder = None if inlined else (lambda values: ("built", values))
    straight = lalr._straight_filter(include, append_none, builder)
    expected = _loop_filter(include, append_none, builder)([list(c) if isinstance(c, list) else c
                                                             for c in children])
    assert straight([list(c) if isinstance(c, list) else c for c in children]) == expected


def _tokens(text: str, space: str | None) -> list:
    tables = parser._tables()
    assert tables is not None
    conf = parser._conf("t.robot", "+" in text)
    record: list = []
    saved = conf.lexer.space
    conf.lexer.space = space
    try:
        lalr.run(text, conf, record)
    except Exception as exc:  # noqa: BLE001 - the same error either way
        record.append(repr(exc))
    finally:
        conf.lexer.space = saved
    return [(t.type, str(t), t.start_pos, t.line, t.column, t.end_line, t.end_column,
             t.end_pos) if not isinstance(t, str) or hasattr(t, "type") else t for t in record]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(["MOVEJ", " ", "  ", "\t", "p1", ",", "1.5", "mm", "\n", " \n",
                                 "# c ", "(", ")", "OFFS", "=", "POS", "\r", "END", "REPEAT",
                                 "2", "-", "+", "%", "\f", "IF", "THEN", "n", ">", "?"]),
                max_size=30))
def test_stepping_over_spaces_lexes_as_matching_them(pieces):
    parser.parse(SourceFile.from_text("t.robot", "HOME\n"))  # (the tables loaded)
    text = "".join(pieces) + "\n"
    assert _tokens(text, " ") == _tokens(text, None)


def test_spaces_are_stepped_over_only_where_nothing_else_starts_with_one():
    parser.parse(SourceFile.from_text("t.robot", "HOME\n"))
    spec = parser._tables().lexer
    assert skip_space(spec) and parser._lexer().space == " "
    for string_first in (frozenset(' "'), frozenset('\t"'), None):  # another terminal's start
        other = spec._replace(first={**spec.first, "STRING": string_first})
        assert not skip_space(other)
    ranged = spec._replace(expressions={**spec.expressions, "WS": "[\t-\r ]+"})
    assert not skip_space(ranged)
    kept = LexerSpec(spec.expressions, spec.flags, spec.first, spec.lexers, spec.state_lexer,
                     spec.root, spec.ignore - {"WS"}, spec.newline_types)
    assert not skip_space(kept)


PROGRAM = """PROC p(a)
  REPEAT 2
    IF a > 1 THEN
      WAIT IN[1] ON TIMEOUT 1 s
      ON TIMEOUT
        FOR i = 0 TO 1
          WHILE i < 0
            MOVEJ 0, 0, 0, 0, 0
          END
        END
      END
    ELSE
      OPEN
    END
  END
END
CALL p(2)
IF 1 > 0 THEN
  CLOSE
ELSEIF 2 > 1 THEN
  OPEN
END
"""


def _full_walk_ifs(body):
    """The IF headers in the order a walk over every statement meets them (compiler's)."""
    out = []
    stack = list(body)
    while stack:
        s = stack.pop()
        if isinstance(s, ast.If):
            out += [b.header for b in s.branches] + ([s.else_span] if s.else_span else [])
        for inner in ast.bodies(s):
            stack.extend(inner)
    return out


def _full_walk_nesting(body, max_depth):
    """check_nesting over every statement (what it was): the first block popped too deep."""
    stack = [(s, 1) for s in body]
    while stack:
        statement, depth = stack.pop()
        if isinstance(statement, ast.BLOCKS):
            if depth > max_depth:
                return [structure.error("E016", f"blocks nested more than {max_depth} deep",
                                        getattr(statement, "header", statement.span),
                                        "too deep here", help="flatten the nesting, or move "
                                                              "inner blocks into a PROC")]
            for inner in ast.bodies(statement):
                stack.extend((s, depth + 1) for s in inner)
    return []


def test_walks_over_blocks_only_find_what_full_walks_find():
    from lang.compiler import _branches_never_run
    from lang.explore import _handled_waits

    module, _ = parser.parse(SourceFile.from_text("w.robot", PROGRAM))
    body = module.body
    wait = next(s for s, _ in structure.walk(body) if isinstance(s, ast.WaitInput))
    assert _handled_waits(body) == {wait.span}
    never = _branches_never_run(body, [])
    assert [d.primary.span for d in never] == _full_walk_ifs(body)
    for depth in range(1, 9):
        assert structure.check_nesting(body, depth) == _full_walk_nesting(body, depth)
    assert structure.check_nesting(body, 6) == [] != structure.check_nesting(body, 5)


class _CountedBody(tuple):
    """A program body that counts the passes made over it."""

    passes = 0

    def __iter__(self):
        _CountedBody.passes += 1
        return super().__iter__()


def test_the_type_check_passes_over_a_program_a_fixed_number_of_times():
    def passes(variables: int) -> int:
        text = "POS v0 = XYZPR(300, 0, 200, -90, 0)\n" + "".join(
            f"VAR v{i} = {i}\n" for i in range(variables)) + "MOVEJ v0\n"
        module, _ = parser.parse(SourceFile.from_text("v.robot", text))
        body = _CountedBody(module.body)
        _CountedBody.passes = 0
        found = types.check_types(body)
        assert [d.code for d in found] == ["E073"]  # v0: a position, and the first VAR's name
        return _CountedBody.passes
    assert passes(300) == passes(3)


def test_a_variable_named_like_a_position_is_reported_at_its_first_var():
    text = ("POS p = XYZPR(300, 0, 200, -90, 0)\nVAR q = 1\nVAR p = 1\nVAR p = 2\nMOVEJ p\n")
    result = compile_source(text, "c.robot")
    clashes = [d for d in result.diagnostics if d.code == "E073"]
    assert len(clashes) == 1 and clashes[0].primary.span.line == 3


def _too_deep_every_node(expr):
    """types._too_deep as it was: every node on the walk, leaves too."""
    stack = [(expr, 1)]
    while stack:
        e, depth = stack.pop()
        if depth > resolver.MAX_DEPTH:
            return e.span
        kind = e.__class__
        if kind in (ast.BinOp, ast.Compare, ast.Logic):
            stack += [(e.left, depth + 1), (e.right, depth + 1)]
        elif kind in (ast.Neg, ast.Not):
            stack.append((e.operand, depth + 1))
        elif kind is ast.Apply:
            stack += [(a, depth + 1) for a in e.args]
        elif kind is ast.Signal:
            stack.append((e.channel, depth + 1))
    return None


def test_too_deep_finds_the_node_a_walk_over_every_node_finds():
    import random

    rng = random.Random(17)
    counter = iter(range(10**9))

    def span() -> Span:
        k = next(counter)
        return Span("d.robot", k, k + 1, 1, 1, 1, 2)

    def leaf():
        return ast.Number("1", None, span()) if rng.random() < 0.5 else ast.Name("a", span())

    def expression(depth: int):
        """A spine `depth` deep (operators, calls), with shallow branches off it."""
        if depth <= 1:
            return leaf()
        pick = rng.random()
        if pick < 0.5:
            args = [leaf() if rng.random() < 0.7 else expression(rng.randint(1, 3))
                    for _ in range(rng.randint(0, 3))]
            args.insert(rng.randint(0, len(args)), expression(depth - 1))
            return ast.Apply("offs", span(), tuple(args), span())
        if pick < 0.7:
            return ast.Neg(expression(depth - 1), span())
        sides = [expression(depth - 1), leaf()]
        rng.shuffle(sides)
        return ast.BinOp("+", sides[0], sides[1], span(), span())

    deep = 0
    for _ in range(600):
        expr = expression(rng.randint(resolver.MAX_DEPTH - 5, resolver.MAX_DEPTH + 5))
        found = types._too_deep(expr)
        assert found == _too_deep_every_node(expr)
        deep += found is not None
    assert 100 < deep < 500  # both answers were met often
