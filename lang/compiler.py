"""The pipeline: read -> parse (with INCLUDEs) -> resolve -> (optionally) motion checks.

Each phase returns data; a phase runs only if the ones before it found no errors, so a typo does
not come back as ten follow-on problems. Nothing here prints, exits or lets an exception escape:
an unexpected exception becomes one E999 diagnostic that says it is a bug.
"""

from __future__ import annotations

import errno
import os
import stat
import traceback
from dataclasses import dataclass, field
from typing import Callable

from . import ast
from .diagnostics import Diagnostic, Label, error
from .ir import Program
from .parser import parse
from .resolver import resolve
from .source import SourceFile, Span

#: Reads an included file: returns its bytes (or text); raises OSError if it cannot.
Loader = Callable[[str], "bytes | str"]
#: Parses one file: parser.parse, or one with the same results (lang.incremental.ParseCache).
Parser = Callable[[SourceFile], "tuple[ast.Module | None, list[Diagnostic]]"]

MAX_INCLUDE_DEPTH = 32


@dataclass(frozen=True)
class CompileResult:
    program: Program | None
    diagnostics: tuple[Diagnostic, ...]
    sources: dict[str, SourceFile] = field(default_factory=dict)  # every file read, for rendering

    @property
    def has_errors(self) -> bool:
        return any(d.is_error for d in self.diagnostics)


def compile_source(text: str, filename: str, *, loader: Loader | None = None,
                   dof: int = 5, parser: Parser = parse) -> CompileResult:
    """Compile program text; INCLUDEs are read with `loader` (default: the file system).
    `parser` is parser.parse or one that gives the same results faster (lang.incremental)."""
    sources: dict[str, SourceFile] = {}
    try:
        return _compile(text, filename, loader or _read_bytes, dof, sources, parser)
    except Exception as exc:  # noqa: BLE001 - the pipeline must never raise
        return internal_error(exc, filename, sources)


def compile_file(path: str, *, dof: int = 5) -> CompileResult:
    """Read and compile a file (UTF-8, a BOM is allowed)."""
    sources: dict[str, SourceFile] = {}
    try:
        try:
            data = _read_bytes(path)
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
        return _compile(text, path, _read_bytes, dof, sources)
    except Exception as exc:  # noqa: BLE001
        return internal_error(exc, path, sources)


def check(result: CompileResult, robot) -> CompileResult:
    """Add the motion checks (reach, limits, arcs) of `lang.reach` to a clean compile result."""
    if result.program is None or result.has_errors:
        return result
    try:
        from .reach import check_motion  # lazy: kinematics is only needed from here on

        extra = tuple(check_motion(result.program, robot))
    except Exception as exc:  # noqa: BLE001
        name = result.program.files[0] if result.program.files else "<input>"
        return internal_error(exc, name, dict(result.sources), result.diagnostics)
    diagnostics = result.diagnostics + extra
    program = None if any(d.is_error for d in extra) else result.program
    return CompileResult(program, in_source_order(diagnostics, result.sources), result.sources)


def check_file(path: str, robot) -> CompileResult:
    return check(compile_file(path, dof=robot.dof), robot)


def check_source(text: str, filename: str, robot, *, loader: Loader | None = None) -> CompileResult:
    return check(compile_source(text, filename, loader=loader, dof=robot.dof), robot)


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


MAX_SOURCE_BYTES = 16 * 1024 * 1024  # a script larger than this is not a script


def _read_bytes(path: str) -> bytes:
    """A script's bytes: regular files only (not /dev/zero, a FIFO or a directory), size-capped."""
    with open(path, "rb") as handle:
        if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
            raise OSError(errno.EINVAL, "not a regular file")
        data = handle.read(MAX_SOURCE_BYTES + 1)
    if len(data) > MAX_SOURCE_BYTES:
        raise OSError(errno.EFBIG, f"larger than {MAX_SOURCE_BYTES // (1024 * 1024)} MiB")
    return data


def refuse_includes(path: str) -> bytes:
    """A loader for scripts from elsewhere (the controller's clients): INCLUDE reads no file."""
    raise OSError(errno.EACCES, "INCLUDE is not available here: send one self-contained script")


# --- the phases ---------------------------------------------------------------------------------


def _compile(text: str, filename: str, loader: Loader, dof: int,
             sources: dict[str, SourceFile], parser: Parser = parse) -> CompileResult:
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
    program, found = resolve(body, tuple(sources), dof=dof)
    diagnostics.extend(found)
    return CompileResult(program, in_source_order(diagnostics, sources), sources)


class _Includer:
    """Parses a file and splices in the files it INCLUDEs (once each, no cycles)."""

    def __init__(self, loader: Loader, sources: dict[str, SourceFile],
                 diagnostics: list[Diagnostic], parser: Parser = parse):
        self.parse = parser
        self.loader = loader
        self.sources = sources
        self.diagnostics = diagnostics
        self.first_include: dict[str, Span] = {}

    def expand(self, source: SourceFile, active: tuple[str, ...] = ()) -> list | None:
        module, found = self.parse(source)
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
        return self.expand(included, active) or []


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
