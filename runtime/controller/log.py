"""The controller's durable journal in SQLite (WAL): telemetry, events and runs.

A writer thread owns the only write connection and commits in batches (every BATCH_SECONDS or
BATCH_MAX records), so the control loop only ever appends to a bounded in-memory queue. Readers
open their own connections (WAL lets them read while the writer writes).

Sequence numbers are never reused, even across a crash: records in the queue when the process
dies are lost, and the next start skips past every number that could have been handed out
(at most QUEUE_MAX + BATCH_MAX of them), recording the skip in its `controller_started` event.
"""

from __future__ import annotations

import json
import queue
import sqlite3
import threading
import time
from dataclasses import dataclass

QUEUE_MAX = 200_000  # records waiting for the disk (≈ 100 s of telemetry at 20 × 100 Hz)
BATCH_MAX = 5_000
BATCH_SECONDS = 0.1
ACTIVE = ("submitted", "running", "paused")

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT);
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY, kind TEXT NOT NULL, filename TEXT, source TEXT, client TEXT,
    status TEXT NOT NULL, reason TEXT, submitted REAL, started REAL, ended REAL,
    planned_s REAL, duration_s REAL, samples INTEGER, first_seq INTEGER, last_seq INTEGER,
    max_tip_error_mm REAL, max_joint_error_rad REAL, policy TEXT, diagnostics TEXT);
CREATE TABLE IF NOT EXISTS telemetry (seq INTEGER PRIMARY KEY, run_id INTEGER, body TEXT NOT NULL);
CREATE INDEX IF NOT EXISTS telemetry_run ON telemetry (run_id);
CREATE TABLE IF NOT EXISTS events (
    seq INTEGER PRIMARY KEY, run_id INTEGER, type TEXT NOT NULL, body TEXT NOT NULL);
"""

RUN_FIELDS = ("kind", "filename", "source", "client", "status", "reason", "submitted", "started",
              "ended", "planned_s", "duration_s", "samples", "first_seq", "last_seq",
              "max_tip_error_mm", "max_joint_error_rad", "policy", "diagnostics")


@dataclass(frozen=True)
class Recovery:
    """What opening the log found: where numbering resumes and which runs were cut off."""

    next_seq: int
    next_run_id: int
    interrupted: tuple[int, ...]
    clean: bool  # the previous controller shut down cleanly (or there was none)
    skipped: tuple[int, int] | None  # seq range skipped after a crash


def connect(path: str) -> sqlite3.Connection:
    db = sqlite3.connect(path, timeout=10.0, isolation_level=None, check_same_thread=False)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA synchronous=NORMAL")
    db.execute("PRAGMA busy_timeout=10000")
    return db


def recover(path: str) -> Recovery:
    """Create the schema, mark cut-off runs `interrupted`, find where numbering resumes."""
    db = connect(path)
    try:
        db.executescript(SCHEMA)
        row = db.execute("SELECT value FROM meta WHERE key='clean'").fetchone()
        clean = row is None or row[0] == "1"
        top = db.execute("SELECT MAX(m) FROM (SELECT MAX(seq) m FROM telemetry "
                         "UNION ALL SELECT MAX(seq) FROM events)").fetchone()[0]
        reserved = db.execute("SELECT value FROM meta WHERE key='next_seq'").fetchone()
        next_seq = max((top + 1) if top is not None else 0, int(reserved[0]) if reserved else 0)
        skipped = None
        if not clean:
            skipped = (next_seq, next_seq + QUEUE_MAX + BATCH_MAX)
            next_seq = skipped[1]
        marks = ",".join("?" * len(ACTIVE))
        cut = tuple(r[0] for r in db.execute(f"SELECT id FROM runs WHERE status IN ({marks})",
                                            ACTIVE))
        db.execute("BEGIN")
        db.execute(f"UPDATE runs SET status='interrupted', reason='controller ended during the "
                   f"run', ended=COALESCE(ended, ?) WHERE status IN ({marks})", (time.time(), *ACTIVE))
        db.execute("INSERT OR REPLACE INTO meta VALUES ('clean', '0')")
        db.execute("INSERT OR REPLACE INTO meta VALUES ('next_seq', ?)", (str(next_seq),))
        db.execute("COMMIT")
        top_run = db.execute("SELECT MAX(id) FROM runs").fetchone()[0]
        return Recovery(next_seq, (top_run or 0) + 1, cut, clean, skipped)
    finally:
        db.close()


class LogWriter:
    """The one writer: a bounded queue in front of a thread that commits in batches."""

    def __init__(self, path: str) -> None:
        self.path = path
        self._queue: queue.Queue = queue.Queue(maxsize=QUEUE_MAX)
        self._lock = threading.Lock()
        self._done = threading.Condition(self._lock)
        self._queued = 0
        self._committed = 0
        self.dropped = 0
        self._lost: list[int] | None = None  # [first seq, last seq, rows] dropped, not yet logged
        self.batches = 0
        self.rows = 0
        self.max_commit_s = 0.0
        self._thread = threading.Thread(target=self._run, name="controller-log", daemon=True)
        self._thread.start()

    # -- producers (any thread) -----------------------------------------------------------

    def record(self, kind: str, seq: int, run_id, type_, body: str) -> None:
        """A telemetry sample or an event; never blocks (drops, counted, when the disk lags)."""
        self._put(("t", (seq, run_id, body)) if kind == "telemetry"
                  else ("e", (seq, run_id, type_, body)))

    def insert_run(self, run_id: int, **fields) -> None:
        self._put(("insert", run_id, fields))

    def update_run(self, run_id: int, **fields) -> None:
        self._put(("update", run_id, fields))

    def _put(self, op) -> None:
        """Queue without blocking. When the disk lags so far that the queue is full, the row is
        dropped, but never silently: the dropped sequence range is written to `meta` (key
        `lost:FIRST-LAST`) as soon as the queue has room again."""
        with self._lock:
            try:
                if self._lost is not None:
                    self._queue.put_nowait(("lost", *self._lost))
                    self._queued += 1
                    self._lost = None
                self._queue.put_nowait(op)
                self._queued += 1
            except queue.Full:
                self.dropped += 1
                if op[0] in ("t", "e"):
                    seq = op[1][0]
                    if self._lost is None:
                        self._lost = [seq, seq, 0]
                    self._lost[1] = seq
                    self._lost[2] += 1

    def barrier(self, timeout: float = 5.0) -> bool:
        """Wait (not from the control loop) until everything queued so far is committed."""
        with self._done:
            target = self._queued
            return self._done.wait_for(lambda: self._committed >= target, timeout)

    @property
    def backlog(self) -> int:
        return self._queue.qsize()

    def close(self, clean: bool = True) -> None:
        self._put(("close", clean))
        self._thread.join(timeout=30)

    # -- the writer thread ----------------------------------------------------------------

    def _run(self) -> None:
        db = connect(self.path)
        closing = None
        try:
            while closing is None:
                ops = [self._queue.get()]
                deadline = time.monotonic() + BATCH_SECONDS
                while len(ops) < BATCH_MAX:
                    remaining = deadline - time.monotonic()
                    if remaining <= 0:
                        break
                    try:
                        ops.append(self._queue.get(timeout=remaining))
                    except queue.Empty:
                        break
                closing = self._commit(db, ops)
        finally:
            db.close()

    def _commit(self, db: sqlite3.Connection, ops: list):
        started = time.perf_counter()
        telemetry, events, closing = [], [], None
        db.execute("BEGIN")
        for op in ops:
            tag = op[0]
            if tag == "t":
                telemetry.append(op[1])
            elif tag == "e":
                events.append(op[1])
            elif tag == "insert":
                fields = {k: v for k, v in op[2].items() if k in RUN_FIELDS}
                names = ",".join(("id", *fields))
                db.execute(f"INSERT OR REPLACE INTO runs ({names}) VALUES "
                           f"({','.join('?' * (len(fields) + 1))})", (op[1], *fields.values()))
            elif tag == "update":
                fields = {k: v for k, v in op[2].items() if k in RUN_FIELDS}
                if fields:
                    sets = ",".join(f"{k}=?" for k in fields)
                    db.execute(f"UPDATE runs SET {sets} WHERE id=?", (*fields.values(), op[1]))
            elif tag == "lost":
                db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (f"lost:{op[1]}-{op[2]}", str(op[3])))
            elif tag == "close":
                closing = op[1]
        db.executemany("INSERT OR REPLACE INTO telemetry VALUES (?,?,?)", telemetry)
        db.executemany("INSERT OR REPLACE INTO events VALUES (?,?,?,?)", events)
        if closing is not None:
            db.execute("INSERT OR REPLACE INTO meta VALUES ('clean', ?)", ("1" if closing else "0",))
        db.execute("COMMIT")
        self.max_commit_s = max(self.max_commit_s, time.perf_counter() - started)
        self.batches += 1
        self.rows += len(telemetry) + len(events)
        with self._done:
            self._committed += len(ops)
            self._done.notify_all()
        return closing


class LogReader:
    """Queries, on a connection of the calling thread's own."""

    def __init__(self, path: str) -> None:
        self._db = connect(path)
        self._db.row_factory = sqlite3.Row

    def close(self) -> None:
        self._db.close()

    def frames(self, from_seq: int, limit: int = 2000, telemetry: bool = True) -> list[tuple]:
        """(seq, kind, body) in seq order from `from_seq`, at most `limit`."""
        if telemetry:
            sql = ("SELECT seq, 'telemetry', body FROM telemetry WHERE seq >= ? UNION ALL "
                   "SELECT seq, 'event', body FROM events WHERE seq >= ? ORDER BY seq LIMIT ?")
            return [tuple(r) for r in self._db.execute(sql, (from_seq, from_seq, limit))]
        sql = "SELECT seq, 'event', body FROM events WHERE seq >= ? ORDER BY seq LIMIT ?"
        return [tuple(r) for r in self._db.execute(sql, (from_seq, limit))]

    def runs(self, limit: int = 20, before: int | None = None) -> list[dict]:
        cols = [c for c in RUN_FIELDS if c not in ("source", "diagnostics")]
        sql = f"SELECT id,{','.join(cols)} FROM runs"
        args: tuple = ()
        if before is not None:
            sql += " WHERE id < ?"
            args = (before,)
        sql += " ORDER BY id DESC LIMIT ?"
        return [dict(r) for r in self._db.execute(sql, (*args, max(0, min(limit, 1000))))]

    def run(self, run_id: int) -> dict | None:
        row = self._db.execute("SELECT * FROM runs WHERE id=?", (run_id,)).fetchone()
        if row is None:
            return None
        out = dict(row)
        if out.get("diagnostics"):
            out["diagnostics"] = json.loads(out["diagnostics"])
        return out
