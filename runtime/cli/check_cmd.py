"""`robolang check` and `robolang compile`: the front end on the command line.

Exit codes: 0 clean (warnings allowed), 1 problems in a script (or warnings with --strict),
2 usage or internal errors (a bad robot file, an E999). Only argparse/sys are imported at
module level so that `robolang --help` stays fast; the language is loaded by the handlers.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from typing import TYPE_CHECKING, Iterator

from .common import (EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, exit_code, include_option, robot_or_report,
                     use_color)

if TYPE_CHECKING:
    from lang.diagnostics import Diagnostic


def register(subparsers) -> None:
    """Add the `check` and `compile` subcommands to an argparse subparsers object."""
    check = subparsers.add_parser(
        "check", help="check scripts without running them",
        description="Parse, resolve and check robolang scripts (syntax, names, units, reach, "
                    "joint limits, arcs, and every MOVES/MOVEC path: reachability, branch jumps, "
                    "speed) and report every problem found. Nothing is simulated.")
    check.add_argument("files", nargs="+", metavar="FILE", help="robolang scripts (.robot)")
    _format_option(check)
    check.add_argument("--strict", action="store_true", help="treat warnings as problems (exit 1)")
    include_option(check)
    check.set_defaults(func=check_handler)

    compile_ = subparsers.add_parser(
        "compile", help="compile a script to its IR",
        description="Compile and check a robolang script (as `check` does) and print its "
                    "intermediate representation; a script with errors prints none (exit 1).")
    compile_.add_argument("file", metavar="FILE", help="robolang script (.robot)")
    compile_.add_argument("--emit", choices=("ir", "source"), default="ir",
                          help="ir: the IR as JSON (default): `code`, the program with its "
                               "control flow (constants folded), and `instructions`, the moves "
                               "and settings it executes (inputs OFF, WAITs met); source: the "
                               "executed trace as a flat script")
    compile_.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout (`-`: stdout)")
    _format_option(compile_)
    include_option(compile_)
    compile_.set_defaults(func=compile_handler)


def _format_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", choices=("human", "concise", "json"), default="human",
                        help="how to print diagnostics (default: human)")


@contextlib.contextmanager
def collect_young_only() -> Iterator[None]:
    """This process's cyclic garbage collector set for one batch check, which allocates millions
    of small objects (AST, IR, steps, diagnostics) that all live until it ends and make no
    cycles worth collecting: a full collection rescans them all, again and again as they grow
    (an eighth to a sixth of a 10,000-line check's CPU time). What is loaded so far is frozen
    (never scanned again) and only young objects are collected, rarely, so short-lived cycles
    are still reclaimed. Restored on leaving: the CLI's handlers also run inside other
    processes (the tests, scripts calling runtime.cli.main), whose cycles must be collected."""
    import gc

    thresholds = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(YOUNG_THRESHOLD, 20, 1000)  # a full collection after 1000 middle ones: never
    try:
        yield
    finally:
        gc.set_threshold(*thresholds)
        gc.unfreeze()


#: Allocations between two young collections (Python's default is 700).
YOUNG_THRESHOLD = 50_000


def check_handler(args) -> int:
    with collect_young_only():
        return _check(args)


def _check(args) -> int:
    from lang.render import render, summary_line
    from runtime.motion.check import check_file

    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    diagnostics: list[Diagnostic] = []
    sources: dict = {}
    for path in args.files:
        result = check_file(path, robot, include_path=tuple(args.include_path))
        diagnostics.extend(result.diagnostics)
        sources.update(result.sources)
    files = len(args.files)
    if args.format == "json":
        sys.stdout.write(render(diagnostics, sources, format="json", files=files))
    else:
        text = render(diagnostics, sources, format=args.format, color=use_color(sys.stdout))
        sys.stdout.write(text)
        if args.format == "human":
            sys.stdout.write(summary_line(diagnostics, files) + "\n")
    return exit_code(diagnostics, args.strict)


def compile_handler(args) -> int:
    with collect_young_only():
        return _compile(args)


def _compile(args) -> int:
    import json

    from lang.ir_json import program_to_json, program_to_source
    from lang.render import render
    from runtime.motion.check import check_file

    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    # The same checks as `check` (motion included): IR of a script with errors is not printed.
    result = check_file(args.file, robot, include_path=tuple(args.include_path)).result
    if result.diagnostics:
        stream = sys.stderr if result.program is not None else sys.stdout
        stream.write(render(result.diagnostics, result.sources, format=args.format,
                            color=use_color(stream), files=1))
    if result.program is None:
        return exit_code(result.diagnostics, strict=False) or EXIT_PROBLEMS
    if args.emit == "source":
        text = program_to_source(result.program)
    else:
        from lang.code import code_to_json

        document = program_to_json(result.program)
        document["code"] = code_to_json(result.code)  # the program with its control flow
        text = json.dumps(document, indent=1) + "\n"
    if args.output:
        from runtime.atomic import open_output

        try:
            with open_output(args.output, binary=False) as handle:
                handle.write(text)
        except OSError as exc:
            print(f"error: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
            return EXIT_USAGE
    else:
        sys.stdout.write(text)
    return EXIT_OK

