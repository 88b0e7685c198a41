"""Executing a program: the statements of issue 13 (variables, FOR, WHILE, IF, I/O, zones,
frames) on top of the expander's value checks, into the flat trace of executed instructions.

The old expander (resolver.py) is the language of fixed moves; this class runs the same
statements the same way (the oracle test in tests/lang/test_interpreter_oracle.py holds that the
traces and diagnostics are equal on every old program) and adds what needs values at run time:
variables in scopes, loops with an index, conditions, input reads. Inputs come from an `Oracle`
(the interpreter asks it, in program order, with the instructions executed so far, so a driver
that knows time can plan them); the default reads every input OFF and takes every WAIT as met.

Scoping: a VAR at the top level is the program's (visible in every PROC); a VAR or FOR variable
inside a PROC is local to that call; parameters are values (assigning one changes the copy).
Run-time errors (division by zero, SQRT of a negative, a WHILE that does not end, a WAIT that
times out without a handler) stop the run with a diagnostic at the span and the chain of calls
and loop passes that led there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable, Protocol, Sequence

from . import ast, ir, values
from .construct import dict_constructor
from .diagnostics import Diagnostic, Label, Severity, error
from .resolver import (_SLOTS, MAX_INSTRUCTIONS, Cart, Expander, Joints, Num, Scope, Unknown,
                       _dedupe, _fmt, _target_help)
from .resolver import _checked, _shifted
from .resolver import _respan as _respan_value
from .resolver import _Cart, _Num
from .source import Span

MAX_WHILE_PASSES = 10_000  # one WHILE execution; more is E077 (the guard)
MAX_CHANNEL = 16  # IN[1..16], OUT[1..16]: the SCORBOT controller's 16 inputs and 16 outputs


@dataclass(frozen=True)
class Bool:
    """A truth value, while expressions are evaluated."""

    value: bool
    span: Span


class Oracle(Protocol):
    """Where inputs come from while a program runs (see runtime.interpreter for real sources)."""

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        """IN[channel] now (None: unknown, both values are checked)."""
        ...

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        """How a WAIT ends: (outcome, seconds it held)."""
        ...

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        """OUT[channel] changed (after `emitted`)."""
        ...


class Offline:
    """No input source: inputs read OFF, every WAIT is met at once ("assumed")."""

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        return False

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        return "assumed", 0.0

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        return None


class _Stop(Exception):
    """A run-time error ended the run (already reported)."""


class Suspend(Exception):
    """Raised by an oracle that cannot answer yet (the controller plans a live run only so far
    ahead): the run ends there, without an error, and its trace so far is the program."""


class _Break(Exception):
    pass


class _Continue(Exception):
    pass


@dataclass(frozen=True)
class Signal:
    """A declared digital signal (INPUT / OUTPUT name = IN[n] / OUT[n])."""

    output: bool
    channel: int
    name: str
    span: Span


@dataclass(frozen=True)
class Frame:
    """A work frame: origin (m) and rotation about z (rad)."""

    origin: tuple[float, float, float]
    rz: float


class Interpreter(Expander):
    def __init__(self, dof: int, max_instructions: int = MAX_INSTRUCTIONS,
                 max_tool_speed: float | None = None, oracle: Oracle | None = None,
                 max_while_passes: int = MAX_WHILE_PASSES):
        super().__init__(dof, max_instructions, max_tool_speed)
        self.oracle: Oracle = oracle or Offline()
        self.max_while_passes = max_while_passes
        self.suspended = False  # the oracle suspended the run (Suspend): the trace is a prefix
        self.globals: dict[str, object] = {}
        self.declared_globals: set[str] = set()
        self.signals: dict[str, Signal] = {}
        self.frames: dict[str, Frame | None] = {}
        self.outputs: dict[int, bool] = {}
        self.zone = 0.0  # m, the ZONE in force (FINE)
        self.tool: float | None = None
        self.out: list[ir.Instruction] = []
        self.branches_taken: set[Span] = set()  # IF/ELSEIF/ELSE headers whose body ran
        self.input_reads = 0

    # --- entry ----------------------------------------------------------------------------------

    def run(self, body: tuple[ast.Statement, ...]) -> list[ir.Instruction] | None:
        self.declared_globals = {s.name for s in body if isinstance(s, ast.VarDef)} | \
            {s.var for s in body if isinstance(s, ast.For)}
        for statement in body:
            if isinstance(statement, ast.SignalDef):
                self.define_signal(statement)
            elif isinstance(statement, ast.FrameDef):
                self.define_frame(statement)
            elif isinstance(statement, ast.Tool):
                self.define_tool(statement)
        try:
            return super().run(body)  # the expander's passes, into self.out
        except _Stop:
            return None
        except Suspend:
            self.suspended = True
            return self.out

    def trace(self) -> list[ir.Instruction]:
        return self.out  # the oracle is handed what ran so far

    def statement(self, s: Any, scope: Scope, out: list) -> None:
        kind = s.__class__  # dispatch on the exact class: `s` is the matching node
        if kind in _MOVES:
            self.move(s, scope, out)
        elif kind is ast.Call:  # (the expander's; the most frequent after moves: first)
            self.call(s, scope, out)
        elif kind in _SETTINGS:
            super().statement(s, scope, out)
        elif kind is ast.VarDef:
            self.define_var(s, scope)
        elif kind is ast.Assign:
            self.assign(s, scope)
        elif kind is ast.For:
            self.for_loop(s, scope, out)
        elif kind is ast.While:
            self.while_loop(s, scope, out)
        elif kind is ast.If:
            self.if_block(s, scope, out)
        elif kind is ast.Break:
            raise _Break
        elif kind is ast.Continue:
            raise _Continue
        elif kind is ast.ZoneSetting:
            zone = self.zone_value(s.value, scope)
            if zone is not None:
                self.zone = zone
        elif kind is ast.SetOutput:
            self.set_output(s, scope, out)
        elif kind is ast.WaitInput:
            self.wait_input(s, scope, out)
        elif kind is ast.Repeat:
            self.repeat(s, scope, out)
        elif kind in (ast.SignalDef, ast.FrameDef, ast.Tool, ast.OnTimeout):
            return
        else:
            super().statement(s, scope, out)
        if len(out) > self.max_instructions:
            self.report(error("E016", f"program runs more than {self.max_instructions:,} steps",
                              getattr(s, "header", s.span), "the limit is crossed here",
                              notes=("steps are moves, settings and waits, as executed",),
                              help="lower the loop counts"))
            raise _Stop

    def fail(self, code: str, message: str, span: Span, label: str, **extra) -> None:
        """A run-time error: reported with the chain, and the run stops."""
        self.report(error(code, message, span, label, **extra))
        raise _Stop

    # --- moves ---------------------------------------------------------------------------------

    def move(self, s, scope: Scope, out: list) -> None:
        kind = s.__class__
        for repeated in s.repeated:
            self.report(error("E074", "a move option is given twice", repeated, "second time",
                              help="give SPEED, ZONE and IN at most once on a move"))
            return
        if s.frame is None:
            frame = None
        else:
            ok, frame = self.frame_of(s, scope)
            if not ok:
                return
        zone = self.zone if s.zone is None else self.zone_value(s.zone, scope)
        if zone is None:
            return
        origin = ir.Origin(s.span, self.chain)
        if kind is ast.Home:
            speed = self.move_speed(s.speed, scope, linear_ok=False, command="HOME")
            if speed is not False and not scope.check_only:
                out.append(ir.Home(origin, speed, zone))
            return
        if kind is ast.MoveJ:
            target = self.move_target(s.target, scope, "MOVEJ")
            speed = None if s.speed is None else \
                self.move_speed(s.speed, scope, linear_ok=False, command="MOVEJ")
            if target is None or speed is False:
                return
            if frame is not None and isinstance(target, Joints):
                self.report(error("E074", "joint angles are not given in a frame", s.frame.span,
                                  "a frame", help="remove `IN ...`, or use a Cartesian position"))
                return
            if not scope.check_only:
                out.append(ir.MoveJ(target.target if frame is None else
                                  _in_frame(target.target, frame), origin, speed, zone))
            return
        command = "MOVES" if kind is ast.MoveS else "MOVEC"
        target = self.move_target(s.target, scope, command)
        via = self.move_target(s.via, scope, command + " VIA") if kind is ast.MoveC else None
        speed = self.move_speed(s.speed, scope, linear_ok=True, command=command)
        if target is None or speed is False or (kind is ast.MoveC and via is None):
            return
        if scope.check_only:
            return
        if kind is ast.MoveS:
            out.append(ir.MoveS(_in_frame(target.target, frame), origin, speed, zone))
        else:
            assert via is not None
            out.append(ir.MoveC(_in_frame(target.target, frame), _in_frame(via.target, frame),
                                origin, speed, zone))

    def frame_of(self, s: Any, scope: Scope) -> tuple[bool, Frame | None]:
        """(False, None) if the move's frame is wrong (reported), else (True, frame or None)."""
        if s.frame is None:
            return True, None
        if s.__class__ is ast.Home:
            self.report(error("E074", "HOME is a joint position: it has no frame", s.frame.span,
                              "not for HOME", help="remove `IN ...`"))
            return False, None
        name = s.frame.name
        if name not in self.frames:
            self.undefined(name, s.frame.span, lambda: list(self.frames), "frame")
            return False, None
        frame = self.frames[name]
        return frame is not None, frame

    def zone_value(self, expr, scope: Scope) -> float | None:
        """A zone in metres (FINE = 0), or None after E058."""
        if isinstance(expr, ast.Fine):
            return 0.0
        value = self.value(expr, scope)
        if value is None:
            return None
        if isinstance(value, Unknown):
            return 0.0
        if not isinstance(value, Num) or values.dimension(value.unit) not in ("length", "plain"):
            what = values.WORDS["position"] if not isinstance(value, Num) else \
                f"`{value.unit}`" if isinstance(value, Num) and value.unit else "this"
            self.report(error("E058", f"ZONE needs a length (mm or m), not {what}", expr.span,
                              "not a length", help="write e.g. ZONE 10 mm, or ZONE FINE"))
            return None
        if not self.finite(value, expr.span):
            return None
        metres = value.value / 1000.0 if value.unit in (None, "mm") else value.value
        if metres < 0:
            self.report(error("E058", f"ZONE cannot be negative ({_fmt(value.value)} "
                                      f"{value.unit or 'mm'})", expr.span, "negative",
                              help="write ZONE FINE to stop at the target, or e.g. ZONE 10 mm"))
            return None
        return metres

    # --- definitions ---------------------------------------------------------------------------

    def define_signal(self, s: ast.SignalDef) -> None:
        channel = self.channel(s.signal.channel, Scope({}))
        if channel is None:
            return
        if s.signal.output != s.output:
            kind = "OUTPUT" if s.output else "INPUT"
            self.report(error("E079", f"{kind} needs {'OUT' if s.output else 'IN'}[n]",
                              s.signal.span, "wrong kind of signal"))
            return
        self.signals[s.name] = Signal(s.output, channel, s.name, s.name_span)

    def define_frame(self, s: ast.FrameDef) -> None:
        if len(s.values) != 4:
            self.report(error("E082", f"FRAME takes 4 values (x, y, z, rz), got {len(s.values)}",
                              s.span, "expected 4", help="write e.g. FRAME table = 400, 0, 50, 30"))
            self.frames[s.name] = None
            return
        scope = Scope({})
        x, y, z = (self.number(v, scope, "length") for v in s.values[:3])
        rz = self.number(s.values[3], scope, "angle")
        parts = (x, y, z, rz)
        if any(p is None or isinstance(p, Unknown) for p in parts):
            self.frames[s.name] = None
            return
        self.frames[s.name] = Frame((float(x), float(y), float(z)), float(rz))  # type: ignore[arg-type]

    def define_tool(self, s: ast.Tool) -> None:
        length = self.number(s.value, Scope({}), "length")
        if length is None or isinstance(length, Unknown):
            return
        if length < 0 or length > 1.0:
            self.report(error("E081", f"TOOL must be from 0 to 1000 mm, not {_fmt(length * 1000)} mm",
                              s.value.span, "out of range", help="write e.g. TOOL 160 mm"))
            return
        self.tool = float(length)

    def channel(self, expr: ast.Expr, scope: Scope) -> int | None:
        value = self.value(expr, scope)
        if value is None or isinstance(value, Unknown):
            return None
        if not isinstance(value, Num) or value.unit is not None or not value.value.is_integer() \
                or not 1 <= value.value <= MAX_CHANNEL:
            shown = _fmt(value.value) if isinstance(value, Num) else "a position"
            self.report(error("E079", f"a signal number is a whole number from 1 to "
                                      f"{MAX_CHANNEL}, not {shown}", expr.span, "not a channel",
                              help="write e.g. IN[3] or OUT[1]"))
            return None
        return int(value.value)

    # --- variables -------------------------------------------------------------------------------

    def define_var(self, s: ast.VarDef, scope: Scope) -> None:
        value = self.value(s.value, scope)
        if value is None:
            value = Unknown()
        self.store(s.name, value, scope, declare=True)

    def assign(self, s: ast.Assign, scope: Scope) -> None:
        value = self.value(s.value, scope)
        if value is None:
            value = Unknown()
        self.store(s.name, value, scope, declare=False)

    def store(self, name: str, value, scope: Scope, declare: bool) -> None:
        if scope.proc is not None and (declare or name in scope.params):
            scope.params[name] = value
        else:
            self.globals[name] = value

    def lookup(self, name: ast.Name, scope: Scope):
        key = name.name
        if key in scope.params:
            return _respan(scope.params[key], name.span)
        if key in self.globals:
            return _respan(self.globals[key], name.span)
        signal = self.signals.get(key)
        if signal is not None:
            return self.read_signal(signal.output, signal.channel, signal.name, name.span, scope)
        if key in self.declared_globals and key not in self.positions:
            self.report(error("E072", f"variable `{key}` is used before it has a value",
                              name.span, "no value yet",
                              help=f"give it a value first: VAR {key} = ..."))
            return None
        return super().lookup(name, scope)

    # --- expressions ----------------------------------------------------------------------------

    def value(self, expr, scope: Scope):
        kind = expr.__class__
        if kind is ast.Name:  # (the most frequent, with numbers: first)
            return self.lookup(expr, scope)
        if kind is ast.Number:
            return self.literal(expr)
        if kind is ast.BinOp:
            return self.binop(expr, scope)
        if kind is ast.Compare:
            return self.compare(expr, scope)
        if kind is ast.Logic:
            left = self.truth(expr.left, scope)
            right = self.truth(expr.right, scope)
            if left is None or right is None:
                return None
            if isinstance(left, Unknown) or isinstance(right, Unknown):
                return Unknown()
            both = (left and right) if expr.op == "and" else (left or right)
            return _Bool(bool(both), expr.span)
        if kind is ast.Not:
            inner = self.truth(expr.operand, scope)
            if inner is None or isinstance(inner, Unknown):
                return inner
            return _Bool(not inner, expr.span)
        if kind is ast.Signal:
            channel = self.channel(expr.channel, scope)
            if channel is None:
                return None
            return self.read_signal(expr.output, channel, None, expr.span, scope)
        if kind is ast.Apply:  # (the expander's, but for the math functions)
            if expr.func.lower() in values.FUNCTIONS:
                return self.math(expr, scope)
            return self.apply(expr, scope)
        if kind is ast.Neg:
            inner = self.value(expr.operand, scope)
            if isinstance(inner, Bool):
                self.report(error("E071", "a truth value cannot be negated with `-`", expr.span,
                                  "truth value", help="write NOT ... instead"))
                return None
            if isinstance(inner, Num):
                return _Num(-inner.value, inner.unit, expr.span)
            if inner is None or isinstance(inner, Unknown):
                return inner
        return super().value(expr, scope)

    # --- truth values where the expander expects numbers or positions ------------------------

    def convert(self, value, span: Span, slot: str):
        if isinstance(value, Bool):
            self.report(error("E071", f"expected {_SLOTS[slot][2]}, but this is a truth value",
                              span, "a truth value"))
            return None
        return super().convert(value, span, slot)

    def target_value(self, target: ast.Target, scope: Scope, command: str):
        if len(target.values) != 1:
            return super().target_value(target, scope, command)
        value = self.value(target.values[0], scope)
        if isinstance(value, Num):  # as resolver.target_value says it
            self.report(error("E013", f"{command} needs a position, not a single number",
                              target.span, "a number", help=_target_help(command, self.dof)))
            return None
        if isinstance(value, Bool):
            self.report(error("E071", f"{command} needs a position, not a truth value",
                              target.span, "a truth value", help=_target_help(command, self.dof)))
            return None
        return value

    def _apply(self, expr: ast.Apply, scope: Scope):
        if expr.func.lower() == "offs" and len(expr.args) == 4:
            base = self.value(expr.args[0], scope)
            if isinstance(base, Bool):
                self.report(error("E071", "OFFS needs a position first, not a truth value",
                                  expr.args[0].span, "a truth value",
                                  help="write OFFS(p, 0, 0, 50)"))
                return None
            return self._offs(expr, scope, base)
        return super()._apply(expr, scope)

    def _offs(self, expr: ast.Apply, scope: Scope, base):
        """OFFS with its base already evaluated (resolver._apply's, without reading it twice)."""
        shifts = [self.number(a, scope, "length") for a in expr.args[1:]]
        if base.__class__ is Cart and _checked(shifts) is True:  # (the usual case: as below)
            return _shifted(base, shifts, expr.span)
        if isinstance(base, Joints):
            self.report(error("E013", "OFFS shifts a Cartesian position, not joint angles",
                              expr.args[0].span, "joint angles",
                              help="define the point with POS p = XYZPR(...)"))
            return None
        if isinstance(base, Num):
            self.report(error("E013", "OFFS needs a position first, then dx, dy, dz",
                              expr.args[0].span, "a number", help="write OFFS(p, 0, 0, 50)"))
            return None
        if isinstance(base, Unknown) or any(isinstance(x, Unknown) for x in shifts):
            return Unknown()
        if base is None or any(x is None for x in shifts):
            return None
        position = tuple(p + d for p, d in zip(base.target.position, shifts))
        return _Cart(ir.PoseTarget(position, base.target.orientation, expr.span, None, None))

    def numbers(self, expr, scope: Scope):
        """Both operands of a binary operator as Nums, Unknown(), or None (reported)."""
        left = self.value(expr.left, scope)
        right = self.value(expr.right, scope)
        if left is None or right is None:
            return None
        if isinstance(left, Unknown) or isinstance(right, Unknown):
            return Unknown()
        for side in (left, right):
            if not isinstance(side, Num):
                what = "a truth value" if isinstance(side, Bool) else "a position"
                help_text = "use OFFS(p, dx, dy, dz) to shift a position" \
                    if not isinstance(side, Bool) else None
                self.report(error("E071", f"`{expr.op}` needs numbers, but this is {what}",
                                  _span_of(side, expr.span), what,
                                  **({"help": help_text} if help_text else {})))
                return None
        return left, right

    def binop(self, expr: ast.BinOp, scope: Scope):
        pair = self.numbers(expr, scope)
        if pair is None or isinstance(pair, Unknown):
            return pair
        left, right = pair
        try:
            value, unit = values.arithmetic(expr.op, left.value, left.unit, right.value,
                                            right.unit)
        except values.UnitError as exc:
            self.report(error("E070", f"{exc}", expr.span, "units do not fit",
                              secondary=(Label(left.span, _unit_words(left)),
                                         Label(right.span, _unit_words(right))),
                              help="give both sides the same kind of unit, e.g. `10 mm`"))
            return None
        except ZeroDivisionError:
            self.fail("E054", "division by zero", expr.right.span, "this is 0",
                      help="check the value before dividing (IF ... <> 0 THEN)")
        if not math.isfinite(value) or abs(value) > 1e300:
            self.report(error("E003", "the result is not a finite number", expr.span,
                              "overflows", help="use smaller values"))
            return None
        return _Num(value, unit, expr.span)

    def compare(self, expr: ast.Compare, scope: Scope):
        left = self.value(expr.left, scope)
        right = self.value(expr.right, scope)
        if left is None or right is None:
            return None
        if isinstance(left, Unknown) or isinstance(right, Unknown):
            return Unknown()
        if isinstance(left, Bool) and isinstance(right, Bool) and expr.op in ("==", "!=", "<>"):
            same = left.value == right.value
            return _Bool(same if expr.op == "==" else not same, expr.span)
        pair = self.numbers(expr, scope) if not (isinstance(left, Num) and isinstance(right, Num)) \
            else (left, right)
        if pair is None or isinstance(pair, Unknown):
            return pair
        a, b = pair
        try:
            return _Bool(values.compare(expr.op, a.value, a.unit, b.value, b.unit), expr.span)
        except values.UnitError as exc:
            self.report(error("E070", f"{exc}", expr.span, "units do not fit",
                              secondary=(Label(a.span, _unit_words(a)),
                                         Label(b.span, _unit_words(b))),
                              help="compare values of one kind, e.g. `z > 10 mm`"))
            return None

    def math(self, expr: ast.Apply, scope: Scope):
        name = expr.func.lower()
        least, most = values.FUNCTIONS[name]
        if not least <= len(expr.args) <= most:
            want = str(least) if least == most else f"at least {least}"
            self.report(error("E012", f"{name.upper()} takes {want} value{'s' * (least != 1)}, "
                                      f"got {len(expr.args)}", expr.span, f"expected {want}"))
            return None
        args = [self.value(a, scope) for a in expr.args]
        if any(a is None for a in args):
            return None
        if any(isinstance(a, Unknown) for a in args):
            return Unknown()
        for arg, node in zip(args, expr.args):
            if not isinstance(arg, Num):
                what = "a truth value" if isinstance(arg, Bool) else "a position"
                self.report(error("E071", f"{name.upper()} needs numbers, but this is {what}",
                                  node.span, what))
                return None
        try:
            value, unit = values.function(name, [(a.value, a.unit) for a in args])  # type: ignore[union-attr]
        except values.UnitError as exc:
            self.report(error("E070", str(exc), expr.span, "units do not fit"))
            return None
        except ValueError:
            self.fail("E055", f"SQRT of a negative number ({_fmt(args[0].value)})",  # type: ignore[union-attr]
                      expr.args[0].span, "negative", help="SQRT takes 0 or more")
        return _Num(value, unit, expr.span)

    def truth(self, expr, scope: Scope):
        """A condition: True/False, Unknown(), or None (reported)."""
        value = self.value(expr, scope)
        if value is None or isinstance(value, Unknown):
            return value
        if not isinstance(value, Bool):
            what = "a number" if isinstance(value, Num) else "a position"
            self.report(error("E071", f"a condition must be true or false, but this is {what}",
                              expr.span, what, help="compare it, e.g. `n > 0`, or read an input, "
                                                    "e.g. `IN[2]`"))
            return None
        return value.value

    def read_signal(self, output: bool, channel: int, name: str | None, span: Span,
                    scope: Scope):
        if output:
            return _Bool(self.outputs.get(channel, False), span)
        if scope.check_only:
            return Unknown()
        self.input_reads += 1
        value = self.oracle.read(channel, span, self.out)
        return Unknown() if value is None else _Bool(value, span)

    # --- control flow ---------------------------------------------------------------------------

    def body(self, statements, scope: Scope, out: list) -> None:
        for statement in statements:
            self.statement(statement, scope, out)

    def repeat(self, s: ast.Repeat, scope: Scope, out: list) -> None:
        count = self.number(s.count, scope, "count")
        if isinstance(count, Unknown):
            count = 1
        if count is None:
            return
        if count < 1 or not float(count).is_integer():
            self.report(error("E052", f"REPEAT needs a positive whole number, not {_fmt(count)}",
                              s.count.span, "not a positive whole number",
                              help="write e.g. REPEAT 3"))
            return
        for iteration in range(1, 2 if scope.check_only else int(count) + 1):
            broke, found = self.loop_pass(s.body, scope, out,
                                          ir.Frame("loop", "REPEAT", s.header, iteration))
            if broke or found:  # REPEAT stops at any finding, as the expander did
                break

    def loop_pass(self, body, scope: Scope, out: list, frame: ir.Frame) -> tuple[bool, list]:
        """One pass of a loop's body with `frame` on the chain: whether BREAK ended the loop,
        and what the pass reported."""
        outer = self.chain
        self.chain = outer + (frame,)
        before = len(self.diagnostics)
        try:
            self.body(body, scope, out)
        except _Continue:
            pass
        except _Break:
            return True, self.diagnostics[before:]
        finally:
            self.chain = outer
        return False, self.diagnostics[before:]

    def for_loop(self, s: ast.For, scope: Scope, out: list) -> None:
        start = self.value(s.start, scope)
        stop = self.value(s.stop, scope)
        step = self.value(s.step, scope) if s.step is not None else _Num(1.0, None, s.header)
        if start is None or stop is None or step is None:
            return
        passes: Iterable[Any]
        if any(isinstance(v, Unknown) for v in (start, stop, step)):
            passes = [Unknown()]
        else:
            for part, node in ((start, s.start), (stop, s.stop), (step, s.step or s.start)):
                if not isinstance(part, Num):
                    self.report(error("E076", "FOR needs numbers from TO and STEP", node.span,
                                      "not a number"))
                    return
            dims = {values.dimension(v.unit) for v in (start, stop)}
            step_dim = values.dimension(step.unit)
            if len(dims) > 1 or (step_dim not in dims and not (step_dim == "plain" and
                                                                s.step is None)):
                self.report(error("E070", "FOR needs its start, end and STEP in one kind of unit",
                                  s.header, "units do not fit",
                                  help="e.g. FOR z = 0 mm TO 100 mm STEP 10 mm"))
                return
            unit = start.unit
            a = start.value
            b = values.to_si(stop.value, stop.unit) / values.to_si(1.0, unit) \
                if stop.unit != unit else stop.value
            d = step.value if s.step is None or step.unit == unit else \
                values.to_si(step.value, step.unit) / values.to_si(1.0, unit)
            if d == 0:
                self.fail("E076", "FOR with STEP 0 never ends",
                          s.step.span if s.step is not None else s.header, "STEP 0",
                          help="write STEP 1, or a negative STEP to count down")
            if not all(math.isfinite(v) for v in (a, b, d)):
                self.report(error("E003", "FOR bounds are not finite", s.header, "not finite"))
                return
            passes_f = (b - a) / d + 1e-9
            if not math.isfinite(passes_f) or passes_f > self.max_instructions:
                self.fail("E016", f"FOR runs more than {self.max_instructions:,} passes",
                          s.header, "too many passes", help="lower the bounds or raise STEP")
            count = math.floor(passes_f) + 1
            if count <= 0:
                if not scope.check_only:
                    self.report(Diagnostic("W070", Severity.WARNING,
                                           f"FOR runs zero times: {_fmt(a)} TO {_fmt(b)} STEP "
                                           f"{_fmt(d)}", Label(s.header, "no pass"),
                                           help="a negative STEP counts down: STEP -1"))
                return
            if count > self.max_instructions:
                self.fail("E016", f"FOR runs more than {self.max_instructions:,} passes",
                          s.header, "too many passes", help="lower the bounds or raise STEP")
            passes = (_Num(a + k * d, unit, s.var_span) for k in range(count))
        for iteration, index in enumerate(passes, start=1):
            self.store(s.var, index, scope, declare=True)
            shown = "?" if isinstance(index, Unknown) else _fmt(index.value) + \
                (f" {index.unit}" if index.unit else "")
            broke, found = self.loop_pass(s.body, scope, out, ir.Frame(
                "loop", f"FOR {s.var} = {shown}", s.header, iteration))
            if broke or scope.check_only or (found and any(d.is_error for d in found)):
                break

    def while_loop(self, s: ast.While, scope: Scope, out: list) -> None:
        iteration = 0
        reads = self.input_reads
        while True:
            condition = self.truth(s.condition, scope)
            if condition is None or condition is False:
                return
            iteration += 1
            if iteration > self.max_while_passes:
                polls = self.input_reads > reads
                self.fail("E077", f"WHILE ran {self.max_while_passes:,} passes without its condition "
                                  "becoming false", s.header, "runs on and on",
                          notes=(("its condition reads an input that never changed: with no "
                                  "I/O scenario inputs read OFF",) if polls else ()),
                          help="give the dry run an I/O scenario in which the input comes "
                               "(`--io`), or wait for it with WAIT IN[n] ON [TIMEOUT t]" if polls
                          else "change a variable of the condition in the loop")
            broke, found = self.loop_pass(s.body, scope, out,
                                          ir.Frame("loop", "WHILE", s.header, iteration))
            if broke or isinstance(condition, Unknown) or scope.check_only or \
                    (found and any(d.is_error for d in found)):
                return

    def if_block(self, s: ast.If, scope: Scope, out: list) -> None:
        unknown = False
        for branch in s.branches:
            condition = self.truth(branch.condition, scope)
            if condition is None:
                return
            if isinstance(condition, Unknown):
                unknown = True
                self.branches_taken.add(branch.header)
                self.body(branch.body, scope, out)
                continue
            if condition and not unknown:
                self.branches_taken.add(branch.header)
                self.body(branch.body, scope, out)
                return
        if s.orelse is not None:
            if s.else_span is not None:
                self.branches_taken.add(s.else_span)
            self.body(s.orelse, scope, out)

    # --- I/O ------------------------------------------------------------------------------------

    def signal_of(self, expr, scope: Scope, output: bool) -> tuple[int, str | None] | None:
        if isinstance(expr, ast.Signal):
            if expr.output != output:
                self.report(error("E079", f"{'SET' if output else 'WAIT'} needs "
                                          f"{'an output OUT' if output else 'an input IN'}[n]",
                                  expr.span, "wrong kind of signal"))
                return None
            channel = self.channel(expr.channel, scope)
            return None if channel is None else (channel, None)
        if isinstance(expr, ast.Name) and expr.name in self.signals:
            signal = self.signals[expr.name]
            if signal.output != output:
                self.report(error("E079", f"`{expr.name}` is an {'input' if output else 'output'}"
                                          f"; {'SET' if output else 'WAIT'} needs an "
                                          f"{'output' if output else 'input'}", expr.span,
                                  "wrong kind of signal",
                                  secondary=(Label(signal.span, "declared here"),)))
                return None
            return signal.channel, signal.name
        word = "OUT[n] or an OUTPUT name" if output else "IN[n] or an INPUT name"
        if isinstance(expr, ast.Name):
            self.undefined(expr.name, expr.span, lambda: list(self.signals), "signal")
        else:
            self.report(error("E079", f"expected {word}", expr.span, "not a signal"))
        return None

    def set_output(self, s: ast.SetOutput, scope: Scope, out: list) -> None:
        found = self.signal_of(s.signal, scope, output=True)
        if found is None or scope.check_only:
            return
        channel, name = found
        self.oracle.output(channel, s.on, self.out)
        self.outputs[channel] = s.on
        out.append(ir.SetOutput(channel, s.on, ir.Origin(s.span, self.chain), name))

    def wait_input(self, s: ast.WaitInput, scope: Scope, out: list) -> None:
        found = self.signal_of(s.signal, scope, output=False)
        timeout = None
        if s.timeout is not None:
            seconds = self.number(s.timeout, scope, "time")
            if seconds is None:
                return
            if isinstance(seconds, Unknown):
                seconds = 0.0
            if seconds < 0:
                self.report(error("E051", f"TIMEOUT cannot be negative ({_fmt(seconds)} s)",
                                  s.timeout.span, "negative", help="write e.g. TIMEOUT 5 s"))
                return
            timeout = float(seconds)
        if found is None:
            return
        if scope.check_only:
            if s.handler is not None:
                self.body(s.handler, scope, out)
            return
        channel, name = found
        outcome, held = self.oracle.wait(channel, s.on, timeout, s.span, self.out)
        out.append(ir.WaitInput(channel, s.on, timeout, ir.Origin(s.span, self.chain), name,
                                held, outcome))
        if outcome == "timeout" and timeout is None:  # a source that never gives the input
            self.fail("E094", f"WAIT for {name or f'IN[{channel}]'} {'ON' if s.on else 'OFF'} "
                              "never ends: the input source never gives that value",
                      s.span, "waits forever", help="give it a TIMEOUT and an `ON TIMEOUT` "
                                                    "... `END`, or fix the I/O scenario")
        if outcome == "timeout":
            if s.handler is None:
                self.fail("E056", f"WAIT for {name or f'IN[{channel}]'} "
                                  f"{'ON' if s.on else 'OFF'} timed out after {_fmt(timeout or 0)} s",
                          s.span, "timed out", help="handle it: add `ON TIMEOUT` ... `END` right "
                                                    "after this line")
            self.body(s.handler, scope, out)


_MOVES = frozenset({ast.MoveJ, ast.MoveS, ast.MoveC, ast.Home})
_SETTINGS = frozenset({ast.SetSpeed, ast.Delay, ast.Grip})  # run by the expander as they are
_Bool = dict_constructor(Bool)


def _respan(value, span: Span):
    if value.__class__ is Bool:
        return _Bool(value.value, span)
    return _respan_value(value, span)


def _span_of(value: Any, default: Span) -> Span:
    span = getattr(value, "span", default)
    return span if isinstance(span, Span) else default


def _unit_words(value: Num) -> str:
    return f"in {value.unit}" if value.unit else "a plain number"


def _in_frame(target, frame: Frame | None):
    """A target given in a work frame, in the robot's base frame."""
    if frame is None or not isinstance(target, ir.PoseTarget):
        return target
    c, s = math.cos(frame.rz), math.sin(frame.rz)
    x, y, z = target.position
    ox, oy, oz = frame.origin
    position = (ox + c * x - s * y, oy + s * x + c * y, oz + z)
    orientation = target.orientation
    if isinstance(orientation, ir.RPY):
        orientation = ir.RPY(orientation.roll, orientation.pitch, orientation.yaw + frame.rz)
    return replace(target, position=position, orientation=orientation)


@dataclass(frozen=True)
class Execution:
    """One run of a program: the trace (None after errors) and what was found."""

    program: ir.Program | None
    diagnostics: tuple[Diagnostic, ...]
    tool: float | None = None
    branches_taken: frozenset[Span] = frozenset()
    suspended: bool = False  # the oracle suspended the run: `program` is the trace so far


def execute(statements: Sequence[ast.Statement], files: tuple[str, ...], *, dof: int = 5,
            max_instructions: int = MAX_INSTRUCTIONS, max_tool_speed: float | None = None,
            oracle: Oracle | None = None,
            max_while_passes: int = MAX_WHILE_PASSES) -> Execution:
    """Run the top-level statements (includes spliced in) with inputs from `oracle`."""
    interpreter = Interpreter(dof, max_instructions, max_tool_speed, oracle, max_while_passes)
    instructions = interpreter.run(tuple(statements))
    diagnostics = _dedupe(interpreter.diagnostics)
    taken = frozenset(interpreter.branches_taken)
    if instructions is None or any(d.is_error for d in diagnostics):
        return Execution(None, tuple(diagnostics), interpreter.tool, taken)
    return Execution(ir.Program(tuple(interpreter.out), files), tuple(diagnostics),
                     interpreter.tool, taken, interpreter.suspended)
