"""A client of the controller: requests with replies, the event stream, heartbeats.

A reader thread sorts incoming frames into replies (matched by id) and events (a queue), and a
pinger keeps the link alive at the controller's heartbeat; silence from the controller for
3 heartbeats counts as a lost link here too.
"""

from __future__ import annotations

import concurrent.futures
import itertools
import json
import queue
import socket
import threading

from .connection import DEAD_AFTER
from .protocol import FrameReader, FrameTooLarge, encode


class LinkError(Exception):
    """The controller cannot be reached, or the link to it was lost."""


class RequestFailed(Exception):
    """The controller answered `ok: false`."""

    def __init__(self, error: dict) -> None:
        super().__init__(error.get("message", "request failed"))
        self.code = error.get("code", "error")
        self.error = error


class Client:
    def __init__(self, host: str = "127.0.0.1", port: int = 7421, name: str = "robolang",
                 timeout: float = 5.0, heartbeat: bool = True, token: str | None = None) -> None:
        try:
            self.sock = socket.create_connection((host, port), timeout=timeout)
        except OSError as exc:
            raise LinkError(f"cannot connect to the controller at {host}:{port}: "
                            f"{exc.strerror or exc}") from None
        self.events: queue.Queue = queue.Queue()
        self._frames = FrameReader()
        self._pending: dict[int, concurrent.futures.Future] = {}
        self._ids = itertools.count(1)
        self._send_lock = threading.Lock()
        self._lock = threading.Lock()
        self.closed = threading.Event()
        self.lost_reason: str | None = None
        self.hello = self._first_frame(timeout)
        self.heartbeat = float(self.hello.get("heartbeat_s", 1.0))
        self.sock.settimeout(self.heartbeat * DEAD_AFTER + 1.0)
        self._reader = threading.Thread(target=self._read, daemon=True, name="client-read")
        self._reader.start()
        self._pinger = None
        if heartbeat:
            self._pinger = threading.Thread(target=self._ping, daemon=True, name="client-ping")
            self._pinger.start()
        if name:
            self.request("hello", client=name)
        if token is not None:
            self.request("auth", token=token)

    def _first_frame(self, timeout: float) -> dict:
        try:
            while True:
                data = self.sock.recv(65536)
                if not data:
                    raise LinkError("the controller closed the connection")
                frames = self._frames.feed(data)
                if frames:
                    for extra in frames[1:]:
                        self.events.put(json.loads(extra))
                    return json.loads(frames[0])
        except (OSError, ValueError) as exc:
            self.sock.close()
            raise LinkError(f"no greeting from the controller: {exc}") from None

    def request(self, cmd: str, timeout: float = 10.0, **fields) -> dict:
        rid = next(self._ids)
        future: concurrent.futures.Future = concurrent.futures.Future()
        with self._lock:
            self._pending[rid] = future
        self.send({"id": rid, "cmd": cmd, **fields})
        try:
            message = future.result(timeout=timeout)
        except concurrent.futures.TimeoutError:
            raise LinkError(f"no answer to `{cmd}` within {timeout:g} s") from None
        finally:
            with self._lock:
                self._pending.pop(rid, None)
        if not message.get("ok"):
            raise RequestFailed(message.get("error") or {})
        return message

    def send(self, message: dict) -> None:
        if self.closed.is_set():
            raise LinkError(f"link to the controller lost ({self.lost_reason})")
        try:
            with self._send_lock:
                self.sock.sendall(encode(message))
        except OSError as exc:
            self._lost(f"send failed: {exc}")
            raise LinkError(f"link to the controller lost ({self.lost_reason})") from None

    def next_event(self, timeout: float | None = None) -> dict | None:
        """The next event, None on timeout; LinkError once the link is gone and all are read."""
        try:
            return self.events.get(timeout=timeout if not self.closed.is_set() else 0)
        except queue.Empty:
            if self.closed.is_set():
                raise LinkError(f"link to the controller lost ({self.lost_reason})") from None
            return None

    def close(self) -> None:
        self._lost("closed by the client")
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()
        self._reader.join(timeout=2.0)

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _lost(self, reason: str) -> None:
        if not self.closed.is_set():
            self.lost_reason = reason
            self.closed.set()
        with self._lock:
            pending = list(self._pending.values())
        for future in pending:
            if not future.done():
                future.set_exception(LinkError(f"link to the controller lost ({reason})"))

    def _read(self) -> None:
        while not self.closed.is_set():
            try:
                data = self.sock.recv(65536)
            except socket.timeout:
                self._lost("the controller went silent")
                return
            except OSError as exc:
                self._lost(f"receive failed: {exc}")
                return
            if not data:
                self._lost("the controller closed the connection")
                return
            try:
                frames = self._frames.feed(data)
            except FrameTooLarge:
                self._lost("oversized frame from the controller")
                return
            for frame in frames:
                try:
                    message = json.loads(frame)
                except ValueError:
                    continue
                rid = message.get("id") if "ok" in message else None
                if rid is not None:
                    with self._lock:
                        future = self._pending.get(rid)
                    if future is not None and not future.done():
                        future.set_result(message)
                elif "ok" not in message:
                    self.events.put(message)

    def _ping(self) -> None:
        while not self.closed.wait(self.heartbeat):
            try:
                self.send({"cmd": "ping"})
            except LinkError:
                return
