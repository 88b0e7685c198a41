"""The wire protocol: newline-delimited JSON frames, request validation, error codes.

Validation lives here, in one table, so a hostile or buggy client gets the same precise error
whatever command it garbles, and the handlers only ever see well-typed requests.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

MAX_FRAME = 1 << 20  # bytes per frame, newline excluded; a longer frame closes the connection
MAX_SOURCE = 512 * 1024  # characters of a submitted script
PROTOCOL_VERSION = 1


class ProtocolError(Exception):
    """A request that cannot be served; becomes an `ok: false` reply."""

    def __init__(self, code: str, message: str, **details: Any) -> None:
        super().__init__(message)
        self.code = code
        self.message = message
        self.details = details


class FrameTooLarge(Exception):
    """More than MAX_FRAME bytes without a newline: the connection is closed."""


@dataclass(frozen=True)
class Field:
    name: str
    types: tuple[type, ...]
    required: bool = False
    default: Any = None


@dataclass(frozen=True)
class Request:
    id: Any  # int, str or None: echoed in the reply
    cmd: str
    args: dict = field(default_factory=dict)


_INT = (int,)
_STR = (str,)
_BOOL = (bool,)

COMMANDS: dict[str, tuple[Field, ...]] = {
    "hello": (Field("client", _STR, default=""),),
    "ping": (),
    "status": (),
    "submit": (Field("source", _STR, required=True), Field("filename", _STR, default="<submitted>"),
               Field("bind", _BOOL, default=True), Field("home_first", _BOOL, default=False)),
    "pause": (),
    "resume": (),
    "stop": (),
    "home": (Field("bind", _BOOL, default=True),),
    "release": (),
    "subscribe": (Field("from_seq", _INT, default=None), Field("telemetry", _BOOL, default=True),
                  Field("every", _INT, default=1)),
    "unsubscribe": (),
    "runs": (Field("limit", _INT, default=20), Field("run_id", _INT, default=None),
             Field("before", _INT, default=None)),
}


def parse_request(line: bytes) -> Request:
    """One frame to a validated Request, or ProtocolError saying exactly what is wrong."""
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError("bad_json", f"frame is not UTF-8 ({exc.reason} at byte {exc.start})")
    try:
        message = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ProtocolError("bad_json", f"frame is not JSON: {exc}" if isinstance(
            exc, json.JSONDecodeError) else "frame is nested too deeply")
    if not isinstance(message, dict):
        raise ProtocolError("bad_request", "a request must be a JSON object")
    rid = message.get("id")
    if rid is not None and (isinstance(rid, bool) or not isinstance(rid, (int, str))):
        raise ProtocolError("bad_field", "`id` must be an integer or a string")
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
        args[f.name] = value
    return Request(rid, cmd, args)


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
