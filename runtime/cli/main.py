"""The `robolang` command: turns the phases' data into output and exit codes.

Exit codes (defined once, in runtime.cli.common): 0 success, 1 problems found (diagnostics, failed
solve, failed run), 2 usage error, bad robot file or internal error, 130 interrupted. Subcommand
modules import their heavy dependencies inside their handlers so that `robolang check` starts
fast.
"""

from __future__ import annotations

import argparse
import sys

from . import (check_cmd, controller_cmd, dryrun_cmd, fmt_cmd, io_cmd, kin_cmd, lsp_cmd,
               panel_cmd, run_cmd)
from .common import EXIT_INTERRUPTED, EXIT_OK, EXIT_USAGE

SUBCOMMAND_MODULES = (check_cmd, dryrun_cmd, run_cmd, controller_cmd, io_cmd, kin_cmd, fmt_cmd,
                      lsp_cmd, panel_cmd)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robolang",
        description="Check, dry-run and simulate .robot scripts for robot arms "
                    "(default arm: SCORBOT-ER V plus).",
        epilog="Lengths are in mm and angles in degrees on the command line and in scripts.")
    from runtime import __version__

    parser.add_argument("--version", action="version", version=f"robolang {__version__}")
    parser.add_argument("--robot", metavar="FILE", default=None,
                        help="robot description (TOML); default: the built-in SCORBOT-ER V plus")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in SUBCOMMAND_MODULES:
        module.register(subparsers)
    parser.set_defaults(subcommand_parsers=subparsers.choices)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; `argv` None means this process is robolang's own (the console script),
    which its batch commands tune (runtime.cli.process)."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra:  # a wrong flag of a subcommand: that subcommand's usage, not the top level's
        sub = args.subcommand_parsers.get(args.command) if args.command else None
        (sub or parser).error(f"unrecognized arguments: {' '.join(extra)}")
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    if argv is None:  # before numpy is imported
        from .process import tune_for

        tune_for(args.command)
    from kinematics.robot_file import RobotFileError

    try:
        return args.func(args)
    except RobotFileError as exc:
        print(f"robolang: error: bad robot file\n{exc.render()}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("robolang: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except MemoryError:
        print("robolang: error: out of memory", file=sys.stderr)
        return EXIT_USAGE
    except Exception as exc:  # noqa: BLE001 - a bug of ours: say so, exit 2, no traceback
        print(f"robolang: internal error (this is a bug in robolang): {type(exc).__name__}: {exc}",
              file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
