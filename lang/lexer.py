"""The grammar's contextual lexer without Lark: the same tokens, several times faster.

Lark's contextual lexer gives each parser state its own scanner over the terminals that state
accepts (plus the ignored ones), an alternation of the terminals' regular expressions in Lark's
order (priority, then longest possible match, ...), of which the first that matches wins. Its
cost is that alternation: every keyword is tried at every position. Here the same per-state
alternations are split by the first character: a terminal that cannot start with `c` cannot be
the first to match at a `c`, so leaving it out of the alternation used at `c` changes nothing
(`first_chars` works out, from the parsed expression, a superset of the ASCII characters a
terminal can start with; any other character gets the whole alternation). Which terminals each
state accepts, in which order, and their expressions are read from Lark once (`lexer_spec`) and
kept as plain data in the table cache (lang/lalr.py), so lexing needs no Lark at all.

Positions are counted as Lark counts them (lines by '\\n' inside terminals that may hold one, a
column counts characters, 1-based), and a character no terminal of the state matches raises what
Lark's lexer raises: `UnexpectedText`, or `UnexpectedTerminal` when a terminal of another state
matches there (Lark's "nicer error"). tests/lang/test_lexer.py holds both lexers to the same
tokens and errors.
"""

from __future__ import annotations

import re
from typing import Any, Callable, NamedTuple

#: A terminal's first characters when they cannot be narrowed down (any character may start it).
ANY = None


class Token(str):
    """A token: its text, with Lark's attributes (type, positions), and equal to Lark's Token
    for the same text (a str subclass: `str(token)` is its text)."""

    __slots__ = ("type", "start_pos", "line", "column", "end_line", "end_column", "end_pos")

    type: str
    start_pos: int | None
    line: int | None
    column: int | None
    end_line: int | None
    end_column: int | None
    end_pos: int | None

    def __new__(cls, type: str, value: str, start_pos: int | None = None, line: int | None = None,
                column: int | None = None, end_line: int | None = None,
                end_column: int | None = None, end_pos: int | None = None) -> "Token":
        token = str.__new__(cls, value)
        token.type = type
        token.start_pos = start_pos
        token.line = line
        token.column = column
        token.end_line = end_line
        token.end_column = end_column
        token.end_pos = end_pos
        return token

    @property
    def value(self) -> str:
        return str(self)

    def __repr__(self) -> str:
        return f"Token({self.type!r}, {str(self)!r})"

    def __reduce__(self) -> Any:
        return (Token, (self.type, str(self), self.start_pos, self.line, self.column,
                        self.end_line, self.end_column, self.end_pos))

    def __deepcopy__(self, memo: Any) -> "Token":
        return self


class UnexpectedText(Exception):
    """No terminal at all matches at `pos` (Lark's UnexpectedCharacters)."""

    def __init__(self, pos: int, line: int, column: int, allowed: frozenset[str], stack: list):
        super().__init__(f"no terminal matches at line {line} col {column}")
        self.pos = pos
        self.line = line
        self.column = column
        self.allowed = allowed  # the terminals the state's own lexer knows (ignored ones aside)
        self.stack = stack  # the parser's state stack where the lexer stopped


class UnexpectedTerminal(Exception):
    """A terminal the parser cannot take here (Lark's UnexpectedToken); `expected` is what
    Lark's exception lists (the state's terminals), `stack` the parser's state stack at the
    token, after the reductions it caused."""

    def __init__(self, token: Token, expected: frozenset[str], stack: list):
        super().__init__(f"unexpected {token.type} {str(token)!r}")
        self.token = token
        self.expected = expected
        self.stack = stack


class LexerSpec(NamedTuple):
    """What the lexer needs to know, as plain (picklable) data."""

    expressions: dict[str, str]  # terminal -> its regular expression (Lark's to_regexp())
    flags: int  # global flags of every expression
    first: dict[str, frozenset[str] | None]  # terminal -> first_chars()
    lexers: list[tuple[str, ...]]  # each distinct state lexer's terminals, in Lark's order
    state_lexer: dict[Any, int]  # parser state -> index in `lexers`
    root: tuple[str, ...]  # the root lexer (every terminal), for Lark's error of the wrong terminal
    ignore: frozenset[str]
    newline_types: frozenset[str]  # terminals that may hold a '\n' (Lark's test)


def lexer_spec(contextual_lexer: Any) -> LexerSpec:
    """Read a Lark ContextualLexer into a LexerSpec; raises ValueError for what this lexer does
    not do the same way (terminal callbacks, a scanner split over several expressions)."""
    by_id: dict[int, int] = {}
    lexers: list[tuple[str, ...]] = []
    state_lexer: dict[Any, int] = {}
    basic = list(contextual_lexer.lexers.items()) + [(None, contextual_lexer.root_lexer)]
    expressions: dict[str, str] = {}
    flags = contextual_lexer.root_lexer.g_regex_flags
    for state, lexer in basic:
        index = by_id.get(id(lexer))
        if index is None:
            scanner = lexer.scanner
            if lexer.callback or len(scanner._mres) != 1 or lexer.g_regex_flags != flags:
                raise ValueError("the grammar needs a lexer feature this lexer does not have")
            names = tuple(t.name for t in scanner.terminals)
            for t in scanner.terminals:
                expressions[t.name] = t.pattern.to_regexp()
            if scanner._mres[0].pattern != alternation(names, expressions):
                raise ValueError("Lark's scanner is not the alternation of its terminals")
            index = by_id[id(lexer)] = len(lexers)
            lexers.append(names)
        if state is not None:
            state_lexer[state] = index
    root = lexers[by_id[id(contextual_lexer.root_lexer)]]
    root_lexer = contextual_lexer.root_lexer
    return LexerSpec(expressions, flags, {name: first_chars(e, flags) for name, e in expressions.items()},
                     lexers, state_lexer, root, frozenset(root_lexer.ignore_types),
                     frozenset(root_lexer.newline_types))


def alternation(names: tuple[str, ...] | list[str], expressions: dict[str, str]) -> str:
    """Lark's scanner expression: one named group per terminal, in order."""
    return "|".join(f"(?P<{name}>{expressions[name]})" for name in names)


# --- first characters ----------------------------------------------------------------------


def first_chars(expression: str, flags: int = 0) -> frozenset[str] | None:
    """A superset of the ASCII characters a match of `expression` can start with, or ANY.

    Conservative where it cannot be sure: a non-ASCII literal matched without regard to case
    (the Kelvin sign matches 'k'), a category (\\d, \\w), a negated set, '.' give ANY."""
    from re import _constants as c  # type: ignore[attr-defined]
    from re import _parser  # type: ignore[attr-defined]

    parsed = _parser.parse(expression, flags)
    found, _ = _first(parsed.data, bool(parsed.state.flags & re.IGNORECASE), c)
    return None if found is None else frozenset(found)


def _first(items: Any, icase: bool, c: Any) -> tuple[set[str] | None, bool]:
    """(first characters or None for any, whether the sequence can match the empty string)."""
    out: set[str] = set()
    for op, av in items:
        if op in (c.AT, c.ASSERT, c.ASSERT_NOT):  # zero width: a superset without them
            continue
        if op is c.LITERAL:
            chars = _cased(av, av, icase)
            return (None if chars is None else out | chars), False
        if op is c.IN:
            chars = _set_chars(av, icase, c)
            return (None if chars is None else out | chars), False
        if op is c.BRANCH:
            nullable = False
            for alternative in av[1]:
                chars, empty = _first(alternative, icase, c)
                if chars is None:
                    return None, False
                out |= chars
                nullable = nullable or empty
            if not nullable:
                return out, False
            continue
        if op is c.SUBPATTERN:
            _, add, remove, inner = av
            inner_icase = (icase or bool(add & re.IGNORECASE)) and not remove & re.IGNORECASE
            chars, empty = _first(inner, inner_icase, c)
        elif op is c.ATOMIC_GROUP:
            chars, empty = _first(av, icase, c)
        elif op in (c.MAX_REPEAT, c.MIN_REPEAT, c.POSSESSIVE_REPEAT):
            low, _, inner = av
            chars, empty = _first(inner, icase, c)
            empty = empty or low == 0
        else:  # ANY, NOT_LITERAL, group references, ...: anything may start it
            return None, False
        if chars is None:
            return None, False
        out |= chars
        if not empty:
            return out, False
    return out, True


def _cased(low: int, high: int, icase: bool) -> set[str] | None:
    """The ASCII characters in [low, high], with their other case when matched without case."""
    if icase and high >= 128:
        return None  # a non-ASCII letter may match an ASCII one without regard to case
    out = {chr(i) for i in range(low, min(high, 127) + 1)}
    if icase:
        out |= {ch.swapcase() for ch in out}
    return out


def _set_chars(items: Any, icase: bool, c: Any) -> set[str] | None:
    out: set[str] = set()
    for op, av in items:
        if op is c.LITERAL:
            chars = _cased(av, av, icase)
        elif op is c.RANGE:
            chars = _cased(av[0], av[1], icase)
        else:  # NEGATE, CATEGORY, ...
            return None
        if chars is None:
            return None
        out |= chars
    return out


# --- the scanners ------------------------------------------------------------------------------


Match = Callable[[str, int], Any]


def _no_match(text: str, pos: int) -> None:
    return None


class Lexer:
    """Per parser state, the matcher to use at each first character (`dispatch[state]`, filled
    as characters are met: a short file compiles only the few it needs)."""

    def __init__(self, spec: LexerSpec):
        self.spec = spec
        self.ignore = spec.ignore
        self.newline_types = spec.newline_types
        self._by_lexer: list[dict[str, Match]] = [{} for _ in spec.lexers]
        #: parser state -> first character -> the compiled alternation's `match`
        self.dispatch: dict[Any, dict[str, Match]] = {
            state: self._by_lexer[index] for state, index in spec.state_lexer.items()}
        #: `dispatch` as a list indexed by state where the states are 0..n-1 (Lark's are)
        self.rows: Any = self.dispatch
        if set(self.dispatch) == set(range(len(self.dispatch))):
            self.rows = [self.dispatch[i] for i in range(len(self.dispatch))]
        self._compiled: dict[tuple[str, ...], Match] = {}
        self._root = spec.lexers.index(spec.root)
        self.allowed = [frozenset(names) - spec.ignore or frozenset({"<END-OF-FILE>"})
                        for names in spec.lexers]
        #: " " where a space is, in every state, the start of an ignored run of blanks
        #: (`skip_space`): the parser then steps over it without matching; else None
        self.space = " " if skip_space(spec) else None

    def matcher(self, state: Any, char: str) -> Match:
        """The `match` of state `state`'s alternation narrowed to terminals that may start
        with `char`, compiled on first use."""
        return self._matcher(self.spec.state_lexer[state], char)

    def _matcher(self, index: int, char: str) -> Match:
        names = self.spec.lexers[index]
        ascii = char < "\x80"
        if ascii:
            first = self.spec.first
            names = tuple(n for n in names if first[n] is None or char in first[n])  # type: ignore[operator]
        match = self._compiled.get(names)
        if match is None:
            if names:
                match = re.compile(alternation(names, self.spec.expressions), self.spec.flags).match
            else:
                match = _no_match
            self._compiled[names] = match
        if ascii:  # (not every other character: a long-lived process would keep them all)
            self._by_lexer[index][char] = match
        return match

    def error(self, text: str, pos: int, line: int, line_start: int, stack: list) -> Exception:
        """What Lark's contextual lexer raises where the state's lexer matches nothing: the
        root lexer's token, if one matches, as an unexpected terminal; else UnexpectedText."""
        allowed = self.allowed[self.spec.state_lexer[stack[-1]]]
        m = self._matcher(self._root, text[pos]) (text, pos)
        if m is None:
            return UnexpectedText(pos, line, pos - line_start + 1, allowed, stack)
        return UnexpectedTerminal(make_token(text, m.lastgroup, pos, m.end(), line, line_start,
                                             self.newline_types), allowed, stack)


def skip_space(spec: LexerSpec) -> bool:
    """Whether stepping over a space, one character at a time, lexes as the state lexers do.

    So it is where a space starts, in every state, only one terminal: an ignored run of blanks
    written as one set of plain characters (`[ \\t...]+`, no newline, ranges or escapes), and
    each character of that set starts that terminal alone too: from any character of a run,
    the state's lexer matches the rest of the same ignored run, and what follows is lexed alike.
    """
    first = spec.first
    for names in spec.lexers:
        starting = _starting(names, first, " ")
        if len(starting) != 1:
            return False
        name = starting[0]
        expression = spec.expressions[name]
        blanks = first[name]
        if name not in spec.ignore or name in spec.newline_types or blanks is None \
                or not re.fullmatch(r"\[[^\]\\\n^-]+\]\+", expression) \
                or set(expression[1:-2]) != blanks:
            return False
        for char in blanks:
            if _starting(names, first, char) != [name]:
                return False
    return True


def _starting(names: tuple[str, ...], first: dict[str, frozenset[str] | None], char: str
              ) -> list[str]:
    """The terminals among `names` that may start with `char`."""
    return [n for n in names if first[n] is None or char in first[n]]  # type: ignore[operator]


def make_token(text: str, kind: str, pos: int, stop: int, line: int, line_start: int,
               newline_types: frozenset[str]) -> Token:
    """The token of terminal `kind` over text[pos:stop], on line `line` that starts at offset
    `line_start`, its end counted as Lark counts it."""
    value = text[pos:stop]
    end_line, end_start = line, line_start
    if kind in newline_types:
        count = value.count("\n")
        if count:
            end_line += count
            end_start = pos + value.rindex("\n") + 1
    return Token(kind, value, pos, line, pos - line_start + 1, end_line, stop - end_start + 1, stop)
