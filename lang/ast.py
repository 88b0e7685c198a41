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


Expr = Union[Number, Name, Neg, Apply]


@dataclass(frozen=True, slots=True)
class Target:
    """A move target as written: one value (a name or constructor) or a bare number list."""

    values: tuple[Expr, ...]
    span: Span


# --- statements -------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Zone:
    """`ZONE 10 mm` (fly by within that distance of the target) or `ZONE FINE` (value None)."""

    value: Expr | None
    span: Span


@dataclass(frozen=True, slots=True)
class MoveJ:
    target: Target
    speed: Expr | None
    span: Span
    zone: Zone | None = None  # ZONE on the move; None: the ZONE setting in force


@dataclass(frozen=True, slots=True)
class MoveS:
    target: Target
    speed: Expr | None
    span: Span
    zone: Zone | None = None  # ZONE on the move; None: the ZONE setting in force


@dataclass(frozen=True, slots=True)
class MoveC:
    target: Target
    via: Target
    speed: Expr | None
    span: Span
    zone: Zone | None = None  # ZONE on the move; None: the ZONE setting in force


@dataclass(frozen=True, slots=True)
class Home:
    speed: Expr | None
    span: Span
    zone: Zone | None = None  # ZONE on the move; None: the ZONE setting in force


@dataclass(frozen=True, slots=True)
class SetSpeed:
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class ZoneSetting:
    """ZONE 10 mm / ZONE FINE: the zone of the moves that follow (in program order, like SPEED)."""

    zone: Zone
    span: Span


@dataclass(frozen=True, slots=True)
class Delay:
    value: Expr
    span: Span


@dataclass(frozen=True, slots=True)
class Grip:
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
    count: Expr
    body: tuple["Statement", ...]
    header: Span  # the `REPEAT n` line, which loop frames point at
    span: Span


@dataclass(frozen=True, slots=True)
class Param:
    name: str
    span: Span


@dataclass(frozen=True, slots=True)
class ProcDef:
    name: str
    name_span: Span
    params: tuple[Param, ...]
    body: tuple["Statement", ...]
    header: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Call:
    name: str
    name_span: Span
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Include:
    path: str
    path_span: Span
    span: Span


@dataclass(frozen=True, slots=True)
class Poison:
    """A line that failed to parse (only exists while collecting syntax errors)."""

    span: Span


Statement = Union[MoveJ, MoveS, MoveC, Home, SetSpeed, ZoneSetting, Delay, Grip, PosDef, Repeat, ProcDef,
                  Call, Include, Poison]


@dataclass(frozen=True, slots=True)
class Module:
    """One parsed file."""

    file: str
    body: tuple[Statement, ...]
