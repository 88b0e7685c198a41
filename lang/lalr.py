"""Our LALR driver over Lark's tables, fused with our lexer (lang/lexer.py): the same parse,
with no Lark at run time.

Lark analyses the grammar once; its parse table, the shape of every rule's callback and its
contextual lexer are read into `Tables`, plain data (dicts, tuples, strings) pickled in the
user's cache folder, keyed by the grammar, Lark's and Python's versions and this format
(`load_tables`). A warm check loads that file and never imports Lark; a missing, stale, corrupt
or unreadable file is rebuilt (with Lark) and rewritten, silently.

`run` is one loop that lexes a token in the parser's current state (the contextual lexer: each
state scans for its own terminals), then shifts it after the reductions it causes. Reductions
carry their size, goal and callback; an inlined rule's value is the list of its children, which
the parent splices in, so a unit rule costs no Python call (`_atom: number` none at all, `_or:
_and` not even a list: the value stays where it is). A run of one-child reductions (a value
climbing the precedence levels, a statement into its body) changes only the top state and the
top value, so it is worked out once per top state, state below and lookahead (`reduce_chain`)
and then applied at once. The callbacks keep the semantics of Lark's child filters (kept
children in order, inlined ones spliced, `None` placeholders for missing `[...]`; each rule's
as straight-line code, `_straight_filter`), so every callback of ours sees the children Lark
would give it (tests/lang/test_lalr.py compares whole ASTs and errors with Lark's own parser).
A space is stepped over without a match where the grammar makes that the same (lexer.skip_space).

Errors are raised as lang.lexer's UnexpectedText / UnexpectedTerminal with the state stack, and
`accepts` says which terminals that stack would take (Lark's `interactive_parser.accepts()`).
The Lark-backed driver (`State`, `Conf`: Lark's ParserState fed through compiled steps) stays
for the tests that hold this one to Lark's; importing it imports Lark.
"""

from __future__ import annotations

import os
import pickle
import sys
from functools import cache, partial
from operator import itemgetter
from typing import Any, Callable, NamedTuple, TypeVar

from .lexer import Lexer, LexerSpec, Token, UnexpectedTerminal, lexer_spec, make_token

Callback = Callable[[list], Any]

#: Bump when what `build_tables` stores, or how it is read, changes.
TABLES_FORMAT = 2


class Reduction(NamedTuple):
    """Reduce by one rule: pop `size` values, push `callback(values)` (the values themselves
    when `callback` is None: an inlined rule's children list), go to the `goal` state. `unit`:
    a one-child rule whose value is its child's, unchanged (only the state changes)."""

    size: int
    goal: str  # the rule's nonterminal, a plain str (Lark's may be a Token: a slow `__eq__`)
    callback: Callback | None
    unit: bool = False


#: state -> symbol -> the next state (a shift, an int) or a Reduction
Steps = dict[Any, dict[str, "int | Reduction"]]
_R = TypeVar("_R")  # what `table_rows` keeps of a reduction


class RuleSpec(NamedTuple):
    """One rule's callback as data: Lark's child filter (`include`: (index, splice, Nones
    before) per kept child, or None for no filter) around a builder (the name of a method of
    the AST builder, or None for an inlined rule: the children list is the value)."""

    size: int
    goal: str
    builder: str | None
    include: tuple[tuple[int, bool, int], ...] | None
    append_none: int


class Tables(NamedTuple):
    """Everything the parser needs from Lark, as plain data."""

    key: str
    start_state: Any
    end_state: Any
    actions: dict[Any, dict[str, int]]  # a shift to state a >= 0, or a reduction by rules[~a]
    rules: list[RuleSpec]
    lexer: LexerSpec
    dropped: frozenset[str]  # terminals no rule keeps (`_NL`, quoted punctuation): no Token made


# --- tables from Lark, and their cache ---------------------------------------------------------


class TablesUnavailable(ValueError):
    """This Lark's parser cannot be read into Tables (its internals are not what `build_tables`
    knows, or the grammar needs a lexer feature lang/lexer.py does not have)."""


def build_tables(lark: Any, key: str) -> Tables:
    """Read a Lark LALR parser (built with an embedded transformer) into Tables; raises
    TablesUnavailable when it cannot."""
    try:
        return _build_tables(lark, key)
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise TablesUnavailable(f"Lark's tables cannot be read: {exc}") from exc


def _build_tables(lark: Any, key: str) -> Tables:
    parser = lark.parser.parser.parser
    table = parser.parse_table
    rules: list[RuleSpec] = []
    kept: set[str] = set()

    def reduction(rule: Any) -> int:  # a rule's number, its RuleSpec appended to `rules`
        spec = rule_spec(rule, parser.callbacks[rule])
        rules.append(spec)
        positions = range(spec.size) if spec.include is None else [i for i, _, _ in spec.include]
        kept.update(str(rule.expansion[i].name) for i in positions)
        return ~(len(rules) - 1)

    actions = table_rows(table, reduction)
    lexer = lexer_spec(lark.parser.lexer)
    return Tables(key, table.start_states["start"], table.end_states["start"], actions, rules,
                  lexer, frozenset(lexer.expressions) - kept - lexer.ignore)


def table_rows(parse_table: Any, reduction: Callable[[Any], _R]) -> dict[Any, dict[str, int | _R]]:
    """Lark's parse table as plain rows, state -> {terminal: the state to shift to, or
    `reduction(rule)`}, made once per rule (what both drivers keep of a reduction differs)."""
    from lark.parsers.lalr_analysis import Shift

    made: dict[int, _R] = {}
    rows: dict[Any, dict[str, int | _R]] = {}
    for state, actions in parse_table.states.items():
        row: dict[str, int | _R] = {}
        for symbol, (action, arg) in actions.items():
            if action is Shift:
                row[str(symbol)] = arg
                continue
            if id(arg) not in made:
                made[id(arg)] = reduction(arg)
            row[str(symbol)] = made[id(arg)]
        rows[state] = row
    return rows


def rule_spec(rule: Any, callback: Callback) -> RuleSpec:
    """The RuleSpec of one of Lark's rule callbacks; ValueError for a builder that is neither
    a method of the transformer nor Lark's Tree for an inlined rule."""
    from lark.parse_tree_builder import ChildFilterLALR, ChildFilterLALR_NoPlaceholders
    from lark.tree import Tree

    goal = str(rule.origin.name)
    include: tuple | None = None
    append_none = 0
    builder = callback
    if isinstance(callback, ChildFilterLALR):
        include = tuple((i, bool(e), n) for i, e, n in callback.to_include)
        append_none = callback.append_none
        builder = callback.node_builder
    elif isinstance(callback, ChildFilterLALR_NoPlaceholders):
        include = tuple((i, bool(e), 0) for i, e in callback.to_include)
        builder = callback.node_builder
    if goal.startswith("_") and isinstance(builder, partial) and builder.func is Tree:
        name = None
    elif getattr(builder, "__self__", None) is not None:
        name = builder.__name__
    else:
        raise ValueError(f"rule {goal}: no AST builder method for it")
    return RuleSpec(len(rule.expansion), goal, name, include, append_none)


def tables_key(grammar: str) -> str:
    """The cache key: grammar text, Lark's version, Python's version, this file's format."""
    text = f"{grammar}\0{lark_version()}\0{sys.version_info[:2]}\0{TABLES_FORMAT}"
    return sha256_hex(text.encode())[:16]


def sha256_hex(data: bytes) -> str:
    """The SHA-256 of `data` in hex (the table cache's key and checksum)."""
    import hashlib

    return hashlib.sha256(data).hexdigest()


def lark_version() -> str:
    """Lark's version, read from its package without importing it (an import costs a cold
    check ~30 ms), or from the import where the file does not say."""
    import importlib.util
    import re

    try:
        spec = importlib.util.find_spec("lark")
        origin = spec.origin if spec is not None else None
        if origin:
            with open(origin, encoding="utf-8") as file:
                found = re.search(r"""^__version__\s*(?::\s*str\s*)?=\s*['"]([^'"]+)['"]""",
                                  file.read(), re.MULTILINE)
            if found:
                return found.group(1)
    except (OSError, ImportError, ValueError):
        pass
    import lark
    return str(lark.__version__)


def load_tables(grammar: str, folder: str | None, build: Callable[[], Any]) -> Tables:
    """The tables for `grammar`: from `folder`'s cache file when it is there, intact (its
    checksum) and of this key and shape, else
    built from `build()` (a Lark parser) and written there (atomically: a concurrent reader
    sees the old file or the new one). Any problem with the file costs a rebuild, never an
    error; `folder` None: no cache."""
    key = tables_key(grammar)
    path = None if folder is None else os.path.join(folder, f"tables-{key}.pickle")
    if path is not None:
        try:
            with open(path, "rb") as file:
                content = file.read()
            head, digest, payload = content.split(b"\n", 2)
            if head == _MAGIC and digest == sha256_hex(payload).encode():
                tables = pickle.loads(payload)
                if _sound(tables, key):
                    return tables
        except Exception:  # noqa: BLE001 - missing, truncated, corrupt, foreign: rebuild it
            pass
    tables = build_tables(build(), key)
    if path is not None:
        _write(path, tables)
    return tables


def _sound(tables: Any, key: str) -> bool:
    return (isinstance(tables, Tables) and tables.key == key and isinstance(tables.actions, dict)
            and isinstance(tables.lexer, LexerSpec) and tables.start_state in tables.actions
            and isinstance(tables.dropped, frozenset)
            and all(isinstance(r, RuleSpec) for r in tables.rules))


#: A cache file: this line, the SHA-256 of the rest (a flipped bit costs a rebuild, not a
#: wrong table), then the pickled Tables.
_MAGIC = b"robolang parser tables"


def _write(path: str, tables: Tables) -> None:
    temporary = f"{path}.{os.getpid()}.tmp"
    payload = pickle.dumps(tables, protocol=pickle.HIGHEST_PROTOCOL)
    try:
        with open(temporary, "wb") as file:
            file.write(_MAGIC + b"\n" + sha256_hex(payload).encode() + b"\n" + payload)
        os.replace(temporary, path)
    except OSError:  # a read-only cache: rebuild next time
        try:
            os.unlink(temporary)
        except OSError:
            pass


# --- the parser --------------------------------------------------------------------------------


class Parser:
    """Compiled steps with callbacks bound to one builder, and the lexer, for `run`."""

    __slots__ = ("steps", "rows", "start_state", "end_state", "lexer", "chains", "dropped")

    def __init__(self, tables: Tables, bind: Callable[[str], Callback], lexer: Lexer):
        callbacks = [spec_callback(spec, bind) for spec in tables.rules]
        reductions = [Reduction(spec.size, spec.goal, callback, _is_unit(spec))
                      for spec, callback in zip(tables.rules, callbacks)]
        self.steps: Steps = {state: {symbol: arg if arg >= 0 else reductions[~arg]
                                     for symbol, arg in row.items()}
                             for state, row in tables.actions.items()}
        self.start_state = tables.start_state
        self.end_state = tables.end_state
        self.lexer = lexer
        #: `steps` as a list when the states are 0..n-1 (Lark's are): faster to index
        self.rows: Any = as_list(self.steps)
        self.dropped = tables.dropped
        #: (top state, state below, lookahead) -> the run of one-child reductions it causes
        #: (`reduce_chain`), filled in by `run`
        self.chains: dict[tuple[Any, Any, str], tuple[Any, tuple, Any]] = {}


def as_list(by_state: dict) -> Any:
    """`by_state` as a list indexed by state where its keys are 0..n-1, else itself."""
    if set(by_state) != set(range(len(by_state))):
        return by_state
    return [by_state[i] for i in range(len(by_state))]


def reduce_chain(steps: Steps, top: Any, below: Any, lookahead: str) -> tuple[Any, tuple, Any]:
    """The run of one-child reductions that lookahead `lookahead` causes in state `top` over
    state `below` (`name` -> `_atom` -> `_unary` ... `_expr` -> `target`: a value climbs the
    precedence levels): each replaces only the top state, so the run depends on these three
    alone. Returns the top state after it, what it does to the top value in order (a callback
    on the one-value list; None for an inlined rule: the list itself; a unit rule, whose value
    is its child's, nothing) and the step that follows it (a shift, a longer reduction or None)."""
    transforms = []
    step = steps[top].get(lookahead)
    while step.__class__ is Reduction and step.size == 1:  # type: ignore[union-attr]
        if not step.unit:  # type: ignore[union-attr]
            transforms.append(step.callback)  # type: ignore[union-attr]
        top = steps[below][step.goal]  # type: ignore[union-attr]
        step = steps[top].get(lookahead)
    found = tuple(transforms)
    return top, WRAP if found == WRAP else NOTHING if found == NOTHING else found, step


def _nothing(children: list) -> list:
    """The value of an inlined rule that keeps none of its children (`_NL+`)."""
    return []


#: `reduce_chain`'s transforms of the two most frequent runs, which `run` does in place: one
#: inlined rule over the value (its one-value list), and one that keeps nothing (`_NL+`).
WRAP: tuple = (None,)
NOTHING: tuple = (_nothing,)


def _is_unit(spec: RuleSpec) -> bool:
    return spec.size == 1 and spec.builder is None and spec.include == ((0, True, 0),) \
        and not spec.append_none


def spec_callback(spec: RuleSpec, bind: Callable[[str], Callback]) -> Callback | None:
    """The callback of a RuleSpec, its builder method found by `bind(name)`."""
    builder = None if spec.builder is None else bind(spec.builder)
    if spec.include is None:
        return builder
    return _filter(list(spec.include), spec.append_none, spec.size, builder)


def run(text: str, parser: Parser, record: list | None = None) -> Any:
    """Lex and parse `text`: the start rule's value, or UnexpectedText / UnexpectedTerminal.
    `record`, if given, gets every token the parser is fed (the tests' view of the lexer)."""
    steps = parser.rows
    chains = parser.chains
    lexer = parser.lexer
    dispatch = lexer.rows
    ignore = lexer.ignore
    newline_types = lexer.newline_types
    new = str.__new__
    state = parser.start_state
    state_stack = [state]
    value_stack: list = []
    push_state = state_stack.append
    push_value = value_stack.append
    pos = 0
    line = 1
    line_start = 0  # offset of the current line's first character
    length = len(text)
    token = None
    dropped = parser.dropped if record is None else frozenset()
    dropped_kind: str | None = None
    dropped_at = dropped_stop = dropped_line = dropped_start = 0
    space = lexer.space  # a space starts an ignored run of blanks in every state (or None)
    while pos < length:
        char = text[pos]
        if char == space:  # (a third of all matches: stepped over, see lexer.skip_space)
            pos += 1
            continue
        match = dispatch[state].get(char)
        if match is None:
            match = lexer.matcher(state, char)
        found = match(text, pos)
        if found is None:
            raise lexer.error(text, pos, line, line_start, state_stack)
        kind = found.lastgroup
        stop = found.end()
        if kind in ignore:
            if kind in newline_types:
                value = found.group()
                newlines = value.count("\n")
                if newlines:
                    line += newlines
                    line_start = pos + value.rindex("\n") + 1
            pos = stop
            continue
        if kind in dropped:  # a value no callback sees: no Token (made only for an error)
            token = None
            dropped_at = pos
            dropped_stop = stop
            dropped_line = line
            dropped_start = line_start
            dropped_kind = kind
            if kind in newline_types:
                value = found.group()
                newlines = value.count("\n")
                if newlines:
                    line += newlines
                    line_start = pos + value.rindex("\n") + 1
        else:
            token = new(Token, found.group())
            token.type = kind
            token.start_pos = pos
            token.line = line
            token.column = pos - line_start + 1
            if kind in newline_types:
                newlines = token.count("\n")
                if newlines:
                    line += newlines
                    line_start = pos + token.rindex("\n") + 1
            token.end_line = line
            token.end_column = stop - line_start + 1
            token.end_pos = stop
            if record is not None:
                record.append(token)
        step = steps[state].get(kind)
        while step.__class__ is not int:
            if step is None:
                if token is None:  # (a dropped one: this one)
                    token = make_token(text, kind, pos, stop, dropped_line, dropped_start,
                                       newline_types)
                raise _unexpected(token, steps, state_stack)
            size, goal, callback, _ = step  # type: ignore[misc]
            if size == 1:  # (the most frequent: a value, a statement): the whole run, in place
                key = (state_stack[-1], state_stack[-2], kind)
                chain = chains.get(key)
                if chain is None:
                    chain = chains[key] = reduce_chain(steps, *key)
                top, transforms, step = chain
                if transforms is WRAP:  # (an inlined rule over one child: the most frequent)
                    value_stack[-1] = [value_stack[-1]]
                elif transforms is NOTHING:  # (`_NL+` after a statement)
                    value_stack[-1] = []
                elif transforms:
                    value = value_stack[-1]
                    for transform in transforms:
                        value = [value] if transform is None else transform([value])
                    value_stack[-1] = value
                state_stack[-1] = top
                continue
            if size:
                values = value_stack[-size:]
                del state_stack[-size:]
                del value_stack[-size:]
            else:
                values = []
            push_state(steps[state_stack[-1]][goal])  # type: ignore[arg-type]
            push_value(values if callback is None else callback(values))
            step = steps[state_stack[-1]].get(kind)
        push_state(step)
        push_value(token)
        state = step
        pos = stop
    if token is None and dropped_kind is not None:  # the last token was a dropped one
        token = make_token(text, dropped_kind, dropped_at, dropped_stop, dropped_line,
                           dropped_start, newline_types)
    if token is None:
        end = Token("$END", "", 0, 1, 1)
    else:  # Lark's: the last token's position
        end = Token("$END", "", token.start_pos, token.line, token.column, token.end_line,
                    token.end_column, token.end_pos)
    end_state = parser.end_state
    while True:
        step = steps[state_stack[-1]].get("$END")
        if step is None:
            raise _unexpected(end, steps, state_stack)
        if step.__class__ is int:
            raise AssertionError("a shift on $END")  # as Lark's parser (never, in an LALR table)
        size, goal, callback, _ = step  # type: ignore[misc]
        if size:
            values = value_stack[-size:]
            del state_stack[-size:]
            del value_stack[-size:]
        else:
            values = []
        if callback is not None:
            values = callback(values)
        push_state(steps[state_stack[-1]][goal])  # type: ignore[arg-type]
        push_value(values)
        if state_stack[-1] == end_state:
            return values


def _unexpected(token: Token, steps: Steps, state_stack: list) -> UnexpectedTerminal:
    expected = frozenset(s for s in steps[state_stack[-1]] if s.isupper())
    return UnexpectedTerminal(token, expected, state_stack)


def accepts(steps: Steps, stack: list, end_state: Any) -> set[str] | None:
    """The terminals the parser would take with state stack `stack` (Lark's
    `interactive_parser.accepts()`: each of the state's terminals fed to a copy); None where
    Lark's would fail."""
    out = set()
    for terminal in steps[stack[-1]]:
        if not terminal.isupper():
            continue
        is_end = terminal == "$END"
        states = list(stack)
        while True:
            step = steps[states[-1]].get(terminal)
            if step is None:
                break
            if step.__class__ is int:
                if is_end:
                    return None  # Lark's parser asserts here: its accepts() raises
                out.add(terminal)
                break
            size = step.size  # type: ignore[union-attr]
            if size:
                del states[-size:]
            states.append(steps[states[-1]][step.goal])  # type: ignore[union-attr, arg-type]
            if is_end and states[-1] == end_state:
                out.add(terminal)
                break
    return out


# --- callbacks from Lark's, for the Lark-backed driver ---------------------------------------


def compile_steps(parse_table: Any, callbacks: dict[Any, Callback | None]) -> Steps:
    """Lark's parse table with each reduction's rule replaced by its `Reduction`."""
    return table_rows(parse_table, lambda rule: Reduction(len(rule.expansion), str(rule.origin.name),
                                                          callbacks[rule]))


def list_callbacks(lark_callbacks: dict[Any, Callback], rebind: Callable[[Callback], Callback]
                   ) -> dict[Any, Callback | None]:
    """Per rule, a callback equivalent to Lark's where inlined rules give plain lists.

    `rebind(method)` gives the builder to call instead of one of Lark's node builders that is a
    bound method (the transformer's); a `Tree` builder for an inlined rule becomes None (the
    filtered children list is the value)."""
    from lark.parse_tree_builder import ChildFilterLALR, ChildFilterLALR_NoPlaceholders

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
    from lark.tree import Tree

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
        if not kept:  # `_NL+`: nothing
            return _nothing if builder is None else lambda children: builder([])
        if builder is None:
            return lambda children: [children[i] for i in kept]
        return lambda children: builder([children[i] for i in kept])
    if not append_none and all(expand and not add for _, expand, add in include):
        return _spliced([i for i, _, _ in include], builder)
    return _straight_filter(include, append_none, builder)


def _straight_filter(include: list[tuple[int, bool, int]], append_none: int,
                     builder: Callback | None) -> Callback:
    """The filter as straight-line code for this rule, the same steps as the loop

        out = []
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

    without the loop and with the `if out` tests that are known in advance left out (after a
    kept child, `out` is not empty); it runs for every reduction of the rule. Made once per
    shape of filter (rules share them: `neg`, `delay`, `move_speed`, ...)."""
    return _filter_factory(tuple(include), append_none, builder is None)(builder)


@cache
def _filter_factory(include: tuple[tuple[int, bool, int], ...], append_none: int, inlined: bool
                    ) -> Callable[[Callback | None], Callback]:
    """The function of a builder that gives `_straight_filter`'s filter of this shape."""
    lines = []
    state = "new"  # `out` not made yet; "some": may be empty (a reused child); "full": not empty
    for i, expand, add_none in include:
        if add_none:
            lines.append(f"out = [None] * {add_none}" if state == "new"
                         else f"out += [None] * {add_none}")
            state = "full"
        if expand:
            if state == "new":
                lines.append(f"out = children[{i}]")
                state = "some"
            elif state == "some":
                lines += ["if out:", f"    out += children[{i}]", "else:",
                          f"    out = children[{i}]"]
            else:
                lines.append(f"out += children[{i}]")
        else:
            lines.append(f"out = [children[{i}]]" if state == "new"
                         else f"out.append(children[{i}])")
            state = "full"
    if append_none:
        lines.append(f"out = [None] * {append_none}" if state == "new"
                     else f"out += [None] * {append_none}")
    elif state == "new":
        lines.append("out = []")
    lines.append("return out" if inlined else "return builder(out)")
    namespace: dict[str, Any] = {}
    body = "".join(f"        {line}\n" for line in lines)
    exec(f"def factory(builder):\n    def filtered(children):\n{body}    return filtered\n",
         namespace)  # noqa: S102 - built from the rule's shape
    return namespace["factory"]


def _spliced(indices: list[int], builder: Callback | None) -> Callback:
    """`filtered` for children that are all inlined (lists): spliced one after the other, the
    first one's list reused (left recursion: `__start_star_1`, `("," _expr)*`)."""
    if len(indices) == 1:
        pass_on = itemgetter(indices[0])
        return pass_on if builder is None else lambda children: builder(children[indices[0]])
    first, rest = indices[0], indices[1:]
    if len(indices) == 2:
        second = indices[1]

        def spliced_two(children: list) -> Any:
            out = children[first]
            if out:
                out += children[second]
            else:
                out = children[second]
            return out if builder is None else builder(out)
        return spliced_two

    def spliced(children: list) -> Any:
        out = children[first]
        for i in rest:
            if out:
                out += children[i]
            else:
                out = children[i]
        return out if builder is None else builder(out)
    return spliced


def _lark_driver() -> dict[str, type]:
    """`State` and `Conf`: Lark's parser state and configuration fed through compiled steps."""
    from lark.exceptions import UnexpectedToken
    from lark.parsers.lalr_parser_state import ParseConf, ParserState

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
        """Lark's parse configuration plus the compiled steps `State` feeds through (the
        callbacks from `list_callbacks`)."""

        __slots__ = ("steps",)

        def __init__(self, parse_table: Any, callbacks: dict[Any, Callback | None], start: str):
            # `callbacks` stays on the configuration as in Lark's (`accepts()` empties a copy's)
            super().__init__(parse_table, callbacks, start)  # type: ignore[arg-type]
            self.steps = compile_steps(parse_table, callbacks)

    return {"State": State, "Conf": Conf}


_LARK_DRIVER: dict[str, type] = {}


def __getattr__(name: str) -> Any:
    """`State` and `Conf` on first use (they import Lark)."""
    if name in ("State", "Conf"):
        if not _LARK_DRIVER:
            _LARK_DRIVER.update(_lark_driver())
        return _LARK_DRIVER[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
