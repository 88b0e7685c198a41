"""The program with its control flow, as `robolang compile --emit ir` prints it ("code").

The interpreter (lang/interpret.py) runs the checked syntax tree directly: a tree of blocks
(FOR, WHILE, IF, REPEAT, WAIT ... ON TIMEOUT, PROC) whose leaves are moves and settings. This
module gives that tree a stable JSON form: the main body and each procedure as a list of
operations, nested blocks as nested lists, expressions as operator trees with their line, and
every expression whose value needs nothing at run time folded into one constant (`i * 50`
stays a tree; `2 * 25 mm` becomes 50 mm). The executed trace ("instructions") sits next to it.
"""

from __future__ import annotations

import math
from dataclasses import fields, is_dataclass
from typing import Any, Sequence

from . import ast, values
from .source import Span

_SKIP = ("span", "name_span", "var_span", "func_span", "header", "else_span", "handler_span",
         "repeated")


def code_to_json(statements: Sequence[ast.Statement]) -> dict:
    main = [s for s in statements if not isinstance(s, ast.ProcDef)]
    procs = {s.name: {"params": [p.name for p in s.params], "line": s.span.line,
                      "body": [_node(b) for b in s.body]}
             for s in statements if isinstance(s, ast.ProcDef)}
    return {"main": [_node(s) for s in main], "procedures": procs}


def _node(node: Any) -> Any:
    """One statement or expression as JSON (iterative over statement lists only: expressions
    are at most MAX_DEPTH deep, the type check refuses deeper ones)."""
    if node is None or isinstance(node, (str, int, float, bool)):
        return node
    if isinstance(node, tuple):
        return [_node(n) for n in node]
    if isinstance(node, ast.Number):
        return {"const": float(node.text), "unit": node.unit}
    if _is_expression(node):
        folded = fold(node)
        if folded is not None:
            return {"const": folded[0], "unit": folded[1]}
    if not is_dataclass(node):
        return repr(node)
    out: dict[str, Any] = {"node": type(node).__name__.lower()}
    for f in fields(node):
        if f.name in _SKIP:
            continue
        out[f.name] = _node(getattr(node, f.name))
    span = getattr(node, "span", None)
    if isinstance(span, Span):
        out["line"] = span.line
    return out


_EXPRESSIONS = (ast.Number, ast.Neg, ast.BinOp, ast.Apply, ast.Name, ast.Compare, ast.Logic,
                ast.Not, ast.Signal)


def _is_expression(node: Any) -> bool:
    return isinstance(node, _EXPRESSIONS)


def fold(expr: Any) -> tuple[float, str | None] | None:
    """The value of an expression made of literals, operators and math functions only (the
    compile-time folding); None when it needs a name, an input or would fail (left to run)."""
    kind = expr.__class__
    try:
        if kind is ast.Number:
            value = float(expr.text)
            return (value, expr.unit) if math.isfinite(value) else None
        if kind is ast.Neg:
            inner = fold(expr.operand)
            return None if inner is None else (-inner[0], inner[1])
        if kind is ast.BinOp:
            left, right = fold(expr.left), fold(expr.right)
            if left is None or right is None:
                return None
            result = values.arithmetic(expr.op, left[0], left[1], right[0], right[1])
            return result if math.isfinite(result[0]) else None
        if kind is ast.Apply and expr.func.lower() in values.FUNCTIONS:
            args = [fold(a) for a in expr.args]
            if any(a is None for a in args):
                return None
            return values.function(expr.func.lower(), args)  # type: ignore[arg-type]
    except (values.UnitError, ZeroDivisionError, ValueError, OverflowError, IndexError):
        return None
    return None
