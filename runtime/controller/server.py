"""The network side: one I/O thread for every connection, a few workers for the requests.

The I/O thread (a selector over non-blocking sockets) accepts, reads frames, copies published
frames to subscribers (`Stream.fan_out`) and writes; it never waits on a client, and neither
does the control loop, which publishes each frame once whatever the number of watchers.
Requests are parsed on the I/O thread and served by a small pool (one request of a connection
at a time, in order), so checking a script or waiting for the loop never stalls the network.
Subscriptions that start in the log replay on a pool of their own, then join the live stream
without a gap (Stream.attach).

Limits, all global or per connection, so no client and no number of clients can exhaust the
process: `max_connections`, a byte budget for output queued and partial input together, the
per-connection queue, an idle deadline for an unfinished frame (slowloris) and the heartbeat.
"""

from __future__ import annotations

import concurrent.futures
import hmac
import itertools
import os
import selectors
import socket
import threading
import time

from .connection import DEAD_AFTER, MAX_PENDING, SNDBUF, Budget, Connection
from .log import LogReader
from .protocol import (CONTROL_COMMANDS, MAX_SOURCE, PROTOCOL_VERSION, READ_COMMANDS,
                       FrameTooLarge, ProtocolError, Request, encode, error_reply, parse_request)
from .runner import CommandError
from .stream import Subscription

REPLAY_PAGE = 2000
WORKERS = 8  # threads serving requests (a submit holds one while its script is checked)
REPLAYERS = 4  # threads replaying the log to subscribers
HOUSEKEEPING = 0.1  # s between heartbeat / deadline sweeps
FLUSH_MIN = 0.005  # s: the I/O thread copies and writes at most this often per watcher...
FLUSH_PER_WATCHER = 50e-6  # ...plus this per watcher (1,000 watchers: one pass per 55 ms)
YIELD_MARGIN = 0.0005  # s: this close to the loop's next tick, the I/O thread steps aside
YIELD_MAX = 0.005  # s it waits for that tick at most


class Limits:
    """The server's resource bounds (Options carries them from the command line)."""

    def __init__(self, max_connections: int = 2048, max_buffered: int = 256 << 20,
                 frame_timeout: float = 10.0, out_max: int = 4096) -> None:
        self.max_connections, self.max_buffered = max_connections, max_buffered
        self.frame_timeout, self.out_max = frame_timeout, out_max


class Server:
    def __init__(self, app, host: str, port: int, heartbeat: float, limits: Limits,
                 token: str | None = None, read_token: str | None = None) -> None:
        self.app = app
        self.heartbeat, self.limits = heartbeat, limits
        self.token, self.read_token = token, read_token
        self.listener = socket.create_server((host, port), reuse_port=False, backlog=1024)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()[:2]
        self.budget = Budget(limits.max_buffered)
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self.connections: dict[int, Connection] = {}
        self._closing = threading.Event()
        self._selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._dirty: set[Connection] = set()
        self._dirty_lock = threading.Lock()
        self._poked = False
        self._io_ident: int | None = None
        self._workers = concurrent.futures.ThreadPoolExecutor(WORKERS, "controller-request")
        self._replayers = concurrent.futures.ThreadPoolExecutor(REPLAYERS, "controller-replay")
        self._thread = threading.Thread(target=self._io, name="controller-io", daemon=True)
        self.rejected = 0  # connections refused at the cap
        self._yielded_tick = -1

    def start(self) -> None:
        self.app.stream.wake = self._poke
        self._thread.start()

    def close(self) -> None:
        self._closing.set()
        self._poke()
        if self._thread.ident is not None:  # closing a server that never started is fine
            self._thread.join(timeout=5.0)
        self._workers.shutdown(wait=False, cancel_futures=True)
        self._replayers.shutdown(wait=False, cancel_futures=True)
        self.listener.close()
        self._selector.close()
        os.close(self._wake_r)
        os.close(self._wake_w)

    # -- waking the I/O thread (any thread) -----------------------------------------------

    def _poke(self) -> None:
        if self._poked or threading.get_ident() == self._io_ident:
            return
        self._poked = True
        try:
            os.write(self._wake_w, b"\0")
        except (BlockingIOError, OSError):
            pass

    def _mark(self, conn: Connection) -> None:
        """`conn` has output or is closing: the I/O thread will write it."""
        with self._dirty_lock:
            self._dirty.add(conn)
        self._poke()

    # -- the I/O thread ---------------------------------------------------------------------

    def _io(self) -> None:
        self._io_ident = threading.get_ident()
        sel = self._selector
        sel.register(self.listener, selectors.EVENT_READ, None)
        sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        next_sweep = next_flush = time.monotonic()
        stream = self.app.stream
        try:
            while not self._closing.is_set():
                now = time.monotonic()
                busy = self._dirty or stream.has_pending
                timeout = max(0.0, (min(next_sweep, next_flush) if busy else next_sweep) - now)
                for key, mask in sel.select(timeout):
                    if key.data is None:
                        self._accept()
                    elif key.data == "wake":
                        self._drain_wake()
                    else:
                        conn = key.data
                        try:
                            if mask & selectors.EVENT_READ:
                                self._read(conn)
                        except Exception as exc:  # noqa: BLE001 - a bug of ours: that link only
                            conn.push(error_reply(None, "internal",
                                                  f"{type(exc).__name__}: {exc}"))
                            conn.abort("internal", flush=True)
                        if mask & selectors.EVENT_WRITE:
                            self._mark(conn)
                now = time.monotonic()
                if now >= next_flush and (self._dirty or stream.has_pending):
                    # batch: one copy-and-write pass per interval, however many frames
                    stream.fan_out(self.yield_to_loop)
                    self._flush()
                    watchers = stream.subscribers
                    next_flush = now + FLUSH_MIN + FLUSH_PER_WATCHER * watchers
                if now >= next_sweep:
                    self._sweep(now)
                    next_sweep = now + HOUSEKEEPING
        finally:
            with self._lock:
                conns = list(self.connections.values())
            for conn in conns:
                conn.abort("shutdown", flush=True)
                try:
                    conn.sock.setblocking(True)
                    conn.sock.settimeout(0.5)
                    conn.write()
                except OSError:
                    pass
                self._close(conn)

    def _drain_wake(self) -> None:
        self._poked = False
        try:
            while os.read(self._wake_r, 4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def _accept(self) -> None:
        for _ in range(64):
            try:
                sock, peer = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # out of descriptors, or the listener closing
                return
            with self._lock:
                full = len(self.connections) >= self.limits.max_connections
            if full:
                self.rejected += 1
                try:
                    sock.setblocking(False)
                    sock.send(error_reply(None, "too_many_connections",
                                          f"the controller serves at most "
                                          f"{self.limits.max_connections} connections"))
                except OSError:
                    pass
                sock.close()
                continue
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            # a bounded kernel buffer: a stalled reader fills it (and then our queue) in well
            # under a second of telemetry, instead of hiding megabytes of stale samples
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, SNDBUF)
            conn = Connection(sock, next(self._ids), f"{peer[0]}:{peer[1]}", self.budget,
                              self._mark, self.limits.out_max)
            with self._lock:
                self.connections[conn.id] = conn
            self._selector.register(sock, selectors.EVENT_READ, conn)
            self.app.stream.event("client_connected", conn=conn.id, peer=conn.peer)
            conn.push(encode({"event": "hello", "protocol": PROTOCOL_VERSION, "conn": conn.id,
                              "heartbeat_s": self.heartbeat, "auth": self._auth_mode(),
                              **self.app.describe()}))

    def _read(self, conn: Connection) -> None:
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            conn.abort("error")
            return
        if not data:
            conn.abort("closed")
            return
        if conn.closed.is_set():  # closing: what it still sends is read and dropped
            return
        conn.last_heard = time.monotonic()
        try:
            frames = conn.frames.feed(data)
        except FrameTooLarge:
            conn.push(error_reply(None, "frame_too_large", "frame longer than the limit; closing"))
            conn.abort("oversized_frame", flush=True)
            return
        self._account_partial(conn)
        if conn.closed.is_set():
            return
        for frame in frames:
            self._queue_request(conn, frame)

    def _account_partial(self, conn: Connection) -> None:
        """Charge the unfinished frame to the global budget; start or clear its deadline."""
        held = conn.frames.buffered
        delta = held - conn.partial_bytes
        if delta > 0 and not self.budget.take(delta):
            conn.abort("overloaded")
            return
        if delta < 0:
            self.budget.give(-delta)
        conn.partial_bytes = held
        if held == 0:
            conn.partial_since = None
        elif conn.partial_since is None:
            conn.partial_since = time.monotonic()

    def _queue_request(self, conn: Connection, frame: bytes) -> None:
        if not conn.requests and len(frame) < 64:  # a heartbeat ping: answered right here
            try:
                request = parse_request(frame)
            except ProtocolError:
                request = None
            if request is not None and request.cmd == "ping":
                conn.push(encode({"id": request.id, "ok": True, "pong": round(time.time(), 3)}))
                return
        if len(conn.requests) >= MAX_PENDING:
            conn.push(error_reply(None, "flooding", f"more than {MAX_PENDING} requests waiting"))
            conn.abort("flooding", flush=True)
            return
        conn.requests.append(frame)
        if not conn.serving:
            conn.serving = True
            try:
                self._workers.submit(self._serve_all, conn)
            except RuntimeError:  # shutting down
                conn.serving = False

    def yield_to_loop(self) -> None:
        """Step aside (release the interpreter) when the control loop's tick is due.

        A long pass over a thousand sockets holds the GIL in stretches; the loop, waking at its
        deadline, would wait up to a switch interval for it, again and again. So the passes
        call this between sockets: once per tick, just before it, they sleep until the loop has
        ticked (at most YIELD_MAX), and the loop runs on time with the GIL uncontended.
        """
        stats, runner = self.app.runner.stats, self.app.runner
        tick = stats.ticks
        if tick == self._yielded_tick or time.perf_counter() < runner.next_deadline - YIELD_MARGIN:
            return
        self._yielded_tick = tick
        until = time.perf_counter() + YIELD_MAX
        while stats.ticks == tick and time.perf_counter() < until:
            time.sleep(0.0002)

    def _flush(self) -> None:
        with self._dirty_lock:
            dirty, self._dirty = self._dirty, set()
        for conn in dirty:
            self.yield_to_loop()
            if conn.id not in self.connections:
                continue
            if conn.closed.is_set() and not conn.flush_first:
                self._close(conn)
                continue
            try:
                done = conn.write()
            except OSError:
                conn.abort("error")
                self._close(conn)
                continue
            if conn.closed.is_set() and (done or not conn.flush_first):
                self._close(conn)
            elif done != (not conn.writing):
                conn.writing = not done
                events = selectors.EVENT_READ | (selectors.EVENT_WRITE if conn.writing else 0)
                self._selector.modify(conn.sock, events, conn)

    def _sweep(self, now: float) -> None:
        """Heartbeats, unfinished frames past their deadline, connections being closed."""
        silent = self.heartbeat * DEAD_AFTER
        with self._lock:
            conns = list(self.connections.values())
        for conn in conns:
            if conn.closed.is_set():
                self._mark(conn)
            elif conn.serving:  # waiting for our answer is not silence: the clock restarts
                conn.last_heard = now
            elif now - conn.last_heard > silent:
                conn.abort("heartbeat")
            elif conn.partial_since is not None and \
                    now - conn.partial_since > self.limits.frame_timeout:
                conn.abort("incomplete_frame")
        for conn in conns:  # a closing connection whose output cannot drain goes anyway
            if conn.closed.is_set() and now - conn.closed_at > silent:
                self._close(conn)

    def _close(self, conn: Connection) -> None:
        with self._lock:
            if self.connections.pop(conn.id, None) is None:
                return
        try:
            self._selector.unregister(conn.sock)
        except (KeyError, ValueError, OSError):
            pass
        try:
            conn.sock.close()
        except OSError:
            pass
        conn.release()
        if conn.subscription is not None:
            self.app.stream.detach(conn.subscription)
        self.app.stream.event("client_lost", conn=conn.id, peer=conn.peer, reason=conn.reason,
                              client=conn.name)
        try:  # the loop answers within a tick; never wait on it from the I/O thread
            self.app.runner.post_nowait("link_lost", conn.id, reason=conn.reason)
        except CommandError:
            pass

    # -- requests (worker threads) ----------------------------------------------------------

    def _serve_all(self, conn: Connection) -> None:
        while not conn.closed.is_set():
            try:
                frame = conn.requests.popleft()
            except IndexError:
                break
            self._serve(conn, frame)
        conn.last_heard = time.monotonic()  # the heartbeat deadline runs from our answer
        conn.serving = False
        if conn.requests and not conn.closed.is_set():  # arrived while we were finishing
            conn.serving = True
            try:
                self._workers.submit(self._serve_all, conn)
            except RuntimeError:
                conn.serving = False

    def _serve(self, conn: Connection, frame: bytes) -> None:
        rid = None
        try:
            request = parse_request(frame)
            rid = request.id
            result = self.handle(conn, request)
            if result is not None:
                conn.send(encode({"id": rid, "ok": True, **result}), timeout=self.heartbeat)
        except ProtocolError as exc:
            rid = exc.details.pop("id", rid)
            close = exc.details.pop("close", None)
            conn.send(error_reply(rid, exc.code, exc.message, **exc.details), timeout=1.0)
            if close is not None:
                conn.abort(close, flush=True)
        except Exception as exc:  # noqa: BLE001 - a bug of ours: an error reply, never silence
            conn.send(error_reply(rid, "internal", f"{type(exc).__name__}: {exc}"), timeout=1.0)

    def _auth_mode(self) -> str:
        return "none" if self.token is None else ("control+read" if self.read_token else "control")

    def _authorize(self, conn: Connection, cmd: str) -> None:
        if self.token is None or conn.role == "control":
            return
        if cmd in CONTROL_COMMANDS:
            raise ProtocolError("unauthorized", f"`{cmd}` changes the arm's state: send "
                                "`auth` with the controller's token first")
        if cmd in READ_COMMANDS and self.read_token is not None and conn.role != "read":
            raise ProtocolError("unauthorized", f"`{cmd}` needs the read token (or the "
                                "control token): send `auth` first")

    def handle(self, conn: Connection, request: Request) -> dict | None:
        method = getattr(self, f"_do_{request.cmd}")
        try:
            self._authorize(conn, request.cmd)
            if request.cmd == "subscribe":  # replies itself, before the replay starts
                self._subscribe(conn, request.args, request.id)
                return None
            return method(conn, request.args)
        except ProtocolError as exc:
            exc.details.setdefault("id", request.id)
            raise
        except CommandError as exc:
            raise ProtocolError(exc.code, exc.message, id=request.id) from None
        except concurrent.futures.TimeoutError:
            raise ProtocolError("timeout", "the control loop did not answer in time",
                                id=request.id) from None

    def _do_hello(self, conn, args) -> dict:
        conn.name = args["client"][:100]
        return {"conn": conn.id, "heartbeat_s": self.heartbeat, "auth": self._auth_mode(),
                **self.app.describe()}

    def _do_auth(self, conn, args) -> dict:
        given = args["token"].encode()
        if self.token is not None and hmac.compare_digest(given, self.token.encode()):
            conn.role = "control"
        elif self.read_token is not None and hmac.compare_digest(given, self.read_token.encode()):
            conn.role = "read"
        else:  # one guess per connection: the reply, then the link is closed
            raise ProtocolError("unauthorized", "wrong token; closing the connection",
                                close="bad_token")
        return {"role": conn.role}

    def _do_ping(self, conn, args) -> dict:
        return {"pong": round(time.time(), 3)}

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
        """Answers once, itself, before any event (the reply is queued before the attach)."""
        if conn.subscription is not None:
            raise ProtocolError("already_subscribed", "this connection is already subscribed")
        from_seq = args["from_seq"]
        sub = Subscription(conn.push, args["telemetry"], args["every"],
                           min_seq=from_seq or 0)
        conn.subscription = sub
        stream = self.app.stream
        if from_seq is None:  # live only
            conn.send(encode({"id": rid, "ok": True, "from_seq": stream.next_seq, "live": True}))
            stream.attach(sub, stream.next_seq - 1, force=True)
            return None
        conn.send(encode({"id": rid, "ok": True, "from_seq": from_seq, "live": False,
                          "next_seq": stream.next_seq}))
        self._replayers.submit(self._replay_guarded, conn, sub, from_seq, rid)
        return None

    def _do_unsubscribe(self, conn, args) -> dict:
        if conn.subscription is not None:
            self.app.stream.detach(conn.subscription)
            conn.subscription = None
        return {}

    def _replay_guarded(self, conn: Connection, sub: Subscription, cursor: int, rid) -> None:
        """A replay that fails tells its client and closes the link: never a silent wait."""
        try:
            self._replay(conn, sub, cursor)
        except Exception as exc:  # noqa: BLE001
            conn.push(error_reply(rid, "internal", f"the replay failed: {type(exc).__name__}: "
                                  f"{exc}; resubscribe from your last seq + 1"))
            conn.abort("replay_failed", flush=True)

    def _replay(self, conn: Connection, sub: Subscription, cursor: int) -> None:
        """The log from `cursor`, then live: ring frames fill the gap the log has not caught."""
        reader = LogReader(self.app.db_path)
        misses = 0
        try:
            while not conn.closed.is_set() and not sub.dead:
                rows = reader.frames(cursor, REPLAY_PAGE, sub.telemetry)
                for seq, kind, body in rows:
                    if not conn.wait_room(timeout=self.heartbeat):
                        conn.abort("slow_reader")  # not reading: it catches up later
                        return
                    sub.offer(seq, kind, body.encode() + b"\n")
                    if sub.dead:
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
