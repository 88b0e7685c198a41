"""Hover text: what a name, a command or a line means and what the arm does there.

Language facts (definitions, syntax, units) come from the index and help tables; motion facts
(coordinates, joints, reach margin, time in the cycle) from the last motion report, and only
when it was made for the text the editor shows now.
"""

from __future__ import annotations

import re

from lang.source import SourceFile

from .help import COMMANDS, function_signature
from .index import Index
from .motion import Execution, MotionReport

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def word_at(source: SourceFile, offset: int) -> tuple[str, int, int] | None:
    """The word (name or keyword) at an offset, with its start and end offsets."""
    line, column = source.position(offset)
    start = source.line_starts[line - 1]
    text = source.line_text(line)
    cut = text.find("#"), text.find(";")
    for match in _WORD.finditer(text):
        if any(0 <= c <= match.start() for c in cut):
            break  # in a comment
        if match.start() <= column - 1 <= match.end():
            return match.group(), start + match.start(), start + match.end()
    return None


def hover_text(source: SourceFile, offset: int, index: Index | None,
               motion: MotionReport | None, sources: dict | None = None) -> str | None:
    """Markdown for a hover at `offset` of `source`, or None when there is nothing to say."""
    word = word_at(source, offset)
    parts: list[str] = []
    execution = _execution_at(motion, source.name, offset)
    if word is not None:
        name = word[0]
        symbol, _ = index.at(source.name, offset) if index is not None else (None, None)
        if symbol is not None and index is not None:  # a symbol comes from the index
            parts.append(_symbol_text(symbol, index, (sources or {}).get(symbol.span.file, source)))
            if symbol.kind in ("POS", "JPOS") and execution is None:
                execution = _first_move_to(motion, symbol.name)
        elif name.upper() in COMMANDS:
            syntax, doc = COMMANDS[name.upper()]
            parts.append(f"```robolang\n{syntax}\n```\n{doc}")
        elif (signature := function_signature(name)) is not None:
            parts.append(f"```robolang\n{signature.label}\n```\n{signature.doc}")
    if execution is not None and motion is not None:  # an execution comes from the motion
        parts.append(execution_text(execution, motion))
    elif motion is None and word is not None and word[0].upper().startswith("MOVE"):
        parts.append("_motion check pending (it runs after a pause in typing)_")
    return "\n\n---\n\n".join(parts) if parts else None


def _symbol_text(symbol, index: Index, source: SourceFile) -> str:
    where = f"{symbol.name_span.file}:{symbol.name_span.line}"
    if symbol.kind == "PROC":
        calls = len(index.uses(symbol.key))
        return (f"```robolang\nPROC {symbol.name}({', '.join(symbol.params)})\n```\n"
                f"procedure, defined at {where}; called {calls} time{'s' * (calls != 1)} in the text")
    if symbol.kind == "PARAM":
        return f"`{symbol.name}`: parameter of PROC {symbol.scope} ({where})"
    definition = _definition_text(symbol, source)
    return f"```robolang\n{definition}\n```\n{'joint' if symbol.kind == 'JPOS' else 'Cartesian'} " \
           f"position, defined at {where}"


def _definition_text(symbol, source: SourceFile) -> str:
    if symbol.span.file == source.name:
        return source.text[symbol.span.start:symbol.span.end].strip()
    return f"{symbol.kind} {symbol.name} = ..."


def _execution_at(motion: MotionReport | None, file: str, offset: int) -> Execution | None:
    if motion is None:
        return None
    found = [(end - start, e) for (f, start, end), e in motion.lines.items()
             if f == file and start <= offset <= end]
    return min(found, key=lambda t: t[0])[1] if found else None


def _first_move_to(motion: MotionReport | None, name: str) -> Execution | None:
    if motion is None:
        return None
    return next((e for e in motion.lines.values() if e.target_name == name), None)


def execution_text(e: Execution, motion: MotionReport) -> str:
    lines = []
    if e.target_name:
        lines.append(f"**{e.kind}** to `{e.target_name}`")
    else:
        lines.append(f"**{e.kind}**")
    if e.position_mm is not None:
        xyz = ", ".join(f"{v:.1f}" for v in e.position_mm)
        lines.append(f"- position: ({xyz}) mm, {e.orientation}")
    if e.joints_deg is not None:
        joints = ", ".join(f"{v:.1f}" for v in e.joints_deg)
        lines.append(f"- joints the arm takes: ({joints}) deg")
        if e.reach_margin_mm is not None and e.limit_margin is not None:  # set with the joints
            lines.append(f"- reach margin: {e.reach_margin_mm:.1f} mm before full stretch; closest "
                         f"joint limit: joint {e.limit_margin[0]}, {e.limit_margin[1]:.1f} deg away")
    elif e.kind in ("MoveJ", "MoveS", "MoveC"):
        lines.append("- not reached: see the diagnostics")
    if e.times:
        start, end = e.times[0]
        text = f"- time in the cycle: {start:.2f} s to {end:.2f} s ({end - start:.2f} s)"
        if e.count > 1:
            more = ", ".join(f"{s:.2f} s" for s, _ in e.times[1:])
            text += f"; runs {e.count} times" + (f", also from {more}" if more else "")
        if motion.duration is not None:
            text += f"; the whole program takes {motion.duration:.2f} s"
        lines.append(text)
    return "\n".join(lines)
