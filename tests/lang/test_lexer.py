"""lang/lexer.py and lang/lalr.py's fused loop give exactly the tokens Lark's contextual lexer
gives (type, text, line, column, end line, end column, start and end offset), and raise the
same errors at the same place, on every example, every .robot file of the tests, generated
programs and garbage; Lark's own lexer is the reference."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lang import lalr, parser
from lang.lexer import Lexer, Token, UnexpectedTerminal, UnexpectedText, first_chars, lexer_spec

from test_lang_properties import mutated, programs

ROOT = Path(__file__).resolve().parents[2]
FILES = sorted(ROOT.glob("examples/*.robot")) + sorted((ROOT / "tests").rglob("*.robot"))


def _fields(token) -> tuple:
    return (token.type, str(token), token.line, token.column, token.end_line, token.end_column,
            token.start_pos, token.end_pos)


def _work(text: str) -> str:
    """The text as the parser lexes it (lang/parser.py `_recover`)."""
    return text.replace(parser.POISON, "?").replace(parser.POISON_BLOCK, "?") + "\n"


def _lark_tokens(work: str) -> tuple[list, tuple | None]:
    """Lark's tokens for `work` as its parser consumes them, and how it stopped."""
    from lark.exceptions import UnexpectedCharacters, UnexpectedToken

    interactive = parser._lark().parse_interactive(work)
    tokens: list = []
    try:
        for token in interactive.iter_parse():
            tokens.append(_fields(token))
        interactive.feed_eof(interactive.lexer_thread.state.last_token)
    except UnexpectedCharacters as exc:
        return tokens, ("text", exc.pos_in_stream, exc.line, exc.column, frozenset(exc.allowed))
    except UnexpectedToken as exc:
        return tokens, ("terminal", _fields(exc.token), frozenset(exc.expected))
    return tokens, None


def _our_tokens(work: str, record: bool = True) -> tuple[list, tuple | None]:
    conf = parser._conf("t.robot", "+" in work)
    tokens: list = []
    try:
        lalr.run(work, conf, tokens if record else None)
    except UnexpectedText as exc:
        return [_fields(t) for t in tokens], ("text", exc.pos, exc.line, exc.column, exc.allowed)
    except UnexpectedTerminal as exc:
        return [_fields(t) for t in tokens], ("terminal", _fields(exc.token), exc.expected)
    return [_fields(t) for t in tokens], None


def _same(text: str) -> None:
    work = _work(text)
    ours = _our_tokens(work)
    assert ours == _lark_tokens(work)
    # without recording, no Token is made for dropped terminals: the same error all the same
    assert _our_tokens(work, record=False)[1] == ours[1]


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_file_lexes_as_with_lark(path):
    _same(path.read_bytes().decode("utf-8", errors="replace"))  # (one is not UTF-8 on purpose)


def test_there_are_files_and_tokens():
    assert len(FILES) > 30
    tokens, error = _our_tokens(_work((ROOT / "examples" / "palletize.robot").read_text()))
    assert error is None and len(tokens) > 100


@settings(max_examples=150, deadline=None)
@given(programs())
def test_generated_programs_lex_as_with_lark(text):
    _same(text)


@settings(max_examples=150, deadline=None)
@given(mutated())
def test_mutated_programs_lex_as_with_lark(text):
    _same(text)


#: Characters that make lexers differ: case folding outside ASCII (Kelvin sign, long s, dotted
#: I), non-ASCII digits and spaces, the degree sign, the parser's own markers, line ends.
TRICKY = "MOVEJSPDLAYXZROFINTHEWmovejsk_ \t\r\f\n#;\"'()+-*/=<>![],.%°0123456789eE" \
         "\u212a\u017f\u0130\u0131\u0663\u00a0\u3000\ue000\ue001\u00e9"


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet=TRICKY, max_size=80))
def test_garbage_lexes_as_with_lark(text):
    _same(text)


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=60))
def test_any_text_lexes_as_with_lark(text):
    _same(text)


@pytest.mark.parametrize("text", [
    "", "\n\n", "# only a comment", "MOVEJ p\n  \t\n# c\n\n", "REPEAT 2\n  MOVEJ p\n",
    "MOVEJ 1, 2\r\n", "POS movej = XYZPR(1,2,3,4,5)", "MOVEJ p SPEED 10 mm/s ZONE FINE",
    "SPEED 50\u00b0", "MOVEJ \u212aelvin", "\u017fpeed 5", "MOVEJ @", "MOVEJ p\nMOVEJ (\nEND",
    "INCLUDE \"a.robot\"", "INCLUDE \"unclosed\nMOVEJ p", "x = 1 <> 2 == 3 >= 4", "\ue000",
    "MOVEJ p ; comment\n", "IF a THEN\nEND END", "CALL f(1, 2)(3)", "1e5e5", ".5.5", "MOVEJ OUT[1]",
])
def test_edge_cases_lex_as_with_lark(text):
    _same(text)


def test_the_end_token_borrows_the_last_tokens_position_as_larks():
    """An unclosed block fails on $END, whose position is the last token's (a dropped `_NL`,
    made only for the error)."""
    for text in ("REPEAT 2\n  MOVEJ p\n", "PROC a\n", "REPEAT 2\n  MOVEJ p # c"):
        ours = _our_tokens(_work(text), record=False)[1]
        assert ours is not None and ours[0] == "terminal" and ours[1][0] == "$END"
        assert ours == _lark_tokens(_work(text))[1]


# --- the scanners, state by state ------------------------------------------------------------


def _probes() -> list[str]:
    """Texts starting at every offset of every example line, and at tricky characters."""
    out = set()
    for path in sorted(ROOT.glob("examples/*.robot")):
        for line in path.read_text(encoding="utf-8").splitlines():
            out.update(line[i:] + "\n" for i in range(len(line)))
    out.update(c + rest for c in TRICKY for rest in ("", "x", "peed 1", "elvin", "1.5e3 mm", "\n"))
    return sorted(out)


def test_each_states_narrowed_scanners_match_as_larks_whole_scanner():
    """For every state's lexer and every probe: the alternation narrowed to the probe's first
    character gives the same terminal and length as Lark's scanner of all the state's terminals."""
    from lark.lexer import TextSlice

    contextual = parser._lark().parser.lexer
    ours = Lexer(lexer_spec(contextual))
    probes = _probes()
    checked = 0
    for state, lark_lexer in list(contextual.lexers.items())[::3]:  # a third of the states
        for probe in probes:
            expected = lark_lexer.match(TextSlice(probe, 0, len(probe)), 0)
            found = ours.matcher(state, probe[0])(probe, 0)
            got = None if found is None else (found.group(), found.lastgroup)
            assert got == expected, (state, probe)
            checked += 1
    assert checked > 50_000


def test_the_spec_is_larks_own_order_and_expressions():
    contextual = parser._lark().parser.lexer
    spec = lexer_spec(contextual)
    assert spec.root == tuple(t.name for t in contextual.root_lexer.terminals)
    for state, lark_lexer in contextual.lexers.items():
        assert spec.lexers[spec.state_lexer[state]] == tuple(t.name for t in lark_lexer.terminals)
    assert spec.ignore == {"WS", "COMMENT"} and "_NL" in spec.newline_types


def test_a_lexer_with_callbacks_is_refused():
    from lark import Lark

    lark = Lark('start: A+\nA: "a"\n', parser="lalr", lexer_callbacks={"A": lambda t: t})
    with pytest.raises(ValueError):
        lexer_spec(lark.parser.lexer)


# --- first characters --------------------------------------------------------------------------


def _cases(text: str) -> frozenset[str]:
    return frozenset(text)


@pytest.mark.parametrize("expression, flags, expected", [
    (r"(?i:movej(?![a-z0-9_]))", 0, _cases("mM")),
    (r"(?i:[a-z_][a-z0-9_]*)", 0, _cases("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ_")),
    (r"(?i:([0-9]+(\.[0-9]*)?|\.[0-9]+)(e[+-]?[0-9]+)?)", 0, _cases("0123456789.")),
    (r"(?:(?i:(mm\/s|m|deg)(?![a-z0-9_]))|%|°)", 0, _cases("mMdD%")),  # ° is not ASCII
    (r"\n[\n \t\x0c\r]*", 0, _cases("\n")),
    (r"[ \t\x0c\r]+", 0, _cases(" \t\x0c\r")),
    (r"a*b?c", 0, _cases("abc")),  # optional prefixes: what follows may start it
    (r"(?:x|y?)z", 0, _cases("xyz")),
    (r"movej", re.IGNORECASE, _cases("mM")),  # global flags
    (r"(?i)movej", 0, _cases("mM")),
    (r"(?=m)mo", 0, _cases("m")),
    ("\ue000", 0, frozenset()),  # matches no ASCII character at all
    (r"(?i:\u212a)", 0, None),  # the Kelvin sign matches 'k' without regard to case
    (r"(?i:[\u0100-\u0200])", 0, None),
    (r"\d+", 0, None), (r"[^a]", 0, None), (r".x", 0, None), (r"(a)\1", 0, _cases("a")),
    (r"(a)?(?(1)b|c)", 0, None),
])
def test_first_characters(expression, flags, expected):
    assert first_chars(expression, flags) == expected


def test_first_characters_are_a_superset_of_what_matches():
    """Brute force over ASCII for each of the grammar's terminals: a terminal that matches a
    text starting with c has c among its first characters."""
    spec = parser._tables().lexer
    for name, expression in spec.expressions.items():
        first = spec.first[name]
        if first is None:
            continue
        compiled = re.compile(expression, spec.flags)
        for code in range(128):
            c = chr(code)
            for rest in ("", "m/s", "peed", "5", " ", "\n", "e5", "\""):
                if compiled.match(c + rest):
                    assert c in first, (name, c + rest)


def test_tokens_are_strings_with_larks_fields():
    token = Token("NAME", "abc", 3, 1, 4, 1, 7, 6)
    assert token == "abc" and str(token) == "abc" and token.value == "abc"
    assert _fields(token) == ("NAME", "abc", 1, 4, 1, 7, 3, 6)
    assert repr(token) == "Token('NAME', 'abc')"
    import copy
    import pickle
    assert _fields(pickle.loads(pickle.dumps(token))) == _fields(token)
    assert copy.deepcopy(token) is token
