"""The network side, as the control loop's process sees it: a front process and its requests.

Sockets, watchers and the fan-out live in a separate front process (front.py), so no number
of clients costs this process the interpreter lock or, since the front runs at a lower
priority, the processor. This process keeps the listening socket (a restarted front takes it
over without a new bind) and one channel to the front (channel.py): frames go out from the
stream, one non-blocking write each; requests come in and are served here by a small pool,
one request of a connection at a time (the front forwards the next one after the answer).

A link thread reads the channel and drains what the loop could not write at once. When the
front dies (end of file on the channel, or its process exits) the link thread notices: every
connection it held is lost (`client_lost`, reason `front_ended`, so the link-loss policy
applies to a bound run), `front_ended` is logged, and a new front is started. The loop keeps
running the program meanwhile: it never waits on the front.
"""

from __future__ import annotations

import concurrent.futures
import json
import os
import select
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from . import channel as ch
from .connection import OUT_MAX
from .protocol import (MAX_SOURCE, ProtocolError, Request, encode, error_reply,
                       parse_request)
from .runner import CommandError

WORKERS = 8  # threads serving requests (a submit holds one while its script is checked)
LINK_POLL = 0.02  # s between looks at the front (and writes of frames waiting to be sent)
COALESCE = 0.002  # s: ticks closer than this (faster than real time) share channel writes
STALLED_AFTER = 10.0  # s a front may leave frames undelivered (its channel full) before it
# is taken for hung, killed and replaced
RESTART_GAP = 0.5  # s at least between two starts of a front...
RESTART_GAP_MAX = 10.0  # ...doubling while each dies within a few seconds, up to this
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
FRONT_CMD = ("import sys; sys.path.insert(0, sys.argv[1]); "
             "from runtime.controller.front import main; sys.exit(main(sys.argv[2:]))")


class Limits:
    """The server's resource bounds (Options carries them from the command line)."""

    def __init__(self, max_connections: int = 2048, max_buffered: int = 256 << 20,
                 frame_timeout: float = 10.0, out_max: int = OUT_MAX) -> None:
        self.max_connections, self.max_buffered = max_connections, max_buffered
        self.frame_timeout, self.out_max = frame_timeout, out_max


@dataclass(frozen=True)
class Peer:
    """A client connection as the front described it with a forwarded request."""

    id: int
    peer: str
    name: str
    role: str


class FrontHandle:
    """One front: its process (or thread, in-process mode), our end of the channel, its outbox."""

    def __init__(self, sock: socket.socket, proc: subprocess.Popen | None,
                 thread: threading.Thread | None, coalesce: float = 0.0) -> None:
        self.sock, self.proc, self.thread = sock, proc, thread
        self.outbox = ch.Outbox(sock.fileno(), ch.OUTBOX_MAX, coalesce)
        self.inbox = ch.Inbox()
        self.started = time.monotonic()

    @property
    def pid(self) -> int | None:
        return self.proc.pid if self.proc is not None else None

    def exited(self) -> bool:
        if self.proc is not None:
            return self.proc.poll() is not None
        return self.thread is not None and not self.thread.is_alive()

    def end(self, wait: float) -> None:
        """Let it finish for `wait` s (it was told to), then kill it; close our end."""
        if self.proc is not None:
            try:
                self.proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=5.0)
        elif self.thread is not None:
            self.thread.join(timeout=wait)
        self.outbox.close()  # first: a late reply must never write to a reused descriptor
        try:
            self.sock.close()
        except OSError:
            pass


class Server:
    def __init__(self, app, host: str, port: int, heartbeat: float, limits: Limits,
                 token: str | None = None, read_token: str | None = None,
                 front_process: bool = True) -> None:
        self.app = app
        self.heartbeat, self.limits = heartbeat, limits
        self.token, self.read_token = token, read_token
        self.front_process = front_process
        self.listener = socket.create_server((host, port), reuse_port=False, backlog=1024)
        self.address = self.listener.getsockname()[:2]
        self.front: FrontHandle | None = None
        self.fronts = 0  # fronts started (1 + restarts)
        self._conns: dict[int, Peer] = {}  # connections the current front has told us of
        self._conns_lock = threading.Lock()
        self._next_conn = 1
        self._closing = threading.Event()
        self._last_start = 0.0
        self._restart_gap = RESTART_GAP
        self._workers = concurrent.futures.ThreadPoolExecutor(WORKERS, "controller-request")
        self._thread = threading.Thread(target=self._link, name="controller-link", daemon=True)

    def start(self) -> None:
        self._spawn()
        self._thread.start()

    def close(self) -> None:
        """Tell the front to say goodbye to its clients, wait for it, stop serving."""
        self._closing.set()
        if self._thread.ident is not None:
            self._thread.join(timeout=10.0)
        front = self.front
        if front is not None:
            front.outbox.put(ch.pack(ch.SHUTDOWN, b""))
            self._drain_until_exit(front, timeout=5.0)
            self.app.stream.connect(None)
            front.end(wait=1.0)
            self.front = None
        self._workers.shutdown(wait=False, cancel_futures=True)
        self.listener.close()

    @property
    def front_pid(self) -> int | None:
        return self.front.pid if self.front is not None else None

    # -- the front's life -----------------------------------------------------------------

    def _config(self, next_seq: int) -> bytes:
        limits = self.limits
        return ch.pack_json(ch.CONFIG, {
            "heartbeat": self.heartbeat, "max_connections": limits.max_connections,
            "max_buffered": limits.max_buffered, "frame_timeout": limits.frame_timeout,
            "out_max": limits.out_max, "token": self.token, "read_token": self.read_token,
            "describe": self.app.describe(), "db": os.path.abspath(self.app.db_path),
            "next_seq": next_seq, "first_conn": self._next_conn, "nice": self._front_nice(),
            "cpus": self._front_cpus()})

    def _front_cpus(self) -> list[int] | None:
        """The cores the front may use: all but the loop's, when the loop has one (sched.py);
        None: wherever the kernel puts it."""
        scheduling = getattr(self.app, "scheduling", None)
        others = getattr(scheduling, "others", None)
        return sorted(others) if others else None

    def _front_nice(self) -> int:
        """Lower the front's priority only where it helps: a loop at 1 × in the normal class.
        A real-time loop does not need it, and faster than real time is a simulation whose
        loop would take the processor from the clients' heartbeats."""
        from .front import NICE

        scheduling = getattr(self.app, "scheduling", None)
        real_time = getattr(self.app.options, "time_scale", 1.0) <= 1.0
        fifo = scheduling is not None and scheduling.loop == "fifo"
        return NICE if real_time and not fifo else 0

    def _spawn(self) -> None:
        wait = self._last_start + self._restart_gap - time.monotonic()
        if wait > 0 and self._closing.wait(wait):
            return  # closing meanwhile: no new front
        self._last_start = time.monotonic()
        ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
        ours.setblocking(False)
        proc = thread = None
        if self.front_process:
            proc = subprocess.Popen(
                [sys.executable, "-c", FRONT_CMD, ROOT, str(self.listener.fileno()),
                 str(theirs.fileno())], pass_fds=(self.listener.fileno(), theirs.fileno()),
                stdin=subprocess.DEVNULL)
            theirs.close()
        else:  # in this process (tests that patch the front's code in place)
            from .front import serve

            listener = socket.socket(fileno=os.dup(self.listener.fileno()))
            thread = threading.Thread(target=self._serve_inline, args=(serve, listener, theirs),
                                      name="controller-front", daemon=True)
        runner = self.app.runner
        tick = runner.period / runner.time_scale  # s of wall time between ticks
        front = FrontHandle(ours, proc, thread, COALESCE if tick < COALESCE else 0.0)
        self.app.stream.connect(front.outbox, self._config)
        self.front = front
        self.fronts += 1
        if thread is not None:
            thread.start()
        lifeline = getattr(self.app, "lifeline", None)
        if lifeline is not None:
            lifeline.watch()  # a kill -9 of this process takes the front along

    @staticmethod
    def _serve_inline(serve, listener: socket.socket, link: socket.socket) -> None:
        try:
            serve(listener, link)
        finally:
            listener.close()
            link.close()

    def _link(self) -> None:
        """The link thread: read the channel, drain the outbox, notice a front that ended;
        once a second, give threads started since their scheduling (sched.py)."""
        scheduling = getattr(self.app, "scheduling", None)
        next_look = 0.0
        while not self._closing.is_set():
            front = self.front
            if front is None:
                return
            if scheduling is not None and time.monotonic() >= next_look:
                scheduling.helpers()
                next_look = time.monotonic() + 1.0
            reason = self._pump(front)
            if reason is not None and not self._closing.is_set():
                self._front_ended(front, reason)

    def _pump(self, front: FrontHandle, timeout: float = LINK_POLL) -> str | None:
        """One look at the channel; why the front ended, if it did."""
        writing = [front.sock] if front.outbox.pending else []
        try:
            readable, writable, _ = select.select([front.sock], writing, [], timeout)
        except (OSError, ValueError):
            return "channel closed"
        if writable:
            front.outbox.flush()
        if readable:
            try:
                data = front.sock.recv(1 << 20)
            except (BlockingIOError, InterruptedError):
                data = None
            except OSError:
                data = b""
            if data == b"":
                return "its channel closed"
            if data:
                for kind, payload in front.inbox.feed(data):
                    self._from_front(front, kind, payload)
        if front.outbox.broken:
            return "its channel broke"
        since = front.outbox.gap_since
        if since is not None and time.monotonic() - since > STALLED_AFTER:
            return f"it stopped reading its channel for {STALLED_AFTER:g} s"
        if front.exited():
            code = front.proc.returncode if front.proc is not None else None
            return f"it exited (status {code})" if code is not None else "it exited"
        return None

    def _drain_until_exit(self, front: FrontHandle, timeout: float) -> None:
        """Closing: keep reading its news (the clients it says goodbye to) until it exits."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self._pump(front, timeout=0.05) is not None:
                return

    def _front_ended(self, front: FrontHandle, reason: str) -> None:
        stream, runner = self.app.stream, self.app.runner
        stream.connect(None)
        if front.proc is not None and front.proc.poll() is None:
            front.proc.kill()
        front.end(wait=1.0)
        with self._conns_lock:
            lost, self._conns = list(self._conns.values()), {}
        stream.event("front_ended", reason=reason, pid=front.pid, connections=len(lost))
        lived = time.monotonic() - front.started  # a front that cannot start is not respawned
        self._restart_gap = RESTART_GAP if lived > 5.0 else min(  # in a tight loop
            self._restart_gap * 2, RESTART_GAP_MAX)
        for conn in lost:
            self._lost(conn.id, conn.peer, "front_ended", conn.name)
        if not self._closing.is_set():
            self._spawn()

    def _lost(self, conn_id: int, peer: str, reason: str, client: str) -> None:
        self.app.stream.event("client_lost", conn=conn_id, peer=peer, reason=reason,
                              client=client)
        try:  # the loop answers within a tick; never wait on it from the link thread
            self.app.runner.post_nowait("link_lost", conn_id, reason=reason)
        except CommandError:
            pass

    def _from_front(self, front: FrontHandle, kind: int, payload: bytes) -> None:
        if kind == ch.REQUEST:
            meta = json.loads(payload)
            conn = Peer(meta["conn"], meta["peer"], meta["name"], meta["role"])
            with self._conns_lock:
                if conn.id in self._conns:
                    self._conns[conn.id] = conn  # its name may have changed (hello)
            try:
                self._workers.submit(self._serve, front, conn, meta["frame"].encode())
            except RuntimeError:  # shutting down
                pass
        elif kind == ch.CONNECTED:
            meta = json.loads(payload)
            with self._conns_lock:
                self._conns[meta["conn"]] = Peer(meta["conn"], meta["peer"], "", "none")
                self._next_conn = max(self._next_conn, meta["conn"] + 1)
            self.app.stream.event("client_connected", conn=meta["conn"], peer=meta["peer"])
        elif kind == ch.LOST:
            meta = json.loads(payload)
            with self._conns_lock:
                self._conns.pop(meta["conn"], None)
            self._lost(meta["conn"], meta["peer"], meta["reason"], meta["client"])
        elif kind == ch.BARRIER:
            try:
                self._workers.submit(self._barrier, front, payload)
            except RuntimeError:
                pass

    def _barrier(self, front: FrontHandle, payload: bytes) -> None:
        scheduling = getattr(self.app, "scheduling", None)
        if scheduling is not None:
            scheduling.this_thread()
        self.app.log.barrier(timeout=1.0)
        front.outbox.put(ch.pack(ch.BARRIER, payload))

    # -- requests (worker threads) ----------------------------------------------------------

    def _serve(self, front: FrontHandle, conn: Peer, frame: bytes) -> None:
        scheduling = getattr(self.app, "scheduling", None)
        if scheduling is not None:
            scheduling.this_thread()  # a new worker takes the interpreter lock too
        rid, flags = None, ch.REPLY_DONE
        try:
            request = parse_request(frame)
            rid = request.id
            result = self.handle(conn, request)
            if request.cmd == "status":  # the front adds who is connected
                flags |= ch.REPLY_STATUS
                body = json.dumps({"id": rid, "ok": True, **result}).encode()
            else:
                body = encode({"id": rid, "ok": True, **result})
        except ProtocolError as exc:
            rid = exc.details.pop("id", rid)
            exc.details.pop("close", None)
            body = error_reply(rid, exc.code, exc.message, **exc.details)
        except Exception as exc:  # noqa: BLE001 - a bug of ours: an error reply, never silence
            body = error_reply(rid, "internal", f"{type(exc).__name__}: {exc}")
        front.outbox.put(ch.pack_reply(conn.id, body, flags))
        with self._conns_lock:
            gone = conn.id not in self._conns
        if gone:  # lost while we served it (a run may have been bound to it meanwhile)
            try:
                self.app.runner.post_nowait("link_lost", conn.id, reason="lost while served")
            except CommandError:
                pass

    def handle(self, conn: Peer, request: Request) -> dict:
        method = getattr(self, f"_do_{request.cmd}")
        try:
            return method(conn, request.args)
        except ProtocolError as exc:
            exc.details.setdefault("id", request.id)
            raise
        except CommandError as exc:
            raise ProtocolError(exc.code, exc.message, id=request.id) from None
        except concurrent.futures.TimeoutError:
            raise ProtocolError("timeout", "the control loop did not answer in time",
                                id=request.id) from None

    def _do_status(self, conn, args) -> dict:
        return self.app.status()

    def _do_submit(self, conn, args) -> dict:
        source = args["source"]
        if len(source) > MAX_SOURCE:
            raise ProtocolError("too_large", f"scripts are limited to {MAX_SOURCE} characters")
        return self.app.submit(conn, source, args["filename"][:200], args["bind"],
                               args["home_first"], args["files"], args["lines"])

    def _do_pause(self, conn, args) -> dict:
        return self.app.runner.post("pause", conn.id, reason=f"pause from connection {conn.id}")

    def _do_resume(self, conn, args) -> dict:
        return self.app.runner.post("resume", conn.id, bind=args["bind"])

    def _do_stop(self, conn, args) -> dict:
        return self.app.runner.post("stop", conn.id, reason=f"stop from connection {conn.id}")

    def _do_release(self, conn, args) -> dict:
        return self.app.runner.post("release", conn.id)

    def _do_set_input(self, conn, args) -> dict:
        return self.app.runner.post("set_input", conn.id, channel=args["channel"], on=args["on"])

    def _do_home(self, conn, args) -> dict:
        return self.app.home(conn, args["bind"])
