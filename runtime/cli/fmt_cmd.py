"""`robolang fmt`: rewrite scripts in the canonical layout (lang.format), or check that they are.

Exit codes: 0 nothing to do (or files rewritten), 1 with --check when a file would change, or
when a file cannot be formatted (syntax errors, unreadable, not UTF-8), 2 on an internal error.
A file is replaced atomically and only when its text changes.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field

from .common import EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, use_color

_BOM = b"\xef\xbb\xbf"


def register(subparsers) -> None:
    fmt = subparsers.add_parser(
        "fmt", help="format scripts in the canonical layout",
        description="Rewrite robolang scripts in one canonical layout: keywords in upper case, "
                    "one space after commas, blocks indented by two spaces, comments kept. The "
                    "program's meaning never changes; files with syntax errors are left alone.")
    fmt.add_argument("files", nargs="+", metavar="FILE", help="robolang scripts (.robot)")
    fmt.add_argument("--check", action="store_true",
                     help="write nothing; exit 1 if a file would change (for CI)")
    fmt.add_argument("--diff", action="store_true", help="write nothing; print what would change")
    fmt.set_defaults(func=fmt_handler)


def fmt_handler(args) -> int:
    from lang.render import render

    would_change = changed = failed = 0
    internal = False
    for path in args.files:
        outcome = _format_file(path, write=not (args.check or args.diff), diff=args.diff)
        if outcome.diagnostics:
            failed += 1
            internal = internal or any(d.code == "E999" for d in outcome.diagnostics)
            sys.stderr.write(render(outcome.diagnostics, outcome.sources, format="human",
                                    color=use_color(sys.stderr)))
        elif outcome.changed:
            would_change += 1
            if args.check and not args.diff:
                print(f"would reformat {path}")
            elif not (args.check or args.diff):
                changed += 1
                print(f"reformatted {path}", file=sys.stderr)
    if not (args.check or args.diff):
        print(f"{changed} file{'s' * (changed != 1)} reformatted, "
              f"{len(args.files) - changed - failed} unchanged", file=sys.stderr)
    if internal:
        return EXIT_USAGE
    if failed or (args.check and would_change):
        return EXIT_PROBLEMS
    return EXIT_OK


@dataclass(frozen=True)
class _Outcome:
    """What happened to one file (diagnostics when it could not be formatted)."""

    changed: bool = False
    diagnostics: tuple = ()
    sources: dict = field(default_factory=dict)


def _format_file(path: str, *, write: bool, diff: bool) -> _Outcome:
    import difflib

    from lang.compiler import read_bytes, decode
    from lang.format import format_source
    from lang.source import SourceFile

    try:
        data = read_bytes(path)
    except OSError as exc:
        return _not_formatted(path, f"cannot read `{path}`: {exc.strerror or type(exc).__name__}",
                              "unreadable")
    text, problem = decode(data)
    if text is None:
        return _not_formatted(path, f"`{path}` {problem}", "not a robolang script",
                              help="save the file as UTF-8 text")
    result = format_source(text, path)
    if result.text is None:
        return _Outcome(diagnostics=result.diagnostics,
                        sources={path: SourceFile.from_text(path, text)})
    if result.text == text:
        return _Outcome()
    if diff:
        sys.stdout.writelines(difflib.unified_diff(
            text.splitlines(keepends=True), result.text.splitlines(keepends=True),
            fromfile=f"{path} (original)", tofile=f"{path} (formatted)"))
    if write:
        from runtime.atomic import replaced_atomically

        encoded = (_BOM if data.startswith(_BOM) else b"") + result.text.encode("utf-8")
        try:
            with replaced_atomically(path, binary=True) as handle:
                handle.write(encoded)
        except OSError as exc:
            return _not_formatted(path, f"cannot write `{path}`: {exc.strerror or exc}",
                                  "not written")
    return _Outcome(changed=True)


def _not_formatted(path: str, message: str, label: str, **extra) -> _Outcome:
    """An E002 for a file that could not be read or written (as `robolang check` reports it)."""
    from lang.diagnostics import error
    from lang.source import SourceFile

    empty = SourceFile.from_text(path, "")
    return _Outcome(diagnostics=(error("E002", message, empty.span(0, 0), label, **extra),),
                    sources={path: empty})
