"""Definitions and references of a program's names, across its INCLUDEs, for navigation.

Built from the syntax trees of every file the compiler read. Names follow the resolver's
rules: case-sensitive; inside a PROC a name is its parameter if it has one of that name, else
a position (POS/JPOS); CALL names a procedure. Procedures and positions are separate spaces.
"""

from __future__ import annotations

from dataclasses import dataclass

from lang import ast
from lang.parser import parse
from lang.source import SourceFile, Span


@dataclass(frozen=True)
class Symbol:
    name: str
    kind: str  # "POS", "JPOS", "PROC" or "PARAM"
    name_span: Span
    span: Span  # the whole definition (for a PROC: through its END)
    params: tuple[str, ...] = ()  # PROC parameters
    scope: str | None = None  # the PROC a parameter belongs to

    @property
    def key(self) -> tuple:
        space = "proc" if self.kind == "PROC" else "value"
        return (space, self.scope, self.name)


@dataclass(frozen=True)
class Reference:
    name: str
    span: Span
    key: tuple  # Symbol.key of what it refers to (may name nothing defined)
    proc: str | None = None  # the PROC whose body it is in


@dataclass(frozen=True)
class Index:
    symbols: tuple[Symbol, ...]
    references: tuple[Reference, ...]

    def symbol(self, key: tuple) -> Symbol | None:
        return next((s for s in self.symbols if s.key == key), None)

    def at(self, file: str, offset: int) -> tuple[Symbol | None, Reference | None]:
        """The symbol defined or referenced at a place (a name's span includes its end)."""
        for s in self.symbols:
            if s.name_span.file == file and s.name_span.start <= offset <= s.name_span.end:
                return s, None
        for r in self.references:
            if r.span.file == file and r.span.start <= offset <= r.span.end:
                return self.symbol(r.key), r
        return None, None

    def uses(self, key: tuple) -> list[Span]:
        return [r.span for r in self.references if r.key == key]

    def enclosing_proc(self, file: str, offset: int) -> Symbol | None:
        return next((s for s in self.symbols if s.kind == "PROC" and s.span.file == file
                     and s.span.start <= offset <= s.span.end), None)

    def visible(self, file: str, offset: int) -> list[Symbol]:
        """Names usable as values at a place: the enclosing PROC's parameters, then positions."""
        proc = self.enclosing_proc(file, offset)
        params = [s for s in self.symbols if s.kind == "PARAM" and proc and s.scope == proc.name]
        return params + [s for s in self.symbols if s.kind in ("POS", "JPOS")]


def build_index(sources: dict[str, SourceFile], parser=parse) -> Index | None:
    """The index of every file in `sources`, or None if one of them does not parse."""
    modules = []
    for source in sources.values():
        module, _ = parser(source)
        if module is None:
            return None
        modules.append(module)
    symbols: list[Symbol] = []
    references: list[Reference] = []
    for module in modules:
        for statement in module.body:
            _top(statement, symbols, references)
    return Index(tuple(symbols), tuple(references))


def _top(s, symbols: list, references: list) -> None:
    if isinstance(s, ast.PosDef):
        symbols.append(Symbol(s.name, "JPOS" if s.joint else "POS", s.name_span, s.span))
        _target(s.value, None, (), references)
    elif isinstance(s, ast.ProcDef):
        params = tuple(p.name for p in s.params)
        symbols.append(Symbol(s.name, "PROC", s.name_span, s.span, params))
        for p in s.params:
            symbols.append(Symbol(p.name, "PARAM", p.span, p.span, scope=s.name))
        _body(s.body, s.name, params, references)
    else:
        _body((s,), None, (), references)


def _body(body, proc: str | None, params: tuple[str, ...], references: list) -> None:
    """References of a block in source order; an explicit stack, as the parser takes nests
    deeper than Python's recursion limit (a recursive walk raised on 1000-deep REPEATs)."""
    pending = [iter(body)]
    while pending:
        s = next(pending[-1], None)
        if s is None:
            pending.pop()
        elif isinstance(s, (ast.MoveJ, ast.MoveS)):
            _target(s.target, proc, params, references)
            _expr(s.speed, proc, params, references)
        elif isinstance(s, ast.MoveC):
            _target(s.target, proc, params, references)
            _target(s.via, proc, params, references)
            _expr(s.speed, proc, params, references)
        elif isinstance(s, ast.Home):
            _expr(s.speed, proc, params, references)
        elif isinstance(s, (ast.SetSpeed, ast.Delay)):
            _expr(s.value, proc, params, references)
        elif isinstance(s, ast.Repeat):
            _expr(s.count, proc, params, references)
            pending.append(iter(s.body))
        elif isinstance(s, ast.Call):
            references.append(Reference(s.name, s.name_span, ("proc", None, s.name), proc))
            for a in s.args:
                _expr(a, proc, params, references)


def _target(target: ast.Target, proc, params, references: list) -> None:
    for value in target.values:
        _expr(value, proc, params, references)


def _expr(e, proc, params, references: list) -> None:
    """References in an expression in source order (explicit stack: OFFS nests can be deep)."""
    stack = [e]
    while stack:
        e = stack.pop()
        if isinstance(e, ast.Name):
            scope = proc if e.name in params else None
            references.append(Reference(e.name, e.span, ("value", scope, e.name), proc))
        elif isinstance(e, ast.Neg):
            stack.append(e.operand)
        elif isinstance(e, ast.Apply):
            stack.extend(reversed(e.args))
