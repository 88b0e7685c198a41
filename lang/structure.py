"""Checks on the shape of a program that need no values: nesting, definitions, recursion, use.

All walks are iterative, so they are safe on any nesting depth the parser accepts (the nesting
check runs first and stops the resolver before anything recursive sees a deep tree).
"""

from __future__ import annotations

from collections import deque
from typing import Any, Iterator

from . import ast
from .diagnostics import Diagnostic, Label, error, warning


def check_nesting(body: tuple[ast.Statement, ...], max_depth: int) -> list[Diagnostic]:
    """E016 for the first block nested deeper than `max_depth` (the first popped: the walk
    holds only blocks, the other statements cannot be too deep)."""
    blocks = ast.BLOCK_TYPES
    stack = [(s, 1) for s in body if s.__class__ in blocks]
    while stack:
        statement, depth = stack.pop()
        if depth > max_depth:
            header = getattr(statement, "header", statement.span)
            return [error("E016", f"blocks nested more than {max_depth} deep",
                          header, "too deep here",
                          help="flatten the nesting, or move inner blocks into a PROC")]
        for body in ast.bodies(statement):
            stack.extend((s, depth + 1) for s in body if s.__class__ in blocks)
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
    """id() of every CALL inside a cycle of calls, and an E014 per cycle found.

    Linear in procedures plus calls: one depth-first pass finds the strongly connected groups
    (Tarjan), a call between two members of a group is recursive, and each group is reported
    once, with one cycle through it found by a search inside the group. (An earlier version
    searched from every call: 12,000 chained procedures took 24 s and 2 GB.)
    """
    calls = {name: [site for site in _calls_in(proc.body) if site.name in procs]
             for name, proc in procs.items()}
    group = _strongly_connected(calls)
    recursive: set[int] = set()
    diagnostics: list[Diagnostic] = []
    reported: set[int] = set()  # groups with a reported cycle of two or more procedures
    self_reported: set[str] = set()
    for caller, sites in calls.items():
        for site in sites:
            if group[site.name] != group[caller]:
                continue
            recursive.add(id(site))
            if site.name == caller:
                if caller not in self_reported:
                    self_reported.add(caller)
                    diagnostics.append(_recursion_error(procs, site, [caller, caller]))
            elif group[caller] not in reported:
                reported.add(group[caller])
                cycle = [caller] + _path_within(site.name, caller, calls, group)
                diagnostics.append(_recursion_error(procs, site, cycle))
    return recursive, diagnostics


def _recursion_error(procs: dict[str, ast.ProcDef], site: ast.Call, cycle: list[str]) -> Diagnostic:
    direct = len(cycle) == 2 and cycle[0] == cycle[1]
    if len(cycle) > 12:  # a cycle through thousands of procedures: its ends and its length
        shown = " -> ".join(cycle[:5]) + f" -> ... ({len(cycle) - 10} more) -> " + \
            " -> ".join(cycle[-5:])
    else:
        shown = " -> ".join(cycle)
    return error("E014", f"procedure `{cycle[0]}` calls itself" if direct
                 else f"recursive call: {shown}", site.name_span, "recursive call",
                 secondary=(Label(procs[site.name].name_span, "procedure defined here"),),
                 notes=("procedures are expanded before running, so they cannot recurse",),
                 help="use REPEAT n ... END to do something several times")


def _strongly_connected(calls: dict[str, list[ast.Call]]) -> dict[str, int]:
    """Tarjan's strongly connected components, iterative: procedure -> group number."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    group: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    counter = 0
    for root in calls:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, next_edge = work.pop()
            if next_edge == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            sites = calls[node]
            descended = False
            while next_edge < len(sites):
                callee = sites[next_edge].name
                next_edge += 1
                if callee not in index:
                    work.append((node, next_edge))
                    work.append((callee, 0))
                    descended = True
                    break
                if callee in on_stack:
                    low[node] = min(low[node], index[callee])
            if descended:
                continue
            if low[node] == index[node]:
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    group[member] = index[node]
                    if member == node:
                        break
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return group


def _path_within(start: str, goal: str, calls: dict[str, list[ast.Call]],
                 group: dict[str, int]) -> list[str]:
    """Procedures from `start` to `goal` (both included) by calls inside their group (BFS)."""
    parents: dict[str, str | None] = {start: None}
    queue = deque([start])
    while queue:
        current = queue.popleft()
        if current == goal:
            break
        for site in calls[current]:
            if site.name not in parents and group[site.name] == group[goal]:
                parents[site.name] = current
                queue.append(site.name)
    path = [goal]
    while path[-1] != start:
        parent = parents[path[-1]]
        assert parent is not None  # only `start` has no parent
        path.append(parent)
    return path[::-1]


def unused_warnings(body, positions: dict[str, ast.PosDef],
                    procs: dict[str, ast.ProcDef]) -> list[Diagnostic]:
    """W010/W011 for positions never referenced and procedures never called (anywhere)."""
    used_names: set[str] = set()
    used_procs: set[str] = set()
    _uses(body, used_names, used_procs)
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


def _uses(body, used_names: set[str], used_procs: set[str]) -> None:
    """Add the names every statement of `body` reads (a procedure's own parameters aside) and
    the procedures it calls, at any depth. The order of the walk is free (sets): one plain
    loop over the blocks, a move's target values read without building its expression list
    (the most frequent statements by far)."""
    blocks: list[tuple[Any, Any]] = [(body, frozenset())]
    moves = (ast.MoveJ, ast.MoveS)
    while blocks:
        statements, params = blocks.pop()
        for statement in statements:
            kind = statement.__class__
            if kind in moves and statement.zone is None and statement.frame is None:
                exprs: Any = statement.target.values
                if statement.speed is not None:
                    exprs = (*exprs, statement.speed)
            else:
                exprs = exprs_of(statement)
            for e in exprs:
                if e.__class__ is ast.Name:
                    if e.name not in params:
                        used_names.add(e.name)
                elif e.__class__ is not ast.Number:
                    _names_used(e, params, used_names)
            if kind is ast.Call:
                used_procs.add(statement.name)
            elif kind is ast.ProcDef:
                blocks.append((statement.body, frozenset(p.name for p in statement.params)))
            elif kind in ast.BLOCK_TYPES:
                for block in ast.bodies(statement):
                    blocks.append((block, params))


def _names_used(expr, params, used_names: set[str]) -> None:
    stack: list[Any] = [expr]
    while stack:
        e = stack.pop()
        kind = e.__class__
        if kind is ast.Number:  # (the most frequent: a constructor's values)
            continue
        if kind is ast.Name:
            if e.name not in params:
                used_names.add(e.name)
        elif kind is ast.Neg or kind is ast.Not:
            stack.append(e.operand)
        elif kind is ast.Apply:
            stack.extend(e.args)
        elif kind is ast.BinOp or kind is ast.Compare or kind is ast.Logic:
            stack.append(e.left)
            stack.append(e.right)
        elif kind is ast.Signal:
            stack.append(e.channel)


def walk(body, params: frozenset = frozenset()) -> Iterator[tuple[ast.Statement, frozenset]]:
    """Every statement, depth first in source order, with the parameter names in scope."""
    stack = [(s, params) for s in reversed(body)]
    while stack:
        statement, scope = stack.pop()
        yield statement, scope
        if isinstance(statement, ast.ProcDef):
            inner = frozenset(p.name for p in statement.params)
            stack.extend((s, inner) for s in reversed(statement.body))
        else:
            for block in reversed(ast.bodies(statement)):
                stack.extend((s, scope) for s in reversed(block))


def exprs_of(statement) -> list[ast.Expr]:
    if isinstance(statement, (ast.MoveJ, ast.MoveS)):
        return [*statement.target.values, *([statement.speed] if statement.speed else []),
                *_options(statement)]
    if isinstance(statement, ast.MoveC):
        return [*statement.target.values, *statement.via.values,
                *([statement.speed] if statement.speed else []), *_options(statement)]
    if isinstance(statement, ast.Home):
        return [*([statement.speed] if statement.speed else []), *_options(statement)]
    if isinstance(statement, (ast.VarDef, ast.Assign, ast.Tool)):
        return [statement.value]
    if isinstance(statement, ast.ZoneSetting):
        return [] if isinstance(statement.value, ast.Fine) else [statement.value]
    if isinstance(statement, ast.For):
        return [statement.start, statement.stop, *([statement.step] if statement.step else [])]
    if isinstance(statement, ast.While):
        return [statement.condition]
    if isinstance(statement, ast.If):
        return [b.condition for b in statement.branches]
    if isinstance(statement, ast.FrameDef):
        return list(statement.values)
    if isinstance(statement, ast.SetOutput):
        return [statement.signal]
    if isinstance(statement, ast.WaitInput):
        return [statement.signal, *([statement.timeout] if statement.timeout else [])]
    if isinstance(statement, (ast.SetSpeed, ast.Delay)):
        return [statement.value]
    if isinstance(statement, ast.Repeat):
        return [statement.count]
    if isinstance(statement, ast.Call):
        return list(statement.args)
    if isinstance(statement, ast.PosDef):
        return list(statement.value.values)
    return []


def _options(move) -> list[ast.Expr]:
    """The zone and frame of a move, as expressions (a frame is a name that is used)."""
    out: list[ast.Expr] = []
    if move.zone is not None and not isinstance(move.zone, ast.Fine):
        out.append(move.zone)
    if move.frame is not None:
        out.append(move.frame)
    return out


def names_in(expr: ast.Expr) -> Iterator[ast.Name]:
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, ast.Name):
            yield e
        elif isinstance(e, (ast.Neg, ast.Not)):
            stack.append(e.operand)
        elif isinstance(e, ast.Apply):
            stack.extend(e.args)
        elif isinstance(e, (ast.BinOp, ast.Compare, ast.Logic)):
            stack.extend((e.left, e.right))
        elif isinstance(e, ast.Signal):
            stack.append(e.channel)


def _calls_in(body) -> Iterator[ast.Call]:
    for statement, _ in walk(body):
        if isinstance(statement, ast.Call):
            yield statement
