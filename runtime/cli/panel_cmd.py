"""`robolang panel`: the operator's web page onto the controller (docs in README, "Panel").

The panel is a client of the controller like `robolang watch`: it runs until interrupted, and
neither closing the browser nor stopping the panel stops a program. Exit codes: 0 after an
interrupt, 2 for usage errors (bad address, port in use).
"""

from __future__ import annotations

import sys

from .common import EXIT_OK, EXIT_USAGE, robot_or_report

PANEL_TOKEN_ENV = "ROBOLANG_PANEL_TOKEN"


def register(subparsers) -> None:
    panel = subparsers.add_parser(
        "panel", help="serve the operator panel (a web page) for a controller",
        description="Serve one web page that shows the controller live (arm in 3D, joints, "
                    "tool pose, expected-vs-actual plots, program line) and sends it commands. "
                    "The panel is just another client: closing the page or stopping the panel "
                    "never stops a program.")
    panel.add_argument("--controller", metavar="HOST:PORT", default="127.0.0.1:7421",
                       help="the controller to follow (default %(default)s)")
    panel.add_argument("--http", type=int, default=8421, metavar="PORT",
                       help="web port (default %(default)s; 0 picks a free one)")
    panel.add_argument("--listen", default="127.0.0.1", metavar="ADDR",
                       help="web address to bind (default loopback only: %(default)s; beyond "
                            "loopback a panel token is required)")
    panel.add_argument("--token-file", metavar="FILE", default=None,
                       help="the controller's token, for the commands that move the arm "
                            "(first line of FILE; default $ROBOLANG_CONTROLLER_TOKEN if set; "
                            "without one a controller that wants a token is shown read-only)")
    panel.add_argument("--panel-token-file", metavar="FILE", default=None,
                       help=f"a token the page's users must give (first line of FILE, or "
                            f"${PANEL_TOKEN_ENV}); required with --listen beyond loopback")
    panel.set_defaults(func=panel_handler)


def panel_handler(args) -> int:
    import socket

    try:
        from runtime.panel.link import parse_address

        controller = parse_address(args.controller)
    except ValueError as exc:
        print(f"robolang: error: --controller: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if not 0 <= args.http <= 65535:
        print(f"robolang: error: --http must be 0..65535, not {args.http}", file=sys.stderr)
        return EXIT_USAGE
    from .controller_cmd import TOKEN_ENV, read_token
    from runtime.panel.guard import Guard, is_loopback

    try:
        token = read_token(args.token_file, TOKEN_ENV)
        panel_token = read_token(args.panel_token_file, PANEL_TOKEN_ENV)
    except (OSError, ValueError) as exc:
        print(f"robolang: error: cannot read the token: {getattr(exc, 'strerror', None) or exc}",
              file=sys.stderr)
        return EXIT_USAGE
    local = is_loopback(args.listen)
    if not local and panel_token is None:
        print(f"robolang: error: --listen {args.listen} lets other machines open the panel, "
              f"which can move the arm: give a panel token (--panel-token-file FILE or "
              f"${PANEL_TOKEN_ENV})", file=sys.stderr)
        return EXIT_USAGE
    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    try:
        sock = socket.create_server((args.listen, args.http))
    except OSError as exc:
        print(f"robolang: error: cannot serve on {args.listen}:{args.http}: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USAGE
    host, port = sock.getsockname()[:2]
    from runtime.panel.app import serve

    def ready() -> None:
        if not local:
            print(f"robolang panel: warning: serving on {host}, reachable from other machines; "
                  f"open it as http://HOST:{port}/?token=... (the panel token travels in clear "
                  f"text: use a trusted network or an encrypting tunnel)", file=sys.stderr,
                  flush=True)
        print(f"robolang panel on http://{host}:{port}/ (controller {controller})", flush=True)

    def guard(app):
        return Guard(app, panel_token, loopback_only=local)

    try:
        serve(robot, controller, sock, on_ready=ready, token=token, guard=guard)
    except KeyboardInterrupt:
        pass
    print("robolang panel: stopped (programs on the controller go on)", flush=True)
    return EXIT_OK
