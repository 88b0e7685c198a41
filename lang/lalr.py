"""A leaner driver for Lark's LALR tables: the same parse, about a third faster.

Lark's `ParserState.feed_token` asserts on every action (`Rule != int`, a Python-level
`__eq__`), hashes the rule of every reduction with a Python-level `__hash__`, and builds a
`Tree` for every inlined `_rule` (the nine-level expression precedence chain is nine of them per
value) that the parent's child filter then takes apart again. Here the tables are compiled once
into plain dicts whose reductions carry their size, goal and callback; an inlined rule's value is
the list of its children, which the parent splices in, so a unit rule costs no Python call
(`_atom: number` none at all, `_or: _and` a C-level `itemgetter`). The callbacks keep the semantics of Lark's child filters (kept children in
order, inlined ones spliced, `None` placeholders for missing `[...]`), so every callback of
ours sees the children Lark would give it (tests/lang/test_lalr.py compares whole ASTs).

Error handling stays Lark's: the state is a `ParserState`, so `UnexpectedToken` carries it and
its `interactive_parser.accepts()` works (it feeds copies of this state).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from operator import itemgetter
from typing import Any, Callable

from lark.exceptions import UnexpectedToken
from lark.parse_tree_builder import ChildFilterLALR, ChildFilterLALR_NoPlaceholders
from lark.parsers.lalr_analysis import Shift
from lark.parsers.lalr_parser_state import ParseConf, ParserState
from lark.tree import Tree

Callback = Callable[[list], Any]


@dataclass(frozen=True, eq=False)
class Reduction:
    """Reduce by one rule: pop `size` values, push `callback(values)` (the values themselves
    when `callback` is None: an inlined rule's children list), go to the `goal` state."""

    size: int
    goal: str  # the rule's nonterminal, a plain str (Lark's may be a Token: a slow `__eq__`)
    callback: Callback | None


#: state -> symbol -> the next state (a shift, an int) or a Reduction
Steps = dict[Any, dict[str, "int | Reduction"]]


def compile_steps(parse_table: Any, callbacks: dict[Any, Callback | None]) -> Steps:
    """Lark's parse table with each reduction's rule replaced by its `Reduction`."""
    reductions: dict[int, Reduction] = {}
    steps: Steps = {}
    for state, actions in parse_table.states.items():
        row: dict[str, int | Reduction] = {}
        for symbol, (action, arg) in actions.items():
            if action is Shift:
                row[str(symbol)] = arg
                continue
            reduction = reductions.get(id(arg))
            if reduction is None:
                reduction = Reduction(len(arg.expansion), str(arg.origin.name), callbacks[arg])
                reductions[id(arg)] = reduction
            row[str(symbol)] = reduction
        steps[state] = row
    return steps


def list_callbacks(lark_callbacks: dict[Any, Callback], rebind: Callable[[Callback], Callback]
                   ) -> dict[Any, Callback | None]:
    """Per rule, a callback equivalent to Lark's where inlined rules give plain lists.

    `rebind(method)` gives the builder to call instead of one of Lark's node builders that is a
    bound method (the transformer's); a `Tree` builder for an inlined rule becomes None (the
    filtered children list is the value)."""
    out: dict[Any, Callback | None] = {}
    for rule, callback in lark_callbacks.items():
        inlined = str(rule.origin.name).startswith("_")
        if isinstance(callback, (ChildFilterLALR, ChildFilterLALR_NoPlaceholders)):
            builder = _builder(callback.node_builder, inlined, rebind)
            if isinstance(callback, ChildFilterLALR):
                include = [(i, expand, add_none) for i, expand, add_none in callback.to_include]
                append_none = callback.append_none
            else:
                include = [(i, expand, 0) for i, expand in callback.to_include]
                append_none = 0
            out[rule] = _filter(include, append_none, len(rule.expansion), builder)
        else:
            out[rule] = _builder(callback, inlined, rebind)
    return out


def _builder(node_builder: Callback, inlined: bool, rebind: Callable[[Callback], Callback]
             ) -> Callback | None:
    if inlined and isinstance(node_builder, partial) and node_builder.func is Tree:
        return None
    if getattr(node_builder, "__self__", None) is not None:
        return rebind(node_builder)
    return node_builder


def _filter(include: list[tuple[int, bool, int]], append_none: int, size: int,
            builder: Callback | None) -> Callback | None:
    """Lark's child filter over lists: children kept in order, inlined ones (lists) spliced,
    `add_none` placeholders before a child and `append_none` at the end."""
    if not append_none and include == [(0, True, 0)] and size == 1:  # `_or: _and`: pass it on
        pass_on = itemgetter(0)
        return pass_on if builder is None else lambda children: builder(children[0])
    if not append_none and not any(expand or add for _, expand, add in include):
        kept = [i for i, _, _ in include]
        if kept == list(range(size)):  # every child, as it is: the values list itself
            return builder
        if builder is None:
            return lambda children: [children[i] for i in kept]
        return lambda children: builder([children[i] for i in kept])

    def filtered(children: list) -> Any:
        out: list = []
        for i, expand, add_none in include:
            if add_none:
                out += [None] * add_none
            if expand:
                if out:
                    out += children[i]
                else:  # reuse the inlined child's own list (left recursion: a growing list)
                    out = children[i]
            else:
                out.append(children[i])
        if append_none:
            out += [None] * append_none
        return out if builder is None else builder(out)
    return filtered


class State(ParserState):
    """Lark's parser state, fed through compiled `Steps` (in `conf.steps`)."""

    __slots__ = ()

    def feed_token(self, token: Any, is_end: bool = False) -> Any:
        state_stack = self.state_stack
        value_stack = self.value_stack
        conf = self.parse_conf
        steps = conf.steps  # type: ignore[attr-defined]
        end_state = conf.end_state
        build = bool(conf.callbacks)  # Lark's `accepts()` feeds copies with no callbacks
        while True:
            state = state_stack[-1]
            try:
                step = steps[state][token.type]
            except KeyError:
                expected = {s for s in steps[state] if s.isupper()}
                raise UnexpectedToken(token, expected, state=self, interactive_parser=None)
            if step.__class__ is int:  # shift once and return
                state_stack.append(step)
                value_stack.append(token)
                return None
            size = step.size
            if size:
                values = value_stack[-size:]
                del state_stack[-size:]
                del value_stack[-size:]
            else:
                values = []
            callback = step.callback
            state_stack.append(steps[state_stack[-1]][step.goal])
            value_stack.append(callback(values) if build and callback is not None else values)
            if is_end and state_stack[-1] == end_state:
                return value_stack[-1]


class Conf(ParseConf):
    """Lark's parse configuration plus the compiled steps `State` feeds through (the callbacks
    from `list_callbacks`)."""

    __slots__ = ("steps",)

    def __init__(self, parse_table: Any, callbacks: dict[Any, Callback | None], start: str):
        # `callbacks` stays on the configuration as in Lark's (`accepts()` empties a copy's)
        super().__init__(parse_table, callbacks, start)  # type: ignore[arg-type]
        self.steps = compile_steps(parse_table, callbacks)
