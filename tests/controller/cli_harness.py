"""`robolang` with the controller subcommands, until the lead wires them into runtime/cli/main.py.

Run as a script (`python tests/controller/cli_harness.py controller --port 0 ...`) or call
`main([...])`. Mirrors runtime.cli.main's parser: the global --robot option, exit codes.
"""

from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))

from runtime.cli import controller_cmd  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="robolang")
    parser.add_argument("--robot", metavar="FILE", default=None)
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    controller_cmd.register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if not getattr(args, "func", None):
        return 2
    try:
        return args.func(args)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
