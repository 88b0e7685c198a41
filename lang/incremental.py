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
from dataclasses import fields, is_dataclass

from . import ast
from .diagnostics import Diagnostic
from .parser import POISON, POISON_BLOCK, attach_handlers, parse
from .source import SourceFile, fast_constructor, make_span

_OPENS = re.compile(r"[ \t\f\r]*(REPEAT|PROC|FOR|WHILE|IF|ON)(?![A-Za-z0-9_])", re.IGNORECASE)
_CLOSES = re.compile(r"[ \t\f\r]*END(?![A-Za-z0-9_])", re.IGNORECASE)
#: Deeper blocks go to the whole-file parse: `shift` recurses per level (the parser does not,
#: and takes 1000-deep nests), and the resolver refuses more than 100 levels anyway (E016).
MAX_SHIFT_DEPTH = 100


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
                elif _deep(text):
                    self._files.pop(source.name, None)
                    return parse(source)  # `shift` recurses per nested expression
                else:
                    module, problems = parse(SourceFile.from_text(source.name, text))
                    if module is None or problems:
                        self._files.pop(source.name, None)
                        return parse(source)  # the whole file's own diagnostics
                    statements = shift(module.body, start, line - 1)
            new[key] = statements
            body.extend(statements)
        self._files[source.name] = new
        # A WAIT and its `ON TIMEOUT` block are two top-level chunks: fold them as parse does.
        return ast.Module(source.name, attach_handlers(tuple(body))), []


def _deep(text: str) -> bool:
    """Whether a chunk may hold expressions too deep for the recursive `shift`."""
    if len(text) < MAX_SHIFT_DEPTH:
        return False
    return any(sum(line.count(c) for c in "(+-*/<>=") > MAX_SHIFT_DEPTH
               for line in text.split("\n") if len(line) > MAX_SHIFT_DEPTH)


def split(text: str) -> list[tuple[str, int, int]] | None:
    """Top-level chunks as (text, start offset, first line), or None when blocks do not balance,
    nest deeper than MAX_SHIFT_DEPTH, or the text holds the parser's own markers."""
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
            if depth > MAX_SHIFT_DEPTH:
                return None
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
    shifters = _shifters()
    return tuple(shifters[s.__class__](s, offset, lines) for s in statements)


_PLAIN = ("str", "bool", "str | None", "int", "float")


@functools.cache
def _shifters() -> dict:
    """One generated function per AST class that rebuilds a node with moved spans.

    Generated from the dataclass fields (as dataclasses builds __init__), so moving a tree
    costs about one constructor call per node: a generic getattr loop was slower than Lark.
    """
    classes = [c for c in vars(ast).values()
               if isinstance(c, type) and c.__module__ == ast.__name__ and is_dataclass(c)]
    shifters: dict = {}
    namespace: dict = {"S": make_span, "SH": shifters}
    for cls in classes:
        namespace["make_" + cls.__name__] = fast_constructor(cls)
        args = []
        for f in fields(cls):
            value = f"n.{f.name}"
            if f.type == "Span":
                args.append(f"S({value}.file, {value}.start + d, {value}.end + d, "
                            f"{value}.line + l, {value}.column, {value}.end_line + l, "
                            f"{value}.end_column)")
            elif f.type == "Span | None":
                args.append(f"(None if {value} is None else S({value}.file, {value}.start + d, "
                            f"{value}.end + d, {value}.line + l, {value}.column, "
                            f"{value}.end_line + l, {value}.end_column))")
            elif f.type == "tuple[Span, ...]":
                args.append(f"tuple([S(v.file, v.start + d, v.end + d, v.line + l, v.column, "
                            f"v.end_line + l, v.end_column) for v in {value}])")
            elif f.type.startswith("tuple") and f.type.endswith("| None"):
                args.append(f"(None if {value} is None else "
                            f"tuple([SH[v.__class__](v, d, l) for v in {value}]))")
            elif f.type in _PLAIN:
                args.append(value)
            elif f.type.startswith("tuple"):
                args.append(f"tuple([SH[v.__class__](v, d, l) for v in {value}])")
            else:  # one node, or None
                args.append(f"(None if {value} is None else SH[{value}.__class__]({value}, d, l))")
        code = (f"def shift_{cls.__name__}(n, d, l):\n"
                f"    return make_{cls.__name__}({', '.join(args)})\n")
        exec(code, namespace)  # noqa: S102 - built from the AST's own field names
        shifters[cls] = namespace[f"shift_{cls.__name__}"]
    return shifters
