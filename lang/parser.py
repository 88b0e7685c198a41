"""Text to syntax tree, with syntax errors as diagnostics that say what was expected in words.

The Lark LALR parser is built once per process (`_lark`). On a syntax error the broken line is
replaced by a POISON marker of the same length and the text is parsed again, so one run reports
every independent syntax error (one per line) without follow-on errors, and offsets never move.
"""

from __future__ import annotations

import difflib
import functools
from dataclasses import replace
import unicodedata
from importlib import resources

from lark import Lark, Token, Transformer_NonRecursive, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from . import ast
from .diagnostics import Diagnostic, Label, error
from .source import SourceFile, Span

MAX_SYNTAX_ERRORS = 25

POISON = "\ue000"
POISON_BLOCK = "\ue001"

KEYWORDS = ("MOVEJ", "MOVES", "MOVEC", "VIA", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
            "PROC", "END", "CALL", "INCLUDE", "POS", "JPOS")
_COMMANDS = ("MOVEJ", "MOVES", "MOVEC", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
             "CALL", "POS", "JPOS", "PROC", "INCLUDE", "END")
#: Words from ACL, RAPID, URScript and KRL that users type by habit, and what to write instead.
_HABITS = {
    "MOVE": "MOVEJ", "MOVED": "MOVEJ", "MOVEL": "MOVES", "MOVELD": "MOVES", "MOVEP": "MOVEJ",
    "MOVEABSJ": "MOVEJ", "PTP": "MOVEJ", "LIN": "MOVES", "CIRC": "MOVEC", "MOVECD": "MOVEC",
    "WAIT": "DELAY", "WAITTIME": "DELAY", "SLEEP": "DELAY", "GOSUB": "CALL", "FOR": "REPEAT",
    "LOOP": "REPEAT", "ENDPROC": "END", "ENDFOR": "END", "ENDLOOP": "END", "DEFP": "POS",
    "SPEEDL": "SPEED (on the move, in mm/s)", "JAW": "OPEN or CLOSE", "GRIP": "CLOSE",
}
_WORDS = {
    "NAME": "a name", "NUMBER": "a number", "UNIT": "a unit", "STRING": "a file name in quotes",
    "_NL": "end of line", "$END": "end of file", "COMMA": "','", "LPAR": "'('", "RPAR": "')'",
    "EQUAL": "'='", "MINUS": "'-'", "PLUS": "'+'", "VALUE": "a value (a number or a name)",
}
_ORDER = ("COMMA", "LPAR", "RPAR", "EQUAL", "NUMBER", "MINUS", "PLUS", "NAME", "UNIT", "STRING")
_UNITS = {"°": "deg"}


@functools.cache
def _lark() -> Lark:
    """The parser, built on first use (not at import) and then shared by the whole process."""
    grammar = resources.files(__package__).joinpath("grammar.lark").read_text(encoding="utf-8")
    return Lark(grammar, parser="lalr", propagate_positions=True, maybe_placeholders=True)


def parse(source: SourceFile) -> tuple[ast.Module | None, list[Diagnostic]]:
    """Parse one file. Returns the module (None if there were syntax errors) and diagnostics."""
    text = source.text
    work = text.replace(POISON, "?").replace(POISON_BLOCK, "?") + "\n"
    diagnostics: list[Diagnostic] = []
    while True:
        try:
            tree = _lark().parse(work)
        except UnexpectedInput as exc:
            diagnostics.append(_syntax_diagnostic(exc, source, work))
            if len(diagnostics) >= MAX_SYNTAX_ERRORS:
                last = diagnostics.pop()
                diagnostics.append(_with_note(last, f"stopped after {MAX_SYNTAX_ERRORS} syntax "
                                                    "errors; fix these and run again"))
                return None, diagnostics
            poisoned = _poison(work, exc)
            if poisoned is None or poisoned == work:
                return None, diagnostics
            work = poisoned
            continue
        if diagnostics:
            return None, diagnostics
        return _ToAst(source).transform(tree), []


# --- error recovery ---------------------------------------------------------------------------


def _error_pos(exc: UnexpectedInput, work: str) -> int:
    if isinstance(exc, UnexpectedToken):
        pos = getattr(exc.token, "start_pos", None)
        if exc.token.type == "$END" or pos is None:
            return len(work)
        return pos
    pos = getattr(exc, "pos_in_stream", None)
    return len(work) if pos is None else pos


def _poison(work: str, exc: UnexpectedInput) -> str | None:
    """Replace the line holding the error by a same-length marker the grammar accepts."""
    if isinstance(exc, UnexpectedToken) and exc.token.type == "$END":
        return None  # an unclosed block at the end: nothing later to recover for
    pos = min(_error_pos(exc, work), len(work) - 1)
    start = work.rfind("\n", 0, pos) + 1
    end = work.find("\n", pos)
    end = len(work) if end < 0 else end
    line = work[start:end]
    stripped = line.lstrip()
    indent = len(line) - len(stripped)
    word = stripped.split(None, 1)[0].upper() if stripped else ""
    word = "".join(ch for ch in word if ch.isalnum() or ch == "_")
    error_on_first_word = start + indent >= pos
    if word in ("REPEAT", "PROC") and not _is_poison(stripped):
        marker = POISON_BLOCK
    elif word == "END" and not error_on_first_word:
        return work[:start + indent] + "END" + " " * (len(stripped) - 3) + work[end:]
    else:
        marker = POISON
    if not stripped:  # the error is the newline itself on an empty line: nothing to replace
        return None
    return work[:start + indent] + marker + " " * (len(stripped) - 1) + work[end:]


def _is_poison(stripped: str) -> bool:
    return stripped.startswith((POISON, POISON_BLOCK))


# --- messages -----------------------------------------------------------------------------------


def _syntax_diagnostic(exc: UnexpectedInput, source: SourceFile, work: str) -> Diagnostic:
    pos = min(_error_pos(exc, work), len(source.text))
    if isinstance(exc, UnexpectedCharacters):
        return _bad_character(exc, source, pos)
    assert isinstance(exc, UnexpectedToken)
    token = exc.token
    expected = {t for t in _acceptable(exc) if t not in ("POISON", "POISON_BLOCK")}
    end = pos if token.type in ("_NL", "$END") else min(pos + len(str(token)), len(source.text))
    span = source.span(pos, end)
    found = _describe_token(token)
    if token.type == "$END":
        return _unclosed_block(source, span, expected)
    if token.type == "END" and "END" not in expected and "MOVEJ" in expected:
        return error("E001", "END without a matching REPEAT or PROC", span, "nothing to close",
                     help="remove this line, or add the REPEAT or PROC it should close")
    if "MOVEJ" in expected and token.type == "NAME":
        word = str(token).upper()
        hint = _HABITS.get(word)
        if hint is None:
            close = difflib.get_close_matches(word, _COMMANDS, n=1, cutoff=0.6)
            hint = close[0] if close else None
        extra = {"help": f"did you mean `{hint}`?"} if hint else {}
        return error("E001", f"unknown command `{token}`", span, "not a robolang command",
                     notes=("commands: " + ", ".join(_COMMANDS),), **extra)
    if token.type in ("PROC", "INCLUDE", "POS", "JPOS") and "MOVEJ" in expected:
        return error("E001", f"{token.type} is only allowed at the top level of a file, "
                             "not inside PROC or REPEAT", span, "move this out of the block")
    if "NAME" in expected and token.type in KEYWORDS:
        return error("E001", f"`{token}` is a keyword and cannot be used as a name", span,
                     "expected a name here", help=f"choose another name, e.g. `{str(token).lower()}_1`")
    want = _expected_words(expected)
    extra = {}
    if "COMMA" in expected and token.type in ("NUMBER", "MINUS", "PLUS", "NAME"):
        extra["help"] = "values are separated by commas: add a ',' before this"
    return error("E001", f"unexpected {found}; expected {want}", span, f"expected {want}", **extra)


def _acceptable(exc: UnexpectedInput) -> set[str]:
    """Tokens the parser would really accept here (LALR's raw `expected` over-approximates)."""
    try:
        accepted = set(exc.interactive_parser.accepts())
    except Exception:  # noqa: BLE001 - only a better message is lost
        accepted = set()
    return accepted or set(getattr(exc, "expected", None) or getattr(exc, "allowed", None) or ())


def _bad_character(exc: UnexpectedCharacters, source: SourceFile, pos: int) -> Diagnostic:
    span = source.span(pos, pos + 1)
    ch = source.text[pos] if pos < len(source.text) else ""
    if ch and unicodedata.category(ch) == "Nd":
        ascii_digit = unicodedata.digit(ch, None)
        return error("E003", f"number uses the non-ASCII digit '{ch}' "
                             f"({unicodedata.name(ch, 'unknown digit')})", span,
                     "only 0-9 are digits here",
                     help=f"write the ASCII digit {ascii_digit}" if ascii_digit is not None else None)
    if ch in ("\u00a0", "\u2009", "\u202f", "\u3000"):
        return error("E001", "non-breaking or special space character", span,
                     "replace with a plain space")
    shown = ch if ch.isprintable() else f"U+{ord(ch):04X}" if ch else "end of file"
    allowed = {t for t in _acceptable(exc) if not t.startswith("POISON")}
    want = _expected_words(allowed) if allowed else None
    return error("E001", f"unexpected character '{shown}'" + (f"; expected {want}" if want else ""),
                 span, "not allowed here")


def _unclosed_block(source: SourceFile, span: Span, expected: set[str]) -> Diagnostic:
    opened = _open_blocks(source.text)
    if "END" in expected and opened:
        keyword, start, end = opened[-1]
        return error("E001", f"{keyword} block is never closed with END", span,
                     "file ends here", secondary=(Label(source.span(start, end),
                                                          f"this {keyword} needs an END"),),
                     help="add a line `END` after the last statement of the block")
    return error("E001", f"unexpected end of file; expected {_expected_words(expected)}", span,
                 "file ends here")


def _open_blocks(text: str) -> list[tuple[str, int, int]]:
    """Blocks still open at the end, by scanning first words (good enough for a message)."""
    stack: list[tuple[str, int, int]] = []
    offset = 0
    for line in text.split("\n"):
        stripped = line.lstrip()
        word = stripped.split(None, 1)[0].upper() if stripped else ""
        start = offset + len(line) - len(stripped)
        if word in ("REPEAT", "PROC"):
            stack.append((word, start, start + len(word)))
        elif word == "END" and stack:
            stack.pop()
        offset += len(line) + 1
    return stack


def _describe_token(token: Token) -> str:
    if token.type == "_NL":
        return "end of line"
    if token.type == "$END":
        return "end of file"
    if token.type == "NAME":
        return f"name `{token}`"
    if token.type == "NUMBER":
        return f"number `{token}`"
    if token.type in KEYWORDS:
        return f"keyword `{str(token).upper()}`"
    if token.type == "UNIT":
        return f"unit `{token}`"
    if token.type == "STRING":
        return f"text {token}"
    return f"'{token}'"


def _expected_words(expected: set[str]) -> str:
    commands = [k for k in _COMMANDS if k in expected]
    rest = sorted((t for t in expected if t not in commands),
                  key=lambda t: (_ORDER.index(t) if t in _ORDER else len(_ORDER), t))
    if {"NUMBER", "NAME", "MINUS", "PLUS"} <= set(rest):
        rest = [t for t in rest if t not in ("NUMBER", "MINUS", "PLUS", "NAME")]
        rest.insert(0, "VALUE")
    words = [_WORDS.get(t, t if t in KEYWORDS else f"'{t.lower()}'") for t in rest]
    if len(commands) > 3:
        words.insert(0, "a command (" + ", ".join(commands) + ")")
    else:
        words = commands + words
    if not words:
        return "something else"
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _with_note(diagnostic: Diagnostic, note: str) -> Diagnostic:
    return replace(diagnostic, notes=diagnostic.notes + (note,))


# --- tree to AST ------------------------------------------------------------------------------


@v_args(meta=True)
class _ToAst(Transformer_NonRecursive):
    """Lark tree to ast.* (non-recursive, so 1000-deep REPEAT nests do not hit Python's stack)."""

    def __init__(self, source: SourceFile):
        super().__init__()
        self._source = source

    def _span(self, meta) -> Span:
        return self._source.span(meta.start_pos, meta.end_pos)

    def _tok(self, token: Token) -> Span:
        return self._source.span(token.start_pos, token.end_pos)

    def start(self, meta, children):
        return ast.Module(self._source.name, tuple(children))

    # expressions
    def number(self, meta, children):
        unit = str(children[1]).lower() if len(children) > 1 and children[1] is not None else None
        return ast.Number(str(children[0]), _UNITS.get(unit, unit), self._span(meta))

    def name(self, meta, children):
        return ast.Name(str(children[0]), self._tok(children[0]))

    def neg(self, meta, children):
        return ast.Neg(children[0], self._span(meta))

    def apply(self, meta, children):
        func = children[0]
        args = tuple(c for c in children[1:] if c is not None)
        return ast.Apply(str(func), self._tok(func), args, self._span(meta))

    def target(self, meta, children):
        return ast.Target(tuple(children), self._span(meta))

    # motion
    def move_speed(self, meta, children):
        return children[1]

    def movej(self, meta, children):
        return ast.MoveJ(children[1], _opt(children, 2), self._span(meta))

    def moves(self, meta, children):
        return ast.MoveS(children[1], _opt(children, 2), self._span(meta))

    def movec(self, meta, children):
        return ast.MoveC(children[1], children[3], _opt(children, 4), self._span(meta))

    def home(self, meta, children):
        return ast.Home(_opt(children, 1), self._span(meta))

    def speed(self, meta, children):
        return ast.SetSpeed(children[1], self._span(meta))

    def delay(self, meta, children):
        return ast.Delay(children[1], self._span(meta))

    def open(self, meta, children):
        return ast.Grip(False, self._span(meta))

    def close(self, meta, children):
        return ast.Grip(True, self._span(meta))

    # structure
    def repeat(self, meta, children):
        count = children[1]
        header = self._source.span(meta.start_pos, count.span.end)
        body = tuple(c for c in children[2:-1])
        return ast.Repeat(count, body, header, self._span(meta))

    def proc_params(self, meta, children):
        return tuple(ast.Param(str(t), self._tok(t)) for t in children if t is not None)

    def proc(self, meta, children):
        name = children[1]
        rest = children[2:-1]
        params: tuple = ()
        header_end = name.end_pos
        if rest and isinstance(rest[0], tuple):
            params, rest = rest[0], rest[1:]
            header_end = _params_end(self._source.text, name.end_pos)
        header = self._source.span(meta.start_pos, header_end)
        return ast.ProcDef(str(name), self._tok(name), params, tuple(rest), header,
                           self._span(meta))

    def call_args(self, meta, children):
        return tuple(c for c in children if c is not None)

    def call(self, meta, children):
        name = children[1]
        args = children[2] if len(children) > 2 else ()
        return ast.Call(str(name), self._tok(name), args, self._span(meta))

    def include(self, meta, children):
        token = children[1]
        return ast.Include(str(token)[1:-1], self._tok(token), self._span(meta))

    def pos_def(self, meta, children):
        return ast.PosDef(False, str(children[1]), self._tok(children[1]), children[2],
                          self._span(meta))

    def jpos_def(self, meta, children):
        return ast.PosDef(True, str(children[1]), self._tok(children[1]), children[2],
                          self._span(meta))

    def poison(self, meta, children):
        return ast.Poison(self._span(meta))

    def poison_block(self, meta, children):
        return ast.Poison(self._span(meta))


def _opt(children: list, index: int):
    return children[index] if len(children) > index else None


def _params_end(text: str, after: int) -> int:
    close = text.find(")", after)
    return after if close < 0 else close + 1
