"""Where keys and values sit in a TOML file's text, so a diagnostic can point at them.

`tomllib` gives values without positions. This scanner walks the text once (strings, comments
and brackets understood) and records every table header and every `key = value` line, keyed by
the table path as `tomllib` builds it (`("input", 0, "changes")`), plus the start and end of each
element inside an array value. Only what a hand-written scenario uses is resolved (headers,
bare or quoted keys, arrays); anything else falls back to the nearest enclosing key or header.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

Path = tuple  # of str (keys) and int (array indices)

_KEY = re.compile(r'\s*("(?:[^"\\]|\\.)*"|\'[^\']*\'|[A-Za-z0-9_\-.]+)\s*=')
_HEADER = re.compile(r'\s*(\[\[?)\s*([^\]\n]+?)\s*(\]\]?)')


@dataclass(frozen=True)
class Place:
    start: int
    end: int


class Locator:
    """Offsets of the keys and values of a TOML text (see the module docstring)."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.keys: dict[Path, Place] = {}  # the key's name
        self.values: dict[Path, Place] = {}  # the value after `=`
        self.headers: dict[Path, Place] = {}
        self._scan()

    def key(self, path: Path) -> Place:
        """The key at `path`, or (for a missing key) where its table starts."""
        return self._find(path, self.keys)

    def value(self, path: Path) -> Place:
        """The value at `path` (an array element: `("input", 0, "changes", 2, 0)`)."""
        for cut in range(len(path), 0, -1):
            head = path[:cut]
            if head in self.values:
                place = self.values[head]
                for index in path[cut:]:
                    if not isinstance(index, int):
                        break
                    items = elements(self.text, place.start, place.end)
                    if not 0 <= index < len(items):
                        break
                    place = items[index]
                return place
        return self._find(path, self.keys)

    def _find(self, path: Path, table: dict[Path, Place]) -> Place:
        for cut in range(len(path), 0, -1):
            head = path[:cut]
            for found in (table.get(head), self.keys.get(head), self.headers.get(head)):
                if found is not None:
                    return found
        return Place(0, min(len(self.text), max(self.text.find("\n"), 0)) or len(self.text))

    def _scan(self) -> None:
        text, n = self.text, len(self.text)
        table: Path = ()
        counts: dict[Path, int] = {}
        i = 0
        while i < n:
            line_end = text.find("\n", i)
            line_end = n if line_end < 0 else line_end
            stripped = text[i:line_end].lstrip()
            if not stripped or stripped.startswith("#"):
                i = line_end + 1
                continue
            header = _HEADER.match(text, i, line_end) if stripped.startswith("[") else None
            if header:
                name = tuple(_unquote(p.strip()) for p in _split_dotted(header.group(2)))
                if header.group(1) == "[[":
                    index = counts.get(name, 0)
                    counts[name] = index + 1
                    table = (*name, index)
                    self.headers.setdefault(name, Place(header.start(1), header.end(3)))
                else:
                    table = name
                self.headers[table] = Place(header.start(1), header.end(3))
                i = line_end + 1
                continue
            key = _KEY.match(text, i, line_end)
            if not key:
                i = line_end + 1
                continue
            names = tuple(_unquote(p.strip()) for p in _split_dotted(key.group(1)))
            path = (*table, *names)
            self.keys[path] = Place(key.start(1), key.end(1))
            start = key.end()
            while start < n and text[start] in " \t":
                start += 1
            end = _value_end(text, start)
            self.values[path] = Place(start, end)
            i = end
            next_line = text.find("\n", i)
            i = n if next_line < 0 else next_line + 1


def _split_dotted(name: str) -> list[str]:
    parts, current, quote = [], "", ""
    for c in name:
        if quote:
            current += c
            if c == quote:
                quote = ""
        elif c in "\"'":
            quote = c
            current += c
        elif c == ".":
            parts.append(current)
            current = ""
        else:
            current += c
    return parts + [current]


def _unquote(part: str) -> str:
    if len(part) >= 2 and part[0] == part[-1] and part[0] in "\"'":
        return part[1:-1]
    return part


def _skip_string(text: str, i: int) -> int:
    """The offset just after the string starting at `i`."""
    n = len(text)
    quote = text[i]
    if text.startswith(quote * 3, i):
        end = text.find(quote * 3, i + 3)
        return n if end < 0 else end + 3
    j = i + 1
    while j < n and text[j] != quote and text[j] != "\n":
        if quote == '"' and text[j] == "\\":
            j += 1
        j += 1
    return min(j + 1, n)


def _value_end(text: str, i: int) -> int:
    """The end of the value starting at `i`: the end of its line at bracket depth 0, comments
    and trailing blanks excluded."""
    n = len(text)
    depth = 0
    last = i
    while i < n:
        c = text[i]
        if c in "\"'":
            i = _skip_string(text, i)
            last = i
            continue
        if c == "#":
            newline = text.find("\n", i)
            i = n if newline < 0 else newline
            continue
        if c == "\n" and depth <= 0:
            break
        if c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        if not c.isspace():
            last = i + 1
        i += 1
    return last


def elements(text: str, start: int, end: int) -> list[Place]:
    """The top-level elements of the array (or inline table) written in text[start:end]."""
    if start >= end or text[start] not in "[{":
        return []
    items: list[Place] = []
    depth = 0
    item_start: int | None = None
    last = start
    i = start
    while i < end:
        c = text[i]
        if c in "\"'":
            if item_start is None and depth == 1:
                item_start = i
            i = _skip_string(text, i)
            last = i
            continue
        if c == "#":
            newline = text.find("\n", i)
            i = end if newline < 0 else newline
            continue
        if c in "[{":
            depth += 1
            if depth == 2 and item_start is None:
                item_start = i
        elif c in "]}":
            depth -= 1
            if depth == 0:
                if item_start is not None:
                    items.append(Place(item_start, last))
                break
            last = i + 1
            i += 1
            continue
        elif c == "," and depth == 1:
            if item_start is not None:
                items.append(Place(item_start, last))
            item_start = None
        elif not c.isspace() and depth == 1 and item_start is None:
            item_start = i
        if not c.isspace() and c != ",":
            last = i + 1
        i += 1
    return items
