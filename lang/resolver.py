"""Syntax tree to IR: names resolved, units converted to SI, loops and calls expanded.

Works in passes that each collect every problem they can find: the AST-only passes of
structure.py (nesting depth, duplicate definitions, recursion, unused names), positions in order
(E010/E013), the size of the expansion (E016), then the expansion itself, where every value is checked against the slot it fills
(E003, E012, E013, E017, E050-E052). A name that failed once is marked and stays silent after,
so one mistake gives one diagnostic. Identical diagnostics from repeated calls are merged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence, Union

from . import ast, ir, structure
from .construct import dict_constructor
from .diagnostics import Diagnostic, Label, error
from .source import Span
from .suggest import closest, did_you_mean

MAX_INSTRUCTIONS = 1_000_000
MAX_DEPTH = 100  # REPEAT and CALL nesting, static and through calls
MAX_MAGNITUDE = 1e9
_LIMIT = f"1e{round(math.log10(MAX_MAGNITUDE))}"  # as a script would write it
MAX_SUGGESTION_WORK = 100_000  # name comparisons for "did you mean" in one compile
#: The slowest speeds a program may ask for (docs/language.md). Slower is not a speed a robot
#: program means (0.1 mm/s crosses the 600 mm work envelope in 100 minutes), and numbers near
#: zero make the timing divide by nothing: 1e-300 would plan a move longer than the universe.
MIN_SPEED_PERCENT = 0.1
MIN_TOOL_SPEED = 0.1e-3  # m/s (0.1 mm/s)

# --- values -------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Num:
    """A number as written (value in its unit), while expressions are evaluated."""

    value: float  # in the unit as written
    unit: str | None
    span: Span


@dataclass(frozen=True)
class Cart:
    """A Cartesian position, while expressions are evaluated."""

    target: ir.PoseTarget


@dataclass(frozen=True)
class Joints:
    """Joint angles, while expressions are evaluated."""

    target: ir.JointTarget


@dataclass(frozen=True)
class Unknown:
    """A parameter of a procedure checked without a call: accepted anywhere, silently."""


Value = Union[Num, Cart, Joints, Unknown]

#: Constructors of the values made while expressions are evaluated (lang/construct.py: the same
#: objects, without the frozen __init__'s cost); also lang.interpret's. Not for what stays in
#: the IR: an object with an attribute dictionary is 64 bytes bigger than one made by its
#: class (the IR of 10,000 lines: 2.4 MB more, for a percent of the time).
_Num = dict_constructor(Num)
_Cart = dict_constructor(Cart)
_Joints = dict_constructor(Joints)

#: slot kind -> (default unit, {unit: factor to SI}, words for messages)
def _same(value: float) -> float:
    return value


def _thousandth(value: float) -> float:
    return value / 1000.0  # division, not * 1e-3: 350 mm is exactly 0.35 m


_SLOTS: dict[str, tuple[str | None, dict[str | None, Callable[[float], float]], str]] = {
    "length": ("mm", {None: _thousandth, "mm": _thousandth, "m": _same}, "a length (mm or m)"),
    "angle": ("deg", {None: math.radians, "deg": math.radians, "rad": _same},
              "an angle (deg or rad)"),
    "time": ("s", {None: _same, "s": _same, "ms": _thousandth}, "a time (s or ms)"),
    "percent": ("%", {None: _same, "%": _same}, "a percentage (%)"),
    "count": (None, {None: _same}, "a plain whole number"),
}
BUILTINS = {  # name -> (argument slots, argument names); public: the formatter and editor read it
    "xyzpr": (("length",) * 3 + ("angle",) * 2, "x, y, z, pitch, roll"),
    "xyzrpy": (("length",) * 3 + ("angle",) * 3, "x, y, z, roll, pitch, yaw"),
    "joints": (None, ""),  # one angle per joint: the names come from _arg_names
    "offs": (("position",) + ("length",) * 3, "position, dx, dy, dz"),
}


#: Statements that expand to no step (measure)
_NO_STEPS = frozenset({ast.PosDef, ast.ProcDef, ast.Include, ast.Poison})


class _TooDeep(Exception):
    def __init__(self, span: Span):
        super().__init__()
        self.span = span


@dataclass
class _Scope:
    """Names visible in one procedure body (parameters) over the global positions."""

    params: dict[str, Value]
    proc: ast.ProcDef | None = None
    check_only: bool = False  # an uncalled procedure: one loop pass, calls not entered


# --- entry point ----------------------------------------------------------------------------------


def resolve(statements: Sequence[ast.Statement], files: tuple[str, ...], *, dof: int = 5,
            max_instructions: int = MAX_INSTRUCTIONS, max_tool_speed: float | None = None
            ) -> tuple[ir.Program | None, list[Diagnostic]]:
    """Resolve the top-level statements of a program (includes already spliced in).

    `max_tool_speed` (m/s) is the arm's top tool speed: a faster SPEED on a move is E050.
    """
    resolver = _Resolver(dof, max_instructions, max_tool_speed)
    instructions = resolver.run(tuple(statements))
    diagnostics = _dedupe(resolver.diagnostics)
    if instructions is None or any(d.is_error for d in diagnostics):
        return None, diagnostics
    return ir.Program(tuple(instructions), files), diagnostics


def _dedupe(diagnostics: list[Diagnostic]) -> list[Diagnostic]:
    seen: set = set()
    out = []
    for d in diagnostics:
        key = (d.code, d.primary.span, d.message)
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out


class _Resolver:
    def __init__(self, dof: int, max_instructions: int, max_tool_speed: float | None = None):
        self.dof = dof
        self.max_tool_speed = max_tool_speed
        self.max_instructions = max_instructions
        self.diagnostics: list[Diagnostic] = []
        self.positions: dict[str, ast.PosDef] = {}
        self.values: dict[str, Value | None] = {}  # None: definition failed, stay silent
        self.procs: dict[str, ast.ProcDef] = {}
        self.recursive_calls: set[int] = set()  # id() of CALL nodes closing a cycle
        self.chain: tuple[ir.Frame, ...] = ()
        self.defining: str | None = None  # POS being evaluated: later positions not visible
        self.called: set[str] = set()
        self.expression_depth = 0  # OFFS(OFFS(...)) nesting being evaluated
        self.suggestions: dict[tuple, list[str]] = {}  # see suggest()
        self.suggestion_work = 0

    def report(self, diagnostic: Diagnostic) -> None:
        if self.chain and not diagnostic.chain:
            diagnostic = replace(diagnostic, chain=self.chain)
        self.diagnostics.append(diagnostic)

    # --- passes -------------------------------------------------------------------------------

    def run(self, body: tuple[ast.Statement, ...]) -> list[ir.Instruction] | None:
        nesting = structure.check_nesting(body, MAX_DEPTH)
        if nesting:
            self.diagnostics.extend(nesting)
            return None
        self.positions, self.procs, found = structure.collect_definitions(body)
        self.diagnostics.extend(found)
        self.define_positions()
        self.recursive_calls, found = structure.find_recursion(self.procs)
        self.diagnostics.extend(found)
        # A position whose definition is already an error gets no "never used" warning as well.
        defined = {n: d for n, d in self.positions.items() if self.values.get(n) is not None}
        self.diagnostics.extend(structure.unused_warnings(body, defined, self.procs))
        out = self.trace()
        total, too_big = 0, False
        for statement in body:
            kind = statement.__class__
            try:
                if kind is ast.Repeat or kind is ast.Call:
                    size = self.measure((statement,), _Scope({}), 0)
                else:  # (measure's own answer for one statement that holds no expansion)
                    size = 0 if kind in _NO_STEPS else 1
            except _TooDeep as exc:
                self.report(error("E016", f"procedure calls nested more than {MAX_DEPTH} deep",
                                  exc.span, "too deep here"))
                continue
            if total + size > self.max_instructions:
                if not too_big:
                    self.report_too_large(statement, size)
                too_big = True
                continue
            total += size
            self.statement(statement, _Scope({}), out)
        for name, proc in self.procs.items():
            if name not in self.called:
                scope = _Scope({p.name: Unknown() for p in proc.params}, proc, check_only=True)
                self.expand(proc.body, scope, [])
        return out

    def trace(self) -> list[ir.Instruction]:
        """The list the program's instructions go into (the interpreter keeps its own, which
        the input oracle reads as the program runs)."""
        return []

    def define_positions(self) -> None:
        for name, definition in self.positions.items():
            self.defining = name
            value = self.target_value(definition.value, _Scope({}), "POS" if not definition.joint
                                      else "JPOS")
            self.defining = None
            if value is not None and definition.joint and isinstance(value, Cart):
                self.report(error("E013", "JPOS needs joint angles, not a Cartesian position",
                                  definition.value.span, "Cartesian position",
                                  help=f"write `POS {name} = ...` for a Cartesian position"))
                value = None
            elif value is not None and not definition.joint and isinstance(value, Joints):
                self.report(error("E013", "POS needs a Cartesian position, not joint angles",
                                  definition.value.span, "joint angles",
                                  help=f"write `JPOS {name} = JOINTS(...)` for joint angles"))
                value = None
            self.values[name] = _renamed(value, name, definition.value.span)

    # --- size -------------------------------------------------------------------------------

    def measure(self, body, scope: _Scope, depth: int, memo: dict | None = None) -> int:
        """Instructions the body expands to (capped just above the limit); no diagnostics."""
        memo = {} if memo is None else memo
        total = 0
        for statement in body:
            kind = statement.__class__
            if kind is ast.Repeat:
                count = _quiet_number(statement.count, scope)
                n = int(count) if count is not None and count >= 1 and count.is_integer() else 0
                if n:
                    total += n * (1 + self.measure(statement.body, scope, depth + 1, memo))
            elif kind is ast.Call:
                proc = self.procs.get(statement.name)
                if proc is None or id(statement) in self.recursive_calls:
                    continue
                if depth >= MAX_DEPTH:
                    raise _TooDeep(statement.name_span)
                args = tuple(_quiet_number(a, scope) for a in statement.args)
                key = (statement.name, args)
                if key not in memo:
                    inner = _Scope({p.name: _Num(a, None, p.span) if a is not None else Unknown()
                                    for p, a in zip(proc.params, args)}, proc)
                    memo[key] = self.measure(proc.body, inner, depth + 1, memo)
                total += 1 + memo[key]
            elif kind not in _NO_STEPS:
                total += 1
            if total > self.max_instructions:
                return self.max_instructions + 1
        return total

    def report_too_large(self, statement, size: int) -> None:
        span = getattr(statement, "header", statement.span)
        alone = "this statement alone expands to more than that" if size > self.max_instructions \
            else f"this statement adds {size:,}"
        self.report(error("E016", f"program expands to more than {self.max_instructions:,} steps",
                          span, "the limit is crossed here",
                          notes=(f"{alone}; steps are moves, settings, calls and loop passes, "
                                 "and the IR holds every one of them",),
                          help="lower the REPEAT counts"))

    # --- expansion ----------------------------------------------------------------------------

    def expand(self, body, scope: _Scope, out: list) -> None:
        for statement in body:
            self.statement(statement, scope, out)

    def statement(self, s: ast.Statement, scope: _Scope, out: list) -> None:
        kind = s.__class__  # the AST classes are final: a type test is an isinstance test
        if kind is ast.MoveJ:
            target = self.move_target(s.target, scope, "MOVEJ")
            speed = self.move_speed(s.speed, scope, linear_ok=False, command="MOVEJ")
            if target is not None and speed is not False:
                out.append(ir.MoveJ(target.target, ir.Origin(s.span, self.chain), speed))
        elif kind is ast.MoveS or kind is ast.MoveC:
            command = "MOVES" if kind is ast.MoveS else "MOVEC"
            target = self.move_target(s.target, scope, command)
            via = self.move_target(s.via, scope, command + " VIA") if kind is ast.MoveC \
                else None
            speed = self.move_speed(s.speed, scope, linear_ok=True, command=command)
            if target is None or speed is False or (kind is ast.MoveC and via is None):
                return
            if kind is ast.MoveS:
                out.append(ir.MoveS(target.target, ir.Origin(s.span, self.chain), speed))
            else:
                out.append(ir.MoveC(target.target, via.target, ir.Origin(s.span, self.chain),
                                    speed))
        elif kind is ast.Home:
            speed = self.move_speed(s.speed, scope, linear_ok=False, command="HOME")
            if speed is not False:
                out.append(ir.Home(ir.Origin(s.span, self.chain), speed))
        elif kind is ast.SetSpeed:
            percent = self.percent(s.value, scope, "SPEED")
            if percent is not None:
                out.append(ir.SetSpeed(percent / 100.0, ir.Origin(s.span, self.chain)))
        elif kind is ast.Delay:
            seconds = self.number(s.value, scope, "time")
            if isinstance(seconds, Unknown):
                return
            if seconds is not None and seconds < 0:
                self.report(error("E051", f"DELAY cannot be negative ({_fmt(seconds)} s)",
                                  s.value.span, "negative", help="write DELAY 0.5 for half a second"))
            elif seconds is not None:
                out.append(ir.Delay(seconds, ir.Origin(s.span, self.chain)))
        elif kind is ast.Grip:
            out.append(ir.Grip(s.close, ir.Origin(s.span, self.chain)))
        elif kind is ast.Repeat:
            self.repeat(s, scope, out)
        elif kind is ast.Call:
            self.call(s, scope, out)

    def repeat(self, s: ast.Repeat, scope: _Scope, out: list) -> None:
        count = self.number(s.count, scope, "count")
        if isinstance(count, Unknown):
            count = 1  # an unchecked parameter: check the body once
        if count is None:
            return
        if count < 1 or not float(count).is_integer():
            self.report(error("E052", f"REPEAT needs a positive whole number, not {_fmt(count)}",
                              s.count.span, "not a positive whole number",
                              help="write e.g. REPEAT 3"))
            return
        outer = self.chain
        for iteration in range(1, 2 if scope.check_only else int(count) + 1):
            self.chain = outer + (ir.Frame("loop", "REPEAT", s.header, iteration),)
            before = len(self.diagnostics)
            self.expand(s.body, scope, out)
            self.chain = outer
            if len(self.diagnostics) > before:
                break  # every pass would report the same problems

    def call(self, s: ast.Call, scope: _Scope, out: list) -> None:
        proc = self.procs.get(s.name)
        if proc is None:
            self.undefined(s.name, s.name_span, lambda: list(self.procs), "procedure")
            return
        if id(s) in self.recursive_calls:
            return
        if len(s.args) != len(proc.params):
            want = len(proc.params)
            self.report(error("E012", f"`{s.name}` takes {want} argument{'s' * (want != 1)}, "
                                      f"got {len(s.args)}", s.span, f"expected {want}",
                              secondary=(Label(proc.header, "defined here"),)))
            return
        args = {}
        for param, arg in zip(proc.params, s.args):
            value = self.value(arg, scope)
            if value is None:
                return
            args[param.name] = value
        if scope.check_only:
            return  # the callee is checked on its own
        self.called.add(s.name)
        if len(self.chain) >= MAX_DEPTH:
            self.report(error("E016", f"calls and loops nested more than {MAX_DEPTH} deep",
                              s.span, "too deep here"))
            return
        outer = self.chain
        self.chain = outer + (ir.Frame("call", s.name, s.span),)
        self.expand(proc.body, _Scope(args, proc), out)
        self.chain = outer

    # --- targets and speeds ---------------------------------------------------------------------

    def move_target(self, target: ast.Target, scope: _Scope, command: str):
        value = self.target_value(target, scope, command)
        if value is None or isinstance(value, Unknown):
            return None
        if command != "MOVEJ" and isinstance(value, Joints):
            how = "along an arc" if command.startswith("MOVEC") else "in a straight line"
            self.report(error("E013", f"{command.split()[0]} moves the tool {how}, so it needs a "
                                      "Cartesian position, not joint angles",
                              target.span, "joint angles",
                              help="use MOVEJ for a joint target, or define the point with "
                                   "POS p = XYZPR(x, y, z, pitch, roll)"))
            return None
        return value

    def target_value(self, target: ast.Target, scope: _Scope, command: str) -> Value | None:
        values = target.values
        if len(values) == 1:
            value = self.value(values[0], scope)
            if isinstance(value, Num):
                self.report(error("E013", f"{command} needs a position, not a single number",
                                  target.span, "a number", help=_target_help(command, self.dof)))
                return None
            return value
        want = self.dof if command == "MOVEJ" else 6
        if command in ("POS", "JPOS") or len(values) != want:
            self.report(error("E012", f"{command} takes {_target_words(command, self.dof)}, "
                                      f"got {len(values)} values", target.span,
                              f"{len(values)} values", help=_target_help(command, self.dof)))
            return None
        if command == "MOVEJ":
            return self.joints(values, scope, target.span)
        return self.pose(values, scope, target.span, rpy=True)

    def joints(self, args, scope: _Scope, span: Span) -> Value | None:
        number = self.number
        angles = [number(a, scope, "angle") for a in args]
        checked = _checked(angles)
        if checked is not True:
            return checked
        return _Joints(ir.JointTarget(tuple(angles), span))

    def pose(self, args, scope: _Scope, span: Span, rpy: bool) -> Value | None:
        slots = BUILTINS["xyzrpy" if rpy else "xyzpr"][0]
        number = self.number
        numbers = [number(a, scope, slot) for a, slot in zip(args, slots)]
        checked = _checked(numbers)
        if checked is not True:
            return checked
        x, y, z, *angles = numbers
        orientation = ir.RPY(*angles) if rpy else ir.PitchRoll(*angles)
        return _Cart(ir.PoseTarget((x, y, z), orientation, span))

    def move_speed(self, expr: ast.Expr | None, scope: _Scope, *, linear_ok: bool, command: str):
        """Speed for one move; False if it was wrong (already reported)."""
        if expr is None:
            return None
        value = self.value(expr, scope)
        if isinstance(value, Num) and value.unit in ("mm/s", "m/s"):
            if not linear_ok:
                self.report(error("E017", f"{command} is a joint move: its SPEED is a percentage, "
                                          f"not {value.unit}", expr.span, "tool speed",
                                  help="write e.g. SPEED 50%; tool speeds suit MOVES and MOVEC"))
                return False
            if not self.finite(value, expr.span):
                return False
            metres = value.value * (1e-3 if value.unit == "mm/s" else 1.0)
            top = self.max_tool_speed
            if metres < MIN_TOOL_SPEED:
                self.report(error("E050", f"tool speed must be at least "
                                          f"{MIN_TOOL_SPEED * 1e3:g} mm/s, not "
                                          f"{_fmt(value.value)} {value.unit}", expr.span,
                                  "not positive" if metres <= 0 else "too slow",
                                  help="write e.g. SPEED 100 mm/s",
                                  fix=(("speed_mm_s", MIN_TOOL_SPEED * 1e3),)))
                return False
            if top is not None and metres > top:
                self.report(error("E050", f"tool speed {_fmt(value.value)} {value.unit} is above "
                                          f"the arm's maximum of {_fmt(top * 1e3)} mm/s",
                                  expr.span, "too fast for this arm",
                                  help=f"write SPEED {_fmt(top * 1e3)} mm/s or less",
                                  fix=(("speed_mm_s", top * 1e3),)))
                return False
            return ir.Speed(linear=metres)
        if isinstance(value, Unknown):
            return False
        percent = self.percent(expr, scope, command + " ... SPEED", value)
        return False if percent is None else ir.Speed(fraction=percent / 100.0)

    def percent(self, expr: ast.Expr, scope: _Scope, what: str, value=None) -> float | None:
        if value is None:
            value = self.value(expr, scope)
        if isinstance(value, Num) and value.unit in ("mm/s", "m/s"):
            self.report(error("E017", f"{what} sets a percentage of the arm's speed, "
                                      f"not {value.unit}", expr.span, "tool speed",
                              help="put a tool speed on the move instead: MOVES p SPEED 100 mm/s"))
            return None
        percent = self.convert(value, expr.span, "percent")
        if percent is None:
            return None
        if not MIN_SPEED_PERCENT <= percent <= 100:
            self.report(error("E050", f"SPEED must be from {MIN_SPEED_PERCENT:g} to 100 percent, "
                                      f"not {_fmt(percent)}",
                              expr.span, "out of range", help="write e.g. SPEED 50 (half speed) "
                                                              "or SPEED 100 (full speed)",
                              fix=(("speed_percent", 100 if percent > 100 else 1),)))
            return None
        return percent

    # --- values ----------------------------------------------------------------------------------

    def number(self, expr: ast.Expr, scope: _Scope, slot: str):
        """The SI value of a number slot, Unknown() for an unchecked parameter, or None."""
        kind = expr.__class__
        if kind is ast.Number or (kind is ast.Neg and expr.operand.__class__ is ast.Number):
            # The common case, a literal that fits, without the detour through value() and Num;
            # anything else takes the full path below, which reports what is wrong.
            literal = expr if kind is ast.Number else expr.operand
            convert = _SLOTS[slot][1].get(literal.unit)
            number = float(literal.text)
            if convert is not None and math.isfinite(number) and abs(number) <= MAX_MAGNITUDE:
                return convert(number if kind is ast.Number else -number)
        value = self.value(expr, scope)
        if isinstance(value, Unknown):
            return value
        return self.convert(value, expr.span, slot)

    def convert(self, value: Value | None, span: Span, slot: str) -> float | None:
        if value is None or isinstance(value, Unknown):
            return None
        default, factors, words = _SLOTS[slot]
        if not isinstance(value, Num):
            self.report(error("E013", f"expected {words}, but this is a position", span,
                              "a position"))
            return None
        if value.unit not in factors:
            secondary = (Label(value.span, "unit given here"),) if value.span != span else ()
            self.report(error("E017", f"unit `{value.unit}` does not fit here: expected {words}",
                              span, f"`{value.unit}` not allowed", secondary=secondary,
                              help=f"drop the unit (a plain number here is in {default})"
                                   if default else "drop the unit"))
            return None
        if not self.finite(value, span):
            return None
        return factors[value.unit](value.value)

    def finite(self, value: Num, span: Span) -> bool:
        if math.isfinite(value.value) and abs(value.value) <= MAX_MAGNITUDE:
            return True
        if math.isfinite(value.value):  # a plain decimal, only too large: say so, and the limit
            self.report(error("E003", f"number {value.value:g} is too large", span,
                              f"beyond ±{_LIMIT}",
                              help=f"numbers are at most {_LIMIT} in size (mm, deg, s)"))
            return False
        self.report(error("E003", "number is not finite", span, "not allowed",
                          help="write a plain decimal number"))
        return False

    def value(self, expr: ast.Expr, scope: _Scope) -> Value | None:
        kind = expr.__class__
        if kind is ast.Name:
            return self.lookup(expr, scope)
        if kind is ast.Number:
            return self.literal(expr)
        if kind is ast.Neg:
            inner = self.value(expr.operand, scope)
            if isinstance(inner, Num):
                return _Num(-inner.value, inner.unit, inner.span)
            if isinstance(inner, (Cart, Joints)):
                self.report(error("E013", "a position cannot be negated", expr.span, "position",
                                  help="use OFFS(p, dx, dy, dz) to shift a position"))
                return None
            return inner
        return self.apply(expr, scope)

    def literal(self, expr: ast.Number) -> Num | None:
        number = float(expr.text)
        if not math.isfinite(number):
            self.report(error("E003", f"number `{expr.text}` is not finite", expr.span,
                              "too large for a float", help="write a plain decimal number"))
            return None
        return _Num(number, expr.unit, expr.span)

    def lookup(self, name: ast.Name, scope: _Scope) -> Value | None:
        if name.name in scope.params:
            return _respan(scope.params[name.name], name.span)
        definition = self.positions.get(name.name)
        if definition is not None:
            if name.name == self.defining:
                self.report(error("E010", f"position `{name.name}` is defined in terms of itself",
                                  name.span, "refers to itself",
                                  help="refer to another, earlier position"))
                return None
            if self.defining is not None and (name.name not in self.values):
                self.report(error("E010", f"position `{name.name}` is used before its definition",
                                  name.span, "not defined yet",
                                  secondary=(Label(definition.name_span, "defined later here"),),
                                  help="move its POS line above this one"))
                return None
            return _respan(self.values.get(name.name), name.span)
        if name.name.lower() in ("nan", "inf", "infinity"):
            self.report(error("E003", f"`{name.name}` is not a finite number", name.span,
                              "not allowed", help="write a plain decimal number"))
            return None
        self.undefined(name.name, name.span, lambda: list(scope.params) + [
            n for n in self.positions if self.defining is None or n in self.values], "name")
        return None

    def undefined(self, name: str, span: Span, candidates: Callable[[], list[str]],
                  kind: str) -> None:
        """E010; `candidates` lists the visible names, built only if a suggestion is made."""
        matches = self.suggest(name, candidates, kind)
        notes = ()
        if kind == "name" and name in self.procs:
            notes = (f"`{name}` is a procedure; run it with CALL {name}(...)",)
        elif kind == "name" and name.lower() in BUILTINS:
            notes = (f"{name.upper()} needs its values in parentheses: "
                     f"{name.upper()}({_arg_names(name.lower(), self.dof)})",)
        self.report(error("E010", f"undefined {kind} `{name}`", span, "not defined",
                          notes=notes, help=did_you_mean(matches)))

    def suggest(self, name: str, candidates: Callable[[], list[str]], kind: str) -> list[str]:
        """"Did you mean" candidates, within MAX_SUGGESTION_WORK comparisons per compile: each
        misspelt name is compared with every name defined, and a generated script with
        thousands of undefined names among thousands of procedures must not make the check
        quadratic (past the budget, errors come without a suggestion)."""
        key = (name, kind, self.defining)
        if key not in self.suggestions:
            if self.suggestion_work >= MAX_SUGGESTION_WORK:
                return []
            names = candidates()
            self.suggestion_work += len(names)
            exact = [c for c in names if c.lower() == name.lower()]
            # names are case-sensitive: `Pick` for `pick` is the first suggestion
            self.suggestions[key] = exact[:1] or closest(name, names)
        return self.suggestions[key]

    def apply(self, expr: ast.Apply, scope: _Scope) -> Value | None:
        """A constructor call, nested at most MAX_DEPTH deep (deeper is E016, not a crash)."""
        if self.expression_depth >= MAX_DEPTH:
            self.report(error("E016", f"expression nested more than {MAX_DEPTH} deep", expr.span,
                              "too deep", help="name the inner positions with POS"))
            return None
        self.expression_depth += 1
        try:
            return self._apply(expr, scope)
        finally:
            self.expression_depth -= 1

    def _apply(self, expr: ast.Apply, scope: _Scope) -> Value | None:
        func = expr.func.lower()
        if func not in BUILTINS:
            if expr.func in self.procs:
                self.report(error("E013", f"`{expr.func}` is a procedure, not a value", expr.span,
                                  "procedure", help=f"run it on its own line: CALL {expr.func}(...)"))
                return None
            self.undefined(expr.func, expr.func_span, lambda: [b.upper() for b in BUILTINS],
                           "function")
            return None
        slots, _ = BUILTINS[func]
        count = self.dof if slots is None else len(slots)
        if len(expr.args) != count:
            names = _arg_names(func, self.dof)
            self.report(error("E012", f"{func.upper()} takes {count} values ({names}), "
                                      f"got {len(expr.args)}", expr.span, f"expected {count}"))
            return None
        if func == "joints":
            return self.joints(expr.args, scope, expr.span)
        if func in ("xyzpr", "xyzrpy"):
            return self.pose(expr.args, scope, expr.span, rpy=func == "xyzrpy")
        base = self.value(expr.args[0], scope)
        shifts = [self.number(a, scope, "length") for a in expr.args[1:]]
        if base.__class__ is Cart and _checked(shifts) is True:  # (the usual case: as below)
            return _shifted(base, shifts, span=expr.span)
        if isinstance(base, Joints):
            self.report(error("E013", "OFFS shifts a Cartesian position, not joint angles",
                              expr.args[0].span, "joint angles",
                              help="define the point with POS p = XYZPR(...)"))
            return None
        if isinstance(base, Num):
            self.report(error("E013", "OFFS needs a position first, then dx, dy, dz",
                              expr.args[0].span, "a number", help="write OFFS(p, 0, 0, 50)"))
            return None
        if isinstance(base, Unknown) or any(isinstance(s, Unknown) for s in shifts):
            return Unknown()
        if base is None or any(s is None for s in shifts):
            return None
        position = tuple(p + d for p, d in zip(base.target.position, shifts))
        return _Cart(ir.PoseTarget(position, base.target.orientation, expr.span, None, None))


#: The expander, public for lang.interpret (which runs the new statements on top of it).
Expander = _Resolver
Scope = _Scope


# --- helpers -----------------------------------------------------------------------------------


def _respan(value: Value | None, span: Span) -> Value | None:
    """The value as used at `span` (a named position points at where its name was written)."""
    kind = value.__class__
    if kind is Cart:
        t = value.target
        return _Cart(ir.PoseTarget(t.position, t.orientation, span, t.name, t.defined))
    if kind is Joints:
        t = value.target
        return _Joints(ir.JointTarget(t.joints, span, t.name, t.defined))
    return value


def _shifted(base: Cart, shifts: list, span: Span) -> Cart:
    """OFFS: the Cartesian position `base` moved by three numbers (m), as used at `span`."""
    t = base.target
    x, y, z = t.position
    dx, dy, dz = shifts
    return _Cart(ir.PoseTarget((x + dx, y + dy, z + dz), t.orientation, span, None, None))


def _checked(numbers: list) -> bool | Unknown | None:
    """True if every value is a number; else Unknown() if one is unknown, or None (failed)."""
    for n in numbers:
        if n is None or n.__class__ is Unknown:
            return Unknown() if any(n.__class__ is Unknown for n in numbers) else None
    return True


def _renamed(value: Value | None, name: str, defined: Span) -> Value | None:
    if isinstance(value, Cart):
        return _Cart(replace(value.target, name=name, defined=defined))
    if isinstance(value, Joints):
        return _Joints(replace(value.target, name=name, defined=defined))
    return value


def _quiet_number(expr: ast.Expr, scope: _Scope) -> float | None:
    """A number for sizing loops, without diagnostics (the expansion reports problems)."""
    if isinstance(expr, ast.Number):
        value = float(expr.text)
        return value if math.isfinite(value) else None
    if isinstance(expr, ast.Neg):
        inner = _quiet_number(expr.operand, scope)
        return None if inner is None else -inner
    if isinstance(expr, ast.Name):
        value = scope.params.get(expr.name)
        return value.value if isinstance(value, Num) else None
    return None


def _arg_names(func: str, dof: int) -> str:
    """The argument names of a built-in for messages: `j1, j2, j3, j4, j5` for JOINTS."""
    if func == "joints":
        return ", ".join(f"j{k}" for k in range(1, dof + 1))
    return BUILTINS[func][1]


def _target_words(command: str, dof: int) -> str:
    if command == "MOVEJ":
        return f"{dof} joint angles or one position"
    if command in ("POS", "JPOS"):
        return "one position such as XYZPR(...), XYZRPY(...), JOINTS(...) or OFFS(...)"
    return "6 values (x, y, z, roll, pitch, yaw) or one position"


def _target_help(command: str, dof: int) -> str:
    if command == "MOVEJ":
        return f"write MOVEJ j1, ..., j{dof} in degrees, or MOVEJ p for a named position"
    if command == "JPOS":
        return "write JPOS p = JOINTS(j1, ..., j%d)" % dof
    if command == "POS":
        return "write POS p = XYZPR(x, y, z, pitch, roll) or POS p = XYZRPY(x, y, z, roll, pitch, yaw)"
    return (f"write {command.split()[0]} x, y, z, roll, pitch, yaw, or use the five-value ACL form "
            "XYZPR(x, y, z, pitch, roll)")


def _fmt(value: float) -> str:
    return f"{value:g}"
