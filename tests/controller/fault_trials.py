"""Fault injection shared by the bounded suite (test_faults.py) and the soak
(benchmarks/soak_controller.py): randomized link losses under each policy, hostile frames,
many watchers. Each trial returns what it saw; the caller asserts (or counts) the outcome."""

from __future__ import annotations

import json
import selectors
import socket
import sqlite3
import struct
import threading
import time
from dataclasses import dataclass

from runtime.controller.client import Client, LinkError

from ctl_helpers import SHORT, wait_status

WAYS = ("close", "reset", "silent", "half_close")


@dataclass(frozen=True)
class Trial:
    policy: str
    way: str
    delay: float
    run_id: int
    applied: bool  # the policy was applied (the link was lost before the run ended)
    status: str  # the run's final status
    ok: bool
    why: str = ""


def _expected(policy: str, applied: bool) -> str:
    if not applied:
        return "completed"
    return {"continue": "completed", "stop": "stopped", "hold": "completed"}[policy]


def _stopped_in_the_last_ramp(db_path: str, run_id: int, ramp_s: float = 1.0) -> bool:
    """A stop that began within the last ramp of the program may reach the program's end while
    braking: the run then completes (every motion ends at rest), which the policy allows."""
    with sqlite3.connect(db_path) as db:
        planned = db.execute("SELECT planned_s FROM runs WHERE id=?", (run_id,)).fetchone()[0]
        taus = [json.loads(r[0]).get("tau") for r in db.execute(
            "SELECT body FROM events WHERE type='run_stopping' AND run_id=?", (run_id,))]
    return bool(taus) and planned is not None and all(
        t is not None and t >= planned - ramp_s for t in taus)


def disconnect_trial(ctl, rng, policy: str) -> Trial:
    """Submit bound to a link, lose the link one of WAYS after a random delay, and check the
    run ends as the policy says (hold: paused until a second client resumes it)."""
    way = rng.choice(WAYS)
    delay = rng.uniform(0.0, 0.6)
    client = Client(*ctl.address, heartbeat=False)
    beating = threading.Event()
    beating.set()

    def beat() -> None:  # our own heartbeat, so that "silent" can stop it
        while beating.is_set() and not client.closed.is_set():
            try:
                client.send({"cmd": "ping"})
            except LinkError:
                return
            time.sleep(client.heartbeat / 3)

    threading.Thread(target=beat, daemon=True).start()
    started = client.request("submit", source=SHORT, filename="short.robot", home_first=True,
                             timeout=60)
    run_id = started["run_id"]
    time.sleep(delay)
    beating.clear()
    if way == "reset":
        client.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        client.close()
    elif way == "half_close":
        client.sock.shutdown(socket.SHUT_WR)
    elif way == "close":
        client.close()
    # silent: no pings; the heartbeat deadline drops it
    ends = ("completed", "stopped", "faulted", "paused") if policy == "hold" else \
        ("completed", "stopped", "faulted")
    try:
        row = wait_status(ctl.db_path, run_id, statuses=ends, timeout=60)
        if row["status"] == "paused":
            with Client(*ctl.address) as other:
                other.request("resume", bind=False)
            row = wait_status(ctl.db_path, run_id, timeout=60)
    finally:
        if not client.closed.is_set():
            client.close()
    ctl.log.barrier(5.0)
    with sqlite3.connect(ctl.db_path) as db:
        applied = any(json.loads(r[0]).get("run") == run_id for r in db.execute(
            "SELECT body FROM events WHERE type='policy_applied'"))
    want = _expected(policy, applied)
    ok = row["status"] == want or (want == "stopped" and row["status"] == "completed"
                                   and _stopped_in_the_last_ramp(ctl.db_path, run_id))
    return Trial(policy, way, round(delay, 3), run_id, applied, row["status"], ok,
                 "" if ok else f"expected {want}")


def log_has_no_gaps(db_path: str) -> bool:
    """Every sequence number from the first to the last, once (one controller lifetime)."""
    with sqlite3.connect(db_path) as db:
        seqs = [r[0] for r in db.execute(
            "SELECT seq FROM telemetry UNION ALL SELECT seq FROM events ORDER BY 1")]
    return seqs == list(range(seqs[0], seqs[0] + len(seqs)))


def completed_runs_have_every_sample(db_path: str, period: float = 0.01) -> list[int]:
    """Runs that completed without a pause whose sample count is not duration / period + 1."""
    bad = []
    with sqlite3.connect(db_path) as db:
        runs = db.execute("SELECT id, planned_s, samples FROM runs WHERE status='completed' "
                          "AND kind='program'").fetchall()
        paused = {json.loads(r[0])["run"] for r in db.execute(
            "SELECT body FROM events WHERE type IN ('run_pausing', 'run_stopping')")}
        for run_id, planned, samples in runs:
            logged = db.execute("SELECT COUNT(*) FROM telemetry WHERE run_id=?",
                                (run_id,)).fetchone()[0]
            if logged != samples or (run_id not in paused and
                                     abs(samples - planned / period - 1) > 1.0 + 1e-9):
                bad.append(run_id)
    return bad


#: Frames a hostile client sends: each gets one error reply and the connection stays usable.
HOSTILE = [
    b"{not json", b"\xff\xfe\x00garbage", b"[1, 2]", b"42", b'"cmd"', b"null", b'{"id": 1}',
    b'{"id": 1, "cmd": 7}', b'{"id": 1, "cmd": "launch_missiles"}', b'{"id": 1, "cmd": ""}',
    b'{"id": 1, "cmd": "submit"}', b'{"id": 1, "cmd": "submit", "source": 42}',
    b'{"id": 1, "cmd": "submit", "source": null}',
    b'{"id": 1, "cmd": "submit", "source": "HOME", "bind": "yes"}',
    b'{"id": 1, "cmd": "submit", "source": "HOME", "files": "a"}',
    b'{"id": 1, "cmd": "submit", "source": "HOME", "files": ["a"], "lines": [[0, 1]]}',
    b'{"id": 1, "cmd": "submit", "source": "HOME", "files": ["a"], "lines": [[0, 1, 99]]}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": "zero"}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": true}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": 1.5}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": -1}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": 100000000000000000000}',
    b'{"id": 1, "cmd": "subscribe", "from_seq": 1e20}',
    b'{"id": 1, "cmd": "subscribe", "every": 0}',
    b'{"id": 1, "cmd": "subscribe", "every": 100000000000000000000}',
    b'{"id": 1, "cmd": "runs", "before": 9223372036854775808}',
    b'{"id": 1, "cmd": "runs", "run_id": 9223372036854775808}',
    b'{"id": 1, "cmd": "runs", "run_id": -9223372036854775809}',
    b'{"id": 1, "cmd": "runs", "limit": 9223372036854775808}',
    b'{"id": 1, "cmd": "runs", "limit": "all"}',
    b'{"id": 1, "cmd": "runs", "from_seq": ' + b"9" * 5000 + b"}",
    b'{"id": ' + b"9" * 5000 + b', "cmd": "ping"}',
    b'{"id": NaN, "cmd": "ping"}', b'{"id": Infinity, "cmd": "ping"}',
    b'{"id": [1], "cmd": "ping"}', b'{"id": {"a": 1}, "cmd": "ping"}',
    b'{"id": true, "cmd": "ping"}', b'{"id": 1, "cmd": "ping", "extra": 1}',
    b'{"id": 1, "cmd": "ping", "cmd": "stop"}',  # a duplicate key: the last wins, a valid stop
    b'{"id": 1, "cmd": "hello", "client": 5}', b'{"id": 1, "cmd": "auth"}',
    b'{"id": 1, "cmd": "resume", "bind": 1}', b'{"id": 1, "cmd": "home", "bind": null, "x": 1}',
    b'{"id": 1, "cmd": "\\u0000"}', b'{"id": 1, "cmd": "ping\\n"}',
    b"[" * 100000 + b"]" * 100000, b'{"a":' * 50000 + b"1" + b"}" * 50000,
    b"\x00" * 1000, b"{" + b" " * 500000 + b"}", b'{"id": 1, "cmd": "status"}\r',
    b'{"id":"' + b"x" * 100000 + b'", "cmd": "ping"}',
    b'{"id": 1, "cmd": "subscribe", "telemetry": "no"}', b'\xef\xbb\xbf{"cmd": "ping"}',
]


def hostile_session(address) -> tuple[int, int, bool]:
    """Send every HOSTILE frame on one connection, then a ping: (replies, errors, alive)."""
    sock = socket.create_connection(address, timeout=10)
    try:
        for frame in HOSTILE:
            sock.sendall(frame + b"\n")
        sock.sendall(b'{"id": "last", "cmd": "ping"}\n')
        buffer, replies, errors, alive = b"", 0, 0, False
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not alive:
            data = sock.recv(1 << 20)
            if not data:
                break
            buffer += data
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                frame = json.loads(line)
                if "ok" in frame:
                    replies += 1
                    errors += frame["ok"] is False
                    alive = alive or frame.get("id") == "last"
        return replies, errors, alive
    finally:
        sock.close()


class Watchers:
    """`count` raw subscribers in this process, read with one selector, pinging every beat."""

    def __init__(self, address, count: int, every: int = 1) -> None:
        self.sel = selectors.DefaultSelector()
        self.socks = []
        self.buffers: dict = {}
        self.done: set = set()
        self.lost = 0
        for _ in range(count):
            s = socket.create_connection(address, timeout=30)
            s.sendall(json.dumps({"id": 1, "cmd": "subscribe", "every": every}).encode() + b"\n")
            s.setblocking(False)
            self.sel.register(s, selectors.EVENT_READ)
            self.socks.append(s)
            self.buffers[s] = b""

    def pump(self, seconds: float, ping_every: float, until_event: str | None = None) -> None:
        """Read for `seconds` (or until every watcher saw `until_event`)."""
        end = time.monotonic() + seconds
        next_ping = 0.0
        while time.monotonic() < end:
            if time.monotonic() >= next_ping:
                for s in self.socks:
                    try:
                        s.send(b'{"cmd":"ping"}\n')
                    except OSError:
                        pass
                next_ping = time.monotonic() + ping_every
            for key, _ in self.sel.select(0.02):
                s = key.fileobj
                try:
                    data = s.recv(1 << 20)
                except BlockingIOError:
                    continue
                except OSError:
                    data = b""
                if not data:
                    self.sel.unregister(s)
                    self.lost += 1
                    continue
                if until_event is not None and s not in self.done:
                    chunk = self.buffers[s] + data
                    if f'"event":"{until_event}"'.encode() in chunk:
                        self.done.add(s)
                    self.buffers[s] = chunk[-200:]
            if until_event is not None and len(self.done) + self.lost >= len(self.socks):
                return

    def close(self) -> None:
        for s in self.socks:
            s.close()
        self.sel.close()


def submit_and_wait(ctl, source: str = SHORT, timeout: float = 60) -> dict:
    with Client(*ctl.address) as client:
        started = client.request("submit", source=source, bind=False, home_first=True,
                                 timeout=timeout)
    return wait_status(ctl.db_path, started["run_id"], timeout=timeout)
