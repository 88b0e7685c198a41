"""The network side: accept connections and serve each request (docs/protocol.md).

Requests are served on the connection's reader thread: checking a script (tens of ms) never
touches the control loop, which only receives the finished trajectory. Subscriptions replay
the log on a thread of their own, then join the live stream without a gap (Stream.attach).
"""

from __future__ import annotations

import concurrent.futures
import itertools
import socket
import threading
import time

from .connection import Connection
from .log import LogReader
from .protocol import MAX_SOURCE, PROTOCOL_VERSION, ProtocolError, Request, encode
from .runner import CommandError
from .stream import Subscription

REPLAY_PAGE = 2000


class Server:
    def __init__(self, app, host: str, port: int, heartbeat: float, out_max: int) -> None:
        self.app = app
        self.heartbeat, self.out_max = heartbeat, out_max
        self.listener = socket.create_server((host, port), reuse_port=False)
        self.listener.settimeout(0.2)
        self.address = self.listener.getsockname()[:2]
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.connections: dict[int, Connection] = {}
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._accept, name="controller-accept", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._closing.set()
        if self._thread.ident is not None:  # closing a server that never started is fine
            self._thread.join(timeout=2.0)
        self.listener.close()
        with self._lock:
            conns = list(self.connections.values())
        for conn in conns:
            conn.abort("shutdown")
        for conn in conns:
            conn.join(timeout=2.0)

    def _accept(self) -> None:
        while not self._closing.is_set():
            try:
                sock, peer = self.listener.accept()
            except socket.timeout:
                continue
            except OSError:
                if self._closing.is_set():
                    break
                time.sleep(0.05)
                continue
            with self._lock:
                conn = Connection(sock, next(self._ids), f"{peer[0]}:{peer[1]}", self.handle,
                                  self._ended, self.heartbeat, self.out_max)
                self.connections[conn.id] = conn
            self.app.stream.event("client_connected", conn=conn.id, peer=conn.peer)
            conn.start({"event": "hello", "protocol": PROTOCOL_VERSION, "conn": conn.id,
                        "heartbeat_s": self.heartbeat, **self.app.describe()})

    def _ended(self, conn: Connection) -> None:
        with self._lock:
            self.connections.pop(conn.id, None)
        if conn.subscription is not None:
            self.app.stream.detach(conn.subscription)
        self.app.stream.event("client_lost", conn=conn.id, peer=conn.peer, reason=conn.reason,
                              client=conn.name)
        try:
            self.app.runner.post("link_lost", conn.id, timeout=2.0, reason=conn.reason)
        except (CommandError, concurrent.futures.TimeoutError):
            pass

    # -- requests -------------------------------------------------------------------------

    def handle(self, conn: Connection, request: Request) -> dict | None:
        method = getattr(self, f"_do_{request.cmd}")
        try:
            if request.cmd == "subscribe":  # replies itself, before the replay starts
                return self._subscribe(conn, request.args, request.id)
            return method(conn, request.args)
        except CommandError as exc:
            raise ProtocolError(exc.code, exc.message, id=request.id) from None
        except concurrent.futures.TimeoutError:
            raise ProtocolError("timeout", "the control loop did not answer in time",
                                id=request.id) from None

    def _do_hello(self, conn, args) -> dict:
        conn.name = args["client"][:100]
        return {"conn": conn.id, "heartbeat_s": self.heartbeat, **self.app.describe()}

    def _do_ping(self, conn, args) -> dict:
        return {"pong": round(time.time(), 3)}

    def _do_status(self, conn, args) -> dict:
        return self.app.status()

    def _do_submit(self, conn, args) -> dict:
        source = args["source"]
        if len(source) > MAX_SOURCE:
            raise ProtocolError("too_large", f"scripts are limited to {MAX_SOURCE} characters")
        return self.app.submit(conn, source, args["filename"][:200], args["bind"],
                               args["home_first"])

    def _do_pause(self, conn, args) -> dict:
        return self.app.runner.post("pause", conn.id, reason=f"pause from connection {conn.id}")

    def _do_resume(self, conn, args) -> dict:
        return self.app.runner.post("resume", conn.id)

    def _do_stop(self, conn, args) -> dict:
        return self.app.runner.post("stop", conn.id, reason=f"stop from connection {conn.id}")

    def _do_release(self, conn, args) -> dict:
        return self.app.runner.post("release", conn.id)

    def _do_home(self, conn, args) -> dict:
        return self.app.home(conn, args["bind"])

    def _do_runs(self, conn, args) -> dict:
        reader = LogReader(self.app.db_path)
        try:
            if args["run_id"] is not None:
                run = reader.run(args["run_id"])
                if run is None:
                    raise ProtocolError("not_found", f"no run {args['run_id']}")
                return {"run": run}
            return {"runs": reader.runs(args["limit"], args["before"])}
        finally:
            reader.close()

    def _do_subscribe(self, conn, args) -> dict:  # pragma: no cover - see _subscribe
        raise AssertionError("served by _subscribe")

    def _subscribe(self, conn, args, rid) -> None:
        if conn.subscription is not None:
            raise ProtocolError("already_subscribed", "this connection is already subscribed")
        if args["every"] < 1:
            raise ProtocolError("bad_field", "`every` must be at least 1")
        sub = Subscription(conn.out, lambda: conn.abort("slow_reader"), args["telemetry"],
                           args["every"])
        conn.subscription = sub
        from_seq = args["from_seq"]
        if from_seq is None:  # live only
            conn.send(encode({"id": rid, "ok": True, "from_seq": self.app.stream.next_seq,
                              "live": True}))
            self.app.stream.attach(sub, self.app.stream.next_seq - 1, force=True)
            return None
        from_seq = max(0, from_seq)
        conn.send(encode({"id": rid, "ok": True, "from_seq": from_seq, "live": False}))
        threading.Thread(target=self._replay, args=(conn, sub, from_seq), daemon=True,
                         name=f"conn-{conn.id}-replay").start()
        return {"from_seq": from_seq, "live": False}

    def _do_unsubscribe(self, conn, args) -> dict:
        if conn.subscription is not None:
            self.app.stream.detach(conn.subscription)
            conn.subscription = None
        return {}

    def _replay(self, conn: Connection, sub: Subscription, cursor: int) -> None:
        """The log from `cursor`, then live: ring frames fill the gap the log has not caught."""
        reader = LogReader(self.app.db_path)
        misses = 0
        try:
            while not conn.closed.is_set() and not sub.dead:
                rows = reader.frames(cursor, REPLAY_PAGE, sub.telemetry)
                for seq, kind, body in rows:
                    if kind == "telemetry" and sub.every > 1:
                        sub.counter += 1
                        if (sub.counter - 1) % sub.every:
                            continue
                    if not conn.send(body.encode() + b"\n", timeout=self.heartbeat * 3):
                        return
                if rows:
                    cursor = rows[-1][0] + 1
                if len(rows) < REPLAY_PAGE:
                    # twice with nothing new: the numbers in between were never written (a
                    # crash skip, or records the log had to drop): go live past them
                    misses = 0 if rows else misses + 1
                    if self.app.stream.attach(sub, cursor - 1, force=misses >= 2) is not None:
                        return
                    self.app.log.barrier(timeout=1.0)
        finally:
            reader.close()
