"""The syntax tree: what the user wrote, with spans, before names and units mean anything.

One frozen dataclass per grammar rule (see grammar.lark), so the Transformer in parser.py is a
one-to-one mapping and the resolver can pattern-match on types. Numbers keep their source text
and unit so that range and unit problems are reported against what was written.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from .source import Span

# --- expressions ------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Number:
    """A literal; `text` is kept so E003 can quote `1e999` as written."""

    text: str
    unit: str | None  # lower-cased unit suffix ("mm", "%", "deg", ...), None if absent
    span: Span


@dataclass(frozen=True, slots=True)
class Name:
    """A reference to a position or a procedure parameter."""

    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class Neg:
    """Unary minus, so `-h` works for a numeric parameter `h`."""

    operand: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Apply:
    """A built-in constructor: XYZPR(...), XYZRPY(...), JOINTS(...), OFFS(...)."""

    func: str
    func_span: Span
    args: tuple["Expr", ...]
    span: Span


@dataclass(frozen=True, slots=True)
class BinOp:
    """`left op right` for + - * / (units checked in lang/types.py and at run time)."""

    op: str
    left: "Expr"
    right: "Expr"
    span: Span
    op_span: Span  # the operator itself (`90 -90` reads as a subtraction: W071 says so)


@dataclass(frozen=True, slots=True)
class Compare:
    """`left op right` for == != <> < <= > >=: a truth value."""

    op: str
    left: "Expr"
    right: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Logic:
    """`left AND right`, `left OR right` (both sides are always evaluated: no side effects)."""

    op: str  # "and" or "or"
    left: "Expr"
    right: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Not:
    """`NOT operand`: the opposite truth value."""

    operand: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Signal:
    """`IN[n]` or `OUT[n]`: a digital input (read in a condition) or an output (SET)."""

    output: bool
    channel: "Expr"
    span: Span


@dataclass(frozen=True, slots=True)
class Fine:
    """`ZONE FINE`: stop exactly at the target (a zone of 0)."""

    span: Span


Expr = Union[Number, Name, Neg, Apply, BinOp, Compare, Logic, Not, Signal]


@dataclass(frozen=True, slots=True)
class Target:
    """A move target as written: one value (a name or constructor) or a bare number list."""

    values: tuple[Expr, ...]
    span: Span


# --- statements -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MoveJ:
    """MOVEJ target [SPEED s] [ZONE z] [IN frame]: a joint move (each joint at its own pace)."""

    target: Target
    speed: Expr | None
    span: Span
    zone: "Expr | Fine | None" = None  # ZONE option on this move
    frame: Name | None = None  # IN frame: the target is given in this work frame
    repeated: tuple[Span, ...] = ()  # options given twice (E074), for the checker


@dataclass(frozen=True, slots=True)
class MoveS:
    """MOVES target [options]: a straight line of the tool to the target."""

    target: Target
    speed: Expr | None
    span: Span
    zone: "Expr | Fine | None" = None  # ZONE option on this move
    frame: Name | None = None  # IN frame: the target is given in this work frame
    repeated: tuple[Span, ...] = ()  # options given twice (E074), for the checker


@dataclass(frozen=True, slots=True)
class MoveC:
    """MOVEC target VIA via [options]: an arc of the tool through `via` to the target."""

    target: Target
    via: Target
    speed: Expr | None
    span: Span
    zone: "Expr | Fine | None" = None
    frame: Name | None = None  # both the target and the via point are in this frame
    repeated: tuple[Span, ...] = ()


@dataclass(frozen=True, slots=True)
class Home:
    """HOME [options]: a joint move to the arm's home position."""

    speed: Expr | None
    span: Span
    zone: "Expr | Fine | None" = None
    frame: Name | None = None  # not allowed on HOME (E074), kept for the message
    repeated: tuple[Span, ...] = ()


@dataclass(frozen=True, slots=True)
class SetSpeed:
    """SPEED n: the percentage of the arm's speed for the moves that follow."""

    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Delay:
    """DELAY t: a pause (seconds unless a unit says otherwise)."""

    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Grip:
    """OPEN / CLOSE: the gripper."""

    close: bool
    span: Span


@dataclass(frozen=True, slots=True)
class PosDef:
    """POS name = ... (Cartesian) or JPOS name = ... (joints); `joint` tells which was written."""

    joint: bool
    name: str
    name_span: Span
    value: Target
    span: Span


@dataclass(frozen=True, slots=True)
class Repeat:
    """REPEAT n ... END: the body n times."""

    count: Expr
    body: tuple["Statement", ...]
    header: Span  # the `REPEAT n` line, which loop frames point at
    span: Span


@dataclass(frozen=True, slots=True)
class Param:
    """One parameter of a PROC, where it is named."""

    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class ProcDef:
    """PROC name(params) ... END: a procedure, expanded where it is called."""

    name: str
    name_span: Span
    params: tuple[Param, ...]
    body: tuple["Statement", ...]
    header: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Call:
    """CALL name(args): runs a procedure with values for its parameters."""

    name: str
    name_span: Span
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Include:
    """INCLUDE "file": another script's statements, spliced in once."""

    path: str
    path_span: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Poison:
    """A line that failed to parse (only exists while collecting syntax errors)."""

    span: Span


# --- variables, control flow, I/O, frames (issue 13) ---------------------------------------


@dataclass(frozen=True, slots=True)
class VarDef:
    """VAR name = value: a variable of the program (top level) or of its PROC (local)."""

    name: str
    name_span: Span
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Assign:
    """`name = value`: a new value for a declared variable."""

    name: str
    name_span: Span
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class For:
    """FOR var = start TO stop [STEP step] ... END (stop included; STEP 1 when omitted)."""

    var: str
    var_span: Span
    start: Expr
    stop: Expr
    step: Expr | None
    body: tuple["Statement", ...]
    header: Span
    span: Span


@dataclass(frozen=True, slots=True)
class While:
    """WHILE condition ... END: the body as long as the condition holds."""

    condition: Expr
    body: tuple["Statement", ...]
    header: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Branch:
    """One `IF cond THEN` or `ELSEIF cond THEN` and its statements."""

    condition: Expr
    body: tuple["Statement", ...]
    header: Span


@dataclass(frozen=True, slots=True)
class If:
    """IF ... THEN, ELSEIF ... THEN, ELSE, END: the first branch whose condition holds."""

    branches: tuple[Branch, ...]  # IF, then each ELSEIF
    orelse: tuple["Statement", ...] | None  # the ELSE statements, None without ELSE
    else_span: Span | None
    header: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Break:
    """BREAK: leaves the innermost loop."""

    span: Span


@dataclass(frozen=True, slots=True)
class Continue:
    """CONTINUE: starts the innermost loop's next pass."""

    span: Span


@dataclass(frozen=True, slots=True)
class ZoneSetting:
    """ZONE 10 mm / ZONE FINE: the zone of the moves that follow (program order, like SPEED)."""

    value: "Expr | Fine"
    span: Span


@dataclass(frozen=True, slots=True)
class Tool:
    """TOOL 160 mm: the tool centre point's distance from the flange along the tool axis."""

    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class FrameDef:
    """FRAME name = x, y, z, rz: a work object (origin and a rotation about z)."""

    name: str
    name_span: Span
    values: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class SignalDef:
    """INPUT name = IN[n] / OUTPUT name = OUT[n]: a named digital signal, declared once."""

    output: bool
    name: str
    name_span: Span
    signal: Signal
    span: Span


@dataclass(frozen=True, slots=True)
class SetOutput:
    """SET OUT[n] ON|OFF (or an OUTPUT name): a digital output changes."""

    signal: Expr  # OUT[n] or an OUTPUT name
    on: bool
    span: Span


@dataclass(frozen=True, slots=True)
class WaitInput:
    """WAIT IN[n] ON [TIMEOUT t], with the `ON TIMEOUT ... END` block that follows it, if any."""

    signal: Expr
    on: bool
    timeout: Expr | None
    handler: tuple["Statement", ...] | None
    span: Span
    handler_span: Span | None = None


@dataclass(frozen=True, slots=True)
class OnTimeout:
    """An `ON TIMEOUT ... END` block; the parser folds it into the WAIT just before it, so one
    left in a body is misplaced (E080)."""

    body: tuple["Statement", ...]
    header: Span
    span: Span


Statement = Union[MoveJ, MoveS, MoveC, Home, SetSpeed, Delay, Grip, PosDef, Repeat, ProcDef,
                  Call, Include, Poison, VarDef, Assign, For, While, If, Break, Continue,
                  ZoneSetting, Tool, FrameDef, SignalDef, SetOutput, WaitInput, OnTimeout]

#: Statements that hold other statements (for walks): type -> its bodies
BLOCKS = (Repeat, ProcDef, For, While, If, WaitInput, OnTimeout)
BLOCK_TYPES = frozenset(BLOCKS)  # (the AST classes are final: `s.__class__ in BLOCK_TYPES`)


def bodies(statement: "Statement") -> tuple[tuple["Statement", ...], ...]:
    """The statement lists inside a block statement, in source order (none for others)."""
    kind = statement.__class__
    if kind is If:
        assert isinstance(statement, If)
        out = tuple(b.body for b in statement.branches)
        return out + ((statement.orelse,) if statement.orelse is not None else ())
    if kind is WaitInput:
        assert isinstance(statement, WaitInput)
        return (statement.handler,) if statement.handler is not None else ()
    if kind in (Repeat, ProcDef, For, While, OnTimeout):
        return (statement.body,)  # type: ignore[union-attr]
    return ()


@dataclass(frozen=True, slots=True)
class Module:
    """One parsed file."""

    file: str
    body: tuple[Statement, ...]
