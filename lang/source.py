"""Source text and spans: where in which file a piece of a program was written.

Spans are half-open character ranges [start, end) with 1-based line and column of both ends, so
every later phase can point at the right place without holding the text itself.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field, fields


@dataclass(frozen=True, slots=True)
class Span:
    """A half-open range [start, end) of one file, with the line and column of both ends."""

    file: str
    start: int
    end: int
    line: int
    column: int
    end_line: int
    end_column: int

    def to_json(self) -> dict:
        return {"file": self.file, "start": self.start, "end": self.end, "line": self.line,
                "column": self.column, "end_line": self.end_line, "end_column": self.end_column}


def fast_constructor(cls):
    """A positional constructor for a frozen, slotted dataclass `cls` (no defaults, no
    __post_init__).

    The generated __init__ of a frozen dataclass calls object.__setattr__ once per field. Here
    the fields are stored into a plain twin of `cls` (the same slots, in the same order, so the
    same memory layout) and the object then becomes a `cls` (`__class__` assignment, which
    Python allows between such layouts): a third of the time, which matters for the parser: it
    makes a Span and a node for every piece of a program. Where the layouts differ (a base
    class with slots of its own) the slots are set through their descriptors instead. Either
    way the result is an ordinary instance of `cls`: same fields, equality, hash and repr.
    """
    if "__slots__" not in cls.__dict__:
        raise TypeError(f"{cls.__name__} needs @dataclass(slots=True)")
    names = [f.name for f in fields(cls)]
    args = ", ".join(names)
    if cls.__bases__ == (object,) and tuple(cls.__dict__["__slots__"]) == tuple(names):
        twin = type(f"{cls.__name__}Draft", (), {"__slots__": tuple(names)})
        namespace = {"twin": twin, "cls": cls}
        stores = "".join(f"    o.{name} = {name}\n" for name in names)
        code = f"def make({args}):\n    o = twin()\n{stores}    o.__class__ = cls\n    return o\n"
        exec(code, namespace)  # noqa: S102 - built from the field names, as dataclasses does
        make = namespace["make"]
        try:
            if type(make(*names)) is cls:
                return _named(make, cls, names)
        except TypeError:  # "object layout differs": the descriptors below
            pass
    namespace = {"new": object.__new__, "cls": cls}
    for name in names:
        namespace["set_" + name] = getattr(cls, name).__set__  # (a slot of cls or a base)
    stores = "".join(f"    set_{name}(o, {name})\n" for name in names)
    code = f"def make({args}):\n    o = new(cls)\n{stores}    return o\n"
    exec(code, namespace)  # noqa: S102 - built from the field names, as dataclasses does
    return _named(namespace["make"], cls, names)


def _named(make, cls, names):
    make.__qualname__ = f"{cls.__qualname__}.make"
    make.__doc__ = f"{cls.__name__}({', '.join(names)}), without the frozen __init__."
    return make


#: Span(file, start, end, line, column, end_line, end_column), faster (see fast_constructor).
make_span = fast_constructor(Span)


@dataclass(frozen=True)
class SourceFile:
    """One file's text with a line index, so offsets turn into line:col in O(log n)."""

    name: str
    text: str
    line_starts: tuple[int, ...] = field(repr=False, default=())

    @classmethod
    def from_text(cls, name: str, text: str) -> "SourceFile":
        starts = [0]
        find, append = text.find, starts.append
        newline = find("\n")
        while newline >= 0:
            append(newline + 1)
            newline = find("\n", newline + 1)
        return cls(name=name, text=text, line_starts=tuple(starts))

    def position(self, offset: int) -> tuple[int, int]:
        """1-based (line, column) of a character offset, clamped into the file."""
        offset = max(0, min(offset, len(self.text)))
        line_index = bisect.bisect_right(self.line_starts, offset) - 1
        return line_index + 1, offset - self.line_starts[line_index] + 1

    def span(self, start: int, end: int) -> Span:
        start = max(0, min(start, len(self.text)))
        end = max(start, min(end, len(self.text)))
        line, column = self.position(start)
        end_line, end_column = self.position(end)
        return Span(self.name, start, end, line, column, end_line, end_column)

    def line_text(self, line: int) -> str:
        """Text of a 1-based line without its newline."""
        if not 1 <= line <= len(self.line_starts):
            return ""
        start = self.line_starts[line - 1]
        end = self.line_starts[line] - 1 if line < len(self.line_starts) else len(self.text)
        return self.text[start:end].rstrip("\r")
