"""Text to syntax tree, with syntax errors as diagnostics that say what was expected in words.

Lark analyses the grammar (lang/grammar.lark); its tables are kept as plain data in the user's
cache (`_tables`, lang/lalr.py) and our lexer and LALR driver (lang/lexer.py, lang/lalr.py) run
them, building the AST during the parse through the callbacks of `_ToAst` (no parse tree). A
warm check does not import Lark. On a syntax error the broken line is replaced by a POISON
marker of the same length and the text is parsed again, so one run reports every independent
syntax error (one per line) without follow-on errors, and offsets never move.

`_parse` is the same parse run by Lark's own lexer and parser loop: the reference the tests hold
ours to.
"""

from __future__ import annotations

import functools
import os
import unicodedata
from dataclasses import dataclass, replace
from typing import Any, Callable
from importlib import resources

from . import ast
from .diagnostics import Diagnostic, Label, error
from .lalr import Parser, Tables, TablesUnavailable, accepts, list_callbacks, load_tables, run
from .lexer import Lexer, Token, UnexpectedTerminal, UnexpectedText
from .source import SourceFile, Span, fast_constructor, make_span
from .suggest import closest, did_you_mean

MAX_SYNTAX_ERRORS = 25

POISON = "\ue000"
POISON_BLOCK = "\ue001"

KEYWORDS = ("MOVEJ", "MOVES", "MOVEC", "VIA", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
            "PROC", "END", "CALL", "INCLUDE", "POS", "JPOS", "VAR", "FOR", "TO", "STEP", "WHILE",
            "IF", "THEN", "ELSEIF", "ELSE", "BREAK", "CONTINUE", "AND", "OR", "NOT", "INPUT",
            "OUTPUT", "IN", "OUT", "SET", "ON", "OFF", "WAIT", "TIMEOUT", "TOOL", "FRAME", "ZONE",
            "FINE")
_COMMANDS = ("MOVEJ", "MOVES", "MOVEC", "HOME", "SPEED", "DELAY", "OPEN", "CLOSE", "REPEAT",
             "CALL", "POS", "JPOS", "PROC", "INCLUDE", "END", "VAR", "FOR", "WHILE", "IF", "BREAK",
             "CONTINUE", "ZONE", "SET", "WAIT", "INPUT", "OUTPUT", "TOOL", "FRAME")
#: The commands listed in the "unknown command" note: the old list, then the new ones.
#: Words from ACL, RAPID, URScript and KRL that users type by habit, and what to write instead.
_HABITS = {
    "MOVE": "MOVEJ", "MOVED": "MOVEJ", "MOVEL": "MOVES", "MOVELD": "MOVES", "MOVEP": "MOVEJ",
    "MOVEABSJ": "MOVEJ", "PTP": "MOVEJ", "LIN": "MOVES", "CIRC": "MOVEC", "MOVECD": "MOVEC",
    "WAITTIME": "DELAY", "SLEEP": "DELAY", "GOSUB": "CALL", "LOOP": "REPEAT",
    "ENDPROC": "END", "ENDFOR": "END", "ENDLOOP": "END", "ENDWHILE": "END", "ENDIF": "END",
    "DEFP": "POS", "JAW": "OPEN or CLOSE", "GRIP": "CLOSE", "SETDO": "SET", "WAITDI": "WAIT",
    "DIM": "VAR", "LOCAL": "VAR", "DEFINE": "VAR", "ELSIF": "ELSEIF", "ELIF": "ELSEIF",
    "EXIT": "BREAK", "TOOLDATA": "TOOL", "WOBJ": "FRAME", "BASE": "FRAME",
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
#: First words of lines that open a block closed by END (ON: `ON TIMEOUT`).
_BLOCK_WORDS = ("REPEAT", "PROC", "FOR", "WHILE", "IF", "ON")


@functools.cache
def _lark() -> Any:
    """Lark's parser for the grammar, with `_ToAst` embedded: what the tables are read from,
    and the tests' reference. Built on first use; Lark keeps its analysis in the user's cache
    too (`_table_cache`), so a rebuild of our tables rarely re-analyses the grammar."""
    from lark import Lark

    grammar = _grammar()
    return Lark(grammar, parser="lalr", maybe_placeholders=True, transformer=_ToAst(_Context("", True)),
                cache=_table_cache(grammar))


def _grammar() -> str:
    return resources.files(__package__).joinpath("grammar.lark").read_text(encoding="utf-8")


@functools.cache
def _tables() -> Tables | None:
    """The parse and lexer tables, loaded from the user's cache (built with Lark when the cache
    file is missing, stale or unreadable); shared by the whole process, never changed. None
    where this Lark's parser cannot be read into them: then Lark parses (`_lark_conf`)."""
    try:
        return load_tables(_grammar(), _cache_folder(), _lark)
    except TablesUnavailable:
        return None


@functools.cache
def _lexer() -> Lexer:
    """The lexer over `_tables()`; it compiles its scanners as characters are first met (the
    same for every parse: filling them in from two threads at once is harmless)."""
    tables = _tables()
    assert tables is not None
    return Lexer(tables.lexer)


def _cache_folder() -> str | None:
    """The user's own cache folder for robolang, created private, or None for no cache: the
    tables are read with pickle, so they must not come from a folder others can write."""
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    folder = os.path.join(home, "robolang")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
        status = os.stat(folder)
        if status.st_uid != os.getuid() or status.st_mode & 0o022:
            return None  # not ours alone: never unpickle what someone else may have written
    except (OSError, AttributeError):  # read-only home, no getuid (Windows): build each time
        return None
    return folder


def _table_cache(grammar: str) -> str | bool:
    """Where Lark keeps the analysed grammar between processes, or False for no cache.

    A file per grammar, Lark and Python version, in the private cache folder. Lark checks the
    grammar's hash stored in the file and rebuilds (and rewrites) it when it does not match or
    cannot be read, so a stale, half-written or corrupt file costs one rebuild."""
    import hashlib
    import sys

    from .lalr import lark_version

    folder = _cache_folder()
    if folder is None:
        return False
    key = hashlib.sha256(f"{grammar}\0{lark_version()}\0{sys.version_info[:2]}".encode()).hexdigest()[:16]
    return os.path.join(folder, f"grammar-{key}.lark")


@functools.lru_cache(maxsize=64)
def _conf(file: str, plus: bool) -> Parser | None:
    """The compiled parse steps with callbacks bound to an immutable `_ToAst(_Context(file,
    plus))` (see lang/lalr.py), cached: the editor re-parses one file name over and over.
    None without tables (`_tables`)."""
    tables = _tables()
    if tables is None:
        return None
    builder = _ToAst(_Context(file, plus))
    return Parser(tables, functools.partial(getattr, builder), _lexer())


@functools.lru_cache(maxsize=64)
def _lark_conf(file: str, plus: bool) -> Any:
    """`_conf` for Lark's own lexer and parser loop (lang.lalr.Conf), where our tables cannot
    be had: the same parse, slower."""
    from .lalr import Conf

    lark = _lark()
    builder = _ToAst(_Context(file, plus))

    def rebind(method):
        return getattr(builder, method.__name__) if method.__self__.__class__ is _ToAst else method

    tables = lark.parser.parser.parser.parse_table
    return Conf(tables, list_callbacks(lark.parser.parser.parser.callbacks, rebind), "start")


def parse(source: SourceFile) -> tuple[ast.Module | None, list[Diagnostic]]:
    """Parse one file. Returns the module (None if there were syntax errors) and diagnostics.

    Safe to call from several threads at once: nothing shared is changed by a parse."""
    plus = "+" in source.text
    parser = _conf(source.name, plus)
    if parser is None:
        return _parse(_lark(), source, _lark_conf(source.name, plus))
    return _parse_text(source, parser)


def _parse_text(source: SourceFile, parser: Parser) -> tuple[ast.Module | None, list[Diagnostic]]:
    """`parse` with the given compiled parser (our lexer and driver)."""
    def attempt(work: str) -> Any:
        try:
            return run(work, parser)
        except UnexpectedTerminal as exc:
            found = accepts(parser.steps, exc.stack, parser.end_state)
            return _Problem(exc.token, exc.token.start_pos, frozenset(found or exc.expected))
        except UnexpectedText as exc:
            found = accepts(parser.steps, exc.stack, parser.end_state)
            return _Problem(None, exc.pos, frozenset(found or exc.allowed))
    return _recover(source, attempt)


def _parse(lark: Any, source: SourceFile, conf: Any, state: Callable[..., Any] | None = None
           ) -> tuple[ast.Module | None, list[Diagnostic]]:
    """`parse` run by Lark's lexer and parser loop with Lark configuration `conf` (a
    lang.lalr.Conf, or Lark's own ParseConf); `state(conf, lexer)` makes the parser state
    (lang.lalr.State by default; tests pass Lark's own, with Lark's callbacks, as the
    reference for lang.lalr's)."""
    from lark.exceptions import UnexpectedInput
    from lark.parsers.lalr_parser import _Parser

    from .lalr import State

    make_state = State if state is None else state
    frontend = lark.parser
    driver = _Parser(conf.parse_table, conf.callbacks)  # its loop, fed through the state

    def attempt(work: str) -> Any:
        try:
            lexer: Any = frontend._make_lexer_thread(work)  # a LexerThread for text input
            return driver.parse_from_state(make_state(conf, lexer))
        except UnexpectedInput as exc:
            return _problem_of_lark(exc)
    return _recover(source, attempt)


@dataclass(frozen=True)
class _Problem:
    """A syntax error, from our parser or Lark's: the unexpected token (None where no terminal
    matches: a bad character), where (None: unknown, the end), and what the parser would take
    there instead."""

    token: Any
    pos: int | None
    accepted: frozenset[str]


def _problem_of_lark(exc: Any) -> _Problem:
    from lark.exceptions import UnexpectedToken

    try:
        accepted = set(exc.interactive_parser.accepts())
    except Exception:  # noqa: BLE001 - only a better message is lost
        accepted = set()
    accepted = accepted or set(getattr(exc, "expected", None) or getattr(exc, "allowed", None) or ())
    if isinstance(exc, UnexpectedToken):
        return _Problem(exc.token, getattr(exc.token, "start_pos", None), frozenset(accepted))
    return _Problem(None, getattr(exc, "pos_in_stream", None), frozenset(accepted))


def _recover(source: SourceFile, attempt: Callable[[str], Any]
             ) -> tuple[ast.Module | None, list[Diagnostic]]:
    """Parse with `attempt(text)` (the module, or a _Problem), poisoning each broken line and
    trying again, up to MAX_SYNTAX_ERRORS."""
    text = source.text
    work = text.replace(POISON, "?").replace(POISON_BLOCK, "?") + "\n"
    diagnostics: list[Diagnostic] = []
    while True:
        module = attempt(work)
        if module.__class__ is not _Problem:
            if diagnostics:
                return None, diagnostics
            return module, []
        problem: _Problem = module
        diagnostics.append(_syntax_diagnostic(problem, source, work))
        if len(diagnostics) >= MAX_SYNTAX_ERRORS:
            last = diagnostics.pop()
            diagnostics.append(_with_note(last, f"stopped after {MAX_SYNTAX_ERRORS} syntax "
                                                "errors; fix these and run again"))
            return None, diagnostics
        poisoned = _poison(work, problem)
        if poisoned is None or poisoned == work:
            return None, diagnostics
        work = poisoned


def __getattr__(name: str) -> Any:
    """The Lark-backed driver's classes (lang.lalr.Conf, State), for the tests: they import
    Lark, so only on use."""
    if name in ("Conf", "State"):
        from . import lalr
        return getattr(lalr, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --- error recovery ---------------------------------------------------------------------------


def _error_pos(problem: _Problem, work: str) -> int:
    token = problem.token
    if token is not None and token.type == "$END" or problem.pos is None:
        return len(work)
    return problem.pos


def _poison(work: str, problem: _Problem) -> str | None:
    """Replace the line holding the error by a same-length marker the grammar accepts."""
    if problem.token is not None and problem.token.type == "$END":
        return None  # an unclosed block at the end: nothing later to recover for
    pos = min(_error_pos(problem, work), len(work) - 1)
    start = work.rfind("\n", 0, pos) + 1
    end = work.find("\n", pos)
    end = len(work) if end < 0 else end
    line = work[start:end]
    stripped = line.lstrip()
    indent = len(line) - len(stripped)
    word = stripped.split(None, 1)[0].upper() if stripped else ""
    word = "".join(ch for ch in word if ch.isalnum() or ch == "_")
    error_on_first_word = start + indent >= pos
    if word in _BLOCK_WORDS and not _is_poison(stripped):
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


def _syntax_diagnostic(problem: _Problem, source: SourceFile, work: str) -> Diagnostic:
    pos = min(_error_pos(problem, work), len(source.text))
    if problem.token is None:
        return _bad_character(problem, source, pos)
    token = problem.token
    expected = {t for t in problem.accepted if t not in ("POISON", "POISON_BLOCK")}
    end = pos if token.type in ("_NL", "$END") else min(pos + len(str(token)), len(source.text))
    span = source.span(pos, end)
    found = _describe_token(token)
    if token.type == "$END":
        return _unclosed_block(source, span, expected)
    if token.type == "END" and "END" not in expected and "MOVEJ" in expected:
        return error("E001", "END without a matching REPEAT or PROC", span, "nothing to close",
                     help="remove this line, or add the REPEAT or PROC it should close")
    statement_word = _statement_word(source, pos, expected)
    if statement_word is not None:  # `MOVE p`: a NAME could start an assignment `n = ...`
        token, span = statement_word
        expected = {"MOVEJ"}
    if "MOVEJ" in expected and token.type == "NAME":
        word = str(token)
        hint = _HABITS.get(word.upper())
        glued = _glued(word, _COMMANDS)
        help_text: str | None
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
    if token.type in ("PROC", "INCLUDE", "POS", "JPOS", "FRAME", "TOOL", "INPUT", "OUTPUT") \
            and "MOVEJ" in expected:
        return error("E001", f"{token.type} is only allowed at the top level of a file, "
                             "not inside PROC or REPEAT", span, "move this out of the block")
    if "NAME" in expected and token.type in KEYWORDS:
        return error("E001", f"`{token}` is a keyword and cannot be used as a name", span,
                     "expected a name here", help=f"choose another name, e.g. `{str(token).lower()}_1`")
    want = _expected_words(_without_operators(expected))
    extra = {}
    glued = _glued(str(token), [k for k in KEYWORDS if k in expected]) \
        if token.type == "NAME" else None
    if glued is not None:
        extra["help"] = _glued_help(glued)
    elif "COMMA" in expected and token.type in ("NUMBER", "MINUS", "PLUS", "NAME"):
        extra["help"] = "values are separated by commas: add a ',' before this"
    else:
        usage = _usage_of_line(source, pos)
        if usage is not None:
            extra["help"] = usage
    return error("E001", f"unexpected {found}; expected {want}", span, f"expected {want}", **extra)


#: How each statement that is new in issue 13 is written, for the help line of a syntax error.
_USAGE = {
    "VAR": "write e.g. `VAR n = 3` or `VAR h = 50 mm`",
    "FOR": "write e.g. `FOR i = 0 TO 2` (or `... STEP 1`), its statements, then `END`",
    "WHILE": "write e.g. `WHILE n < 3`, its statements, then `END`",
    "IF": "write e.g. `IF n > 2 THEN`, then ELSEIF/ELSE if needed, and `END`",
    "ELSEIF": "write e.g. `ELSEIF n > 2 THEN`",
    "SET": "write e.g. `SET OUT[1] ON` or `SET valve OFF`",
    "WAIT": "WAIT waits for a digital input: `WAIT IN[3] ON [TIMEOUT 5 s]`; to pause for a "
            "time, write `DELAY 2`",
    "INPUT": "write e.g. `INPUT part = IN[3]`",
    "OUTPUT": "write e.g. `OUTPUT valve = OUT[1]`",
    "TOOL": "write e.g. `TOOL 160 mm`",
    "FRAME": "write e.g. `FRAME table = 400, 0, 50, 30` (x, y, z in mm, rotation about z in deg)",
    "ZONE": "write e.g. `ZONE 10 mm` or `ZONE FINE`",
    "ON": "a WAIT's handler is `ON TIMEOUT`, its statements, then `END`",
}


def _usage_of_line(source: SourceFile, pos: int) -> str | None:
    text = source.text
    start = text.rfind("\n", 0, pos) + 1
    words = text[start:pos + 1].split(None, 1)
    return _USAGE.get(words[0].upper()) if words else None


#: Operators that may follow any complete value: listing them all after every value would bury
#: what the statement itself still needs.
_OPERATORS = frozenset(("STAR", "SLASH", "COMPARE", "AND", "OR", "RSQB"))


def _without_operators(expected: set[str]) -> set[str]:
    if "NAME" in expected or "NUMBER" in expected:  # a value may start here: +/- are unary
        return expected - _OPERATORS
    return expected - _OPERATORS - {"MINUS", "PLUS"}


def _statement_word(source: SourceFile, pos: int, expected: set[str]) -> tuple[Token, Span] | None:
    """The first word of the line when the error is right after it and only `=` would have
    fitted: the word was meant as a command (`MOVE p`, `SPEED50`), not as an assignment."""
    if "EQUAL" not in expected or len(expected) > 1:
        return None
    text = source.text
    start = text.rfind("\n", 0, pos) + 1
    line = text[start:pos]
    stripped = line.lstrip(" \t\f\r")
    words = stripped.split()
    if len(words) != 1 or not words[0].replace("_", "a").isalnum():
        return None
    begin = start + len(line) - len(stripped)
    span = source.span(begin, begin + len(words[0]))
    return Token("NAME", words[0], begin, span.line, span.column), span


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


def _bad_character(problem: _Problem, source: SourceFile, pos: int) -> Diagnostic:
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
    allowed = _without_operators({t for t in problem.accepted if not t.startswith("POISON")})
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
        if word in _BLOCK_WORDS:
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
        rest = [t for t in rest if t not in ("NUMBER", "MINUS", "PLUS", "NAME", "LPAR", "IN",
                                             "OUT", "NOT")]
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
_Delay = fast_constructor(ast.Delay)
_Grip = fast_constructor(ast.Grip)
_Repeat = fast_constructor(ast.Repeat)
_Param = fast_constructor(ast.Param)
_ProcDef = fast_constructor(ast.ProcDef)
_Call = fast_constructor(ast.Call)
_Include = fast_constructor(ast.Include)
_PosDef = fast_constructor(ast.PosDef)
_Poison = fast_constructor(ast.Poison)
_BinOp = fast_constructor(ast.BinOp)
_Compare = fast_constructor(ast.Compare)
_Logic = fast_constructor(ast.Logic)
_Not = fast_constructor(ast.Not)
_Signal = fast_constructor(ast.Signal)
_Fine = fast_constructor(ast.Fine)
_ZoneSetting = fast_constructor(ast.ZoneSetting)
_Tool = fast_constructor(ast.Tool)
_FrameDef = fast_constructor(ast.FrameDef)
_VarDef = fast_constructor(ast.VarDef)
_Assign = fast_constructor(ast.Assign)
_For = fast_constructor(ast.For)
_While = fast_constructor(ast.While)
_Break = fast_constructor(ast.Break)
_Continue = fast_constructor(ast.Continue)
_SignalDef = fast_constructor(ast.SignalDef)
_SetOutput = fast_constructor(ast.SetOutput)
_WaitInput = fast_constructor(ast.WaitInput)
_OnTimeout = fast_constructor(ast.OnTimeout)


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
    return tuple(c for c in children if not isinstance(c, str))


@dataclass(frozen=True)
class _Context:
    """What the callbacks of one parse need to know: the file name (for spans) and whether
    the text has a '+' at all (with none, there are no PLUS tokens to filter out)."""

    file: str
    plus: bool


@dataclass(frozen=True)
class _Option:
    """One option of a move (SPEED, ZONE, IN frame) until the move's callback sorts them."""

    kind: str
    value: object
    keyword: Span
    end: Span


@dataclass(frozen=True)
class _Clause:
    """An ELSEIF (condition set) or ELSE (condition None) clause, for if_block."""

    condition: object
    body: tuple
    header: Span


_IfNode = fast_constructor(ast.If)
_Branch = fast_constructor(ast.Branch)


def _exprs(children) -> list:
    """The AST nodes among `children` (no tokens)."""
    return [c for c in children if not isinstance(c, str)]


def attach_handlers(statements: tuple) -> tuple:
    """Fold each `ON TIMEOUT ... END` into the WAIT ... TIMEOUT just before it.

    The handler is a statement of its own in the grammar (one token of lookahead cannot tell
    a WAIT's handler from the next statement), so the folding happens here, for every body;
    one that follows no WAIT with a TIMEOUT stays an ast.OnTimeout, reported as E080."""
    on_timeout = ast.OnTimeout
    for s in statements:  # (a plain loop: no generator step per statement of every body)
        if s.__class__ is on_timeout:
            break
    else:
        return statements
    out: list = []
    for statement in statements:
        previous = out[-1] if out else None
        if statement.__class__ is ast.OnTimeout and previous.__class__ is ast.WaitInput \
                and previous.handler is None and previous.timeout is not None:
            out[-1] = replace(previous, handler=statement.body, handler_span=statement.header,
                              span=previous.span)
        else:
            out.append(statement)
    return tuple(out)


class _ToAst:
    """Rule callbacks for the embedded transformer, bound to one immutable `_Context`.

    Deliberately not a lark.Transformer: Lark would route every rule without a method here (the
    inlined `_expr`, `_stmt`, ...) through Transformer.__default__, two extra calls per reduction;
    without it they get Lark's plain Tree constructor, as in a bare parse.
    """

    def __init__(self, context: _Context):
        self.file = context.file  # plain attributes: read on every reduction
        self.plus = context.plus

    def start(self, children):
        return _Module(self.file, attach_handlers(tuple(children)))

    # expressions
    def number(self, children):
        token = children[0]
        if len(children) == 1:  # (the span made here: the most frequent node of all)
            return _Number(str(token), None, make_span(
                self.file, token.start_pos, token.end_pos, token.line, token.column,
                token.end_line, token.end_column))
        unit_token = children[1]
        unit = str(unit_token).lower()
        return _Number(str(token), _UNITS.get(unit, unit), _tokens(self.file, token, unit_token))

    def name(self, children):
        token = children[0]
        return _Name(str(token), make_span(self.file, token.start_pos, token.end_pos, token.line,
                                           token.column, token.end_line, token.end_column))

    def neg(self, children):
        operand = children[-1]
        return _Neg(operand, _from_token(self.file, children[0], operand.span))

    def apply(self, children):
        func = children[0]
        file = self.file
        args = _values(children[1:-1]) if self.plus else tuple(children[1:-1])
        return _Apply(str(func), _token_span(file, func), args, _tokens(file, func, children[-1]))

    def _binary(self, children, make, lower: bool = False):
        left, op, right = children[0], children[1], children[-1]
        text = str(op).lower() if lower else str(op)
        return make(text, left, right, _spans(self.file, left.span, right.span))

    def add(self, children):
        left, op, right = children[0], children[1], children[-1]
        file = self.file
        return _BinOp(str(op), left, right, _spans(file, left.span, right.span),
                      _token_span(file, op))

    def mul(self, children):
        left, op, right = children[0], children[1], children[-1]
        file = self.file
        return _BinOp(str(op), left, right, _spans(file, left.span, right.span),
                      _token_span(file, op))

    def compare(self, children):
        return self._binary(children, _Compare)

    def or_op(self, children):
        return self._binary(children, _Logic, lower=True)

    def and_op(self, children):
        return self._binary(children, _Logic, lower=True)

    def not_op(self, children):
        operand = children[-1]
        return _Not(operand, _from_token(self.file, children[0], operand.span))

    def group(self, children):
        return children[-2]  # ( expr ): the expression itself; the formatter keeps the parens

    def signal(self, children):
        keyword = children[0]
        return _Signal(keyword.type == "OUT", children[-2], _tokens(self.file, keyword, children[-1]))

    def fine(self, children):
        return _Fine(_token_span(self.file, children[0]))

    def target(self, children):
        first, last = children[0], children[-1]
        if isinstance(first, str):  # a unary plus: the target starts at the '+'
            return _Target(_values(children), _from_token(self.file, first, last.span))
        if len(children) == 1:
            return _Target((first,), first.span)
        if self.plus:
            children = _values(children)
        return _Target(tuple(children), _spans(self.file, first.span, last.span))

    # motion
    def move_speed(self, children):
        value = children[-1]
        return _Option("speed", value, _token_span(self.file, children[0]), value.span)

    def move_zone(self, children):
        value = children[-1]
        return _Option("zone", value, _token_span(self.file, children[0]), value.span)

    def move_frame(self, children):
        token = children[-1]
        name = _Name(str(token), _token_span(self.file, token))
        return _Option("frame", name, _token_span(self.file, children[0]), name.span)

    @staticmethod
    def _options(options) -> tuple:
        """(speed, zone, frame, repeated keyword spans) from a move's options."""
        found: dict = {}
        repeated: list = []
        for option in options:
            if option.kind in found:
                repeated.append(option.keyword)
            else:
                found[option.kind] = option.value
        return found.get("speed"), found.get("zone"), found.get("frame"), tuple(repeated)

    def movej(self, children):
        if len(children) == 2:
            target = children[1]
            return _MoveJ(target, None, _from_token(self.file, children[0], target.span), None,
                          None, ())
        speed, zone, frame, repeated = self._options(children[2:])
        return _MoveJ(children[1], speed, _from_token(self.file, children[0], children[-1].end),
                      zone, frame, repeated)

    def moves(self, children):
        if len(children) == 2:
            target = children[1]
            return _MoveS(target, None, _from_token(self.file, children[0], target.span), None,
                          None, ())
        speed, zone, frame, repeated = self._options(children[2:])
        return _MoveS(children[1], speed, _from_token(self.file, children[0], children[-1].end),
                      zone, frame, repeated)

    def movec(self, children):
        if len(children) == 4:
            return _MoveC(children[1], children[3], None,
                          _from_token(self.file, children[0], children[3].span), None, None, ())
        speed, zone, frame, repeated = self._options(children[4:])
        return _MoveC(children[1], children[3], speed,
                      _from_token(self.file, children[0], children[-1].end), zone, frame, repeated)

    def home(self, children):
        keyword = children[0]
        if len(children) == 1:
            return _Home(None, _token_span(self.file, keyword), None, None, ())
        speed, zone, frame, repeated = self._options(children[1:])
        return _Home(speed, _from_token(self.file, keyword, children[-1].end), zone, frame,
                     repeated)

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

    def zone_setting(self, children):
        value = children[-1]
        return _ZoneSetting(value, _from_token(self.file, children[0], value.span))

    def tool(self, children):
        value = children[-1]
        return _Tool(value, _from_token(self.file, children[0], value.span))

    def frame_def(self, children):
        name = children[1]
        values = tuple(_exprs(children[2:]))
        file = self.file
        return _FrameDef(str(name), _token_span(file, name), values,
                         _from_token(file, children[0], values[-1].span))

    # structure
    def repeat(self, children):
        keyword = children[0]
        first = 1
        while isinstance(children[first], str):  # skip unary pluses
            first += 1
        count = children[first]
        file = self.file
        return _Repeat(count, attach_handlers(tuple(children[first + 1:-1])),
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
        return _ProcDef(str(name), _token_span(file, name), params, attach_handlers(tuple(body)),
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

    # variables and control flow
    def var_def(self, children):
        name, value = children[1], children[-1]
        file = self.file
        return _VarDef(str(name), _token_span(file, name), value,
                       _from_token(file, children[0], value.span))

    def assign(self, children):
        name, value = children[0], children[-1]
        file = self.file
        name_span = _token_span(file, name)
        return _Assign(str(name), name_span, value, _from_token(file, name, value.span))

    def for_loop(self, children):
        keyword, var = children[0], children[1]
        file = self.file
        inner = [c for c in children[2:-1] if not isinstance(c, str)]
        parts = [c for c in inner if c.__class__ in _EXPRESSIONS]  # start, stop[, step]
        body = [c for c in inner if c.__class__ not in _EXPRESSIONS]
        step = parts[2] if len(parts) > 2 else None
        return _For(str(var), _token_span(file, var), parts[0], parts[1], step,
                    attach_handlers(tuple(body)), _from_token(file, keyword, parts[-1].span),
                    _tokens(file, keyword, children[-1]))

    def while_loop(self, children):
        keyword = children[0]
        rest = _exprs(children[1:-1])
        condition = rest[0]
        file = self.file
        return _While(condition, attach_handlers(tuple(rest[1:])),
                      _from_token(file, keyword, condition.span),
                      _tokens(file, keyword, children[-1]))

    def elseif_clause(self, children):
        rest = _exprs(children[1:])
        condition = rest[0]
        then = next(c for c in children if isinstance(c, str) and c.type == "THEN")
        return _Clause(condition, attach_handlers(tuple(rest[1:])),
                       _tokens(self.file, children[0], then))

    def else_clause(self, children):
        return _Clause(None, attach_handlers(tuple(_exprs(children[1:]))),
                       _token_span(self.file, children[0]))

    def if_block(self, children):
        keyword = children[0]
        file = self.file
        rest = _exprs(children[1:-1])
        condition = rest[0]
        then = next(c for c in children if isinstance(c, str) and c.type == "THEN")
        header = _tokens(file, keyword, then)
        body = []
        clauses = []
        for child in rest[1:]:
            if child.__class__ is _Clause:
                clauses.append(child)
            else:
                body.append(child)
        branches = [_Branch(condition, attach_handlers(tuple(body)), header)]
        orelse = None
        else_span = None
        for clause in clauses:
            if clause.condition is None:
                orelse, else_span = clause.body, clause.header
            else:
                branches.append(_Branch(clause.condition, clause.body, clause.header))
        return _IfNode(tuple(branches), orelse, else_span, header,
                       _tokens(file, keyword, children[-1]))

    def break_(self, children):
        return _Break(_token_span(self.file, children[0]))

    def continue_(self, children):
        return _Continue(_token_span(self.file, children[0]))

    # I/O
    def signal_def(self, children):
        keyword, name, signal = children[0], children[1], children[-1]
        file = self.file
        return _SignalDef(keyword.type == "OUTPUT", str(name), _token_span(file, name), signal,
                          _from_token(file, keyword, signal.span))

    def set_output(self, children):
        keyword, state = children[0], children[-1]
        signal = _exprs(children[1:-1])[0]
        return _SetOutput(signal, state.type == "ON", _tokens(self.file, keyword, state))

    def wait_input(self, children):
        keyword = children[0]
        file = self.file
        state_index = next(i for i, c in enumerate(children)
                           if isinstance(c, str) and c.type in ("ON", "OFF"))
        signal = _exprs(children[1:state_index])[0]
        state = children[state_index]
        timeout_exprs = _exprs(children[state_index + 1:])
        timeout = timeout_exprs[0] if timeout_exprs else None
        end = _from_token(file, keyword, timeout.span) if timeout is not None \
            else _tokens(file, keyword, state)
        return _WaitInput(signal, state.type == "ON", timeout, None, end, None)

    def on_timeout(self, children):
        keyword = children[0]
        file = self.file
        return _OnTimeout(attach_handlers(tuple(_exprs(children[2:-1]))),
                          _tokens(file, keyword, children[1]),
                          _tokens(file, keyword, children[-1]))

    def poison(self, children):
        return _Poison(_token_span(self.file, children[0]))

    def poison_block(self, children):
        return _Poison(_tokens(self.file, children[0], children[-1]))


_EXPRESSIONS = (ast.Number, ast.Name, ast.Neg, ast.Apply, ast.BinOp, ast.Compare, ast.Logic,
                ast.Not, ast.Signal)


