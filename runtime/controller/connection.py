"""One client connection's state: its socket (non-blocking, owned by the server's I/O thread),
the bytes waiting to go out, the partial frame coming in, and the requests waiting to be served.

Any thread may queue output (`push`, `send`); only the I/O thread touches the socket. Output is
bounded per connection in frames and bytes and, through `Budget`, across all connections: a
client that cannot keep up is dropped (it reconnects and catches up from the log), so memory
stays bounded whatever the clients do and nobody ever waits on a slow socket.
"""

from __future__ import annotations

import socket
import threading
import time
from collections import deque
from typing import TYPE_CHECKING, Callable

from .protocol import FrameReader

if TYPE_CHECKING:
    from .stream import Subscription

DEAD_AFTER = 3.0  # heartbeats of silence before a client is considered lost
OUT_MAX = 4096  # frames waiting for a client's socket
OUT_BYTES = 4 << 20  # bytes waiting for one client's socket
SNDBUF = 64 * 1024  # bytes in the kernel per client
MAX_PENDING = 256  # requests of one connection waiting to be served


class Budget:
    """A global byte budget shared by all connections (output queued + partial input)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.used = 0
        self._lock = threading.Lock()

    def take(self, n: int) -> bool:
        with self._lock:
            if self.used + n > self.limit:
                return False
            self.used += n
            return True

    def give(self, n: int) -> None:
        with self._lock:
            self.used -= n


class Connection:
    def __init__(self, sock: socket.socket, conn_id: int, peer: str, budget: Budget,
                 wake: Callable[["Connection"], None], out_max: int = OUT_MAX) -> None:
        self.sock, self.id, self.peer = sock, conn_id, peer
        self.name = ""
        self.role = "none"  # none, read, control: what the connection has authenticated as
        self.subscription: Subscription | None = None
        self.reason: str | None = None
        self.closed_at = 0.0
        self.closed = threading.Event()  # no more output accepted; the I/O thread will close
        self.flush_first = False  # send what is queued before closing (an error reply)
        self.frames = FrameReader()
        self.partial_since: float | None = None  # monotonic time the unfinished frame began
        self.partial_bytes = 0  # of the global budget, held by the unfinished frame
        self.last_heard = time.monotonic()
        self.requests: deque = deque()  # parsed frames waiting for a worker
        self.serving = False  # a worker is serving this connection's requests (one at a time)
        self.writing = False  # registered for EVENT_WRITE
        self._out: deque = deque()
        self._out_bytes = 0
        self._out_frames = 0  # frames queued (exact when pushed; estimated while draining)
        self._out_max = out_max
        self._budget = budget
        self._wake = wake
        self._lock = threading.Lock()
        self._room = threading.Condition(self._lock)

    # -- any thread -----------------------------------------------------------------------

    def push(self, frame: bytes, frames: int = 1) -> bool:
        """Queue `frames` frames (one bytes object) without waiting; over a limit the client is
        dropped (slow_reader)."""
        with self._lock:
            if self.closed.is_set():
                return False
            if (self._out_frames + frames > self._out_max
                    or self._out_bytes + len(frame) > OUT_BYTES
                    or not self._budget.take(len(frame))):
                overflow = True
            else:
                overflow = False
                self._out.append(frame)
                self._out_bytes += len(frame)
                self._out_frames += frames
        if overflow:
            self.abort("slow_reader")
            return False
        self._wake(self)
        return True

    def wait_room(self, timeout: float) -> bool:
        """Wait until the queue is at most half full (replies, replays: never the loop);
        False when it stayed fuller for `timeout` or the connection closed."""
        with self._room:
            self._room.wait_for(lambda: self.closed.is_set() or (
                self._out_frames < self._out_max // 2 and self._out_bytes < OUT_BYTES // 2),
                timeout)
            return not self.closed.is_set() and self._out_frames < self._out_max // 2 \
                and self._out_bytes < OUT_BYTES // 2

    def send(self, frame: bytes, timeout: float = 0.5) -> bool:
        """Queue a frame, waiting up to `timeout` for room first."""
        self.wait_room(timeout)
        return self.push(frame)

    def abort(self, reason: str, flush: bool = False) -> None:
        """End the connection; safe from any thread, never blocks. With `flush` what is already
        queued (an error reply) is still sent before the socket is closed."""
        with self._lock:
            if self.reason is None:
                self.reason = reason
                self.flush_first = flush
                self.closed_at = time.monotonic()
            self.closed.set()
            self._room.notify_all()
        self._wake(self)

    @property
    def queued(self) -> int:
        return self._out_frames

    # -- the I/O thread -------------------------------------------------------------------

    def write(self) -> bool:
        """Send what the socket takes now; True when everything queued has gone."""
        while True:
            with self._lock:
                if not self._out:
                    return True
                if len(self._out) > 1:
                    chunk = b"".join(self._out)
                    self._out.clear()
                    self._out.append(chunk)
                chunk = self._out[0]
            try:
                sent = self.sock.send(chunk[:262144])
            except (BlockingIOError, InterruptedError):
                return False
            with self._lock:
                if sent == len(chunk):
                    self._out.popleft()
                else:
                    self._out[0] = chunk[sent:]
                before = self._out_bytes
                self._out_bytes -= sent
                self._out_frames = -(-self._out_frames * self._out_bytes // before) if before \
                    else 0
                self._budget.give(sent)
                self._room.notify_all()
            if sent < min(len(chunk), 262144):
                return False

    def release(self) -> None:
        """Give the budget back when the connection is gone."""
        with self._lock:
            self._budget.give(self._out_bytes + self.partial_bytes)
            self._out_bytes = self.partial_bytes = self._out_frames = 0
            self._out.clear()
            self._room.notify_all()
