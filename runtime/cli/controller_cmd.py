"""`robolang controller` and its clients: send, status, stop, watch, runs (and pause, resume, home).

Exit codes: 0 ok, 1 the run failed or was refused (a script with errors prints its
diagnostics), 2 usage or connection errors (a clear message, never a traceback), 130 when a
following client is interrupted (the run goes on on the controller, per its link-loss policy).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

from .common import EXIT_INTERRUPTED, EXIT_OK, EXIT_PROBLEMS, EXIT_USAGE, robot_or_report, use_color

DEFAULT_PORT = 7421
POLICY_MEANING = {"continue": "it runs on to the end",
                  "hold": "it pauses in place until a client resumes it",
                  "stop": "it comes to a controlled stop"}
ENDS = ("run_completed", "run_stopped", "run_faulted")
TOKEN_ENV = "ROBOLANG_CONTROLLER_TOKEN"
READ_TOKEN_ENV = "ROBOLANG_CONTROLLER_READ_TOKEN"
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def state_dir() -> str:
    """Where the controller's log lives by default: $XDG_STATE_HOME/robolang, else
    ~/.local/state/robolang (the XDG Base Directory specification's default for state)."""
    base = os.environ.get("XDG_STATE_HOME") or os.path.join(os.path.expanduser("~"), ".local",
                                                            "state")
    return os.path.join(base, "robolang")


def default_db() -> str:
    return os.path.join(state_dir(), "controller.db")


def register(subparsers) -> None:
    ctl = subparsers.add_parser(
        "controller", help="run the controller: owns the arm, runs submitted programs",
        description="Hold one arm (simulated) and run programs that clients submit over TCP "
                    "(docs/protocol.md). Programs are checked first and run to the end on their "
                    "own; the link-loss policy says what happens when the submitting client "
                    "goes away. Everything is logged to an SQLite file.")
    _address(ctl, client=False)
    ctl.add_argument("--db", metavar="PATH", default=None,
                     help="SQLite log of runs, events and telemetry (default: controller.db in "
                          "$XDG_STATE_HOME/robolang, or ~/.local/state/robolang; here: "
                          f"{default_db()})")
    ctl.add_argument("--time-scale", type=float, default=1.0, metavar="F",
                     help="run F times faster than real time (tests, demos; default 1)")
    ctl.add_argument("--link-loss", choices=("continue", "hold", "stop"), default="continue",
                     help="when the submitting client is lost: continue (the paper's behaviour, "
                          "default), hold (pause until resumed) or stop (controlled stop)")
    ctl.add_argument("--arm", choices=("sim", "ideal"), default="sim",
                     help="sim: the MuJoCo PID simulator (default); ideal: follows exactly")
    ctl.add_argument("--heartbeat", type=float, default=1.0, metavar="S",
                     help="clients ping every S seconds; silent for 3 S means lost (default 1)")
    ctl.add_argument("--token-file", metavar="FILE", default=None,
                     help=f"a secret (first line of FILE, or ${TOKEN_ENV}) that clients must "
                          "give before any command that moves or stops the arm; required "
                          "with a --host beyond loopback")
    ctl.add_argument("--read-token-file", metavar="FILE", default=None,
                     help=f"a second secret (or ${READ_TOKEN_ENV}) for telemetry and history "
                          "only (default: those need no token)")
    ctl.add_argument("--max-connections", type=int, default=2048, metavar="N",
                     help="clients served at once (default %(default)s)")
    ctl.add_argument("--no-realtime", action="store_true",
                     help="leave the control loop in the normal scheduling class (by default, "
                          "at time scale 1 or slower, it asks for SCHED_FIFO where permitted)")
    ctl.add_argument("--no-affinity", action="store_true",
                     help="let the control loop's thread run on any core (by default, at 1 x or "
                          "slower on 2 or more cores, it keeps one core and the rest of the "
                          "controller the others)")
    ctl.set_defaults(func=controller_handler)

    send = subparsers.add_parser("send", help="submit a script to the controller",
                                 description="Submit a script; the controller checks it and "
                                             "runs it. With --follow, print its progress and "
                                             "the tracking summary.")
    send.add_argument("file", metavar="FILE", help="robolang script (.robot)")
    send.add_argument("--follow", action="store_true",
                      help="follow the run to its end (the run is bound to this link)")
    send.add_argument("--home", action="store_true",
                      help="move the arm home first if it is elsewhere")
    _address(send)
    send.set_defaults(func=send_handler)

    for name, help_text, func in (
            ("status", "the controller's state", status_handler),
            ("stop", "stop the running program under control", stop_handler),
            ("pause", "pause the running program (decelerate and hold)", simple_handler),
            ("resume", "resume a paused program", simple_handler),
            ("home", "move the arm home", simple_handler)):
        sub = subparsers.add_parser(name, help=help_text, description=help_text[0].upper()
                                    + help_text[1:] + ".")
        _address(sub)
        sub.add_argument("--json", action="store_true", help="print the reply as JSON")
        sub.set_defaults(func=func, request=name)

    watch = subparsers.add_parser("watch", help="live telemetry and events",
                                  description="Print the controller's telemetry and events.")
    _address(watch)
    watch.add_argument("--from", dest="from_seq", type=int, default=None, metavar="SEQ",
                       help="start from sequence number SEQ in the log (default: live)")
    watch.add_argument("--every", type=int, default=None, metavar="N",
                       help="every N-th telemetry sample (default: about 10 per second)")
    watch.add_argument("--until-done", action="store_true", help="exit when a run ends")
    watch.add_argument("--json", action="store_true", help="print the raw messages")
    watch.set_defaults(func=watch_handler)

    runs = subparsers.add_parser("runs", help="the controller's run history",
                                 description="List past runs, or show one with --run.")
    _address(runs)
    runs.add_argument("--limit", type=int, default=20, metavar="N",
                      help="how many of the latest runs (default 20)")
    runs.add_argument("--run", type=int, default=None, metavar="ID", help="one run in full")
    runs.add_argument("--json", action="store_true", help="print JSON")
    runs.set_defaults(func=runs_handler)


def _address(parser: argparse.ArgumentParser, client: bool = True) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="controller address (default %(default)s)")
    parser.add_argument("--port", type=int, default=DEFAULT_PORT,
                        help="controller port (default %(default)s)")
    if client:
        parser.add_argument("--token-file", metavar="FILE", default=None,
                            help=f"the controller's token (first line of FILE; default "
                                 f"${TOKEN_ENV} if set)")


def address_options(parser: argparse.ArgumentParser) -> None:
    """--host, --port and --token-file, for another command that talks to the controller."""
    _address(parser)


def run_client(args, body) -> int:
    """Connect, run `body(client)`, turn link and request errors into exit codes (io_cmd)."""
    return _run_client(args, body)


def read_token(path: str | None, env: str) -> str | None:
    """A token from the first line of `path`, else from the environment variable `env`."""
    if path is not None:
        with open(path, encoding="utf-8") as handle:
            token = handle.readline().strip()
        if not token:
            raise ValueError(f"{path} holds no token")
        return token
    return os.environ.get(env) or None


def _error(message: str) -> None:
    print(f"robolang: error: {message}", file=sys.stderr)


# -- the controller -----------------------------------------------------------------------


def controller_handler(args) -> int:
    import signal
    import threading

    from runtime.controller.app import Controller, Options
    from runtime.controller.arm import ArmUnavailable

    robot = robot_or_report(args)
    if robot is None:
        return EXIT_USAGE
    import math
    import sqlite3

    if not all(math.isfinite(v) and v > 0 for v in (args.time_scale, args.heartbeat)):
        _error("--time-scale and --heartbeat must be positive finite numbers")
        return EXIT_USAGE
    if not 0 <= args.port <= 65535:
        _error(f"--port must be 0..65535, not {args.port}")
        return EXIT_USAGE
    if args.max_connections < 1:
        _error("--max-connections must be at least 1")
        return EXIT_USAGE
    try:
        token = read_token(args.token_file, TOKEN_ENV)
        read_only = read_token(args.read_token_file, READ_TOKEN_ENV)
    except (OSError, ValueError) as exc:
        _error(f"cannot read the token: {getattr(exc, 'strerror', None) or exc}")
        return EXIT_USAGE
    if args.host not in LOOPBACK:
        if token is None:
            _error(f"--host {args.host} lets other machines connect: give a token "
                   f"(--token-file FILE or ${TOKEN_ENV}) so only its holders can move the arm")
            return EXIT_USAGE
        print(f"robolang controller: warning: listening on {args.host}, beyond loopback: anyone "
              "who can reach this port can watch; commands that move the arm need the token",
              file=sys.stderr, flush=True)
    db = args.db or default_db()
    if args.db is None:
        os.makedirs(state_dir(), mode=0o700, exist_ok=True)
    _raise_file_limit(args.max_connections)
    options = Options(args.host, args.port, db, args.time_scale, args.link_loss, args.arm,
                      args.heartbeat, token=token, read_token=read_only,
                      max_connections=args.max_connections, realtime=not args.no_realtime,
                      affinity=not args.no_affinity)
    sys.setswitchinterval(0.001)  # the loop gets the GIL back within 1 ms, not 5
    try:
        controller = Controller(robot, options)
    except ArmUnavailable as exc:
        _error(str(exc))
        return EXIT_USAGE
    except (OSError, sqlite3.Error) as exc:
        _error(f"cannot listen on {args.host}:{args.port} or open {db}: "
               f"{getattr(exc, 'strerror', None) or exc}")
        return EXIT_USAGE
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    controller.start()
    controller.scheduling.adopt(threading.main_thread())  # it takes the interpreter lock too
    import gc
    gc.freeze()  # the imported world is never scanned again: shorter collector pauses
    host, port = controller.address
    print(f"robolang controller listening on {host}:{port} (arm {args.arm}, link loss "
          f"{args.link_loss}, time scale {args.time_scale:g}, log {db})", flush=True)
    try:
        while not done.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    controller.close()
    print("robolang controller: stopped", flush=True)
    return EXIT_OK


def _raise_file_limit(connections: int) -> None:
    """Room for `connections` sockets: raise the soft descriptor limit towards the hard one."""
    try:
        import resource
    except ImportError:
        return
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    want = connections + 64
    if soft != resource.RLIM_INFINITY and soft < want:
        top = want if hard == resource.RLIM_INFINITY else min(want, hard)
        try:
            resource.setrlimit(resource.RLIMIT_NOFILE, (top, hard))
        except (ValueError, OSError):
            pass


# -- clients ------------------------------------------------------------------------------


def _connect(args, name: str):
    from runtime.controller.client import Client, LinkError

    try:
        token = read_token(args.token_file, TOKEN_ENV)
    except (OSError, ValueError) as exc:
        raise LinkError(f"cannot read the token: {getattr(exc, 'strerror', None) or exc}") \
            from None
    return Client(args.host, args.port, name=name, token=token)


def _run_client(args, body) -> int:
    """Connect, run `body(client)`, map link errors to exit 2 with a clear message."""
    from runtime.controller.client import LinkError, RequestFailed

    client = None
    try:
        client = _connect(args, f"robolang {args.command}")
        return body(client)
    except LinkError as exc:
        _error(str(exc))
        return EXIT_USAGE
    except RequestFailed as exc:
        _error(f"{exc} ({exc.code})")
        return EXIT_PROBLEMS
    finally:
        if client is not None:
            client.close()


def send_handler(args) -> int:
    try:
        with open(args.file, encoding="utf-8") as handle:
            source = handle.read()
    except (OSError, UnicodeDecodeError) as exc:
        _error(f"cannot read {args.file}: {getattr(exc, 'strerror', None) or exc}")
        return EXIT_USAGE
    fields: dict = {"source": source, "filename": args.file}
    texts = {(args.file, i + 1): text for i, text in enumerate(source.split("\n"))}
    if _has_include(source):
        # the controller reads no files for a client: resolve the INCLUDEs here, where the
        # files are, and send one program with its file table (runtime.controller.bundle)
        from lang.render import render
        from runtime.controller.bundle import flatten

        bundle, result = flatten(args.file)
        if bundle is None:
            sys.stdout.write(render(result.diagnostics, result.sources, format="human",
                                    color=use_color(sys.stdout)))
            print("refused: the INCLUDEd files have errors; not sent")
            return EXIT_PROBLEMS
        fields = {"source": bundle.source, "filename": args.file, "files": list(bundle.files),
                  "lines": [list(r) for r in bundle.lines]}
        texts = bundle.texts
    return _run_client(args, lambda client: _send(client, args, fields, texts))


def _has_include(source: str) -> bool:
    import re

    return re.search(r"(?im)^[ \t]*include\b", source) is not None


def _send(client, args, fields: dict, texts: dict) -> int:
    from runtime.controller.client import LinkError, RequestFailed

    policy = client.hello.get("policy", "continue")
    try:
        started = client.request("submit", timeout=90.0, bind=args.follow, home_first=args.home,
                                 **fields)
    except RequestFailed as exc:
        if exc.code == "check_failed":
            sys.stdout.write(exc.error.get("text", ""))
            print(f"refused: {exc.error.get('message')}")
        else:
            _error(f"run refused: {exc} ({exc.code})")
        return EXIT_PROBLEMS
    if started.get("text"):
        sys.stderr.write(started["text"])
    run_id = started["run_id"]
    print(f"run {run_id} started: {args.file}, {started['planned_s']:.2f} s planned, "
          f"{started['samples']:,} setpoints", flush=True)
    if not args.follow:
        return EXIT_OK
    try:
        client.request("subscribe", from_seq=started["seq"])
        return _follow(client, run_id, texts, args.file)
    except LinkError as exc:
        _error(f"{exc}; run {run_id} goes on on the controller (link-loss policy {policy}: "
               f"{POLICY_MEANING.get(policy, '')})")
        return EXIT_USAGE
    except KeyboardInterrupt:
        print(f"\nrobolang: detached; run {run_id} goes on on the controller (link-loss policy "
              f"{policy}: {POLICY_MEANING.get(policy, '')})", file=sys.stderr)
        return EXIT_INTERRUPTED


def _follow(client, run_id: int, texts: dict, main: str) -> int:
    current = None
    while True:
        event = client.next_event(timeout=1.0)
        if event is None or event.get("run") != run_id:
            continue
        kind = event.get("event")
        if kind == "telemetry":
            line, file = event.get("line"), event.get("file") or main
            if line is not None and (file, line) != current:
                current = (file, line)
                text = texts.get((file, line), "").strip()
                where = f"line {line:>3}" if file == main else f"{file}:{line}"
                print(f"  t={event.get('tau', 0):7.2f} s  {where}  {text}", flush=True)
        elif kind in ENDS:
            verb = kind.removeprefix("run_")
            print(f"run {run_id} {verb} after {event.get('duration_s', 0):.2f} s "
                  f"(planned {event.get('planned_s', 0):.2f} s, {event.get('samples', 0):,} "
                  f"samples)" + (f": {event['reason']}" if event.get("reason") else ""))
            print(tracking_line(event), flush=True)
            return EXIT_OK if kind == "run_completed" else EXIT_PROBLEMS
        elif kind == "wait_ended":
            print(f"  WAIT IN[{event.get('channel')}] {'ON' if event.get('on') else 'OFF'}: "
                  f"{event.get('outcome')} after {event.get('waited_s', 0):.2f} s", flush=True)
        elif kind == "decision":  # docs/io.md: a question came out otherwise than planned
            ahead = " (the rest was planned while it waited)" if event.get("planned_ahead") else ""
            idle = "; waiting for an input to change" if event.get("waits_for_input") else ""
            print(f"  decided live: {event.get('what')}{ahead}{idle}", flush=True)
        elif kind == "replanned":
            print(f"  rest re-planned: {event.get('rest_s', 0):.2f} s of it (the arm held "
                  f"{event.get('latency_s', 0) * 1e3:.0f} ms)", flush=True)
        elif kind in ("run_pausing", "run_paused", "run_resumed", "run_stopping",
                      "policy_applied"):
            detail = event.get("reason") or event.get("policy") or ""
            print(f"  {kind.removeprefix('run_').replace('_', ' ')}"
                  + (f" ({detail})" if detail else ""), flush=True)


def tracking_line(event: dict) -> str:
    """A finished run's tracking, in the command line's units (mm, deg) like `robolang run`."""
    import math

    return (f"tracking: max tool-tip error {event.get('max_tip_error_mm', 0):.3f} mm, "
            f"max joint error {math.degrees(event.get('max_joint_error_rad', 0)):.3f} deg "
            "(setpoint vs actual)")


def status_handler(args) -> int:
    def body(client) -> int:
        status = client.request("status")
        status.pop("id", None)
        status.pop("ok", None)
        if args.json:
            import json
            print(json.dumps(status, indent=1))
            return EXIT_OK
        run = status.get("run")
        print(f"state {status['state']}, arm {status['arm']}, link-loss policy "
              f"{status['policy']}, time scale {status['time_scale']:g}, t = {status['t']:.2f} s")
        if run:
            print(f"run {run['id']} ({run['kind']}): {run['tau']:.2f} of {run['planned_s']:.2f} s, "
                  f"line {status.get('line')}, speed {run['rate'] * 100:.0f} %")
        elif status.get("last_run"):
            last = status["last_run"]
            print(f"last run {last['run']}: {last['status']} after {last['duration_s']:.2f} s, "
                  f"max tool-tip error {last['max_tip_error_mm']:.3f} mm")
        io = status.get("io") or {}
        if io.get("inputs_on") or io.get("outputs_on") or io.get("waiting"):
            from .io_cmd import render_io

            print(render_io(io).replace("\n", "; "))
        loop = status["loop"]
        print(f"clients {len(status['clients'])}, next seq {status['next_seq']}, loop late "
              f"p99 {loop['late_ms_p99']:.2f} ms (max {loop['late_ms_max']:.2f}), log backlog "
              f"{status['log']['backlog']}")
        return EXIT_OK
    return _run_client(args, body)


def simple_handler(args) -> int:
    # a one-shot command's link closes as soon as it is answered: it must not become the run's
    # bound link, or the link-loss policy (hold, stop) would fire at once
    fields = {"bind": False} if args.request in ("resume", "home") else {}

    def body(client) -> int:
        reply = client.request(args.request, **fields)
        if args.json:
            import json
            print(json.dumps(reply))
        else:
            run = reply.get("run_id")
            print(f"{args.request}: run {run}, state {reply.get('state', 'running')}"
                  if run is not None else f"{args.request}: nothing to do (state "
                  f"{reply.get('state')})")
        return EXIT_OK
    return _run_client(args, body)


def stop_handler(args) -> int:
    def body(client) -> int:
        client.request("subscribe", telemetry=False)
        reply = client.request("stop")
        run = reply.get("run_id")
        if run is None:
            print(f"nothing running (state {reply.get('state')})")
            return EXIT_OK
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline:
            event = client.next_event(timeout=1.0)
            if event and event.get("run") == run and event.get("event") in ENDS:
                verb = event["event"].removeprefix("run_")
                print(f"run {run} {verb} at t = {event.get('t', 0):.2f} s, holding position")
                return EXIT_OK
        _error(f"run {run} did not come to rest within 60 s")
        return EXIT_PROBLEMS
    return _run_client(args, body)


def watch_handler(args) -> int:
    import json

    if args.every is not None and args.every < 1:
        _error(f"--every must be at least 1, not {args.every}")
        return EXIT_USAGE
    if args.from_seq is not None and args.from_seq < 0:
        _error(f"--from must be 0 or more, not {args.from_seq}")
        return EXIT_USAGE

    def body(client) -> int:
        every = args.every
        if every is None:
            rate = client.hello.get("time_scale", 1) / client.hello.get("period_s", 0.01)
            every = max(1, round(rate / 10))
        client.request("subscribe", from_seq=args.from_seq, every=every)
        try:
            while True:
                event = client.next_event(timeout=1.0)
                if event is None:
                    continue
                if args.json:
                    print(json.dumps(event), flush=True)
                elif event.get("event") == "telemetry":
                    q = " ".join(f"{v * 57.29577951308232:7.2f}" for v in event["q"])
                    tip = " ".join(f"{v:7.1f}" for v in event["tip_mm"])
                    print(f"{event['seq']:>8} t={event['t']:9.2f} {event['state']:<8} "
                          f"run={event['run'] or '-':<4} line={event['line'] or '-':<4} "
                          f"q[deg]={q}  tip[mm]={tip}  err={event['tip_error_mm']:.3f}",
                          flush=True)
                else:
                    extra = {k: v for k, v in event.items() if k not in ("event", "seq", "wall")}
                    print(f"{event.get('seq', ''):>8} {event['event']} {json.dumps(extra)}",
                          flush=True)
                if args.until_done and event.get("event") in ENDS:
                    return EXIT_OK
        except KeyboardInterrupt:
            return EXIT_OK
    return _run_client(args, body)


def runs_handler(args) -> int:
    import json

    def body(client) -> int:
        if args.run is not None:
            run = client.request("runs", run_id=args.run)["run"]
            if args.json:
                print(json.dumps(run, indent=1))
                return EXIT_OK
            for key, value in run.items():
                if key not in ("source", "diagnostics") and value is not None:
                    print(f"{key:>20}: {_human(key, value)}")
            if run.get("source"):
                print("source:\n" + run["source"])
            return EXIT_OK
        runs = client.request("runs", limit=args.limit)["runs"]
        if args.json:
            print(json.dumps(runs, indent=1))
            return EXIT_OK
        print(f"{'id':>5}  {'kind':<8} {'status':<12} {'submitted':<19} {'duration':>9} "
              f"{'max err mm':>10}  file")
        for run in runs:
            when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(run["submitted"] or 0))
            duration = f"{run['duration_s']:.2f}" if run["duration_s"] is not None else "-"
            err = f"{run['max_tip_error_mm']:.3f}" if run["max_tip_error_mm"] is not None else "-"
            print(f"{run['id']:>5}  {run['kind']:<8} {run['status']:<12} {when:<19} "
                  f"{duration:>9} {err:>10}  {run['filename'] or ''}")
        return EXIT_OK
    return _run_client(args, body)


def _human(key: str, value) -> str:
    """A run field as a person reads it: Unix times as local date and time."""
    if key in ("submitted", "started", "ended") and isinstance(value, (int, float)):
        return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(value)) + \
            f".{int(value * 1000) % 1000:03d}"
    return str(value)
