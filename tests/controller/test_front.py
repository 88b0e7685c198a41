"""Issue 11: the sockets and the fan-out live in a front process fed by one channel.

A dead front is noticed (the loop keeps running the program, the link-loss policy applies to
the bound run, a new front takes the same port); a killed controller takes its front along;
across the channel the frames keep their order, and frames it could not carry are a gap
that live subscribers are told of, never a silent hole. Nothing here asserts on wall time.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from runtime.controller import channel as ch
from runtime.controller.client import Client, LinkError

from ctl_helpers import ROOT, SHORT, events, front_status, raw_socket, wait_status
from fault_trials import completed_runs_have_every_sample, log_has_no_gaps
from runtime.controller.protocol import encode

PALLET = open(os.path.join(ROOT, "examples", "palletize.robot")).read()  # 90 s planned


def _wait(predicate, timeout: float = 30.0, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _gone(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            return handle.read().rsplit(b")", 1)[1].split()[0] == b"Z"
    except OSError:
        return True


# -- the channel on its own -------------------------------------------------------------------


def test_outbox_keeps_order_and_announces_what_it_could_not_carry():
    ours, theirs = socket.socketpair(socket.AF_UNIX, socket.SOCK_STREAM)
    ours.setblocking(False)
    box = ch.Outbox(ours.fileno(), limit=4096)
    body = b'{"event":"telemetry","seq":0,' + b"x" * 300 + b"}\n"
    for seq in range(3000):  # nobody reads: the kernel's buffer, then ours, then a gap
        box.frame(seq, ch.pack_frame(seq, "telemetry", body))
    assert box.dropped > 0
    inbox = ch.Inbox()
    got, gaps = [], []
    theirs.setblocking(False)

    def drain() -> None:
        while True:
            try:
                data = theirs.recv(1 << 16)
            except BlockingIOError:
                return
            for kind, payload in inbox.feed(data):
                if kind == ch.FRAME:
                    got.append(ch.FRAME_HEAD.unpack_from(payload)[0])
                elif kind == ch.GAP:
                    gaps.append(ch.SEQ_PAIR.unpack(payload))

    drain()
    for seq in range(3000, 3100):  # room again: the gap is announced before the next frame
        box.frame(seq, ch.pack_frame(seq, "telemetry", body))
        drain()
    box.flush()
    drain()
    assert got == sorted(got) and len(set(got)) == len(got)
    assert len(gaps) == 1
    first, last = gaps[0]
    assert last - first + 1 == box.dropped
    assert set(got) | set(range(first, last + 1)) == set(range(3100))  # nothing silent
    assert max(s for s in got if s < first) == first - 1 and min(s for s in got if s > last) \
        == last + 1
    ours.close()
    theirs.close()


def test_a_message_split_across_reads_is_reassembled():
    message = ch.pack_frame(7, "event", b'{"event":"x"}\n') + ch.pack_reply(3, b"{}\n")
    inbox = ch.Inbox()
    out = []
    for i in range(len(message)):
        out += inbox.feed(message[i:i + 1])
    assert [kind for kind, _ in out] == [ch.FRAME, ch.REPLY]


# -- the front process ------------------------------------------------------------------------


def test_the_front_is_its_own_process(make_controller):
    ctl = make_controller()
    pid = ctl.server.front_pid
    assert pid is not None and pid != os.getpid()
    status = front_status(ctl)
    assert status["front"]["pid"] == pid and status["fronts_started"] == 1
    # faster than real time the clients' heartbeats matter as much as the loop: no nice
    assert os.getpriority(os.PRIO_PROCESS, pid) == os.getpriority(os.PRIO_PROCESS, 0)


def test_at_real_time_without_a_real_time_class_the_front_yields(make_controller):
    ctl = make_controller(time_scale=1.0, realtime=False)
    assert ctl.scheduling.loop == "normal"
    pid = ctl.server.front_pid
    _wait(lambda: os.getpriority(os.PRIO_PROCESS, pid) > os.getpriority(os.PRIO_PROCESS, 0),
          what="the front to lower its priority")


@pytest.mark.parametrize("policy", ["continue", "hold", "stop"])
def test_a_dead_front_is_noticed_the_policy_applies_and_a_new_front_serves(make_controller,
                                                                           policy):
    ctl = make_controller(link_loss=policy, time_scale=5.0, heartbeat=1.0)
    client = Client(*ctl.address, timeout=30)
    started = client.request("submit", source=SHORT, timeout=60)  # bound to this link
    _wait(lambda: ctl.runner.snapshot.get("state") == "running", what="the run to start")
    old = ctl.server.front_pid
    ticks = ctl.runner.stats.ticks
    os.kill(old, signal.SIGKILL)
    with pytest.raises(LinkError):  # the front held our socket: it is gone with it
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            client.request("ping", timeout=2)
            time.sleep(0.05)
    client.close()
    _wait(lambda: ctl.server.front_pid not in (None, old), what="a new front")
    ctl.log.barrier(5.0)
    ended = events(ctl.db_path, "front_ended")
    assert len(ended) == 1 and ended[0]["pid"] == old and ended[0]["connections"] >= 1
    lost = [e for e in events(ctl.db_path, "client_lost") if e["reason"] == "front_ended"]
    assert lost and started["run_id"] and ctl.runner.died is None
    assert ctl.runner.stats.ticks > ticks  # the loop never stopped
    with Client(*ctl.address, timeout=30) as again:  # the same port, a new front
        assert again.request("status")["fronts_started"] == 2
        if policy == "hold":
            _wait(lambda: ctl.runner.snapshot.get("state") == "paused", what="hold")
            again.request("resume", bind=False)
    row = wait_status(ctl.db_path, started["run_id"], timeout=60)
    assert row["status"] == {"continue": "completed", "hold": "completed",
                             "stop": "stopped"}[policy]
    applied = events(ctl.db_path, "policy_applied")
    assert len(applied) == 1 and applied[0]["reason"] == "front_ended"
    assert applied[0]["policy"] == policy
    assert log_has_no_gaps(ctl.db_path)
    assert completed_runs_have_every_sample(ctl.db_path) == []


def test_a_stalled_front_gets_a_gap_notice_and_the_log_fills_it(make_controller, monkeypatch):
    monkeypatch.setattr(ch, "OUTBOX_MAX", 32 * 1024)  # a small buffer for the stalled front
    ctl = make_controller(time_scale=20.0, heartbeat=5.0, client_queue=65536)
    sock = raw_socket(ctl)
    sock.sendall(encode({"id": 1, "cmd": "subscribe"}))
    buffer, frames = b"", []

    def read(until, timeout=30.0):
        nonlocal buffer
        deadline = time.monotonic() + timeout
        sock.settimeout(0.5)
        while time.monotonic() < deadline:
            try:
                data = sock.recv(1 << 16)
            except socket.timeout:
                continue
            if not data:
                return False
            buffer += data
            *lines, buffer = buffer.split(b"\n")
            for line in lines:
                frames.append(json.loads(line))
                if until(frames[-1]):
                    return True
        return False

    assert read(lambda f: f.get("event") == "telemetry")
    started = None
    with Client(*ctl.address, timeout=30) as client:
        started = client.request("submit", source=SHORT, bind=False)  # 2,000 samples/s
    pid = ctl.server.front_pid
    os.kill(pid, signal.SIGSTOP)
    try:
        _wait(lambda: ctl.server.front.outbox.dropped > 0, what="the channel to fill")
    finally:
        os.kill(pid, signal.SIGCONT)
    assert read(lambda f: f.get("ok") is False)  # the notice, then the link closes
    notice = frames[-1]
    assert notice["error"]["code"] == "lagging"
    first, last = notice["error"]["first_seq"], notice["error"]["last_seq"]
    seqs = [f["seq"] for f in frames if "seq" in f]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # in order, none missing before
    assert seqs[-1] < first <= last
    assert not read(lambda f: False, timeout=2.0)  # closed after the notice
    sock.close()
    wait_status(ctl.db_path, started["run_id"])
    with Client(*ctl.address, timeout=30) as client:  # resubscribing fills the hole from the log
        client.request("subscribe", from_seq=seqs[-1] + 1)
        again = []
        while len(again) < last - seqs[-1] + 5:
            event = client.next_event(timeout=10)
            assert event is not None
            again.append(event["seq"])
    assert again == list(range(seqs[-1] + 1, seqs[-1] + 1 + len(again)))
    assert ctl.server.front_pid == pid  # stalled, not dead: the same front goes on
    assert log_has_no_gaps(ctl.db_path)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_controller_takes_its_front_even_without_the_watchdog(tmp_path):
    """No lifeline (checks inline): the front still goes, at end of file on its channel."""
    script = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "from kinematics import load_robot\n"
        "from runtime.controller.app import Controller, Options\n"
        "ctl = Controller(load_robot(None), Options(db=sys.argv[2], arm='ideal',"
        " inline_check=True, lifeline=False)).start()\n"
        "print(ctl.server.front_pid, flush=True)\n"
        "import time; time.sleep(120)\n")
    proc = subprocess.Popen([sys.executable, "-c", script, ROOT, str(tmp_path / "k.db")],
                            stdout=subprocess.PIPE, text=True)
    try:
        front = int(proc.stdout.readline())
        assert not _gone(front)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        _wait(lambda: _gone(front), what="the front to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        proc.stdout.close()


def test_a_hung_front_is_killed_and_replaced(make_controller, monkeypatch):
    import runtime.controller.server as server

    monkeypatch.setattr(ch, "OUTBOX_MAX", 32 * 1024)
    monkeypatch.setattr(server, "STALLED_AFTER", 1.0)
    ctl = make_controller(time_scale=20.0)
    with Client(*ctl.address, timeout=30) as client:  # 90 s planned: 4.5 s of samples
        started = client.request("submit", source=PALLET, bind=False, timeout=60)
    hung = ctl.server.front_pid
    os.kill(hung, signal.SIGSTOP)  # alive, never reading again
    try:
        _wait(lambda: ctl.server.front_pid not in (None, hung), what="a new front")
    finally:
        if not _gone(hung):
            os.kill(hung, signal.SIGCONT)
    _wait(lambda: _gone(hung), what="the hung front to be killed")
    with Client(*ctl.address, timeout=30) as client:
        assert client.request("status")["fronts_started"] == 2
        client.request("stop")  # (if it is still running)
    row = wait_status(ctl.db_path, started["run_id"])
    assert row["status"] in ("stopped", "completed") and ctl.runner.died is None
    ctl.log.barrier(5.0)
    (ended,) = events(ctl.db_path, "front_ended")
    assert "stopped reading" in ended["reason"] and ended["pid"] == hung
    assert log_has_no_gaps(ctl.db_path)


def _policy(tid: int) -> int:
    return os.sched_getscheduler(tid) & ~getattr(os, "SCHED_RESET_ON_FORK", 0)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux thread ids")
def test_at_real_time_the_loop_is_first_and_no_child_inherits_it(make_controller):
    import threading

    ctl = make_controller(time_scale=1.0)
    loop = ctl.runner._thread.native_id
    got = ctl.scheduling.loop
    with Client(*ctl.address, timeout=30) as client:
        assert client.request("status")["loop"]["sched"] == got
    if got != "fifo":
        pytest.skip(f"real-time classes are not permitted here (the loop got {got!r})")
    assert _policy(loop) == os.SCHED_FIFO
    helpers = [t for t in threading.enumerate() if t.name.startswith("controller-")
               and t.name not in ("controller-loop", "controller-front")]
    assert {t.name for t in helpers} >= {"controller-log", "controller-link"}
    assert all(_policy(t.native_id) == os.SCHED_RR for t in helpers)
    assert os.sched_getparam(loop).sched_priority > max(
        os.sched_getparam(t.native_id).sched_priority for t in helpers)
    front = ctl.server.front_pid
    assert _policy(front) == os.SCHED_OTHER  # the front (and the checker) never inherit it
    assert os.getpriority(os.PRIO_PROCESS, front) == os.getpriority(os.PRIO_PROCESS, 0)
    assert _policy(threading.get_native_id()) == os.SCHED_OTHER  # nor the test's own thread


def test_faster_than_real_time_stays_in_the_normal_class(make_controller):
    ctl = make_controller(time_scale=20.0)
    assert ctl.scheduling.loop == "normal"
    assert _policy(ctl.runner._thread.native_id) == os.SCHED_OTHER
