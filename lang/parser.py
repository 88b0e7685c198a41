"""Text to syntax tree, with syntax errors as diagnostics that say what was expected in words.

The Lark LALR parser is built once per process (`_lark`), with the AST built during the parse
by an embedded transformer (no parse tree). On a syntax error the broken line is
replaced by a POISON marker of the same length and the text is parsed again, so one run reports
every independent syntax error (one per line) without follow-on errors, and offsets never move.
"""

from __future__ import annotations

import functools
import threading
import unicodedata
from dataclasses import replace
from importlib import resources

from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from . import ast
from .diagnostics import Diagnostic, Label, error
from .source import SourceFile, Span, fast_constructor, make_span
from .suggest import closest, did_you_mean

MAX_SYNTAX_ERRORS = 25

POISON = "\ue000"
POISON_BLOCK = "\ue001"

KEYWORDS = ("MOVEJ", "MOVES", "MOVEC", "VIA", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
            "PROC", "END", "CALL", "INCLUDE", "POS", "JPOS", "ZONE", "FINE")
_COMMANDS = ("MOVEJ", "MOVES", "MOVEC", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
             "CALL", "POS", "JPOS", "PROC", "INCLUDE", "END")
#: Words from ACL, RAPID, URScript and KRL that users type by habit, and what to write instead.
_HABITS = {
    "MOVE": "MOVEJ", "MOVED": "MOVEJ", "MOVEL": "MOVES", "MOVELD": "MOVES", "MOVEP": "MOVEJ",
    "MOVEABSJ": "MOVEJ", "PTP": "MOVEJ", "LIN": "MOVES", "CIRC": "MOVEC", "MOVECD": "MOVEC",
    "WAIT": "DELAY", "WAITTIME": "DELAY", "SLEEP": "DELAY", "GOSUB": "CALL", "FOR": "REPEAT",
    "LOOP": "REPEAT", "ENDPROC": "END", "ENDFOR": "END", "ENDLOOP": "END", "DEFP": "POS",
    "JAW": "OPEN or CLOSE", "GRIP": "CLOSE",
}
#: Habits with no one-word translation: the whole help line.
_HABIT_HELP = {
    "SPEEDL": "a tool speed goes on the move: `MOVES p SPEED 100 mm/s`",
}
_WORDS = {
    "NAME": "a name", "NUMBER": "a number", "UNIT": "a unit", "STRING": "a file name in quotes",
    "_NL": "end of line", "$END": "end of file", "COMMA": "','", "LPAR": "'('", "RPAR": "')'",
    "EQUAL": "'='", "MINUS": "'-'", "PLUS": "'+'", "VALUE": "a value (a number or a name)",
}
_ORDER = ("COMMA", "LPAR", "RPAR", "EQUAL", "NUMBER", "MINUS", "PLUS", "NAME", "UNIT", "STRING")
_UNITS = {"°": "deg"}


@functools.cache
def _lark() -> tuple[Lark, "_ToAst"]:
    """The parser and its embedded transformer, built on first use (not at import) and then
    shared by the whole process."""
    grammar = resources.files(__package__).joinpath("grammar.lark").read_text(encoding="utf-8")
    to_ast = _ToAst()
    return Lark(grammar, parser="lalr", maybe_placeholders=True, transformer=to_ast), to_ast


def parse(source: SourceFile) -> tuple[ast.Module | None, list[Diagnostic]]:
    """Parse one file. Returns the module (None if there were syntax errors) and diagnostics."""
    lark, to_ast = _lark()
    with to_ast.lock:  # the transformer is shared: one parse at a time
        to_ast.file = source.name
        to_ast.plus = "+" in source.text
        return _parse(lark, source)


def _parse(lark: Lark, source: SourceFile) -> tuple[ast.Module | None, list[Diagnostic]]:
    text = source.text
    work = text.replace(POISON, "?").replace(POISON_BLOCK, "?") + "\n"
    diagnostics: list[Diagnostic] = []
    while True:
        try:
            module = lark.parse(work)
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
        return module, []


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
        word = str(token)
        hint = _HABITS.get(word.upper())
        glued = _glued(word, _COMMANDS)
        if word.upper() in _HABIT_HELP:
            help_text = _HABIT_HELP[word.upper()]
        elif hint is not None:
            help_text = did_you_mean(hint.split(" or "))
        elif glued is not None and (glued[1][:1].isdigit() or glued[1].upper() in KEYWORDS):
            help_text = _glued_help(glued)  # SPEED50, HOMESPEED: a missing space, surely
        else:
            help_text = did_you_mean(closest(word.upper(), _COMMANDS)) or \
                (_glued_help(glued) if glued else None)
        extra = {"help": help_text} if help_text else {}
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
    glued = _glued(str(token), [k for k in KEYWORDS if k in expected]) \
        if token.type == "NAME" else None
    if glued is not None:
        extra["help"] = _glued_help(glued)
    elif "COMMA" in expected and token.type in ("NUMBER", "MINUS", "PLUS", "NAME"):
        extra["help"] = "values are separated by commas: add a ',' before this"
    return error("E001", f"unexpected {found}; expected {want}", span, f"expected {want}", **extra)


def _glued(word: str, keywords) -> tuple[str, str] | None:
    """(keyword, rest) when `word` is a keyword with something glued on (`SPEED50`)."""
    upper = word.upper()
    starts = [k for k in keywords if upper.startswith(k) and len(upper) > len(k)]
    if not starts:
        return None
    keyword = max(starts, key=len)
    return keyword, word[len(keyword):]


def _glued_help(glued: tuple[str, str]) -> str:
    keyword, rest = glued
    return f"did you mean `{keyword} {rest}`? a keyword ends at a space"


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
    if len(expected) > 1:  # ZONE is a move option like SPEED; listing it changed every message
        expected = expected - {"ZONE"}  # that offers SPEED (kept as they were)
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


# --- tokens to AST -----------------------------------------------------------------------------
#
# The transformer is embedded in the LALR parser: each method runs when its rule is reduced, so
# no parse tree is built, and nothing recurses (1000-deep REPEAT nests are fine). A node's span
# runs from its first to its last token, which is why RPAR, MINUS and PLUS are named terminals
# in the grammar (quoted punctuation is dropped from the children). Line and column come from the
# tokens: Lark counts them exactly as SourceFile.position does (1-based; a column counts
# characters, tabs and '\r' included; the end column is that of the end offset).

_Module = fast_constructor(ast.Module)
_Number = fast_constructor(ast.Number)
_Name = fast_constructor(ast.Name)
_Neg = fast_constructor(ast.Neg)
_Apply = fast_constructor(ast.Apply)
_Target = fast_constructor(ast.Target)
_MoveJ = fast_constructor(ast.MoveJ)
_MoveS = fast_constructor(ast.MoveS)
_MoveC = fast_constructor(ast.MoveC)
_Home = fast_constructor(ast.Home)
_SetSpeed = fast_constructor(ast.SetSpeed)
_Zone = fast_constructor(ast.Zone)
_ZoneSetting = fast_constructor(ast.ZoneSetting)
_Delay = fast_constructor(ast.Delay)
_Grip = fast_constructor(ast.Grip)
_Repeat = fast_constructor(ast.Repeat)
_Param = fast_constructor(ast.Param)
_ProcDef = fast_constructor(ast.ProcDef)
_Call = fast_constructor(ast.Call)
_Include = fast_constructor(ast.Include)
_PosDef = fast_constructor(ast.PosDef)
_Poison = fast_constructor(ast.Poison)


def _token_span(file: str, t: Token) -> Span:
    return make_span(file, t.start_pos, t.end_pos, t.line, t.column, t.end_line, t.end_column)


def _from_token(file: str, t: Token, last: Span) -> Span:
    """From token `t` to the end of `last`."""
    return make_span(file, t.start_pos, last.end, t.line, t.column, last.end_line,
                     last.end_column)


def _tokens(file: str, t: Token, u: Token) -> Span:
    """From token `t` to the end of token `u`."""
    return make_span(file, t.start_pos, u.end_pos, t.line, t.column, u.end_line, u.end_column)


def _spans(file: str, first: Span, last: Span) -> Span:
    """From the start of `first` to the end of `last`."""
    return make_span(file, first.start, last.end, first.line, first.column, last.end_line,
                     last.end_column)


def _values(children) -> tuple:
    """The expressions among `children`, without the PLUS tokens of unary pluses."""
    return tuple(c for c in children if c.__class__ is not Token)


def _options(children, fixed: int):
    """A move's last fixed child (its target), SPEED and ZONE options (either order), and the
    node that ends it (for the span)."""
    speed = zone = None
    for option in children[fixed:]:
        if option.__class__ is ast.Zone:
            zone = option
        else:
            speed = option
    return children[fixed - 1], speed, zone, children[-1]


class _ToAst:
    """Rule callbacks for the embedded transformer; `file` is set (under `lock`) per parse.

    Deliberately not a lark.Transformer: Lark would route every rule without a method here (the
    inlined `_expr`, `_stmt`, ...) through Transformer.__default__, two extra calls per reduction;
    without it they get Lark's plain Tree constructor, as in a bare parse.
    """

    def __init__(self):
        self.lock = threading.Lock()  # held for a whole parse: `file` and `plus` are per parse
        self.file = ""  # the name of the file being parsed, for spans
        self.plus = True  # whether the text has a '+': with none, no PLUS token to filter out

    def start(self, children):
        return _Module(self.file, tuple(children))

    # expressions
    def number(self, children):
        token = children[0]
        if len(children) == 1:
            return _Number(str(token), None, _token_span(self.file, token))
        unit_token = children[1]
        unit = str(unit_token).lower()
        return _Number(str(token), _UNITS.get(unit, unit), _tokens(self.file, token, unit_token))

    def name(self, children):
        token = children[0]
        return _Name(str(token), _token_span(self.file, token))

    def neg(self, children):
        operand = children[1]
        return _Neg(operand, _from_token(self.file, children[0], operand.span))

    def apply(self, children):
        func = children[0]
        file = self.file
        args = _values(children[1:-1]) if self.plus else tuple(children[1:-1])
        return _Apply(str(func), _token_span(file, func), args, _tokens(file, func, children[-1]))

    def target(self, children):
        first, last = children[0], children[-1]
        if first.__class__ is Token:  # a unary plus: the target starts at the '+'
            return _Target(_values(children), _from_token(self.file, first, last.span))
        if len(children) == 1:
            return _Target((first,), first.span)
        if self.plus:
            children = _values(children)
        return _Target(tuple(children), _spans(self.file, first.span, last.span))

    # motion
    def move_speed(self, children):
        return children[-1]

    def movej(self, children):
        target, speed, zone, last = _options(children, 2)
        return _MoveJ(target, speed, _from_token(self.file, children[0], last.span), zone)

    def moves(self, children):
        target, speed, zone, last = _options(children, 2)
        return _MoveS(target, speed, _from_token(self.file, children[0], last.span), zone)

    def movec(self, children):
        target, speed, zone, last = _options(children, 4)
        return _MoveC(children[1], target, speed,
                      _from_token(self.file, children[0], last.span), zone)

    def home(self, children):
        keyword = children[0]
        if len(children) == 1:
            return _Home(None, _token_span(self.file, keyword), None)
        _, speed, zone, last = _options(children, 1)
        return _Home(speed, _from_token(self.file, keyword, last.span), zone)

    def zone(self, children):
        value = children[-1]
        if value.__class__ is Token:  # FINE
            return _Zone(None, _tokens(self.file, children[0], value))
        return _Zone(value, _from_token(self.file, children[0], value.span))

    def zone_setting(self, children):
        zone = children[0]
        return _ZoneSetting(zone, zone.span)

    def speed(self, children):
        value = children[-1]
        return _SetSpeed(value, _from_token(self.file, children[0], value.span))

    def delay(self, children):
        value = children[-1]
        return _Delay(value, _from_token(self.file, children[0], value.span))

    def open(self, children):
        return _Grip(False, _token_span(self.file, children[0]))

    def close(self, children):
        return _Grip(True, _token_span(self.file, children[0]))

    # structure
    def repeat(self, children):
        keyword = children[0]
        first = 2 if children[1].__class__ is Token else 1  # skip a unary plus
        count = children[first]
        file = self.file
        return _Repeat(count, tuple(children[first + 1:-1]),
                       _from_token(file, keyword, count.span),
                       _tokens(file, keyword, children[-1]))

    def proc_params(self, children):
        file = self.file
        params = tuple(_Param(str(t), _token_span(file, t)) for t in children[:-1]
                       if t is not None)
        return params, children[-1]

    def proc(self, children):
        keyword, name = children[0], children[1]
        file = self.file
        params: tuple = ()
        header_end = name
        body = children[2:-1]
        if body and body[0].__class__ is tuple:
            params, header_end = body[0]
            body = body[1:]
        return _ProcDef(str(name), _token_span(file, name), params, tuple(body),
                        _tokens(file, keyword, header_end), _tokens(file, keyword, children[-1]))

    def call_args(self, children):
        args = _values(children[:-1]) if self.plus else tuple(children[:-1])
        return args, children[-1]

    def call(self, children):
        keyword, name = children[0], children[1]
        file = self.file
        if len(children) > 2:
            args, end = children[2]
        else:
            args, end = (), name
        return _Call(str(name), _token_span(file, name), args, _tokens(file, keyword, end))

    def include(self, children):
        token = children[1]
        file = self.file
        return _Include(str(token)[1:-1], _token_span(file, token),
                        _tokens(file, children[0], token))

    def pos_def(self, children):
        name, value = children[1], children[2]
        file = self.file
        return _PosDef(False, str(name), _token_span(file, name), value,
                       _from_token(file, children[0], value.span))

    def jpos_def(self, children):
        name, value = children[1], children[2]
        file = self.file
        return _PosDef(True, str(name), _token_span(file, name), value,
                       _from_token(file, children[0], value.span))

    def poison(self, children):
        return _Poison(_token_span(self.file, children[0]))

    def poison_block(self, children):
        return _Poison(_tokens(self.file, children[0], children[-1]))
