"""The wire protocol: newline-delimited JSON frames, request validation, error codes.

Validation lives here, in one table, so a hostile or buggy client gets the same precise error
whatever command it garbles, and the handlers only ever see well-typed requests.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

from runtime.interpreter.inputs import CHANNELS

MAX_FRAME = 1 << 20  # bytes per frame, newline excluded; a longer frame closes the connection
MAX_SOURCE = 512 * 1024  # characters of a submitted script
PROTOCOL_VERSION = 1
MAX_ID = 200  # characters of a string request id


class ProtocolError(Exception):
    """A request that cannot be served; becomes an `ok: false` reply."""

    def __init__(self, code: str, message: str, **details: Any) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.details = details


class FrameTooLarge(Exception):
    """More than MAX_FRAME bytes without a newline: the connection is closed."""


INT64_MAX = (1 << 63) - 1  # sequence numbers and run ids are SQLite integers


@dataclass(frozen=True)
class Field:
    """One request field; integers must lie in [low, high] (checked here, at the boundary,
    so no handler ever sees a number SQLite or the log cannot hold)."""

    name: str
    types: tuple[type, ...]
    required: bool = False
    default: Any = None
    low: int | None = None
    high: int | None = None


@dataclass(frozen=True)
class Request:
    id: Any  # int, str or None: echoed in the reply
    cmd: str
    args: dict = field(default_factory=dict)


_INT = (int,)
_STR = (str,)
_BOOL = (bool,)
_LIST = (list,)

#: Commands that change the arm's state: beyond loopback they need the control token.
CONTROL_COMMANDS = frozenset({"submit", "pause", "resume", "stop", "home", "release", "set_input"})
#: Commands that only read (telemetry, history): the read token if one is set, else open.
READ_COMMANDS = frozenset({"status", "subscribe", "unsubscribe", "runs"})

COMMANDS: dict[str, tuple[Field, ...]] = {
    "hello": (Field("client", _STR, default=""),),
    "auth": (Field("token", _STR, required=True),),
    "ping": (),
    "status": (),
    "submit": (Field("source", _STR, required=True), Field("filename", _STR, default="<submitted>"),
               Field("bind", _BOOL, default=True), Field("home_first", _BOOL, default=False),
               Field("files", _LIST, default=None), Field("lines", _LIST, default=None)),
    "pause": (),
    "resume": (Field("bind", _BOOL, default=True),),
    "stop": (),
    "home": (Field("bind", _BOOL, default=True),),
    "release": (),
    # a digital input, as a sensor would set it (docs/io.md): IN[1]..IN[16]
    "set_input": (Field("channel", _INT, required=True, low=CHANNELS.start, high=CHANNELS.stop - 1),
                  Field("on", _BOOL, required=True)),
    "subscribe": (Field("from_seq", _INT, default=None, low=0, high=INT64_MAX),
                  Field("telemetry", _BOOL, default=True),
                  Field("every", _INT, default=1, low=1, high=1_000_000)),
    "unsubscribe": (),
    "runs": (Field("limit", _INT, default=20, low=0, high=INT64_MAX),
             Field("run_id", _INT, default=None, low=0, high=INT64_MAX),
             Field("before", _INT, default=None, low=0, high=INT64_MAX)),
}


def parse_request(line: bytes) -> Request:
    """One frame to a validated Request, or ProtocolError saying exactly what is wrong."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError("bad_json", f"frame is not UTF-8 ({exc.reason} at byte {exc.start})")
    try:
        message = json.loads(text)
    except RecursionError:
        raise ProtocolError("bad_json", "frame is nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, or an integer of more than 4300 digits
        raise ProtocolError("bad_json", f"frame is not JSON: {str(exc)[:200]}") from None
    if not isinstance(message, dict):
        raise ProtocolError("bad_request", "a request must be a JSON object")
    rid = message.get("id")
    if rid is not None and (isinstance(rid, bool) or not isinstance(rid, (int, str))):
        raise ProtocolError("bad_field", "`id` must be an integer or a string")
    if isinstance(rid, str) and len(rid) > MAX_ID or isinstance(rid, int) and not \
            -INT64_MAX - 1 <= rid <= INT64_MAX:
        raise ProtocolError("bad_field", f"`id` must be a 64-bit integer or at most {MAX_ID} "
                            "characters")
    cmd = message.get("cmd")
    if not isinstance(cmd, str):
        raise ProtocolError("bad_request", "a request needs a string `cmd`", id=rid)
    spec = COMMANDS.get(cmd)
    if spec is None:
        raise ProtocolError("unknown_command", f"unknown command `{cmd[:60]}`", id=rid)
    known = {f.name for f in spec} | {"id", "cmd"}
    extra = sorted(k for k in message if k not in known)
    if extra:
        raise ProtocolError("bad_field", f"`{cmd}` takes no field `{extra[0][:60]}`", id=rid)
    args = {}
    for f in spec:
        value = message.get(f.name)
        if value is None:
            if f.required:
                raise ProtocolError("bad_field", f"`{cmd}` needs `{f.name}`", id=rid)
            args[f.name] = f.default
            continue
        if isinstance(value, bool) and bool not in f.types or not isinstance(value, f.types):
            want = " or ".join(t.__name__ for t in f.types)
            raise ProtocolError("bad_field", f"`{f.name}` must be {want}, not "
                                f"{type(value).__name__}", id=rid)
        if isinstance(value, int) and not _in_range(value, f):
            raise ProtocolError("bad_field", f"`{f.name}` must be in {f.low}..{f.high}", id=rid)
        args[f.name] = value
    return Request(rid, cmd, args)


def _in_range(value: int, f: Field) -> bool:
    return (f.low is None or value >= f.low) and (f.high is None or value <= f.high)


def encode(message: dict) -> bytes:
    """One frame: compact JSON and the newline."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode() + b"\n"


def reply(rid: Any, **fields: Any) -> bytes:
    return encode({"id": rid, "ok": True, **fields})


def error_reply(rid: Any, code: str, message: str, **details: Any) -> bytes:
    return encode({"id": rid, "ok": False, "error": {"code": code, "message": message, **details}})


class FrameReader:
    """Splits a byte stream into frames; a frame longer than `limit` raises FrameTooLarge."""

    def __init__(self, limit: int = MAX_FRAME) -> None:
        self._buffer = bytearray()
        self._limit = limit

    @property
    def buffered(self) -> int:
        """Bytes of an unfinished frame held."""
        return len(self._buffer)

    def feed(self, data: bytes) -> list[bytes]:
        self._buffer += data
        frames = []
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                break
            if end > self._limit:
                raise FrameTooLarge()
            frames.append(bytes(self._buffer[:end]))
            del self._buffer[:end + 1]
        if len(self._buffer) > self._limit:
            raise FrameTooLarge()
        return [f.rstrip(b"\r") for f in frames if f.strip()]
