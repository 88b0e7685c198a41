"""`robolang io`: the controller's digital inputs and outputs (docs/io.md).

`robolang io set IN[3] ON` sets an input as a sensor would (the `set_input` message); `robolang
io show` prints every input and output that is ON and the WAIT holding the arm, if any. The
signal is checked here first (IN[1]..IN[16], ON or OFF), so a typo gets a clear usage error
(exit 2) before anything is sent; the controller checks it again at its protocol boundary.
"""

from __future__ import annotations

import re
import sys

from .common import EXIT_OK, EXIT_USAGE
from .controller_cmd import address_options, run_client

_SIGNAL = re.compile(r"^\s*(?:(IN|OUT)\s*\[\s*([0-9]+)\s*\]|([0-9]+))\s*$", re.IGNORECASE)
_VALUES = {"on": True, "off": False, "1": True, "0": False, "true": True, "false": False}


def register(subparsers) -> None:
    io = subparsers.add_parser(
        "io", help="the controller's digital inputs and outputs",
        description="Set a digital input of the controller as a sensor would, or show the "
                    "inputs, the outputs and the WAIT holding the arm (docs/io.md).")
    commands = io.add_subparsers(dest="io_command", metavar="ACTION",
                                 help="set (an input) or show (inputs, outputs, the WAIT)")
    set_ = commands.add_parser("set", help="set an input: robolang io set IN[3] ON",
                               description="Set a digital input (IN[1] to IN[16]) ON or OFF.")
    set_.add_argument("signal", metavar="IN[n]", help="the input, as IN[3] (or just 3)")
    set_.add_argument("value", metavar="ON|OFF", help="ON or OFF")
    address_options(set_)
    set_.add_argument("--json", action="store_true", help="print the reply as JSON")
    set_.set_defaults(func=set_handler)
    show = commands.add_parser("show", help="the inputs and outputs that are ON, and any WAIT",
                               description="Print the inputs and outputs that are ON and the "
                                           "WAIT holding the arm, if any.")
    address_options(show)
    show.add_argument("--json", action="store_true", help="print the controller's io as JSON")
    show.set_defaults(func=show_handler)
    io.set_defaults(func=lambda args: _usage(io))


def _usage(parser) -> int:
    parser.print_help(sys.stderr)
    return EXIT_USAGE


def parse_signal(signal: str, value: str) -> tuple[int, bool] | str:
    """(channel, on) for `IN[3]` `ON`, or the message saying what is wrong."""
    from runtime.interpreter.inputs import CHANNELS

    match = _SIGNAL.match(signal)
    if match is None:
        return f"`{signal}` is not an input: write it as IN[3]"
    if match.group(1) and match.group(1).upper() == "OUT":
        return (f"`{signal}` is an output: only a program sets outputs (SET OUT[n] ON); a "
                "client sets inputs, as IN[n]")
    channel = int(match.group(2) or match.group(3))
    if channel not in CHANNELS:
        return f"IN[{channel}] does not exist: the inputs are IN[1] to IN[{CHANNELS.stop - 1}]"
    on = _VALUES.get(value.strip().lower())
    if on is None:
        return f"`{value}` is not ON or OFF"
    return channel, on


def set_handler(args) -> int:
    parsed = parse_signal(args.signal, args.value)
    if isinstance(parsed, str):
        print(f"robolang: error: {parsed}", file=sys.stderr)
        return EXIT_USAGE
    channel, on = parsed

    def body(client) -> int:
        reply = client.request("set_input", channel=channel, on=on)
        if args.json:
            import json

            reply.pop("id", None)
            print(json.dumps(reply))
            return EXIT_OK
        state = "ON" if on else "OFF"
        print(f"IN[{channel}] {state}" + ("" if reply.get("changed") else " (it already was)"))
        waiting = reply.get("waiting")
        if waiting:
            print(f"the run is waiting for IN[{waiting['channel']}] "
                  f"{'ON' if waiting['on'] else 'OFF'} (line {waiting.get('line')})")
        return EXIT_OK
    return run_client(args, body)


def show_handler(args) -> int:
    def body(client) -> int:
        io = client.request("status").get("io") or {}
        if args.json:
            import json

            print(json.dumps(io))
            return EXIT_OK
        print(render_io(io))
        return EXIT_OK
    return run_client(args, body)


def render_io(io: dict) -> str:
    """The `io` of a status reply, in words."""
    def listed(kind: str, channels) -> str:
        return ", ".join(f"{kind}[{c}]" for c in channels) if channels else "none"

    lines = [f"inputs ON:  {listed('IN', io.get('inputs_on'))}",
             f"outputs ON: {listed('OUT', io.get('outputs_on'))}"]
    waiting = io.get("waiting")
    if waiting:
        limit = waiting.get("timeout_s")
        lines.append(f"waiting for IN[{waiting['channel']}] {'ON' if waiting['on'] else 'OFF'} at "
                     f"line {waiting.get('line')} for {waiting.get('s', 0):.2f} s"
                     + (f" (timeout {limit:g} s)" if limit is not None else ""))
    else:
        lines.append("no WAIT holding the arm")
    return "\n".join(lines)
