"""Helpers shared by the controller tests (imported by name: tests/ has no packages)."""

from __future__ import annotations

import json
import os
import re
import socket
import sqlite3
import subprocess
import sys
import time

# 12.82 s planned: a joint move, a straight line, a delay and home (641 ms of wall time at 20 ×)
SHORT = ("SPEED 50\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n"
         "MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s\nDELAY 1 s\nHOME\n")
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
HARNESS = os.path.join(os.path.dirname(__file__), "cli_harness.py")
PERIOD = 0.01


def raw_socket(controller, rcvbuf: int | None = None) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    if rcvbuf:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
    sock.settimeout(5.0)
    sock.connect(controller.address)
    return sock


def read_frames(sock: socket.socket, until, timeout: float = 5.0) -> list[dict]:
    """Frames from a raw socket until `until(frame)` is true (or the socket closes)."""
    buffer, out = b"", []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            data = sock.recv(65536)
        except socket.timeout:
            break
        if not data:
            break
        buffer += data
        *lines, buffer = buffer.split(b"\n")
        for line in lines:
            frame = json.loads(line)
            out.append(frame)
            if until(frame):
                return out
    return out


def wait_status(db: str, run_id: int, statuses=("completed", "stopped", "faulted"),
                timeout: float = 15.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with sqlite3.connect(db) as conn:
            conn.row_factory = sqlite3.Row
            row = conn.execute("SELECT * FROM runs WHERE id=?", (run_id,)).fetchone()
        if row is not None and row["status"] in statuses:
            return dict(row)
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} not {statuses} within {timeout} s")


def check_log(controller, run_id: int, planned_s: float) -> dict:
    """The run's log: samples = duration × rate (+1 for t = 0), no gaps in the sequence."""
    controller.log.barrier(5.0)
    with sqlite3.connect(controller.db_path) as conn:
        seqs = [r[0] for r in conn.execute(
            "SELECT seq FROM telemetry UNION ALL SELECT seq FROM events ORDER BY 1")]
        samples = conn.execute("SELECT COUNT(*) FROM telemetry WHERE run_id=?",
                               (run_id,)).fetchone()[0]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs))), "gap in the log's sequence numbers"
    assert abs(samples - planned_s / PERIOD) <= 1.0 + 1e-9, (samples, planned_s)
    return {"samples": samples, "seqs": len(seqs)}


def events(db: str, type_: str | None = None) -> list[dict]:
    with sqlite3.connect(db) as conn:
        rows = conn.execute("SELECT body FROM events ORDER BY seq").fetchall()
    found = [json.loads(r[0]) for r in rows]
    return [e for e in found if type_ is None or e["event"] == type_]


def front_status(controller) -> dict:
    """`status` as a client sees it: the front process adds its connections, subscribers and
    buffered bytes (they live in that process, not in the test's)."""
    from runtime.controller.client import Client

    with Client(*controller.address, timeout=30) as client:
        return client.request("status", timeout=30)


def harness_cmd(*args: str) -> list[str]:
    return [sys.executable, HARNESS, *args]


def start_cli_controller(db: str, *extra: str):
    """A controller process as users run it (checker in its worker): (process, port)."""
    proc = subprocess.Popen(harness_cmd("controller", "--port", "0", "--arm", "ideal", "--db", db,
                                        "--time-scale", "5", "--heartbeat", "0.5", *extra),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    match = re.search(r"127\.0\.0\.1:(\d+)", line)
    if not match:
        proc.kill()
        proc.wait(timeout=10)
        raise AssertionError(f"controller did not start: {line!r} {proc.stderr.read()}")
    return proc, int(match.group(1))


def next_of(client, kind: str, timeout: float = 10.0) -> dict:
    """The next event of `kind` on a subscribed client (AssertionError after `timeout` s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        event = client.next_event(timeout=0.5)
        if event and event.get("event") == kind:
            return event
    raise AssertionError(f"no {kind} event within {timeout} s")
