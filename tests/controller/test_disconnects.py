"""A client lost mid-program in every way the issue names: the program still completes, the
log has every sample (no sequence gaps, duration × rate samples), and a reconnecting client
catches up from the log by sequence number."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from runtime.controller.client import Client
from runtime.controller.protocol import encode

from ctl_helpers import ROOT, SHORT, check_log, events, harness_cmd, raw_socket, wait_status


def test_clean_close_mid_program(make_controller):
    ctl = make_controller()
    client = Client(*ctl.address)
    started = client.request("submit", source=SHORT, filename="short.robot")
    time.sleep(0.2)
    client.close()
    row = wait_status(ctl.db_path, started["run_id"])
    assert row["status"] == "completed"
    check_log(ctl, started["run_id"], started["planned_s"])
    lost = events(ctl.db_path, "client_lost")
    assert lost and lost[0]["reason"] == "closed"
    assert events(ctl.db_path, "policy_applied")[0]["policy"] == "continue"


def test_killed_client_process(make_controller, tmp_path):
    ctl = make_controller(time_scale=10.0)
    script = tmp_path / "short.robot"
    script.write_text(SHORT)
    proc = subprocess.Popen(harness_cmd("send", str(script), "--follow", "--port",
                                        str(ctl.address[1])),
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 20
        while ctl.runner.snapshot.get("state") != "running" and time.monotonic() < deadline:
            time.sleep(0.02)
        assert ctl.runner.snapshot["state"] == "running"
        time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=10)
        proc.stdout.close()
        proc.stderr.close()
    run_id = ctl.runner.snapshot["run"]["id"] if ctl.runner.snapshot["run"] else \
        ctl.runner.last_run["run"]
    row = wait_status(ctl.db_path, run_id)
    assert row["status"] == "completed"
    check_log(ctl, run_id, row["planned_s"])


def test_stalled_reader_is_dropped_and_the_arm_is_not_delayed(make_controller):
    ctl = make_controller(client_queue=64, heartbeat=0.5)
    sock = raw_socket(ctl, rcvbuf=4096)
    sock.sendall(encode({"id": 1, "cmd": "subscribe", "from_seq": 0}))
    submitter = Client(*ctl.address)
    started = submitter.request("submit", source=SHORT, filename="short.robot", bind=False)
    submitter.close()
    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 1.5:  # alive (pings) but never reading
            try:
                sock.sendall(encode({"cmd": "ping"}))
            except OSError:  # dropped by the controller: what this test expects
                break
            time.sleep(0.1)
        row = wait_status(ctl.db_path, started["run_id"])
    finally:
        sock.close()
    assert row["status"] == "completed"
    reasons = {e["reason"] for e in events(ctl.db_path, "client_lost")}
    assert "slow_reader" in reasons
    check_log(ctl, started["run_id"], started["planned_s"])
    assert ctl.runner.stats.resyncs == 0


def test_reconnect_and_resubscribe_from_the_last_sequence(make_controller):
    ctl = make_controller(time_scale=10.0)
    first = Client(*ctl.address)
    started = first.request("submit", source=SHORT, filename="short.robot")
    first.request("subscribe", from_seq=started["seq"])
    seen = []
    while len(seen) < 300:
        event = first.next_event(timeout=5)
        seen.append(event["seq"])
    first.close()  # mid-run: the program goes on (policy continue)
    time.sleep(0.3)
    with Client(*ctl.address) as second:
        second.request("subscribe", from_seq=seen[-1] + 1)
        while True:
            event = second.next_event(timeout=5)
            assert event is not None
            seen.append(event["seq"])
            if event["event"] == "run_completed":
                break
    assert seen == list(range(started["seq"], seen[-1] + 1)), "a sequence number was missed"
    check_log(ctl, started["run_id"], started["planned_s"])
    assert os.path.exists(ctl.db_path)
