"""Helpers shared by the language tests (imported by name: pytest puts this folder on sys.path)."""

from __future__ import annotations

from lang.compiler import CompileResult, compile_source
from lang.diagnostics import Diagnostic


def compile_text(text: str, files: dict[str, str] | None = None,
                 name: str = "t.robot") -> CompileResult:
    """Compile `text` as `name`; INCLUDEs come from `files` (missing -> FileNotFoundError)."""
    files = files or {}

    def loader(path: str):
        if path not in files:
            raise FileNotFoundError(path)
        return files[path].encode("utf-8")

    return compile_source(text, name, loader=loader)


def codes(result: CompileResult) -> list[str]:
    return [d.code for d in result.diagnostics]


def assert_spans_inside(result: CompileResult) -> None:
    """Every label of every diagnostic lies inside the text of its file."""
    for d in result.diagnostics:
        for label in (d.primary, *d.secondary):
            _check_span(label.span, result, d)
        for frame in d.chain:
            _check_span(frame.span, result, d)


def _check_span(span, result: CompileResult, d: Diagnostic) -> None:
    source = result.sources.get(span.file)
    assert source is not None, f"{d.code}: span in unknown file {span.file!r}"
    assert 0 <= span.start <= span.end <= len(source.text), (d, len(source.text))
    assert (span.line, span.column) == source.position(span.start), d
    assert (span.end_line, span.end_column) == source.position(span.end), d
