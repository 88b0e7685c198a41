"""The language pipeline: read -> parse (with INCLUDEs) -> resolve, into the IR.

Each phase returns data; a phase runs only if the ones before it found no errors, so a typo does
not come back as ten follow-on problems. Nothing here prints or exits. The motion checks and the
planner follow in runtime.motion.check, which is also where an unexpected exception (a bug of
ours) becomes one E999 diagnostic, once, for every command.
"""

from __future__ import annotations

import errno
import os
import re
import stat
import traceback
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from . import ast
from .diagnostics import Diagnostic, Label, error
from .ir import Program
from .parser import MAX_SYNTAX_ERRORS, parse
from .explore import explore
from .resolver import MAX_DEPTH
from .structure import check_nesting
from .types import check_types
from .source import SourceFile, Span

#: Reads an included file: returns its bytes (or text); raises OSError if it cannot.
Loader = Callable[[str], "bytes | str"]
#: Parses one file: parser.parse, or one with the same results (lang.incremental.ParseCache).
Parser = Callable[[SourceFile], "tuple[ast.Module | None, list[Diagnostic]]"]

MAX_INCLUDE_DEPTH = 32


@dataclass(frozen=True)
class CompileResult:
    """The language phase's result: the program (None after errors), diagnostics, files read."""

    program: Program | None
    diagnostics: tuple[Diagnostic, ...]
    sources: dict[str, SourceFile] = field(default_factory=dict)  # every file read, for rendering
    #: The traces of the other input stories the checker explored (lang/explore.py): `program`
    #: is the default one (inputs OFF, WAITs met); these are checked for motion too.
    paths: tuple[Program, ...] = ()
    tool: float | None = None  # TOOL: the tool centre point's offset from the flange (m)
    #: The program as the interpreter runs it (top-level statements, INCLUDEs spliced in): a
    #: tree with control flow, which runtime.interpreter runs again against real inputs.
    code: tuple[ast.Statement, ...] = ()
    reads_inputs: bool = False  # whether any run asked an input question

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self.diagnostics)


def compile_source(text: str, filename: str, *, loader: Loader | None = None,
                   dof: int = 5, max_tool_speed: float | None = None,
                   include_path: tuple[str, ...] = (), parser: Parser = parse,
                   sources: dict[str, SourceFile] | None = None) -> CompileResult:
    """Compile program text; INCLUDEs are read with `loader` (default: the file system, inside
    the folder of `filename` and the folders of `include_path` only). `parser` is parser.parse
    or one that gives the same results faster (lang.incremental). Every file read is added to
    `sources` as it is read, so a caller that reports a bug of ours can show them."""
    sources = {} if sources is None else sources
    loader = loader or confined_loader(filename, include_path)
    return _compile(text, filename, loader, dof, sources, max_tool_speed, parser)


def compile_file(path: str, *, dof: int = 5, max_tool_speed: float | None = None,
                 include_path: tuple[str, ...] = (),
                 sources: dict[str, SourceFile] | None = None) -> CompileResult:
    """Read and compile a file (UTF-8, a BOM is allowed); INCLUDEs and `sources` as in
    compile_source."""
    sources = {} if sources is None else sources
    try:
        data = read_bytes(path)
    except OSError as exc:
        empty = SourceFile.from_text(path, "")
        sources[path] = empty
        reason = exc.strerror or type(exc).__name__
        return CompileResult(None, (error("E002", f"cannot read `{path}`: {reason}",
                                          empty.span(0, 0), "unreadable"),), sources)
    text, problem = decode(data)
    if text is None:
        empty = SourceFile.from_text(path, "")
        sources[path] = empty
        return CompileResult(None, (error("E002", f"`{path}` {problem}", empty.span(0, 0),
                                          "not a robolang script",
                                          help="save the file as UTF-8 text"),), sources)
    return _compile(text, path, confined_loader(path, include_path), dof, sources,
                    max_tool_speed)


# --- reading ------------------------------------------------------------------------------------


def decode(data: bytes | str) -> tuple[str | None, str]:
    """Text of a file, or None and why not. UTF-8 only; a leading BOM is dropped."""
    if isinstance(data, str):
        text = data
    else:
        try:
            text = data.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            return None, f"is not UTF-8 text (invalid byte 0x{data[exc.start]:02x} at offset " \
                         f"{exc.start})"
    if text.startswith("\ufeff"):
        text = text[1:]
    if "\x00" in text:
        return None, "looks like a binary file (it contains NUL bytes)"
    return text, ""


#: The size limits of one compile (docs/language.md). Parsing costs about 10 us per statement
#: line, so 100,000 statement lines take about a second; blank and comment-only lines are
#: nearly free and not counted. A robot program is a few hundred lines; far larger is generated
#: or hostile input, refused with E016 before it costs minutes and gigabytes.
MAX_SOURCE_BYTES = 4 * 1024 * 1024
MAX_STATEMENT_LINES = 100_000
_STATEMENT_LINE = re.compile(r"^[ \t\f\r]*[^\s#;]", re.M)


def read_bytes(path: str) -> bytes:
    """A script's bytes: regular files only (not /dev/zero, a FIFO or a directory), size-capped."""
    # O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer, forever. The
    # type is checked on the open descriptor (no race with a rename) before anything is read.
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    with open(fd, "rb", closefd=True) as handle:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise OSError(errno.EINVAL, f"not a regular file (it is {_file_kind(mode)})")
        os.set_blocking(fd, True)
        data = handle.read(MAX_SOURCE_BYTES + 1)
    if len(data) > MAX_SOURCE_BYTES:
        raise OSError(errno.EFBIG, f"larger than {MAX_SOURCE_BYTES // (1024 * 1024)} MiB")
    return data


def _file_kind(mode: int) -> str:
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a file"


class OutsideIncludePath(PermissionError):
    """An INCLUDE that leaves the script's folder tree (and every allowed folder)."""


def confined_loader(script: str, include_path: tuple[str, ...] = ()) -> Loader:
    """The file-system loader for INCLUDEs of `script`: a file is read only if it lies inside
    the script's own folder tree or one of `include_path` (after resolving symlinks), so a
    script from someone else cannot make `check` read and print the operator's files."""
    roots = tuple(os.path.realpath(r) for r in
                  (os.path.dirname(os.path.abspath(script)), *include_path))

    def load(path: str) -> bytes:
        real = os.path.realpath(path)
        if not any(real == root or real.startswith(root.rstrip(os.sep) + os.sep)
                   for root in roots):
            raise OutsideIncludePath(errno.EACCES, "outside the script's folder")
        return read_bytes(path)

    load.roots = roots  # type: ignore[attr-defined]  # for the message
    return load


class IncludesRefused(PermissionError):
    """An INCLUDE where no file is read at all (text from the controller's clients)."""


def refuse_includes(path: str) -> bytes:
    """A loader for scripts from elsewhere (the controller's clients): INCLUDE reads no file."""
    raise IncludesRefused(errno.EACCES,
                          "INCLUDE is not available here: send one self-contained script")


# --- the phases ---------------------------------------------------------------------------------


def _compile(text: str, filename: str, loader: Loader, dof: int,
             sources: dict[str, SourceFile], max_tool_speed: float | None = None,
             parser: Parser = parse) -> CompileResult:
    decoded, problem = decode(text)
    if decoded is None:
        empty = SourceFile.from_text(filename, "")
        sources[filename] = empty
        return CompileResult(None, (error("E002", f"`{filename}` {problem}", empty.span(0, 0),
                                          "not a robolang script"),), sources)
    main = SourceFile.from_text(filename, decoded)
    sources[filename] = main
    diagnostics: list[Diagnostic] = []
    body = _Includer(loader, sources, diagnostics, parser).expand(main)
    if body is None or any(d.is_error for d in diagnostics):
        return CompileResult(None, in_source_order(diagnostics, sources), sources)
    static = check_nesting(tuple(body), MAX_DEPTH) or check_types(body)  # types.py walks recursively
    diagnostics.extend(static)
    if any(d.is_error for d in static):
        return CompileResult(None, in_source_order(diagnostics, sources), sources)
    exploration = explore(body, tuple(sources), dof=dof, max_tool_speed=max_tool_speed)
    runs = (exploration.default, *exploration.others)
    seen: set = set()
    for run in runs:
        for d in run.diagnostics:
            key = (d.code, d.primary.span, d.message)
            if key not in seen:
                seen.add(key)
                diagnostics.append(d)
    diagnostics.extend(exploration.notes)
    failed = any(run.program is None for run in runs)
    if not failed:
        diagnostics.extend(_branches_never_run(body, runs))
    program = None if failed else exploration.default.program
    paths = () if failed else tuple(run.program for run in exploration.others
                                    if run.program is not None)
    return CompileResult(program, in_source_order(diagnostics, sources), sources, paths,
                         exploration.default.tool, tuple(body), exploration.asked)


def _branches_never_run(body, runs) -> list[Diagnostic]:
    """I071 at each IF/ELSEIF/ELSE whose statements ran in no story: said, never skipped."""
    from .diagnostics import Label, Severity

    taken: set = set()
    for run in runs:
        taken |= run.branches_taken
    out = []
    blocks = ast.BLOCK_TYPES  # (the same order of IFs as a walk over every statement)
    stack: list[Any] = [s for s in body if s.__class__ in blocks]
    while stack:
        statement = stack.pop()
        if statement.__class__ is ast.If:
            headers = [b.header for b in statement.branches] + \
                ([statement.else_span] if statement.else_span is not None else [])
            for header in headers:
                if header not in taken:
                    out.append(Diagnostic(
                        "I071", Severity.NOTE, "this branch runs for none of the values the "
                        "checker met: its statements are checked for names and units, not for "
                        "motion", Label(header, "never taken"),
                        help="if it should run, check the condition and the values before it"))
        for inner in ast.bodies(statement):
            stack.extend(s for s in inner if s.__class__ in blocks)
    return out


class _Includer:
    """Parses a file and splices in the files it INCLUDEs (once each, no cycles)."""

    def __init__(self, loader: Loader, sources: dict[str, SourceFile],
                 diagnostics: list[Diagnostic], parser: Parser = parse):
        self.parse = parser
        self.loader = loader
        self.sources = sources
        self.diagnostics = diagnostics
        self.first_include: dict[str, Span] = {}
        self.lines = 0  # statement lines read so far, over all files

    def too_many_lines(self, source: SourceFile) -> bool:
        """E016 at the first statement line beyond MAX_STATEMENT_LINES (all files together)."""
        if len(source.text) > MAX_SOURCE_BYTES:  # text not read by read_bytes
            self.diagnostics.append(error(
                "E016", f"script is larger than {MAX_SOURCE_BYTES // (1024 * 1024)} MiB",
                source.span(0, 0), "too large"))
            return True
        if self.lines + len(source.line_starts) <= MAX_STATEMENT_LINES:
            self.lines += sum(1 for _ in _STATEMENT_LINE.finditer(source.text))
            return False
        for match in _STATEMENT_LINE.finditer(source.text):
            self.lines += 1
            if self.lines > MAX_STATEMENT_LINES:
                start = match.end() - 1
                self.diagnostics.append(error(
                    "E016", f"program has more than {MAX_STATEMENT_LINES:,} statement lines",
                    source.span(start, start + 1), "the limit is crossed here",
                    notes=("blank and comment-only lines do not count",),
                    help="split the work into several programs, or use REPEAT and PROC"))
                return True
        return False

    def expand(self, source: SourceFile, active: tuple[str, ...] = (),
               include: Span | None = None) -> list | None:
        if self.too_many_lines(source):
            return None
        module, found = self.parse(source)
        if found and include is not None:
            found = _first_only(found, source.name)
        self.diagnostics.extend(found)
        if module is None:
            return None
        body: list[ast.Statement] = []
        active = active + (source.name,)
        for statement in module.body:
            if isinstance(statement, ast.Include):
                body.extend(self.include(statement, source, active))
            else:
                body.append(statement)
        return body

    def include(self, statement: ast.Include, source: SourceFile, active: tuple[str, ...]) -> list:
        directory = os.path.dirname(source.name)
        path = os.path.normpath(os.path.join(directory, statement.path)) if statement.path else ""
        span = statement.path_span
        if not statement.path:
            self.diagnostics.append(error("E015", "INCLUDE needs a file name", span, "empty"))
            return []
        if path in active:
            chain = " -> ".join(list(active[active.index(path):]) + [path])
            self.diagnostics.append(error("E015", f"include cycle: {chain}", span,
                                          "includes a file that is including this one",
                                          help="remove this INCLUDE"))
            return []
        if path in self.first_include:
            self.diagnostics.append(error(
                "E015", f"`{statement.path}` is included twice", span, "second INCLUDE",
                secondary=(Label(self.first_include[path], "first included here"),),
                help="remove this INCLUDE; one is enough to define its positions and procedures"))
            return []
        if len(active) > MAX_INCLUDE_DEPTH:
            self.diagnostics.append(error("E016", f"INCLUDEs nested more than "
                                                  f"{MAX_INCLUDE_DEPTH} deep", span, "too deep"))
            return []
        self.first_include[path] = span
        try:
            data = self.loader(path)
        except OutsideIncludePath:
            roots = getattr(self.loader, "roots", ())
            self.diagnostics.append(error(
                "E015", f"cannot include `{statement.path}`: it is outside the script's folder",
                span, "outside the allowed folders",
                notes=("INCLUDE reads files inside the including script's folder tree only"
                       + (f" (allowed: {', '.join(roots)})" if roots else ""),),
                help=f"to allow it, run with --include-path {os.path.dirname(path) or '.'}"))
            return []
        except IncludesRefused as exc:  # no file was looked for, so no path to blame
            self.diagnostics.append(error(
                "E015", f"cannot include `{statement.path}`: {exc.strerror}", span,
                "no file is read here",
                help="send it with `robolang send`, which resolves INCLUDEs on your side"))
            return []
        except OSError as exc:
            reason = "file not found" if isinstance(exc, FileNotFoundError) else \
                (exc.strerror or type(exc).__name__)
            self.diagnostics.append(error("E015", f"cannot include `{statement.path}`: {reason}",
                                          span, "not found" if isinstance(exc, FileNotFoundError)
                                          else "cannot be read",
                                          notes=(f"looked for {path}",),
                                          help="paths are relative to the including file"))
            return []
        text, problem = decode(data)
        if text is None:
            self.diagnostics.append(error("E002", f"included file `{statement.path}` {problem}",
                                          span, "not a robolang script"))
            return []
        included = SourceFile.from_text(path, text)
        self.sources[path] = included
        return self.expand(included, active, span) or []


def _first_only(found: list[Diagnostic], name: str) -> list[Diagnostic]:
    """The first syntax error of an INCLUDEd file only: a file that is not a robolang script
    (INCLUDE "/etc/passwd") shows one of its lines, not a page of them."""
    if len(found) <= 1:
        return found
    return [replace(found[0], notes=found[0].notes + (
        ("more syntax errors" if len(found) >= MAX_SYNTAX_ERRORS else
         f"{len(found) - 1} more syntax error(s)") + " in this included file are not shown; "
        f"check it on its own: robolang check {name}",))]


def in_source_order(diagnostics, sources: dict[str, SourceFile]) -> tuple[Diagnostic, ...]:
    """Diagnostics by file (in reading order) and position, as a user reads them."""
    order = {name: i for i, name in enumerate(sources)}
    return tuple(sorted(diagnostics, key=lambda d: (order.get(d.primary.span.file, len(order)),
                                                    d.primary.span.start)))


def internal_error(exc: Exception, filename: str, sources: dict[str, SourceFile],
                   before: tuple[Diagnostic, ...] = ()) -> CompileResult:
    """A bug of ours as an E999 diagnostic (exit code 2), never a traceback."""
    source = sources.get(filename)
    if source is None:
        source = SourceFile.from_text(filename, "")
        sources[filename] = source
    where = traceback.extract_tb(exc.__traceback__)[-1] if exc.__traceback__ else None
    note = f"raised at {os.path.basename(where.filename)}:{where.lineno}" if where else ""
    diagnostic = error("E999", f"internal error (this is a bug in robolang): "
                               f"{type(exc).__name__}: {exc}", source.span(0, 0), "",
                       notes=(note,) if note else (),
                       help="please report it with the script that triggered it")
    return CompileResult(None, before + (diagnostic,), sources)
