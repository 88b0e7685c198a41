"""Spans and diagnostics in LSP terms: 0-based lines, columns in the client's code units.

robolang's spans count characters (code points); LSP clients count UTF-16 units by default,
so a column is converted through the line's text. Lone surrogates (text that came in as
invalid UTF-8) are counted, never raised on.
"""

from __future__ import annotations

from lsprotocol import types

from lang.diagnostics import Diagnostic, Severity
from lang.source import SourceFile, Span

SOURCE = "robolang"
_SEVERITY = {Severity.ERROR: types.DiagnosticSeverity.Error,
             Severity.WARNING: types.DiagnosticSeverity.Warning,
             Severity.NOTE: types.DiagnosticSeverity.Information}


def units(text: str, encoding: str) -> int:
    """Length of `text` in the client's position units (utf-8, utf-16 or utf-32)."""
    if encoding == "utf-32":
        return len(text)
    if encoding == "utf-8":
        return len(text.encode("utf-8", "surrogatepass"))
    return len(text.encode("utf-16-le", "surrogatepass")) // 2


def position(source: SourceFile, offset: int, encoding: str) -> types.Position:
    line, column = source.position(offset)
    start = source.line_starts[line - 1]
    return types.Position(line=line - 1, character=units(source.text[start:start + column - 1],
                                                         encoding))


def span_range(span: Span, source: SourceFile, encoding: str) -> types.Range:
    return types.Range(start=position(source, span.start, encoding),
                       end=position(source, span.end, encoding))


def offset(source: SourceFile, where: types.Position, encoding: str) -> int | None:
    """Character offset of an LSP position, or None when it is outside the file."""
    if where.line < 0 or where.character < 0 or where.line >= len(source.line_starts):
        return None
    start = source.line_starts[where.line]
    line = source.line_text(where.line + 1)
    count = 0
    for index, char in enumerate(line):
        if count >= where.character:
            return start + index
        count += units(char, encoding)
    return start + len(line)  # past the end of a line means its end (LSP 3.17)


def whole_range(source: SourceFile, encoding: str) -> types.Range:
    return types.Range(start=types.Position(line=0, character=0),
                       end=position(source, len(source.text), encoding))


def diagnostic(d: Diagnostic, sources: dict[str, SourceFile], encoding: str, uri_of) -> types.Diagnostic:
    """One robolang diagnostic as LSP: secondary labels and the call chain become related
    information, notes and help are appended to the message, fix values travel in `data`."""
    source = sources.get(d.primary.span.file) or SourceFile.from_text(d.primary.span.file, "")
    related = []
    for label in d.secondary:
        where = sources.get(label.span.file)
        if where is not None:
            related.append(types.DiagnosticRelatedInformation(
                location=types.Location(uri=uri_of(label.span.file),
                                        range=span_range(label.span, where, encoding)),
                message=label.message or "related"))
    for frame in d.chain:
        where = sources.get(frame.span.file)
        if where is not None:
            what = f"called from here: CALL {frame.name}" if frame.kind == "call" else \
                f"in pass {frame.iteration} of this REPEAT"
            related.append(types.DiagnosticRelatedInformation(
                location=types.Location(uri=uri_of(frame.span.file),
                                        range=span_range(frame.span, where, encoding)),
                message=what))
    message = d.message + (f" ({d.primary.message})" if d.primary.message else "")
    for note in d.notes:
        message += f"\nnote: {note}"
    if d.help:
        message += f"\nhelp: {d.help}"
    return types.Diagnostic(
        range=span_range(d.primary.span, source, encoding), message=message,
        severity=_SEVERITY.get(d.severity, types.DiagnosticSeverity.Error), code=d.code,
        source=SOURCE, related_information=related or None,
        data={"fix": _plain(dict(d.fix)), "help": d.help} if d.fix else None)


def _plain(value):
    """Fix values as JSON-ready data (tuples become lists)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value
