"""The channel between the control loop's process (the core) and the front process.

One Unix stream socket pair carries everything, as length-prefixed messages: the numbered
frames (in sequence order: the core writes them under the stream's lock), replies to
forwarded requests, and a gap notice; the other way, requests and connection news.

The core never waits on it: `Outbox.put` appends to a bounded buffer and makes one
non-blocking write. When the front falls so far behind that the buffer is full, further
frames are not buffered (they are in the log) and, once there is room again, a GAP message
names the numbers it missed, so the front can tell its live subscribers instead of leaving
a silent hole in their stream.
"""

from __future__ import annotations

import json
import os
import struct
import threading
import time

HEADER = struct.Struct("!BI")  # message type, payload length
FRAME_HEAD = struct.Struct("!qB")  # seq, kind (0 telemetry, 1 event)
SEQ_PAIR = struct.Struct("!qq")
CONN_HEAD = struct.Struct("!qB")  # connection id, reply flags

# core -> front
CONFIG = 1  # JSON: tokens, limits, describe(), the next seq, the first connection id
FRAME = 2  # FRAME_HEAD + the frame's bytes (JSON line, newline included)
GAP = 3  # SEQ_PAIR: these numbers were published but not carried (they are in the log)
REPLY = 4  # CONN_HEAD + the reply's bytes
SHUTDOWN = 5  # the controller is closing: say goodbye to every client and exit
BARRIER = 6  # both ways, SEQ_PAIR (token, 0): "is everything published so far in the log?" and
# the answer "yes" (a replay deciding that a missing number was never written)
# front -> core
CONNECTED = 10  # JSON {conn, peer}
LOST = 11  # JSON {conn, peer, reason, client}
REQUEST = 12  # JSON {conn, peer, name, role, frame}

REPLY_DONE = 1  # the request is served: the front may forward the connection's next one
REPLY_STATUS = 2  # the body is the core's half of `status`: the front adds its own and sends it

KINDS = ("telemetry", "event")
OUTBOX_MAX = 4 << 20  # bytes the core holds for a front that is not reading
COALESCE_BYTES = 64 << 10  # a coalescing outbox writes at least this often


def pack(kind: int, payload: bytes) -> bytes:
    return HEADER.pack(kind, len(payload)) + payload


def pack_json(kind: int, value: dict) -> bytes:
    return pack(kind, json.dumps(value, separators=(",", ":")).encode())


def pack_frame(seq: int, kind: str, frame: bytes) -> bytes:
    return pack(FRAME, FRAME_HEAD.pack(seq, KINDS.index(kind)) + frame)


def pack_reply(conn: int, body: bytes, flags: int = REPLY_DONE) -> bytes:
    return pack(REPLY, CONN_HEAD.pack(conn, flags) + body)


class Inbox:
    """Reassembles messages from the bytes read so far."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[tuple[int, bytes]]:
        buf = self._buf
        buf += data
        out, at = [], 0
        while len(buf) - at >= HEADER.size:
            kind, length = HEADER.unpack_from(buf, at)
            end = at + HEADER.size + length
            if end > len(buf):
                break
            out.append((kind, bytes(buf[at + HEADER.size:end])))
            at = end
        del buf[:at]
        return out


class Outbox:
    """Bytes for the other side, written without ever blocking the caller.

    `put` is called by the control loop (frames) and by request threads (replies); both append
    under one lock and try one write. `flush` is also called by a link thread when the socket
    becomes writable, so a backlog drains without the loop's help.
    """

    def __init__(self, fd: int, limit: int = OUTBOX_MAX, coalesce: float = 0.0) -> None:
        self.fd, self.limit = fd, limit
        # s: frames closer together than this share a write (and the front one wake-up); the
        # link thread writes what waits within its poll (faster than real time only: at 1 ×
        # every frame is written at once)
        self.coalesce = coalesce
        self._last_write = 0.0
        self._buf = bytearray()
        self._lock = threading.Lock()
        self._gap: tuple[int, int] | None = None  # frames not carried, not yet announced
        self.broken = False  # the other side is gone
        self.gap_since: float | None = None  # monotonic time frames began to be dropped
        self.gaps = 0  # GAP messages sent
        self.dropped = 0  # frames not carried

    @property
    def pending(self) -> int:
        return len(self._buf) + (1 if self._gap else 0)

    def frame(self, seq: int, message: bytes) -> None:
        """A numbered frame: carried in order, or (the buffer full) counted into a gap."""
        with self._lock:
            if self.broken:
                return
            if self._gap is not None and len(self._buf) <= self.limit // 2:
                self._buf += pack(GAP, SEQ_PAIR.pack(*self._gap))
                self._gap, self.gaps, self.gap_since = None, self.gaps + 1, None
            if self._gap is not None or len(self._buf) + len(message) > self.limit:
                if self._gap is None:
                    self.gap_since = time.monotonic()
                self._gap = (self._gap[0] if self._gap else seq, seq)
                self.dropped += 1
            else:
                self._buf += message
                if self.coalesce and len(self._buf) < COALESCE_BYTES and \
                        time.monotonic() - self._last_write < self.coalesce:
                    return
            self._write()

    def put(self, message: bytes) -> None:
        """A message that is never dropped (a reply, the config, a shutdown)."""
        with self._lock:
            if not self.broken:
                self._buf += message
                self._write()

    def flush(self) -> None:
        with self._lock:
            if self._gap is not None and len(self._buf) <= self.limit // 2:
                self._buf += pack(GAP, SEQ_PAIR.pack(*self._gap))
                self._gap, self.gaps, self.gap_since = None, self.gaps + 1, None
            self._write()

    def close(self) -> None:
        """Write nothing more (the descriptor is about to be closed)."""
        with self._lock:
            self.broken = True
            self._buf.clear()

    def _write(self) -> None:
        buf = self._buf
        if buf:
            self._last_write = time.monotonic()
        while buf and not self.broken:
            try:
                sent = os.write(self.fd, buf[:1 << 20])
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # the other side closed: the link thread notices and restarts it
                self.broken = True
                buf.clear()
                return
            del buf[:sent]
