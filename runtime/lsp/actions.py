"""Code actions from the fix values diagnostics carry (Diagnostic.fix), as text edits.

Each fix value is a number the checker computed and verified (the nearest reachable point, a
via point both halves of a path can follow, a speed in range); this module only writes it into
the text. Targets written as a literal (XYZPR(...), JOINTS(...), bare numbers) are edited where
they are; a named target is edited at its POS/JPOS definition.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from lang import ir
from lang.source import SourceFile

from .index import Index

_CALL = re.compile(r"^(?P<func>[A-Za-z_][A-Za-z0-9_]*)\s*\((?P<args>[^()]*)\)$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Edit:
    """Replace [start, end) of `file` with `text` (character offsets)."""

    file: str
    start: int
    end: int
    text: str


@dataclass(frozen=True)
class Fix:
    title: str
    edits: tuple[Edit, ...]


def number(value: float) -> str:
    """A fix value as the user would type it: no trailing zeros, no `-0`."""
    text = f"{float(value):.3f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def fixes(code: str, fix: dict, source: SourceFile, start: int, end: int,
          program: ir.Program | None, index: Index | None) -> list[Fix]:
    """The edits that apply `fix` of a diagnostic whose primary span is [start, end)."""
    out: list[Fix] = []
    written = source.text[start:end]
    if "speed_percent" in fix:
        value = number(fix["speed_percent"])
        text = f"{value}%" if "%" in written else value
        out.append(Fix(f"use SPEED {value}", (Edit(source.name, start, end, text),)))
    if "speed_mm_s" in fix:
        speed = _tool_speed(source, start, program, math.floor(float(fix["speed_mm_s"])))
        if speed is not None:
            out.append(speed)
    if "via_mm" in fix and code in ("E021", "E022"):
        line = _insert_before(source, start, program, fix["via_mm"])
        if line is not None:
            out.append(line)
    if "position_mm" in fix and code == "E020":
        values = {k: number(v) for k, v in enumerate(fix["position_mm"])}
        edit = _edit_target(source, start, end, values, index, ("XYZPR", "XYZRPY"))
        if edit is not None:
            xyz = ", ".join(values[k] for k in range(3))
            out.append(Fix(f"move the target to the nearest reachable point ({xyz}) mm", (edit,)))
    if "joint" in fix and "value_deg" in fix:
        k = int(fix["joint"]) - 1
        edit = _edit_target(source, start, end, {k: number(fix["value_deg"])}, index, ("JOINTS",))
        if edit is not None:
            out.append(Fix(f"set joint {k + 1} to {number(fix['value_deg'])} deg (its limit)", (edit,)))
    if all(k in fix for k in ("roll_deg", "pitch_deg", "yaw_deg")):
        values = {3: number(fix["roll_deg"]), 4: number(fix["pitch_deg"]), 5: number(fix["yaw_deg"])}
        edit = _edit_target(source, start, end, values, index, ("XYZRPY",))
        if edit is not None:
            out.append(Fix("use the nearest reachable orientation", (edit,)))
    return out


def _path_move(program: ir.Program | None, file: str, start: int):
    """The MOVES or MOVEC whose target was written at `start` (what path diagnostics point at)."""
    return next((i for i in (program.instructions if program else ())
                 if isinstance(i, (ir.MoveS, ir.MoveC)) and i.target.span.file == file
                 and i.target.span.start == start), None)


def _tool_speed(source: SourceFile, start: int, program: ir.Program | None, mm_s: int) -> Fix | None:
    """`SPEED n mm/s` on the move: replaces the move's own SPEED value, or is appended."""
    from lang.format import tokenize

    move = _path_move(program, source.name, start)
    if move is None or mm_s < 1 or move.origin.span.file != source.name:
        return None
    span = move.origin.span
    statement = source.text[span.start:span.end]
    words = [t for t in tokenize(statement) if t.kind not in ("ws", "comment")]
    at = next((k for k, t in enumerate(words) if t.kind == "name" and t.text.upper() == "SPEED"), None)
    value = f"{mm_s} mm/s"
    if at is None or at + 1 >= len(words):
        edit = Edit(source.name, span.end, span.end, f" SPEED {value}")
    else:
        edit = Edit(source.name, span.start + words[at + 1].start, span.end, value)
    return Fix(f"use SPEED {value} (what the joints allow on this path)", (edit,))


def _insert_before(source: SourceFile, start: int, program: ir.Program | None, via) -> Fix | None:
    """A MOVES to the via point on a new line above the move, with the move's orientation."""
    move = _path_move(program, source.name, start)
    if not isinstance(move, ir.MoveS):
        return None
    xyz = ", ".join(number(v) for v in via)
    o = move.target.orientation
    if isinstance(o, ir.RPY):
        target = f"XYZRPY({xyz}, {number(math.degrees(o.roll))}, {number(math.degrees(o.pitch))}, " \
                 f"{number(math.degrees(o.yaw))})"
    else:
        target = f"XYZPR({xyz}, {number(math.degrees(o.pitch))}, {number(math.degrees(o.roll))})"
    line, _ = source.position(start)
    line_start = source.line_starts[line - 1]
    text = source.line_text(line)
    indent = text[:len(text) - len(text.lstrip())]
    command = f"MOVES {target}"
    return Fix(f"insert the via point: {command}",
               (Edit(source.name, line_start, line_start, f"{indent}{command}\n"),))


def _edit_target(source: SourceFile, start: int, end: int, values: dict[int, str],
                 index: Index | None, functions: tuple[str, ...]) -> Edit | None:
    """Replace some arguments of a literal target, or of the definition a name refers to."""
    written = source.text[start:end]
    if _NAME.match(written) and index is not None:
        symbol, _ = index.at(source.name, start)
        if symbol is None or symbol.kind not in ("POS", "JPOS") or symbol.span.file != source.name:
            return None
        text = source.text[symbol.span.start:symbol.span.end]
        equals = text.find("=")
        if equals < 0:
            return None
        value_start = symbol.span.start + equals + 1
        return _edit_target(source, value_start + (len(text[equals + 1:]) -
                                                   len(text[equals + 1:].lstrip())),
                            symbol.span.end, values, None, functions)
    call = _CALL.match(written.strip())
    if call is not None:
        if call.group("func").upper() not in functions:
            return None
        args = call.group("args").split(",")
        prefix = written[:written.index("(") + 1]
        suffix = ")"
    elif "(" not in written:
        args, prefix, suffix = written.split(","), "", ""
    else:
        return None
    if max(values) >= len(args):
        return None
    new = [values[k] if k in values else a.strip() for k, a in enumerate(args)]
    return Edit(source.name, start, end, prefix + ", ".join(new) + suffix)
