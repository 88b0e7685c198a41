"""`robolang lsp`: the language server over stdio (editors start it; see README).

pygls is imported only here, inside the handler, so other commands start without it.
"""

from __future__ import annotations


def register(subparsers) -> None:
    lsp = subparsers.add_parser(
        "lsp", help="run the language server (LSP over stdio) for editors",
        description="Serve the Language Server Protocol on stdin/stdout: the diagnostics of "
                    "`robolang check` as you type, hover, go to definition, references, rename, "
                    "symbols, completion, signature help, formatting and quick fixes.")
    lsp.add_argument("--stdio", action="store_true",
                     help="use stdin/stdout (the default; accepted because clients pass it)")
    lsp.add_argument("--motion-delay", type=float, default=None, metavar="S",
                     help="seconds of quiet typing before the motion check runs (default 0.4)")
    lsp.set_defaults(func=lsp_handler)


def lsp_handler(args) -> int:
    from runtime.cli.common import EXIT_OK, EXIT_USAGE, robot_or_report

    if robot_or_report(args) is None:  # a bad robot file: said on stderr, before serving
        return EXIT_USAGE
    from runtime.lsp.server import DEFAULT_MOTION_DELAY, build_server

    delay = DEFAULT_MOTION_DELAY if args.motion_delay is None else max(0.0, args.motion_delay)
    build_server(getattr(args, "robot", None), delay).start_io()
    return EXIT_OK
