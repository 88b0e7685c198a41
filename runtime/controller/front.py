"""The front process: every client socket, the fan-out to watchers, replays, tokens and limits.

It runs apart from the control loop's process so that no number of watchers costs the loop
anything: not the interpreter lock, and (at a lower priority) not the processor either. The
core sends it each numbered frame once over the channel (channel.py); the front copies it to
its subscribers in batches (`Fanout`), answers what it can alone (ping, hello, auth,
subscribe, unsubscribe, runs: the log is readable by any process), and forwards the rest to
the core, one request per connection at a time, in order.

One I/O thread (a selector over non-blocking sockets) accepts, reads frames, fans out and
writes; it never waits on a client. Limits, all global or per connection, so no client and
no number of clients can exhaust the process: `max_connections`, a byte budget for output
queued and partial input together, the per-connection queue, an idle deadline for an
unfinished frame (slowloris) and the heartbeat.

If the core goes (end of file on the channel) the front goes too; if the front dies the core
notices, applies the link-loss policy and starts another (server.py).
"""

from __future__ import annotations

import concurrent.futures
import hmac
import itertools
import json
import os
import selectors
import signal
import socket
import sys
import threading
import time
from collections import deque

from . import channel as ch
from .connection import DEAD_AFTER, MAX_PENDING, SNDBUF, Budget, Connection
from .log import LogReader
from .protocol import (CONTROL_COMMANDS, PROTOCOL_VERSION, READ_COMMANDS, FrameTooLarge,
                       ProtocolError, encode, error_reply, parse_request)
from .stream import Fanout, Subscription

REPLAY_PAGE = 2000
REPLAYERS = 4  # threads replaying the log to subscribers (and serving `runs`)
HOUSEKEEPING = 0.1  # s between heartbeat / deadline sweeps
FLUSH_MIN = 0.005  # s: the I/O thread copies and writes at most this often per watcher...
FLUSH_PER_WATCHER = 50e-6  # ...plus this per watcher (1,000 watchers: one pass per 55 ms)
LOCAL = frozenset({"ping", "hello", "auth", "subscribe", "unsubscribe", "runs"})
NICE = 10  # how far the front lowers its priority when the loop has no real-time class
BARRIER_WAIT = 2.0  # s a replay waits for the core to say the log holds what was published


class Front:
    def __init__(self, listener: socket.socket, link: socket.socket, config: dict) -> None:
        self.listener, self.link = listener, link
        self.listener.setblocking(False)
        self.link.setblocking(False)
        self.config = config
        self.heartbeat = float(config["heartbeat"])
        self.max_connections = int(config["max_connections"])
        self.frame_timeout = float(config["frame_timeout"])
        self.out_max = int(config["out_max"])
        self.token, self.read_token = config.get("token"), config.get("read_token")
        self.describe = config["describe"]
        self.db_path = config["db"]
        self.budget = Budget(int(config["max_buffered"]))
        self.fanout = Fanout(int(config["next_seq"]))
        self.connections: dict[int, Connection] = {}
        self.rejected = 0  # connections refused at the cap
        self._ids = itertools.count(int(config["first_conn"]))
        self._lock = threading.Lock()
        self._to_core = ch.Outbox(link.fileno(), limit=1 << 62)  # requests: never dropped
        self._inbox = ch.Inbox()
        self._selector = selectors.DefaultSelector()
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._dirty: set[Connection] = set()
        self._dirty_lock = threading.Lock()
        self._served: deque = deque()  # connections whose local request a worker finished
        self._poked = False
        self._io_ident: int | None = None
        self._closing = False
        self._core_gone = False
        self._barriers: dict[int, threading.Event] = {}
        self._barrier_ids = itertools.count(1)
        self._pool = concurrent.futures.ThreadPoolExecutor(REPLAYERS, "front-replay")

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

    def _tell_core(self, message: bytes) -> None:
        self._to_core.put(message)
        self._poke()

    # -- the I/O thread -------------------------------------------------------------------

    def run(self) -> None:
        self._io_ident = threading.get_ident()
        sel = self._selector
        sel.register(self.listener, selectors.EVENT_READ, None)
        sel.register(self._wake_r, selectors.EVENT_READ, "wake")
        sel.register(self.link, selectors.EVENT_READ, "core")
        link_events = selectors.EVENT_READ
        next_sweep = next_flush = time.monotonic()
        fanout = self.fanout
        try:
            while not self._closing:
                want = selectors.EVENT_READ | (selectors.EVENT_WRITE if self._to_core.pending
                                               else 0)
                if want != link_events:
                    sel.modify(self.link, want, "core")
                    link_events = want
                now = time.monotonic()
                busy = self._dirty or fanout.has_pending
                timeout = max(0.0, (min(next_sweep, next_flush) if busy else next_sweep) - now)
                for key, mask in sel.select(timeout):
                    if key.data is None:
                        self._accept()
                    elif key.data == "wake":
                        self._drain_wake()
                    elif key.data == "core":
                        if mask & selectors.EVENT_WRITE:
                            self._to_core.flush()
                        if mask & selectors.EVENT_READ:
                            self._from_core()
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
                if self._core_gone or self._to_core.broken:
                    return  # the controller is gone: so are we (the sockets close with us)
                while self._served:
                    conn = self._served.popleft()
                    conn.serving = False
                    self._next_request(conn)
                now = time.monotonic()
                if now >= next_flush and (self._dirty or fanout.has_pending):
                    # batch: one copy-and-write pass per interval, however many frames
                    fanout.fan_out()
                    self._flush()
                    next_flush = now + FLUSH_MIN + FLUSH_PER_WATCHER * fanout.subscribers
                if now >= next_sweep:
                    self._sweep(now)
                    next_sweep = now + HOUSEKEEPING
            self._goodbye()
        finally:
            self._pool.shutdown(wait=False, cancel_futures=True)

    def _goodbye(self) -> None:
        """A clean shutdown: what is queued (an error reply, the last frames) still goes."""
        with self._lock:
            conns = list(self.connections.values())
        self.fanout.fan_out()
        for conn in conns:
            conn.abort("shutdown", flush=True)
            try:
                conn.sock.setblocking(True)
                conn.sock.settimeout(0.5)
                conn.write()
            except OSError:
                pass
            self._close(conn)
        self._to_core.flush()

    def _drain_wake(self) -> None:
        self._poked = False
        try:
            while os.read(self._wake_r, 4096):
                pass
        except (BlockingIOError, OSError):
            pass

    def _from_core(self) -> None:
        try:
            data = self.link.recv(1 << 20)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self._core_gone = True
            return
        for kind, payload in self._inbox.feed(data):
            if kind == ch.FRAME:
                seq, code = ch.FRAME_HEAD.unpack_from(payload)
                self.fanout.add(seq, ch.KINDS[code], payload[ch.FRAME_HEAD.size:])
            elif kind == ch.REPLY:
                conn_id, flags = ch.CONN_HEAD.unpack_from(payload)
                self._reply(conn_id, flags, payload[ch.CONN_HEAD.size:])
            elif kind == ch.GAP:
                self._gap(*ch.SEQ_PAIR.unpack(payload))
            elif kind == ch.BARRIER:
                done = self._barriers.pop(ch.SEQ_PAIR.unpack(payload)[0], None)
                if done is not None:
                    done.set()
            elif kind == ch.SHUTDOWN:
                self._closing = True

    def _reply(self, conn_id: int, flags: int, body: bytes) -> None:
        conn = self.connections.get(conn_id)
        if conn is None:
            return  # it went while the core was serving it
        if flags & ch.REPLY_STATUS:
            body = encode(self._complete_status(json.loads(body)))
        conn.push(body)
        if flags & ch.REPLY_DONE:
            conn.serving = False
            conn.last_heard = time.monotonic()  # the heartbeat deadline runs from our answer
            self._next_request(conn)

    def _gap(self, first: int, last: int) -> None:
        """The core could not carry frames first..last to us: every live subscriber misses them.
        Each is told (an error naming the range) and closed; it resubscribes from the log."""
        self.fanout.fan_out()  # what came before the gap reaches them first
        cut = set(map(id, self.fanout.gap(first, last)))
        with self._lock:
            conns = [c for c in self.connections.values()
                     if c.subscription is not None and id(c.subscription) in cut]
        for conn in conns:
            conn.push(error_reply(None, "lagging", f"telemetry {first}..{last} could not reach "
                                  "this connection in time; resubscribe from your last seq + 1",
                                  first_seq=first, last_seq=last))
            conn.abort("lagging", flush=True)

    def _accept(self) -> None:
        for _ in range(64):
            try:
                sock, peer = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # out of descriptors, or the listener closing
                return
            with self._lock:
                full = len(self.connections) >= self.max_connections
            if full:
                self.rejected += 1
                try:
                    sock.setblocking(False)
                    sock.send(error_reply(None, "too_many_connections",
                                          f"the controller serves at most "
                                          f"{self.max_connections} connections"))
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
                              self._mark, self.out_max)
            with self._lock:
                self.connections[conn.id] = conn
            self._selector.register(sock, selectors.EVENT_READ, conn)
            self._tell_core(ch.pack_json(ch.CONNECTED, {"conn": conn.id, "peer": conn.peer}))
            conn.push(encode({"event": "hello", "protocol": PROTOCOL_VERSION, "conn": conn.id,
                              "heartbeat_s": self.heartbeat, "auth": self._auth_mode(),
                              **self.describe}))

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
        if not conn.requests and len(frame) < 64:
            try:  # a heartbeat ping: answered right here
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
        self._next_request(conn)

    def _next_request(self, conn: Connection) -> None:
        """Serve the connection's waiting requests in order, until one has to wait (the core, a
        worker): its answer calls this again."""
        while not conn.serving and conn.requests and not conn.closed.is_set():
            frame = conn.requests.popleft()
            rid = None
            try:
                request = parse_request(frame)
                rid = request.id
                self._authorize(conn, request.cmd)
                if request.cmd in LOCAL:
                    self._local(conn, request)
                else:
                    conn.serving = True
                    self._tell_core(ch.pack_json(ch.REQUEST, {
                        "conn": conn.id, "peer": conn.peer, "name": conn.name,
                        "role": conn.role, "frame": frame.decode("utf-8", "replace")}))
            except ProtocolError as exc:
                rid = exc.details.pop("id", rid)
                close = exc.details.pop("close", None)
                conn.push(error_reply(rid, exc.code, exc.message, **exc.details))
                if close is not None:
                    conn.abort(close, flush=True)

    def _authorize(self, conn: Connection, cmd: str) -> None:
        if self.token is None or conn.role == "control":
            return
        if cmd in CONTROL_COMMANDS:
            raise ProtocolError("unauthorized", f"`{cmd}` changes the arm's state: send "
                                "`auth` with the controller's token first")
        if cmd in READ_COMMANDS and self.read_token is not None and conn.role != "read":
            raise ProtocolError("unauthorized", f"`{cmd}` needs the read token (or the "
                                "control token): send `auth` first")

    def _auth_mode(self) -> str:
        return "none" if self.token is None else ("control+read" if self.read_token else "control")

    # -- what the front answers itself ----------------------------------------------------

    def _local(self, conn: Connection, request) -> None:
        cmd, args, rid = request.cmd, request.args, request.id
        if cmd == "subscribe":  # replies itself, before the replay starts
            self._subscribe(conn, args, rid)
            return
        if cmd == "runs":  # a read of the log: on a worker, the connection waits for it
            conn.serving = True
            self._pool.submit(self._runs, conn, args, rid)
            return
        if cmd == "ping":
            result: dict = {"pong": round(time.time(), 3)}
        elif cmd == "hello":
            conn.name = args["client"][:100]
            result = {"conn": conn.id, "heartbeat_s": self.heartbeat, "auth": self._auth_mode(),
                      **self.describe}
        elif cmd == "auth":
            result = self._auth(conn, args)
        else:  # unsubscribe
            if conn.subscription is not None:
                self.fanout.detach(conn.subscription)
                conn.subscription = None
            result = {}
        conn.push(encode({"id": rid, "ok": True, **result}))

    def _auth(self, conn: Connection, args: dict) -> dict:
        given = args["token"].encode()
        if self.token is not None and hmac.compare_digest(given, self.token.encode()):
            conn.role = "control"
        elif self.read_token is not None and hmac.compare_digest(given, self.read_token.encode()):
            conn.role = "read"
        else:  # one guess per connection: the reply, then the link is closed
            raise ProtocolError("unauthorized", "wrong token; closing the connection",
                                close="bad_token")
        return {"role": conn.role}

    def _runs(self, conn: Connection, args: dict, rid) -> None:
        try:
            reader = LogReader(self.db_path)
            try:
                if args["run_id"] is not None:
                    run = reader.run(args["run_id"])
                    if run is None:
                        raise ProtocolError("not_found", f"no run {args['run_id']}")
                    result: dict = {"run": run}
                else:
                    result = {"runs": reader.runs(args["limit"], args["before"])}
            finally:
                reader.close()
            conn.push(encode({"id": rid, "ok": True, **result}))
        except ProtocolError as exc:
            conn.push(error_reply(rid, exc.code, exc.message, **exc.details))
        except Exception as exc:  # noqa: BLE001 - an error reply, never silence
            conn.push(error_reply(rid, "internal", f"{type(exc).__name__}: {exc}"))
        self._served.append(conn)
        self._poke()

    def _complete_status(self, reply: dict) -> dict:
        """The core's status plus what only the front knows: who is connected."""
        with self._lock:
            conns = list(self.connections.values())
        run = reply.get("run")
        if run:  # the bound link by name, as `clients` names it (None: unbound)
            conn_id = run.get("bound_by")
            holder = self.connections.get(conn_id) if conn_id is not None else None
            reply["run"] = {**run, "bound_by": None if conn_id is None else {
                "conn": conn_id, "peer": holder and holder.peer,
                "client": holder and holder.name}}
        reply.update({
            "clients": [{"conn": c.id, "peer": c.peer, "client": c.name,
                         "subscribed": c.subscription is not None} for c in conns[:100]],
            "connections": len(conns), "subscribers": self.fanout.subscribers,
            "buffered_bytes": self.budget.used, "refused_connections": self.rejected,
            "front": {"pid": os.getpid(), "next_seq": self.fanout.next_seq}})
        return reply

    def _subscribe(self, conn: Connection, args: dict, rid) -> None:
        """Answers once, itself, before any event (the reply is queued before the attach)."""
        if conn.subscription is not None:
            raise ProtocolError("already_subscribed", "this connection is already subscribed")
        from_seq = args["from_seq"]
        sub = Subscription(conn.push, args["telemetry"], args["every"], min_seq=from_seq or 0)
        conn.subscription = sub
        fanout = self.fanout
        if from_seq is None:  # live only
            conn.push(encode({"id": rid, "ok": True, "from_seq": fanout.next_seq, "live": True}))
            fanout.attach(sub, fanout.next_seq - 1, force=True)
            return
        conn.push(encode({"id": rid, "ok": True, "from_seq": from_seq, "live": False,
                          "next_seq": fanout.next_seq}))
        self._pool.submit(self._replay_guarded, conn, sub, from_seq, rid)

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
        reader = LogReader(self.db_path)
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
                    # twice with nothing new after the core said the log holds all it was
                    # given: the numbers in between were never written (a crash skip, or
                    # records the log had to drop): go live past them
                    misses = 0 if rows else misses + 1
                    if self.fanout.attach(sub, cursor - 1, force=misses >= 2) is not None:
                        return
                    self._barrier()
        finally:
            reader.close()

    def _barrier(self) -> None:
        """Wait (a replay thread) until the core's log has committed what it has published."""
        token = next(self._barrier_ids)
        done = threading.Event()
        self._barriers[token] = done
        self._tell_core(ch.pack(ch.BARRIER, ch.SEQ_PAIR.pack(token, 0)))
        done.wait(BARRIER_WAIT)
        self._barriers.pop(token, None)

    # -- writing and housekeeping (the I/O thread) ----------------------------------------

    def _flush(self) -> None:
        with self._dirty_lock:
            dirty, self._dirty = self._dirty, set()
        for conn in dirty:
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
            elif conn.partial_since is not None and now - conn.partial_since > self.frame_timeout:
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
            self.fanout.detach(conn.subscription)
        self._tell_core(ch.pack_json(ch.LOST, {"conn": conn.id, "peer": conn.peer,
                                               "reason": conn.reason, "client": conn.name}))


def _recv_exact(link: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = link.recv(size - len(data))
        if not chunk:
            raise SystemExit("the controller went before configuring its front")
        data += chunk
    return data


def read_config(link: socket.socket, timeout: float = 30.0) -> dict:
    """The first message on the channel, read to its last byte and no further (frames
    follow it at once): the front's configuration."""
    link.settimeout(timeout)
    kind, length = ch.HEADER.unpack(_recv_exact(link, ch.HEADER.size))
    if kind != ch.CONFIG:
        raise SystemExit("the channel did not start with the configuration")
    return json.loads(_recv_exact(link, length))


def serve(listener: socket.socket, link: socket.socket, process: bool = False) -> None:
    """Run a front on these sockets until the controller closes it or goes away. As its own
    process it takes the niceness the core asks for (a loop at 1 × that could not get a
    real-time class: the front yields the processor to it; otherwise clients come first)
    and keeps to the cores it is given (all but the loop's: sched.py), before it starts a
    thread, so that its threads keep to them too."""
    config = read_config(link)
    if process:
        settle(config)
    Front(listener, link, config).run()


def settle(config: dict) -> None:
    """This process's niceness and cores, as the configuration asks (where permitted)."""
    if config.get("nice"):
        try:
            os.nice(int(config["nice"]))
        except OSError:
            pass
    cpus = config.get("cpus")
    if cpus and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, set(cpus))
        except (OSError, ValueError):
            pass


def main(argv: list[str]) -> int:
    """`python -c ... front LISTENER_FD LINK_FD`: the front as its own process."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the controller's to handle
    listener = socket.socket(fileno=int(argv[0]))
    link = socket.socket(fileno=int(argv[1]))
    serve(listener, link, process=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
