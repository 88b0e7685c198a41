"""What every `robolang` subcommand shares: exit codes, loading the robot, colour on or off.

One place for each, so a command cannot drift from the others (issue 12: the exit codes were
defined twice). Only `os` and `sys` at module level: `robolang --help` stays fast.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from kinematics import RobotModel

EXIT_OK = 0  # success
EXIT_PROBLEMS = 1  # problems found: diagnostics, a failed solve, a failed or refused run
EXIT_USAGE = 2  # usage error, bad robot file, unreachable controller, internal error (E999)
EXIT_INTERRUPTED = 130  # Ctrl-C (128 + SIGINT, the shell's convention)


def exit_code(diagnostics, strict: bool = False) -> int:
    """The exit code a list of diagnostics earns: E999 is ours (2), an error is the script's (1),
    and with `strict` a warning counts as a problem too."""
    if any(d.code == "E999" for d in diagnostics):
        return EXIT_USAGE
    if any(d.is_error for d in diagnostics):
        return EXIT_PROBLEMS
    if strict and any(d.severity.value == "warning" for d in diagnostics):
        return EXIT_PROBLEMS  # notes (I07x: what the checker could not follow) do not count
    return EXIT_OK


def use_color(stream) -> bool:
    """ANSI colour only on a terminal, and never when NO_COLOR is set to a non-empty value
    (https://no-color.org: an empty NO_COLOR= does not count)."""
    if os.environ.get("NO_COLOR"):  # set and not empty, as the convention says
        return False
    isatty = getattr(stream, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (OSError, ValueError):
        return False


def load_robot(args) -> RobotModel:
    """The robot of `--robot FILE` (default: the built-in arm); a bad file raises
    RobotFileError, which `main` reports as a bad robot file (exit 2)."""
    from kinematics import load_robot as load

    return load(getattr(args, "robot", None))


def robot_or_report(args) -> RobotModel | None:
    """The robot model for a command, or None after saying on stderr why the file is unusable."""
    from kinematics import RobotFileError

    try:
        return load_robot(args)
    except RobotFileError as exc:
        problem = exc.render()
    except OSError as exc:
        problem = f"error: cannot read robot file: {exc}"
    print(problem, file=sys.stderr)
    return None


def include_option(parser) -> None:
    """`--include-path DIR` (repeatable), for every command that reads a script."""
    parser.add_argument("--include-path", action="append", default=[], metavar="DIR",
                        help="also allow INCLUDE to read files under DIR (repeatable); by default "
                             "a script may include files inside its own folder tree only")


def io_option(parser) -> None:
    """`--io SCENARIO.toml`: where the program's digital inputs come from (dryrun, run)."""
    parser.add_argument("--io", metavar="SCENARIO", default=None,
                        help="I/O scenario (TOML: input timelines and rules); without one, "
                             "inputs read OFF and every WAIT is satisfied at once, and the "
                             "dry run says so")


def with_inputs(args, checked, robot):
    """`checked` run against the --io scenario (or the stated default), or None after saying
    on stderr why the scenario cannot be used. Programs without I/O are returned as they are."""
    from runtime.interpreter.inputs import NoInputs
    from runtime.interpreter.run import run_with_inputs

    inputs = NoInputs()
    if getattr(args, "io", None):
        try:
            from runtime.io_scenario import load_scenario  # branch i13io
        except ImportError:
            print("error: --io needs runtime/io_scenario.py (I/O scenarios), which this build "
                  "does not have", file=sys.stderr)
            return None
        loaded, problems = load_scenario(args.io)
        for problem in problems:
            print(problem.render() if hasattr(problem, "render") else str(problem),
                  file=sys.stderr)
        if loaded is None:
            return None
        inputs = loaded
    if checked.result.reads_inputs:
        print(f"inputs: {inputs.description}", file=sys.stderr)
    return run_with_inputs(checked, robot, inputs)
