"""Re-parsing only what changed, for an editor that re-checks on every keystroke.

A script is a sequence of top-level statements, one per line, and blocks (REPEAT, PROC) that
close with END; a top-level chunk parses the same on its own as inside the whole file. So a
`ParseCache` splits the text into chunks, parses only those it has not seen (Lark is most of
the cost of a language check), and moves the cached trees of the others to where they are now.
Anything unusual (a syntax error, a block that does not balance) falls back to parsing the
whole file, so results, diagnostics included, are always those of `parser.parse`; a property
test holds that.
"""

from __future__ import annotations

import functools
import re
from dataclasses import fields

from . import ast
from .diagnostics import Diagnostic
from .parser import POISON, POISON_BLOCK, parse
from .source import SourceFile, Span, fast_constructor, make_span

_OPENS = re.compile(r"[ \t\f\r]*(REPEAT|PROC)(?![A-Za-z0-9_])", re.IGNORECASE)
_CLOSES = re.compile(r"[ \t\f\r]*END(?![A-Za-z0-9_])", re.IGNORECASE)


class ParseCache:
    """One editor document's parse trees by chunk; `parse` is a drop-in for parser.parse.

    Keeps only the chunks of the latest text of each file, so memory stays that of one tree.
    """

    def __init__(self) -> None:
        self._files: dict[str, dict[tuple[str, int, int], tuple]] = {}

    def parse(self, source: SourceFile) -> tuple[ast.Module | None, list[Diagnostic]]:
        chunks = split(source.text)
        if chunks is None:
            return parse(source)
        old = self._files.get(source.name, {})
        moved = {text: key for key in old for text in (key[0],)}
        new: dict[tuple[str, int, int], tuple] = {}
        body: list = []
        for text, start, line in chunks:
            key = (text, start, line)
            statements = old.get(key)
            if statements is None:
                was = moved.get(text)
                if was is not None:
                    statements = shift(old[was], start - was[1], line - was[2])
                else:
                    module, problems = parse(SourceFile.from_text(source.name, text))
                    if module is None or problems:
                        self._files.pop(source.name, None)
                        return parse(source)  # the whole file's own diagnostics
                    statements = shift(module.body, start, line - 1)
            new[key] = statements
            body.extend(statements)
        self._files[source.name] = new
        return ast.Module(source.name, tuple(body)), []


def split(text: str) -> list[tuple[str, int, int]] | None:
    """Top-level chunks as (text, start offset, first line), or None when blocks do not balance
    or the text holds the parser's own markers."""
    if POISON in text or POISON_BLOCK in text:
        return None
    chunks = []
    depth = 0
    start = 0
    first_line = 1
    offset = 0
    line_number = 1
    while offset < len(text):
        newline = text.find("\n", offset)  # the grammar's only line break (not \r, \f, ...)
        end = len(text) if newline < 0 else newline + 1
        if _OPENS.match(text, offset, end):
            depth += 1
        elif _CLOSES.match(text, offset, end):
            depth -= 1
            if depth < 0:
                return None
        offset = end
        line_number += 1
        if depth == 0:
            chunks.append((text[start:offset], start, first_line))
            start, first_line = offset, line_number
    if depth != 0:
        return None
    if start < len(text):
        chunks.append((text[start:], start, first_line))
    return chunks


def shift(statements: tuple, offset: int, lines: int) -> tuple:
    """The same trees `offset` characters and `lines` lines further down the file."""
    if offset == 0 and lines == 0:
        return statements
    return tuple(_shift(s, offset, lines) for s in statements)


def _shift(node, offset: int, lines: int):
    cls = node.__class__
    if cls is Span:
        return make_span(node.file, node.start + offset, node.end + offset, node.line + lines,
                         node.column, node.end_line + lines, node.end_column)
    if cls is tuple:
        return tuple(_shift(v, offset, lines) for v in node)
    shape = _shape(cls)
    if shape is None:
        return node  # str, None, bool
    make, names = shape
    return make(*[_shift(getattr(node, n), offset, lines) for n in names])


@functools.cache
def _shape(cls):
    """(constructor, field names) of an AST class, or None for plain values."""
    if cls.__module__ != ast.__name__ or not hasattr(cls, "__dataclass_fields__"):
        return None
    return fast_constructor(cls), tuple(f.name for f in fields(cls))
