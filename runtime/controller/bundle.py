"""A script with INCLUDEs as one self-contained program plus its file table.

The controller never reads files for a client (`INCLUDE` in submitted text stays refused): the
sending client, which has the files, splices every INCLUDE in (`flatten`), and sends the
flattened text with `files` (the names) and `lines` (runs of [file index, first line, count]
covering the flattened text's lines in order). The controller checks the flattened text as any
other script and maps every line back (`LineMap`), so its diagnostics, the rendered text and
the telemetry's `file`/`line` name the file and line the operator wrote.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

MAX_FILES = 1000
MAX_NAME = 200


class BundleError(ValueError):
    """A file table that does not describe the text it came with."""


@dataclass(frozen=True)
class Bundle:
    source: str  # the flattened program
    filename: str  # the main file
    files: tuple[str, ...]
    lines: tuple[tuple[int, int, int], ...]  # (file index, first line, count), in text order

    @property
    def texts(self) -> dict[tuple[str, int], str]:
        """(file, line) -> the text of that line, for printing progress."""
        table = LineMap(self.files, self.lines, _count_lines(self.source))
        return {table.locate(i + 1): text for i, text in enumerate(self.source.split("\n"))}


def flatten(path: str):
    """(Bundle or None, CompileResult): None when the includes themselves have errors (missing,
    cyclic, unreadable: the operator's side reports them, with their locations)."""
    from lang.compiler import compile_file

    result = compile_file(path)
    if path not in result.sources or any(
            d.is_error and d.code in ("E002", "E015", "E016") for d in result.diagnostics):
        return None, result
    files: list[str] = []
    runs: list[list[int]] = []
    out: list[str] = []
    _splice(path, result.sources, files, runs, out)
    table = tuple((r[0], r[1], r[2]) for r in runs)
    return Bundle("\n".join(out), path, tuple(files), table), result


def _splice(name: str, sources, files: list, runs: list, out: list) -> None:
    from lang import ast
    from lang.parser import parse

    source = sources[name]
    index = len(files)
    files.append(name)
    module, _ = parse(source)
    includes: dict[int, str] = {}
    for statement in module.body if module is not None else ():
        if isinstance(statement, ast.Include):
            includes[statement.span.line] = os.path.normpath(
                os.path.join(os.path.dirname(name), statement.path))
    for number, text in enumerate(source.text.split("\n"), start=1):
        target = includes.get(number)
        if target is not None and target in sources:
            _splice(target, sources, files, runs, out)
            continue
        if runs and runs[-1][0] == index and runs[-1][1] + runs[-1][2] == number:
            runs[-1][2] += 1
        else:
            runs.append([index, number, 1])
        out.append("" if target is not None else text)


def _count_lines(text: str) -> int:
    return text.count("\n") + 1


class LineMap:
    """Flattened line number -> (file, line), validated against the text it describes."""

    def __init__(self, files, lines, total: int) -> None:
        if not isinstance(files, (list, tuple)) or not 0 < len(files) <= MAX_FILES or not all(
                isinstance(f, str) and 0 < len(f) <= MAX_NAME for f in files):
            raise BundleError(f"`files` must be 1..{MAX_FILES} names of 1..{MAX_NAME} characters")
        if not isinstance(lines, (list, tuple)) or not lines:
            raise BundleError("`lines` must be a list of [file index, first line, count]")
        starts, entries, covered = [], [], 0
        for run in lines:
            if not (isinstance(run, (list, tuple)) and len(run) == 3 and all(
                    isinstance(v, int) and not isinstance(v, bool) for v in run)):
                raise BundleError("each `lines` entry must be [file index, first line, count]")
            index, first, count = run
            if not (0 <= index < len(files) and 1 <= first <= 1 << 31 and 1 <= count <= total):
                raise BundleError(f"`lines` entry {list(run)} is out of range")
            starts.append(covered + 1)
            entries.append((files[index], first))
            covered += count
        if covered != total:
            raise BundleError(f"`lines` covers {covered} lines; the source has {total}")
        self.files = tuple(files)
        self._starts, self._entries = starts, entries

    def locate(self, line: int) -> tuple[str, int]:
        import bisect

        i = max(0, bisect.bisect_right(self._starts, line) - 1)
        name, first = self._entries[i]
        return name, first + line - self._starts[i]

    def sources(self, flattened: str) -> dict:
        """Each original file rebuilt from the lines the text carries (others left blank), so
        code frames render at the original positions."""
        from lang.source import SourceFile

        rows: dict[str, dict[int, str]] = {name: {} for name in self.files}
        for number, text in enumerate(flattened.split("\n"), start=1):
            name, line = self.locate(number)
            rows[name][line] = text
        rebuilt = {}
        for name in self.files:
            lines = rows[name]
            top = max(lines) if lines else 0
            rebuilt[name] = SourceFile.from_text(name, "\n".join(lines.get(i, "")
                                                                  for i in range(1, top + 1)))
        return rebuilt

    def span(self, span: dict, sources: dict) -> dict:
        """A diagnostic's span (JSON) in the flattened text -> the same span in its file."""
        name, line = self.locate(span["line"])
        _, end_line = self.locate(span["end_line"])
        source = sources[name]
        starts = source.line_starts

        def offset(row: int, column: int) -> int:
            return (starts[row - 1] if row - 1 < len(starts) else len(source.text)) + column - 1

        return {**span, "file": name, "line": line, "end_line": end_line,
                "start": offset(line, span["column"]), "end": offset(end_line, span["end_column"])}

    def diagnostics(self, found: list[dict], flattened: str) -> tuple[list[dict], str]:
        """Diagnostics (JSON) mapped to the original files, and rendered for a human."""
        from lang.diagnostics import Diagnostic, Label, Severity
        from lang.ir import Frame
        from lang.render import render
        from lang.source import Span

        sources = self.sources(flattened)
        mapped = []
        for d in found:
            mapped.append({**d, "span": self.span(d["span"], sources),
                           "secondary": [{**s, "span": self.span(s["span"], sources)}
                                         for s in d.get("secondary", ())],
                           "chain": [{**f, "span": self.span(f["span"], sources)}
                                     for f in d.get("chain", ())]})
        objects = [Diagnostic(d["code"], Severity(d["severity"]), d["message"],
                              Label(Span(**d["span"]), d.get("label", "")),
                              tuple(Label(Span(**s["span"]), s.get("label", ""))
                                    for s in d["secondary"]),
                              tuple(d.get("notes", ())), d.get("help"),
                              tuple((d.get("fix") or {}).items()),
                              tuple(Frame(f["kind"], f["name"], Span(**f["span"]),
                                          f.get("iteration")) for f in d["chain"]))
                   for d in mapped]
        text = render(objects, sources, format="human", color=False) if objects else ""
        return mapped, text
