"""The canonical layout of a robolang script, for `robolang fmt` and editor formatting.

One layout, so diffs show changes of meaning rather than of taste: keywords and built-in
functions in upper case, units in lower case, one space between words, none inside
parentheses, one after each comma, blocks (REPEAT, PROC) indented by two spaces, at most one
blank line in a row, no trailing whitespace, one final newline. Comments stay on their line,
and a trailing comment keeps its column when the code before it still fits.

The formatter works on tokens, line by line (comments are not in the syntax tree), and then
proves it changed nothing that matters: the syntax tree of the result, without positions, must
equal the original's. A script with syntax errors is not formatted: its diagnostics come back
instead, as from the parser.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, fields, is_dataclass

from .diagnostics import Diagnostic, error
from .parser import KEYWORDS, parse
from .resolver import BUILTINS
from .source import SourceFile, Span

INDENT = "  "
BLOCK_OPENERS = ("REPEAT", "PROC", "FOR", "WHILE", "IF", "ON")
#: Lines that close one block part and open the next: indented like the IF they belong to.
BLOCK_MIDDLES = ("ELSEIF", "ELSE")
#: Tokens after which + and - are binary operators (a value ends there).
_VALUE_ENDS = ("number", "unit", "value_name")
_KEYWORDS = frozenset(KEYWORDS)
_FUNCTIONS = frozenset(BUILTINS)
_ATTACHED_UNITS = ("%", "°")

# Token classes, tried in order at each position (the same words the grammar's lexer knows).
_TOKEN = re.compile(r"""
    (?P<ws>[ \t\f\r]+)
  | (?P<comment>[\#;][^\n]*)
  | (?P<string>"[^"\n]*")
  | (?P<number>([0-9]+(\.[0-9]*)?|\.[0-9]+)(e[+-]?[0-9]+)?)
  | (?P<name>[a-z_][a-z0-9_]*)
  | (?P<punct>==|!=|<>|<=|>=|[(),=+\-*/<>\[\]%°])
""", re.IGNORECASE | re.VERBOSE)
_UNIT = re.compile(r"[ \t\f\r]*((mm/s|m/s|mm|ms|m|deg|rad|s)(?![a-z0-9_])|%|°)", re.IGNORECASE)


@dataclass(frozen=True)
class Token:
    kind: str  # ws, comment, string, number, unit, name, punct, other
    text: str
    start: int  # column (0-based) in the line


@dataclass(frozen=True)
class FormatResult:
    """The formatted text, or None with the reasons it was not formatted."""

    text: str | None
    diagnostics: tuple[Diagnostic, ...] = ()

    def changed(self, original: str) -> bool:
        return self.text is not None and self.text != original


def format_source(text: str, filename: str = "<input>") -> FormatResult:
    """The canonical layout of `text`, checked to mean the same program."""
    source = SourceFile.from_text(filename, text)
    before, problems = parse(source)
    if before is None:
        return FormatResult(None, tuple(problems))
    formatted = layout(text, _name_positions(before))
    after, _ = parse(SourceFile.from_text(filename, formatted))
    if after is None or _shape(before) != _shape(after):
        # A bug of ours: refuse rather than change what the program means.
        return FormatResult(None, (error(
            "E999", "internal error (this is a bug in robolang): the formatted text would mean "
                    "a different program; the file was left as it is", source.span(0, 0), "",
            help="please report it with the script that triggered it"),))
    return FormatResult(formatted, ())


def layout(text: str, names: frozenset[tuple[int, int]] | None = None) -> str:
    """The canonical layout, without any check (see format_source).

    `names`: (line, column) of the words the parser read as names (1-based, as in spans). A
    word such as `to` is a keyword only where the grammar expects one (`PROC t(from, to)` keeps
    its parameter); without `names`, every keyword-like word is taken for a keyword."""
    newline = "\r\n" if "\r\n" in text else "\n"
    rows: list[list] = []  # [code, comment token or None], [] for a blank line
    depth = 0
    for number, raw in enumerate(text.replace("\r\n", "\n").split("\n"), start=1):
        tokens = tokenize(raw)
        code = [t for t in tokens if t.kind not in ("ws", "comment")]
        if names is not None:
            code = [Token("value_name", t.text, t.start)
                    if t.kind == "name" and (number, t.start + 1) in names else t for t in code]
        comment = next((t for t in tokens if t.kind == "comment"), None)
        if not code and comment is None:
            if rows and rows[-1]:
                rows.append([])
            continue
        first = code[0].text.upper() if code else ""
        keyword = bool(code) and code[0].kind == "name"
        if keyword and first in ("END",) + BLOCK_MIDDLES:
            depth = max(0, depth - 1)
        rows.append([INDENT * depth + join(code) if code else INDENT * depth, comment])
        if keyword and first in BLOCK_OPENERS + BLOCK_MIDDLES:
            depth += 1
    while rows and not rows[-1]:
        rows.pop()
    _align_definitions(rows)
    lines = [(_with_comment(row[0], row[1].text.rstrip(), row[1].start, row[0].strip() != "")
              if row[1] is not None else row[0]) if row else "" for row in rows]
    return newline.join(lines) + newline if lines else ""


def _align_definitions(rows: list[list]) -> None:
    """Line up the `=` of consecutive POS/JPOS lines, as a table of positions reads best."""
    run: list[list] = []
    for row in rows + [[]]:
        words = row[0].split(" ", 2) if row else []
        if len(words) == 3 and words[0].strip() in ("POS", "JPOS") and words[2].startswith("= "):
            run.append(row)
            continue
        width = max((len(r[0].split(" = ", 1)[0]) for r in run), default=0)
        for r in run:
            head, tail = r[0].split(" = ", 1)
            r[0] = head.ljust(width) + " = " + tail
        run = []


def tokenize(line: str) -> list[Token]:
    """Tokens of one line; characters the grammar does not know become one `other` token."""
    tokens: list[Token] = []
    pos = 0
    while pos < len(line):
        match = _TOKEN.match(line, pos)
        if match is None:
            tokens.append(Token("other", line[pos], pos))
            pos += 1
            continue
        kind = match.lastgroup or "other"
        tokens.append(Token(kind, match.group(), pos))
        pos = match.end()
        if kind == "number":
            unit = _UNIT.match(line, pos)
            if unit is not None:
                tokens.append(Token("unit", unit.group(1), unit.start(1)))
                pos = unit.end()
        elif kind == "comment":
            break
    return tokens


def join(code: list[Token]) -> str:
    """Tokens of one statement with canonical case and spacing."""
    parts: list[str] = []
    previous: Token | None = None
    for i, token in enumerate(code):
        text = _canonical(token, previous, code[i + 1] if i + 1 < len(code) else None)
        if previous is not None and _space_between(previous, token, code[i - 2] if i >= 2
                                                   else None):
            parts.append(" ")
        parts.append(text)
        previous = token
    return "".join(parts)


def _name_positions(module) -> frozenset[tuple[int, int]]:
    """(line, column) of every word the parser took as a name (see layout)."""
    from . import ast

    found: set[tuple[int, int]] = set()
    stack: list = [module]
    while stack:
        item = stack.pop()
        if isinstance(item, (tuple, list)):
            stack.extend(item)
            continue
        if not is_dataclass(item) or isinstance(item, (type, Span)):
            continue
        if isinstance(item, (ast.Name, ast.Param)):
            found.add((item.span.line, item.span.column))
        for f in fields(item):
            value = getattr(item, f.name)
            if f.name in ("name_span", "var_span") and isinstance(value, Span):
                found.add((value.line, value.column))
            elif not isinstance(value, (str, int, float, bool, Span)) and value is not None:
                stack.append(value)
    return frozenset(found)


def _canonical(token: Token, previous: Token | None, following: Token | None) -> str:
    if token.kind == "value_name":
        return token.text
    if token.kind == "name":
        upper = token.text.upper()
        if upper in _KEYWORDS:
            return upper
        calls_builtin = (following is not None and following.text == "("
                         and token.text.lower() in _FUNCTIONS
                         and (previous is None or previous.text.upper() not in ("PROC", "CALL")))
        return upper if calls_builtin else token.text
    if token.kind == "unit":
        return token.text.lower()
    return token.text


def _space_between(a: Token, b: Token, before_a: Token | None = None) -> bool:
    if b.text in (",", ")", "]") or a.text in ("(", "["):
        return False
    if b.text == "(" and a.kind in ("name", "value_name") and a.text.upper() not in _KEYWORDS:
        return False  # a call: OFFS(...), CALL go(...)
    if b.text == "(" and a.kind == "value_name":
        return False
    if b.text == "[" and a.text.upper() in ("IN", "OUT"):
        return False
    if a.kind == "punct" and a.text in ("-", "+") and not _binary(before_a):
        return False  # a unary sign sticks to its value
    if b.kind == "unit" and b.text in _ATTACHED_UNITS:
        return False
    return True


def _binary(before: Token | None) -> bool:
    """Whether a + or - after `before` is a binary operator (a value ends at `before`)."""
    if before is None:
        return False
    if before.kind in _VALUE_ENDS or before.text in (")", "]"):
        return True
    return before.kind == "name" and before.text.upper() not in _KEYWORDS


def _with_comment(line: str, comment: str, column: int, has_code: bool) -> str:
    if not has_code:
        return line + comment
    if len(line) + 1 <= column:
        return line.ljust(column) + comment
    return line + "  " + comment


def _shape(node) -> object:
    """A syntax tree without its positions (what a layout change must not touch).

    Flattened with an explicit stack, not recursion: the parser takes 1000-deep REPEAT nests,
    and so must the formatter (a recursive walk overflowed near 300 levels: E999)."""
    out: list = []
    stack: list = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, _Close):
            out.append(item)
        elif isinstance(item, Span):
            out.append(None)
        elif is_dataclass(item) and not isinstance(item, type):
            out.append(("node", type(item).__name__))
            children: list = []
            for f in fields(item):
                value = getattr(item, f.name)
                if f.name == "func" and isinstance(value, str):
                    value = value.lower()  # built-in names are case-insensitive
                children += [("field", f.name), value]
            stack.append(_CLOSE)
            stack.extend(reversed(children))
        elif isinstance(item, (tuple, list)):
            out.append(("seq", len(item)))
            stack.extend(reversed(item))
        else:
            out.append(item)
    return tuple(out)


class _Close:
    """Marks the end of a node's fields in a flattened shape."""

    def __eq__(self, other: object) -> bool:
        return isinstance(other, _Close)

    def __hash__(self) -> int:
        return 0


_CLOSE = _Close()
