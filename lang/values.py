"""Arithmetic with units: what `+ - * /`, comparisons and the math functions mean.

Shared by the static unit check (lang/types.py, on dimensions only) and the interpreter (on
values), so a program that passes the one cannot fail the other on units. A number keeps the
unit it was written in (`50 mm`); a result in mixed units of one dimension is given in the SI
unit (`50 mm + 1 m` is 1.05 m). Rules: + - and comparisons need one dimension on both sides
(a plain number does not mix with a length: write `10 mm`); * and / take a plain number on one
side (length / length is a plain ratio); SQRT, ROUND, ABS, MIN, MAX keep the unit (SQRT takes
plain numbers only); SIN and COS take an angle (plain numbers are degrees, as in every angle
slot); ATAN2(y, x) gives degrees.
"""

from __future__ import annotations

import math

#: unit -> (dimension, factor to SI)
UNITS: dict[str | None, tuple[str, float]] = {
    None: ("plain", 1.0), "mm": ("length", 1e-3), "m": ("length", 1.0),
    "deg": ("angle", math.pi / 180.0), "rad": ("angle", 1.0), "s": ("time", 1.0),
    "ms": ("time", 1e-3), "%": ("percent", 1.0), "mm/s": ("speed", 1e-3), "m/s": ("speed", 1.0),
}
SI_UNIT = {"plain": None, "length": "m", "angle": "rad", "time": "s", "percent": "%",
           "speed": "m/s"}
WORDS = {"plain": "a plain number", "length": "a length", "angle": "an angle", "time": "a time",
         "percent": "a percentage", "speed": "a tool speed", "bool": "a truth value",
         "position": "a position"}
#: The math functions: name -> (least, most) arguments
FUNCTIONS = {"abs": (1, 1), "min": (2, 64), "max": (2, 64), "sqrt": (1, 1), "sin": (1, 1),
             "cos": (1, 1), "atan2": (2, 2), "round": (1, 1)}


def dimension(unit: str | None) -> str:
    return UNITS.get(unit, ("plain", 1.0))[0]


def to_si(value: float, unit: str | None) -> float:
    return value * UNITS.get(unit, ("plain", 1.0))[1]


class UnitError(Exception):
    """An operation whose units do not fit: the message says which, in the user's words."""


def combine_dims(op: str, left: str, right: str) -> str:
    """The dimension of `left op right`, or UnitError (both numeric dimensions)."""
    if op in ("+", "-") or op in COMPARISONS:
        if left != right:
            what = "compare" if op in COMPARISONS else ("add" if op == "+" else "subtract")
            raise UnitError(f"cannot {what} {WORDS[left]} and {WORDS[right]}")
        return left if op in ("+", "-") else "bool"
    if op == "*":
        if left != "plain" and right != "plain":
            raise UnitError(f"cannot multiply {WORDS[left]} by {WORDS[right]}: one side must be "
                            "a plain number")
        return right if left == "plain" else left
    if op == "/":
        if right == "plain":
            return left
        if left == right:
            return "plain"
        raise UnitError(f"cannot divide {WORDS[left]} by {WORDS[right]}")
    raise UnitError(f"unknown operator {op}")  # pragma: no cover - the grammar has no other


COMPARISONS = ("==", "!=", "<>", "<", "<=", ">", ">=")


def arithmetic(op: str, a: float, ua: str | None, b: float, ub: str | None
               ) -> tuple[float, str | None]:
    """`a ua op b ub` as (value, unit); raises UnitError, ZeroDivisionError."""
    da, db = dimension(ua), dimension(ub)
    dim = combine_dims(op, da, db)
    if op in ("+", "-"):
        if ua == ub:
            return (a + b if op == "+" else a - b), ua
        sa, sb = to_si(a, ua), to_si(b, ub)
        return (sa + sb if op == "+" else sa - sb), SI_UNIT[dim]
    if op == "*":
        return a * b, (ub if da == "plain" else ua)
    if b == 0:
        raise ZeroDivisionError
    if db == "plain":
        return a / b, ua
    return to_si(a, ua) / to_si(b, ub), None


def compare(op: str, a: float, ua: str | None, b: float, ub: str | None) -> bool:
    combine_dims(op, dimension(ua), dimension(ub))
    sa, sb = (a, b) if ua == ub else (to_si(a, ua), to_si(b, ub))
    if op == "==":
        return sa == sb
    if op in ("!=", "<>"):
        return sa != sb
    if op == "<":
        return sa < sb
    if op == "<=":
        return sa <= sb
    if op == ">":
        return sa > sb
    return sa >= sb


def function_dim(name: str, dims: list[str]) -> str:
    """The dimension of a math function's result, or UnitError."""
    if name in ("abs", "round"):
        return dims[0]
    if name in ("min", "max"):
        if len(set(dims)) > 1:
            raise UnitError(f"{name.upper()} needs values of one kind, got "
                            + " and ".join(sorted({WORDS[d] for d in dims})))
        return dims[0]
    if name == "sqrt":
        if dims[0] != "plain":
            raise UnitError(f"SQRT takes a plain number, not {WORDS[dims[0]]}")
        return "plain"
    if name in ("sin", "cos"):
        if dims[0] not in ("angle", "plain"):
            raise UnitError(f"{name.upper()} takes an angle, not {WORDS[dims[0]]}")
        return "plain"
    if dims[0] != dims[1]:  # atan2
        raise UnitError(f"ATAN2 needs y and x of one kind, got {WORDS[dims[0]]} and "
                        f"{WORDS[dims[1]]}")
    return "angle"


def function(name: str, args: list[tuple[float, str | None]]) -> tuple[float, str | None]:
    """A math function on (value, unit) pairs; ValueError for SQRT of a negative."""
    function_dim(name, [dimension(u) for _, u in args])
    value, unit = args[0]
    if name == "abs":
        return abs(value), unit
    if name == "round":
        return float(math.floor(abs(value) + 0.5)) * (1.0 if value >= 0 else -1.0), unit
    if name in ("min", "max"):
        units = {u for _, u in args}
        pairs = args if len(units) == 1 else [(to_si(v, u), SI_UNIT[dimension(u)]) for v, u in args]
        pick = min if name == "min" else max
        return pick(pairs, key=lambda p: p[0])
    if name == "sqrt":
        if value < 0:
            raise ValueError("negative")
        return math.sqrt(value), None
    if name in ("sin", "cos"):
        radians = to_si(value, unit) if unit is not None else math.radians(value)
        return (math.sin(radians) if name == "sin" else math.cos(radians)), None
    x, ux = args[1]
    return math.degrees(math.atan2(to_si(value, unit), to_si(x, ux))), "deg"
