"""Checks on the shape of a program that need no values: nesting, definitions, recursion, use.

All walks are iterative, so they are safe on any nesting depth the parser accepts (the nesting
check runs first and stops the resolver before anything recursive sees a deep tree).
"""

from __future__ import annotations

from typing import Iterator

from . import ast
from .diagnostics import Diagnostic, Label, error, warning


def check_nesting(body: tuple[ast.Statement, ...], max_depth: int) -> list[Diagnostic]:
    """E016 for the first block nested deeper than `max_depth`."""
    stack = [(s, 1) for s in body]
    while stack:
        statement, depth = stack.pop()
        if isinstance(statement, (ast.Repeat, ast.ProcDef)):
            if depth > max_depth:
                return [error("E016", f"blocks nested more than {max_depth} deep",
                              statement.header, "too deep here",
                              help="flatten the nesting, or move inner blocks into a PROC")]
            stack.extend((s, depth + 1) for s in statement.body)
    return []


def collect_definitions(body: tuple[ast.Statement, ...]):
    """Positions and procedures by name (first definition wins) and E011 for repeats."""
    positions: dict[str, ast.PosDef] = {}
    procs: dict[str, ast.ProcDef] = {}
    diagnostics: list[Diagnostic] = []
    for statement in body:
        if isinstance(statement, ast.PosDef):
            _define(positions, statement, "position", diagnostics)
        elif isinstance(statement, ast.ProcDef):
            _define(procs, statement, "procedure", diagnostics)
            seen: dict[str, ast.Param] = {}
            for param in statement.params:
                if param.name in seen:
                    diagnostics.append(error(
                        "E011", f"parameter `{param.name}` listed twice", param.span,
                        "second time", secondary=(Label(seen[param.name].span, "first time"),),
                        help="give each parameter its own name"))
                seen.setdefault(param.name, param)
    return positions, procs, diagnostics


def _define(table: dict, node, kind: str, diagnostics: list[Diagnostic]) -> None:
    first = table.get(node.name)
    if first is None:
        table[node.name] = node
        return
    diagnostics.append(error("E011", f"{kind} `{node.name}` is defined twice", node.name_span,
                             "defined again here",
                             secondary=(Label(first.name_span, "first defined here"),),
                             help="rename one of them, or delete the second definition"))


def find_recursion(procs: dict[str, ast.ProcDef]) -> tuple[set[int], list[Diagnostic]]:
    """id() of every CALL that closes a cycle, and one E014 per cycle."""
    calls = {name: list(_calls_in(proc.body)) for name, proc in procs.items()}
    reach: dict[str, dict[str, str | None]] = {}
    reported: set[frozenset[str]] = set()
    recursive: set[int] = set()
    diagnostics: list[Diagnostic] = []
    for caller, sites in calls.items():
        for site in sites:
            if site.name not in procs:
                continue
            if site.name not in reach:
                reach[site.name] = _reachable(site.name, calls, procs)
            parents = reach[site.name]
            if caller not in parents:
                continue
            recursive.add(id(site))
            path = [caller]  # caller back to the callee, through the BFS parents
            node: str | None = caller
            while node is not None and node != site.name:
                node = parents[node]
                if node is not None:
                    path.append(node)
            members = frozenset(path)
            if members in reported:
                continue
            reported.add(members)
            direct = caller == site.name
            cycle = " -> ".join([caller] + list(reversed(path))) if not direct else ""
            diagnostics.append(error(
                "E014", f"procedure `{caller}` calls itself" if direct
                else f"recursive call: {cycle}", site.name_span, "recursive call",
                secondary=(Label(procs[site.name].name_span, "procedure defined here"),),
                notes=("procedures are expanded before running, so they cannot recurse",),
                help="use REPEAT n ... END to do something several times"))
    return recursive, diagnostics


def unused_warnings(body, positions: dict[str, ast.PosDef],
                    procs: dict[str, ast.ProcDef]) -> list[Diagnostic]:
    """W010/W011 for positions never referenced and procedures never called (anywhere)."""
    used_names: set[str] = set()
    used_procs: set[str] = set()
    for statement, params in walk(body):
        stack = list(exprs_of(statement))  # names_in, inlined: it runs on every expression
        while stack:
            e = stack.pop()
            kind = e.__class__
            if kind is ast.Name:
                if e.name not in params:
                    used_names.add(e.name)
            elif kind is ast.Neg:
                stack.append(e.operand)
            elif kind is ast.Apply:
                stack.extend(e.args)
        if isinstance(statement, ast.Call):
            used_procs.add(statement.name)
    diagnostics = []
    for name, definition in positions.items():
        if name not in used_names:
            diagnostics.append(warning("W010", f"position `{name}` is never used",
                                       definition.name_span, "defined here",
                                       help="delete it, or use it in a move"))
    for name, proc in procs.items():
        if name not in used_procs:
            diagnostics.append(warning("W011", f"procedure `{name}` is never called",
                                       proc.name_span, "defined here",
                                       help=f"call it with `CALL {name}(...)`, or delete it"))
    return diagnostics


def walk(body, params: frozenset = frozenset()) -> Iterator[tuple[ast.Statement, frozenset]]:
    """Every statement, depth first in source order, with the parameter names in scope."""
    stack = [(s, params) for s in reversed(body)]
    while stack:
        statement, scope = stack.pop()
        yield statement, scope
        if isinstance(statement, ast.ProcDef):
            inner = frozenset(p.name for p in statement.params)
            stack.extend((s, inner) for s in reversed(statement.body))
        elif isinstance(statement, ast.Repeat):
            stack.extend((s, scope) for s in reversed(statement.body))


def exprs_of(statement) -> list[ast.Expr]:
    if isinstance(statement, (ast.MoveJ, ast.MoveS)):
        return [*statement.target.values, *([statement.speed] if statement.speed else [])]
    if isinstance(statement, ast.MoveC):
        return [*statement.target.values, *statement.via.values,
                *([statement.speed] if statement.speed else [])]
    if isinstance(statement, ast.Home):
        return [statement.speed] if statement.speed else []
    if isinstance(statement, (ast.SetSpeed, ast.Delay)):
        return [statement.value]
    if isinstance(statement, ast.Repeat):
        return [statement.count]
    if isinstance(statement, ast.Call):
        return list(statement.args)
    if isinstance(statement, ast.PosDef):
        return list(statement.value.values)
    return []


def names_in(expr: ast.Expr) -> Iterator[ast.Name]:
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, ast.Name):
            yield e
        elif isinstance(e, ast.Neg):
            stack.append(e.operand)
        elif isinstance(e, ast.Apply):
            stack.extend(e.args)


def _calls_in(body) -> Iterator[ast.Call]:
    for statement, _ in walk(body):
        if isinstance(statement, ast.Call):
            yield statement


def _reachable(start: str, calls: dict[str, list[ast.Call]], procs) -> dict[str, str | None]:
    """Procedures reachable from `start`, each with the caller it was reached from (BFS)."""
    parents: dict[str, str | None] = {start: None}
    queue = [start]
    while queue:
        current = queue.pop(0)
        for site in calls.get(current, ()):
            if site.name in procs and site.name not in parents:
                parents[site.name] = current
                queue.append(site.name)
    return parents
