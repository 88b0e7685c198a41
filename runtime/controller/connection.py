"""One client connection: a reader thread (requests, heartbeat deadline) and a sender thread.

Everything to the client goes through one bounded queue, served by the sender, so neither the
control loop nor the reader ever blocks on a slow socket; when the queue is full (or a send
stalls for the heartbeat deadline) the connection is dropped and the client can reconnect and
catch up from the log. The client must send something (a `ping` at least) every heartbeat;
silence for DEAD_AFTER heartbeats drops it even when TCP still looks alive.
"""

from __future__ import annotations

import queue
import socket
import threading
from typing import Callable

from .protocol import FrameReader, FrameTooLarge, ProtocolError, encode, error_reply, parse_request

DEAD_AFTER = 3.0  # heartbeats of silence before a client is considered lost
OUT_MAX = 4096  # frames waiting for a client's socket
SNDBUF = 64 * 1024  # bytes in the kernel per client


class Connection:
    def __init__(self, sock: socket.socket, conn_id: int, peer: str, handle: Callable,
                 ended: Callable, heartbeat: float, out_max: int = OUT_MAX) -> None:
        self.sock, self.id, self.peer = sock, conn_id, peer
        self.name = ""
        self.heartbeat = heartbeat
        self.out: queue.Queue = queue.Queue(maxsize=out_max)
        self.subscription = None
        self.reason: str | None = None
        self.closed = threading.Event()
        self._handle, self._ended = handle, ended
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read, name=f"conn-{conn_id}-read", daemon=True)
        self._sender = threading.Thread(target=self._send, name=f"conn-{conn_id}-send", daemon=True)

    def start(self, hello: dict) -> None:
        self.sock.settimeout(self.heartbeat * DEAD_AFTER)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        # a bounded kernel buffer: a stalled reader fills it (and then our queue) in well under
        # a second of telemetry, instead of hiding megabytes of stale samples
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
        self.send(encode(hello))
        self._sender.start()
        self._reader.start()

    def send(self, frame: bytes, timeout: float = 0.5) -> bool:
        """Queue a frame (never from the control loop); a full queue drops the client."""
        if self.closed.is_set():
            return False
        try:
            self.out.put(frame, timeout=timeout)
            return True
        except queue.Full:
            self.abort("slow_reader")
            return False

    def abort(self, reason: str, flush: bool = False) -> None:
        """End the connection; safe from any thread, never blocks (wakes both threads).

        With `flush` the frames already queued are still sent (an error reply before closing).
        """
        with self._lock:
            if self.reason is None:
                self.reason = reason
        self.closed.set()
        if not flush:
            try:
                self.sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        try:
            self.out.put_nowait(None)
        except queue.Full:
            pass

    def join(self, timeout: float = 2.0) -> None:
        for thread in (self._reader, self._sender):
            if thread.is_alive() and thread is not threading.current_thread():
                thread.join(timeout)

    def _read(self) -> None:
        frames = FrameReader()
        try:
            while not self.closed.is_set():
                try:
                    data = self.sock.recv(65536)
                except socket.timeout:
                    self.abort("heartbeat")
                    break
                except OSError:
                    self.abort("error")
                    break
                if not data:
                    self.abort("closed")
                    break
                try:
                    batch = frames.feed(data)
                except FrameTooLarge:
                    self._push_now(error_reply(None, "frame_too_large",
                                               "frame longer than the limit; closing"))
                    self.abort("oversized_frame", flush=True)
                    break
                for frame in batch:
                    self._serve(frame)
        finally:
            self.abort(self.reason or "closed", flush=True)
            self._sender.join(timeout=2.0)
            for step in (lambda: self.sock.shutdown(socket.SHUT_RDWR), self.sock.close):
                try:
                    step()
                except OSError:
                    pass
            self._ended(self)

    def _serve(self, frame: bytes) -> None:
        rid = None
        try:
            request = parse_request(frame)
            rid = request.id
            result = self._handle(self, request)
            if result is not None:
                self.send(encode({"id": rid, "ok": True, **result}))
        except ProtocolError as exc:
            rid = exc.details.pop("id", rid)
            self.send(error_reply(rid, exc.code, exc.message, **exc.details))
        except Exception as exc:  # noqa: BLE001 - a bug of ours: an error reply, never a crash
            self.send(error_reply(rid, "internal", f"{type(exc).__name__}: {exc}"))

    def _push_now(self, frame: bytes) -> None:
        try:
            self.out.put_nowait(frame)
        except queue.Full:
            pass

    def _send(self) -> None:
        while True:
            frame = self.out.get()
            if frame is None:
                if self.closed.is_set():
                    break
                continue
            try:
                self.sock.sendall(frame)
            except socket.timeout:
                self.abort("slow_reader")
                break
            except OSError:
                self.abort("error")
                break
