"""Link-loss policies on a heartbeat timeout (the client goes silent; TCP stays up), and the
controlled stop: it decelerates inside the acceleration limits and then holds."""

from __future__ import annotations

import time

import numpy as np
import pytest

from runtime.controller.client import Client, RequestFailed
from runtime.controller.protocol import encode

from ctl_helpers import SHORT, events, raw_socket, read_frames, wait_status

PALLET = open(__import__("os").path.join(__import__("ctl_helpers").ROOT, "examples",
                                         "palletize.robot")).read()  # 90 s planned


def _silent_submitter(ctl, source=PALLET):
    """Submit bound to this link, then say nothing more (no pings): a dead client."""
    sock = raw_socket(ctl)
    sock.sendall(encode({"id": 1, "cmd": "submit", "source": source, "filename": "p.robot"}))
    frames = read_frames(sock, lambda f: f.get("id") == 1, timeout=10)
    reply = frames[-1]
    assert reply["ok"], reply
    return sock, reply


def _ref_samples(db, run_id):
    import json
    import sqlite3
    with sqlite3.connect(db) as conn:
        rows = conn.execute("SELECT body FROM telemetry WHERE run_id=? ORDER BY seq",
                            (run_id,)).fetchall()
    return [json.loads(r[0]) for r in rows]


def test_policy_stop_on_heartbeat_timeout(make_controller, robot):
    ctl = make_controller(link_loss="stop", heartbeat=0.2)
    sock, reply = _silent_submitter(ctl)
    try:
        row = wait_status(ctl.db_path, reply["run_id"], timeout=10)
    finally:
        sock.close()
    assert row["status"] == "stopped"
    assert row["duration_s"] < reply["planned_s"] / 2
    lost = [e for e in events(ctl.db_path, "client_lost") if e["reason"] == "heartbeat"]
    assert lost, "the silent client was not dropped by the heartbeat deadline"
    applied = events(ctl.db_path, "policy_applied")
    assert applied and applied[0]["policy"] == "stop"
    ctl.log.barrier()
    samples = _ref_samples(ctl.db_path, reply["run_id"])
    q = np.array([s["q_ref"] for s in samples])
    accel = np.diff(q, n=2, axis=0) / 0.01 ** 2
    assert np.all(np.abs(accel) <= np.array(robot.max_accels) * 1.02 + 1e-6)
    assert samples[-1]["rate"] == 0.0
    time.sleep(0.1)
    snap = ctl.runner.snapshot
    assert snap["state"] == "stopped" and np.allclose(snap["q"], q[-1])  # holding there


def test_policy_hold_pauses_until_a_client_resumes(make_controller):
    ctl = make_controller(link_loss="hold", heartbeat=0.2, time_scale=5.0)
    sock, reply = _silent_submitter(ctl, SHORT)
    try:
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline and not events(ctl.db_path, "run_paused"):
            time.sleep(0.05)
        assert events(ctl.db_path, "run_paused"), "hold did not pause the run"
        tau = ctl.runner.snapshot["run"]["tau"]
        time.sleep(0.3)
        assert ctl.runner.snapshot["state"] == "paused"
        assert ctl.runner.snapshot["run"]["tau"] == tau  # held in place
        with Client(*ctl.address) as other:
            assert other.request("resume")["state"] == "running"
            row = wait_status(ctl.db_path, reply["run_id"])
    finally:
        sock.close()
    assert row["status"] == "completed"


def test_stop_from_a_new_connection_and_then_home(make_controller):
    ctl = make_controller()
    with Client(*ctl.address) as first:
        started = first.request("submit", source=PALLET, filename="p.robot")
        time.sleep(0.3)
        with Client(*ctl.address) as stranger:
            assert stranger.request("stop")["run_id"] == started["run_id"]
        row = wait_status(ctl.db_path, started["run_id"])
        assert row["status"] == "stopped"
        with pytest.raises(RequestFailed) as refused:
            first.request("submit", source=SHORT)
        assert refused.value.code == "not_at_home"
        home = first.request("home")
        assert wait_status(ctl.db_path, home["run_id"])["status"] == "completed"
        again = first.request("submit", source=SHORT)
        assert wait_status(ctl.db_path, again["run_id"])["status"] == "completed"


def test_pause_resume_and_busy(make_controller):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT)
        with pytest.raises(RequestFailed) as busy:
            client.request("submit", source=SHORT)
        assert busy.value.code == "busy"
        assert client.request("pause")["state"] == "paused"
        time.sleep(0.3)
        assert ctl.runner.snapshot["run"]["rate"] == 0.0
        client.request("resume")
        row = wait_status(ctl.db_path, started["run_id"])
    assert row["status"] == "completed"
    assert row["duration_s"] > started["planned_s"] + 0.3  # the pause is part of the run
