"""Diagnostics to text: a rustc-style code frame, one concise line each, or a JSON document.

Rendering is pure: diagnostics plus the sources they point into, in; a string, out. Colour is
the caller's decision (a terminal and no NO_COLOR), passed as `color`.
"""

from __future__ import annotations

import json
from typing import Iterable, Mapping, Sequence

from .diagnostics import Diagnostic, Severity
from .source import SourceFile, Span

MAX_LINE_WIDTH = 100  # longer source lines are cut around the labels
TAB_WIDTH = 4
FORMATS = ("human", "concise", "json")

_RESET = "\x1b[0m"
_COLORS = {"error": "\x1b[1;31m", "warning": "\x1b[1;33m", "note": "\x1b[1;36m",
           "gutter": "\x1b[1;34m", "help": "\x1b[1;36m", "bold": "\x1b[1m"}


def render(diagnostics: Sequence[Diagnostic], sources: Mapping[str, SourceFile], *,
           format: str = "human", color: bool = False, files: int | None = None) -> str:
    """All diagnostics in one of FORMATS; `files` is the number of files checked (summary)."""
    if format == "json":
        return render_json(diagnostics, files)
    if format == "concise":
        return "".join(render_concise(d) + "\n" for d in diagnostics)
    return "".join(render_human(d, sources, color=color) + "\n\n" for d in diagnostics)


def render_concise(d: Diagnostic) -> str:
    s = d.primary.span
    return f"{s.file}:{s.line}:{s.column}: {d.severity.value}[{d.code}]: {d.message}"


def render_json(diagnostics: Sequence[Diagnostic], files: int | None = None) -> str:
    counts = count(diagnostics)
    document = {"version": 1, "diagnostics": [d.to_json() for d in diagnostics],
                "summary": {**counts, "files": files}}
    return json.dumps(document, indent=2, ensure_ascii=False) + "\n"


def count(diagnostics: Iterable[Diagnostic]) -> dict[str, int]:
    result = {"errors": 0, "warnings": 0, "notes": 0}
    for d in diagnostics:
        key = {Severity.ERROR: "errors", Severity.WARNING: "warnings"}.get(d.severity, "notes")
        result[key] += 1
    return result


def summary_line(diagnostics: Sequence[Diagnostic], files: int) -> str:
    counts = count(diagnostics)
    where = f"in {files} file{'s' * (files != 1)}"
    parts = [f"{n} {word}{'s' * (n != 1)}" for n, word in
             ((counts["errors"], "error"), (counts["warnings"], "warning")) if n]
    return (", ".join(parts) if parts else "no problems") + f" {where}"


# --- the human form ------------------------------------------------------------------------------


def render_human(d: Diagnostic, sources: Mapping[str, SourceFile], *, color: bool = False) -> str:
    paint = _painter(color)
    severity = d.severity.value
    out = [paint(severity, f"{severity}[{d.code}]") + paint("bold", f": {d.message}")]
    labels = [(d.primary, True)] + [(label, False) for label in d.secondary]
    files: list[str] = []
    for label, _ in labels:
        if label.span.file not in files:
            files.append(label.span.file)
    width = max(len(str(label.span.line)) for label, _ in labels)
    pad = " " * width
    for index, name in enumerate(files):
        group = sorted(((label, primary) for label, primary in labels if label.span.file == name),
                       key=lambda item: (item[0].span.line, item[0].span.column))
        first = next((label for label, primary in group if primary), group[0][0]).span
        arrow = "-->" if index == 0 else ":::"
        source = sources.get(name)
        if source is not None and not source.text:  # unreadable, empty: no code frame to draw
            out.append(f"{pad}{paint('gutter', arrow)} {name}")
            continue
        out.append(f"{pad}{paint('gutter', arrow)} {name}:{first.line}:{first.column}")
        out.append(f"{pad} {paint('gutter', '|')}")
        if source is None:
            for label, primary in group:
                out.append(f"{pad} {paint('gutter', '=')} {label.message} (source not available)")
            continue
        out.extend(_frame(source, group, width, paint, severity))
    if d.notes or d.help or d.chain:
        out.append(f"{pad} {paint('gutter', '|')}")
    for frame in reversed(d.chain):
        out.append(f"{pad} {paint('gutter', '=')} {paint('bold', 'note')}: {frame_text(frame)}")
    for note in d.notes:
        out.append(f"{pad} {paint('gutter', '=')} {paint('bold', 'note')}: {note}")
    if d.help:
        out.append(f"{pad} {paint('gutter', '=')} {paint('help', 'help')}: {d.help}")
    return "\n".join(out)


def frame_text(frame) -> str:
    """One step of a diagnostic's chain: `in pass i = 2 of FOR at cell.robot:4:1`."""
    where = f"{frame.span.file}:{frame.span.line}:{frame.span.column}"
    if frame.kind == "loop" and frame.name.startswith("FOR "):  # "FOR i = 2": the index's value
        return f"in pass {frame.name[4:]} of FOR at {where}"
    if frame.kind == "loop":
        return f"in pass {frame.iteration} of {frame.name} at {where}"
    return f"in procedure `{frame.name}`, called from {where}"


def _frame(source: SourceFile, group, width: int, paint, severity: str) -> list[str]:
    out: list[str] = []
    previous = None
    lines = sorted({label.span.line for label, _ in group})
    for line in lines:
        if previous is not None and line > previous + 1:
            out.append(paint("gutter", "..."))
        previous = line
        on_line = [(label, primary) for label, primary in group if label.span.line == line]
        text, columns = _display(source.line_text(line))
        spans = [_columns(label.span, line, source, columns) for label, _ in on_line]
        text, shift = _window(text, spans)
        number = str(line).rjust(width)
        out.append(f"{paint('gutter', number + ' |')} {text}".rstrip())
        for (label, primary), (start, end) in zip(on_line, spans):
            start, end = max(0, start - shift), min(end - shift, len(text) + 1)
            mark = ("^" if primary else "-") * max(1, end - start)
            body = " " * start + mark + (f" {label.message}" if label.message else "")
            colour = severity if primary else "gutter"
            out.append(f"{' ' * width} {paint('gutter', '|')} {paint(colour, body)}")
    return out


def _display(line: str) -> tuple[str, list[int]]:
    """The line as shown (tabs expanded, control characters made visible) and, for every
    character index, its display column (0-based); one extra entry for the end of the line."""
    shown: list[str] = []
    columns: list[int] = []
    col = 0
    for ch in line:
        columns.append(col)
        if ch == "\t":
            step = TAB_WIDTH - col % TAB_WIDTH
            shown.append(" " * step)
            col += step
        else:
            shown.append(ch if ch.isprintable() else "\ufffd")
            col += 1
    columns.append(col)
    return "".join(shown), columns


def _columns(span: Span, line: int, source: SourceFile, columns: list[int]) -> tuple[int, int]:
    start = min(span.column - 1, len(columns) - 1)
    if span.end_line == line:
        end = min(span.end_column - 1, len(columns) - 1)
    else:  # a multi-line span: mark to the end of its first line
        end = len(columns) - 1
    return columns[max(start, 0)], max(columns[max(end, 0)], columns[max(start, 0)] + 1)


def _window(text: str, spans: list[tuple[int, int]]) -> tuple[str, int]:
    """Cut a long line to MAX_LINE_WIDTH around the labels; returns the text and its shift."""
    if len(text) <= MAX_LINE_WIDTH:
        return text, 0
    first = min(start for start, _ in spans)
    left = max(0, min(first - MAX_LINE_WIDTH // 3, len(text) - MAX_LINE_WIDTH))
    right = left + MAX_LINE_WIDTH
    prefix = "..." if left > 0 else ""
    suffix = "..." if right < len(text) else ""
    return prefix + text[left:right] + suffix, left - len(prefix)


def _painter(color: bool):
    if not color:
        return lambda _style, text: text
    return lambda style, text: f"{_COLORS.get(style, '')}{text}{_RESET}" if text else text
