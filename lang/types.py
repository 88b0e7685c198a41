"""Checks before anything runs, on every statement of every branch: units through expressions,
truth values where a condition is needed, variables declared before they are assigned, BREAK
inside a loop, move options at most once, ON TIMEOUT right after a WAIT with a TIMEOUT.

A dimension (lang/values.py: plain, length, angle, time, percent, speed, bool, position) is
inferred for each expression where it can be known without running: literals, variables from
the value they are declared with, signals, operators and functions. A procedure parameter's is
not known (each call may pass another), so expressions with one are checked when run.
"""

from __future__ import annotations

from typing import Any, Sequence

from . import ast, structure, values
from .diagnostics import Diagnostic, Label, error, warning
from .resolver import BUILTINS, MAX_DEPTH
from .source import Span

_LOOPS = (ast.For, ast.While, ast.Repeat)
_LEAVES = frozenset({ast.Name, ast.Number})
_MOVING = frozenset({ast.MoveJ, ast.MoveS, ast.MoveC, ast.Home, ast.Call})
_PLAIN_MOVES = frozenset({ast.MoveJ, ast.MoveS})  # (one target, options: speed, zone, frame)


class _Checker:
    def __init__(self, body: Sequence[ast.Statement]):
        self.diagnostics: list[Diagnostic] = []
        self.positions = {s.name for s in body if s.__class__ is ast.PosDef}
        self.frames = {s.name for s in body if s.__class__ is ast.FrameDef}
        self.signals = {s.name: s for s in body if s.__class__ is ast.SignalDef}
        self.globals: dict[str, str | None] = {}
        self.seen_signals: dict[str, ast.SignalDef] = {}
        self.tool: ast.Tool | None = None

    def report(self, diagnostic: Diagnostic) -> None:
        self.diagnostics.append(diagnostic)

    # --- statements ------------------------------------------------------------------------------

    def program(self, body: Sequence[ast.Statement]) -> None:
        statement: Any  # (dispatched on its exact class, which mypy does not narrow on)
        for statement in body:
            if statement.__class__ is ast.VarDef:
                self.globals.setdefault(statement.name, None)
            elif statement.__class__ is ast.For:
                self.globals.setdefault(statement.var, None)
        moved = False
        for statement in body:
            kind = statement.__class__  # (the AST classes are final)
            if kind is ast.ProcDef:
                local: dict[str, str | None] = {p.name: None for p in statement.params}
                for inner in _walk(statement.body):
                    if isinstance(inner, ast.VarDef):
                        local.setdefault(inner.name, None)
                    elif isinstance(inner, ast.For):
                        local.setdefault(inner.var, None)
                self.block(statement.body, local, loops=())
                continue
            if kind is ast.SignalDef:
                first = self.seen_signals.get(statement.name)
                if first is not None:
                    self.report(error("E079", f"signal `{statement.name}` is declared twice",
                                      statement.name_span, "declared again",
                                      secondary=(Label(first.name_span, "first declared here"),)))
                self.seen_signals.setdefault(statement.name, statement)
            if kind is ast.Tool:
                if self.tool is not None:
                    self.report(error("E081", "TOOL is given twice", statement.span,
                                      "second TOOL", secondary=(Label(self.tool.span, "first"),),
                                      help="a program has one tool: keep one TOOL line"))
                elif moved:
                    self.report(error("E081", "TOOL must come before the first move",
                                      statement.span, "after a move",
                                      help="move the TOOL line to the top of the program"))
                self.tool = statement
            if kind in _MOVING:
                moved = True
            self.statement(statement, None, ())
        first_var: dict[str, ast.VarDef] = {}  # (one pass: a scan of the body per name was
        for statement in body:  # quadratic in a program of many variables)
            if statement.__class__ is ast.VarDef:
                first_var.setdefault(statement.name, statement)
        for name in self.globals:
            self.clash(name, first_var.get(name))

    def clash(self, name: str, first: ast.VarDef | None) -> None:
        """E073 where the first top-level VAR of `name` takes a position's, frame's or
        signal's name."""
        if first is None:
            return
        kind = "a position" if name in self.positions else "a frame" \
            if name in self.frames else "a signal" if name in self.signals else None
        if kind:
            self.report(error("E073", f"`{name}` is already {kind}", first.name_span,
                              "name taken", help="give the variable another name"))

    def block(self, body: Sequence[ast.Statement], scope: dict[str, str | None] | None,
              loops: tuple) -> None:
        for statement in body:
            self.statement(statement, scope, loops)

    def statement(self, s, scope: dict[str, str | None] | None, loops: tuple) -> None:
        kind = s.__class__
        if kind in _PLAIN_MOVES and s.zone is None and s.frame is None and not s.repeated:
            # (the most frequent statement, checked as below without building two lists)
            exprs = s.target.values if s.speed is None else (*s.target.values, s.speed)
            for expr in exprs:
                if expr.__class__ not in _LEAVES and self.too_deep(expr):
                    return
            for expr in exprs:
                self.dim(expr, scope)
            return
        for expr in structure.exprs_of(s):
            if expr.__class__ not in _LEAVES and self.too_deep(expr):  # (a leaf never is)
                return
        if kind in (ast.MoveJ, ast.MoveS, ast.MoveC, ast.Home):
            for repeated in s.repeated:
                self.report(error("E074", "a move option is given twice", repeated, "second time",
                                  help="give SPEED, ZONE and IN at most once on a move"))
            for expr in _exprs_of_move(s):
                self.dim(expr, scope)
            if s.zone is not None and not isinstance(s.zone, ast.Fine):
                self.zone(s.zone, scope)
            if s.frame is not None and s.frame.name not in self.frames and kind is not ast.Home:
                self.report(error("E010", f"undefined frame `{s.frame.name}`", s.frame.span,
                                  "not defined", help=f"define it: FRAME {s.frame.name} = x, y, "
                                                      "z, rz"))
        elif kind is ast.VarDef:
            dim = self.dim(s.value, scope)
            target = scope if scope is not None else self.globals
            if target.get(s.name) is None:
                target[s.name] = dim
        elif kind is ast.Assign:
            self.assign(s, scope, loops)
        elif kind is ast.For:
            dims = [self.dim(e, scope) for e in (s.start, s.stop, s.step) if e is not None]
            known = {d for d in dims if d is not None}
            if len(known) > 1:
                self.report(error("E070", "FOR needs its start, end and STEP in one kind of unit",
                                  s.header, "units do not fit",
                                  help="e.g. FOR z = 0 mm TO 100 mm STEP 10 mm"))
            elif known & {"bool", "position"}:
                self.report(error("E076", "FOR needs numbers from TO and STEP", s.header,
                                  "not a number"))
            self.block(s.body, scope, loops + (s,))
        elif kind is ast.While:
            self.condition(s.condition, scope)
            self.block(s.body, scope, loops + (s,))
        elif kind is ast.Repeat:
            self.dim(s.count, scope)
            self.block(s.body, scope, loops + (s,))
        elif kind is ast.If:
            for branch in s.branches:
                self.condition(branch.condition, scope)
                self.block(branch.body, scope, loops)
            if s.orelse is not None:
                self.block(s.orelse, scope, loops)
        elif kind in (ast.Break, ast.Continue):
            if not loops:
                word = "BREAK" if kind is ast.Break else "CONTINUE"
                self.report(error("E075", f"{word} outside a loop", s.span, "not in a loop",
                                  help=f"{word} works inside FOR, WHILE and REPEAT"))
        elif kind is ast.OnTimeout:
            self.report(error("E080", "ON TIMEOUT must follow a WAIT ... TIMEOUT line", s.header,
                              "no WAIT with a TIMEOUT just before this",
                              help="write `WAIT IN[3] ON TIMEOUT 5 s`, then ON TIMEOUT ... END"))
            self.block(s.body, scope, loops)
        elif kind is ast.WaitInput:
            if s.timeout is not None:
                self.dim(s.timeout, scope)
            if s.handler is not None:
                self.block(s.handler, scope, loops)
        elif kind in (ast.SetSpeed, ast.Delay, ast.Tool, ast.ZoneSetting):
            value = s.value
            if kind is ast.ZoneSetting:
                if not isinstance(value, ast.Fine):
                    self.zone(value, scope)
            else:
                self.dim(value, scope)
        elif kind is ast.Call:
            for arg in s.args:
                self.dim(arg, scope)
        elif kind is ast.FrameDef:
            for value in s.values:
                self.dim(value, scope)

    def too_deep(self, expr) -> bool:
        """Whether `expr` is nested too deep (E016, reported)."""
        deep = _too_deep(expr)
        if deep is None:
            return False
        self.report(error("E016", f"expression nested more than {MAX_DEPTH} deep", deep,
                          "too deep here", help="split it with VAR name = ... lines"))
        return True

    def assign(self, s: ast.Assign, scope: dict[str, str | None] | None, loops: tuple) -> None:
        dim = self.dim(s.value, scope)
        for loop in loops:
            if isinstance(loop, ast.For) and loop.var == s.name:
                self.report(error("E078", f"`{s.name}` is the variable of this FOR: it cannot be "
                                          "assigned inside the loop", s.name_span, "loop variable",
                                  secondary=(Label(loop.var_span, "the loop sets it here"),),
                                  help="use another variable, or a WHILE loop"))
                return
        if scope is not None and s.name in scope:
            declared = scope[s.name]
        elif s.name in self.globals:
            declared = self.globals[s.name]
        else:
            kind = "a position (POS)" if s.name in self.positions else "a frame" \
                if s.name in self.frames else "a signal" if s.name in self.signals else None
            if kind:
                self.report(error("E072", f"`{s.name}` is {kind}, not a variable", s.name_span,
                                  "cannot be assigned", help="declare a variable with VAR"))
            else:
                self.report(error("E072", f"assignment to undeclared variable `{s.name}`",
                                  s.name_span, "not declared",
                                  help=f"declare it first: VAR {s.name} = ..."))
            return
        if declared is not None and dim is not None and declared != dim \
                and "position" not in (declared, dim):
            self.report(error("E070", f"`{s.name}` holds {values.WORDS[declared]}; this is "
                                      f"{values.WORDS[dim]}", s.value.span, "units do not fit",
                              help="keep one kind of value in a variable"))

    def zone(self, expr, scope) -> None:
        dim = self.dim(expr, scope)
        if dim is not None and dim not in ("length", "plain"):
            self.report(error("E058", f"ZONE needs a length (mm or m), not {values.WORDS[dim]}",
                              expr.span, "not a length", help="write e.g. ZONE 10 mm, or ZONE FINE"))

    def condition(self, expr, scope) -> None:
        dim = self.dim(expr, scope)
        if dim is not None and dim != "bool":
            self.report(error("E071", f"a condition must be true or false, but this is "
                                      f"{values.WORDS[dim]}", expr.span, values.WORDS[dim],
                              help="compare it, e.g. `n > 0`, or read an input, e.g. `IN[2]`"))

    # --- expressions -----------------------------------------------------------------------------

    def dim(self, expr, scope: dict[str, str | None] | None) -> str | None:
        """The dimension of `expr` if it is known before running; reports what cannot fit."""
        kind = expr.__class__
        if kind is ast.Number:
            return values.dimension(expr.unit)
        if kind is ast.Name:
            if scope is not None and expr.name in scope:
                return scope[expr.name]
            if expr.name in self.globals:
                return self.globals[expr.name]
            if expr.name in self.positions:
                return "position"
            if expr.name in self.signals:
                return "bool"
            return None
        if kind is ast.Neg:
            inner = self.dim(expr.operand, scope)
            return inner if inner not in ("bool", "position") else None
        if kind is ast.Signal:
            self.dim(expr.channel, scope)
            return "bool"
        if kind is ast.Not:
            inner = self.dim(expr.operand, scope)
            if inner is not None and inner != "bool":
                self.report(error("E071", f"NOT needs a truth value, but this is "
                                          f"{values.WORDS[inner]}", expr.operand.span,
                                  values.WORDS[inner]))
            return "bool"
        if kind is ast.Logic:
            for side in (expr.left, expr.right):
                inner = self.dim(side, scope)
                if inner is not None and inner != "bool":
                    self.report(error("E071", f"{expr.op.upper()} needs truth values, but this is "
                                              f"{values.WORDS[inner]}", side.span,
                                      values.WORDS[inner]))
            return "bool"
        if kind is ast.BinOp and expr.op in ("+", "-") and _glued_sign(expr):
            self.report(warning(
                "W071", f"`{_text(expr.left)} {expr.op}{_text(expr.right)}` is read as a "
                        f"{'subtraction' if expr.op == '-' else 'sum'}: is a comma missing?",
                expr.op_span, "space before, none after",
                help=f"write `{expr.op} ` with a space after it to mean the "
                     f"{'subtraction' if expr.op == '-' else 'sum'}, or a ',' before it for "
                     "two values"))
        if kind is ast.BinOp or kind is ast.Compare:
            left = self.dim(expr.left, scope)
            right = self.dim(expr.right, scope)
            if left is None or right is None:
                return None if kind is ast.BinOp else "bool"
            if kind is ast.Compare and left == right == "bool" and expr.op in ("==", "!=", "<>"):
                return "bool"
            for side, dim in ((expr.left, left), (expr.right, right)):
                if dim in ("bool", "position"):
                    what = values.WORDS[dim]
                    self.report(error("E071", f"`{expr.op}` needs numbers, but this is {what}",
                                      side.span, what,
                                      **({"help": "use OFFS(p, dx, dy, dz) to shift a position"}
                                         if dim == "position" else {})))
                    return None
            try:
                return values.combine_dims(expr.op, left, right)
            except values.UnitError as exc:
                self.report(error("E070", str(exc), expr.span, "units do not fit",
                                  secondary=(Label(expr.left.span, _words(left)),
                                             Label(expr.right.span, _words(right))),
                                  help="give both sides the same kind of unit, e.g. `10 mm`"))
                return None
        if kind is ast.Apply:
            func = expr.func.lower()
            if func not in values.FUNCTIONS:  # a position: its values checked, their kinds unused
                for a in expr.args:
                    if a.__class__ not in _LEAVES:  # (a name's or number's kind reports nothing)
                        self.dim(a, scope)
                return "position" if func in BUILTINS else None
            dims = [self.dim(a, scope) for a in expr.args]
            least, most = values.FUNCTIONS[func]
            if not least <= len(dims) <= most or any(d is None for d in dims):
                return None
            if any(d in ("bool", "position") for d in dims):
                return None  # reported when run, with the value
            try:
                return values.function_dim(func, dims)  # type: ignore[arg-type]
            except values.UnitError as exc:
                self.report(error("E070", str(exc), expr.span, "units do not fit"))
                return None
        return None


def _too_deep(expr: Any) -> Span | None:
    """The span of an expression nested deeper than MAX_DEPTH (operators, calls), or None."""
    stack = [(expr, 1)]
    while stack:
        e, depth = stack.pop()
        if depth > MAX_DEPTH:
            return e.span
        kind = e.__class__
        if kind in (ast.BinOp, ast.Compare, ast.Logic):
            stack += [(e.left, depth + 1), (e.right, depth + 1)]
        elif kind in (ast.Neg, ast.Not):
            stack.append((e.operand, depth + 1))
        elif kind is ast.Apply:
            if depth < MAX_DEPTH:  # (a name or number within the depth holds nothing deeper)
                stack += [(a, depth + 1) for a in e.args if a.__class__ not in _LEAVES]
            else:
                stack += [(a, depth + 1) for a in e.args]
        elif kind is ast.Signal:
            stack.append((e.channel, depth + 1))
    return None


def _glued_sign(expr: ast.BinOp) -> bool:
    """`90 -90`: a space before the sign and none after it, as a negative number is written."""
    return expr.op_span.start > expr.left.span.end and expr.op_span.end == expr.right.span.start


def _text(expr: Any) -> str:
    if isinstance(expr, ast.Number):
        return expr.text + (f" {expr.unit}" if expr.unit else "")
    if isinstance(expr, ast.Name):
        return expr.name
    return "..."


def _words(dim: str) -> str:
    return values.WORDS[dim]


def _exprs_of_move(s) -> list:
    out = list(s.target.values) if hasattr(s, "target") else []
    if isinstance(s, ast.MoveC):
        out += list(s.via.values)
    if s.speed is not None:
        out.append(s.speed)
    return out


def _walk(body):
    stack = list(body)
    while stack:
        statement = stack.pop()
        yield statement
        for inner in ast.bodies(statement):
            stack.extend(inner)


def check_types(body: Sequence[ast.Statement]) -> list[Diagnostic]:
    """Every problem the program's text shows before it runs (see the module docstring)."""
    checker = _Checker(body)
    checker.program(body)
    return checker.diagnostics
