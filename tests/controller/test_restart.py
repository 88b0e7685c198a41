"""The controller process killed mid-run (SIGKILL) and restarted on the same log: what was
written is still there, the cut-off run is marked `interrupted`, and no sequence number is
ever handed out twice. Plus the arm factory: the MuJoCo simulator when it is installed."""

from __future__ import annotations

import importlib.util
import json
import signal
import sqlite3
import subprocess
import time

import pytest

from runtime.controller.arm import simulator_available
from runtime.controller.client import Client

from ctl_helpers import ROOT, SHORT, harness_cmd, start_cli_controller, wait_status


_start = start_cli_controller


def _end(proc):
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=10)
    proc.stdout.close()
    proc.stderr.close()


def test_sigkill_mid_run_then_restart(tmp_path):
    db = str(tmp_path / "log.db")
    proc, port = _start(db)
    try:
        with Client("127.0.0.1", port) as client:
            started = client.request("submit", source=SHORT, filename="short.robot", bind=False)
            time.sleep(1.0)  # ≈ 5 s of the 12.8 s program at 5 ×
            seen = client.request("status")["next_seq"]
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        _end(proc)
    with sqlite3.connect(db) as conn:
        before = conn.execute("SELECT COUNT(*), MAX(seq) FROM telemetry WHERE run_id=?",
                              (started["run_id"],)).fetchone()
        status = conn.execute("SELECT status FROM runs WHERE id=?",
                              (started["run_id"],)).fetchone()[0]
    assert before[0] > 100 and status == "running"  # written before the kill, not yet ended
    proc, port = _start(db)
    try:
        row = wait_status(db, started["run_id"], statuses=("interrupted",), timeout=5)
        assert row["source"] == SHORT
        with Client("127.0.0.1", port) as client:
            runs = client.request("runs")["runs"]
            assert runs[0]["status"] == "interrupted"
            nxt = client.request("status")["next_seq"]
        assert nxt > seen  # numbers handed out before the crash are never reused
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=15)
        _end(proc)
    with sqlite3.connect(db) as conn:
        after = conn.execute("SELECT COUNT(*) FROM telemetry WHERE run_id=?",
                             (started["run_id"],)).fetchone()[0]
        kinds = [json.loads(r[0])["event"] for r in conn.execute(
            "SELECT body FROM events ORDER BY seq")]
    assert after == before[0]
    assert "run_interrupted" in kinds and kinds[-1] == "controller_stopped"


@pytest.mark.skipif(simulator_available(), reason="the simulator is installed")
def test_arm_sim_unavailable_is_exit_2(tmp_path):
    out = subprocess.run(harness_cmd("controller", "--port", "0", "--db", str(tmp_path / "x.db")),
                         cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert out.returncode == 2
    assert "simulator" in out.stderr and "Traceback" not in out.stderr


def test_real_simulator_runs_a_program(make_controller):
    if not simulator_available() or importlib.util.find_spec("mujoco") is None:
        pytest.skip("runtime.sim.simulator (MuJoCo) is not installed yet")
    ctl = make_controller(arm="sim", time_scale=10.0)
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT, filename="short.robot")
        row = wait_status(ctl.db_path, started["run_id"], timeout=30)
    assert row["status"] == "completed"
    assert 0.0 <= row["max_tip_error_mm"] < 50.0


def test_a_second_controller_on_the_same_log_is_refused_and_changes_nothing(make_controller, robot, tmp_path):
    import errno
    import sqlite3

    import pytest

    from runtime.controller.app import Controller, Options

    db = str(tmp_path / "shared.db")
    first = make_controller(db=db)
    before = sqlite3.connect(db).execute("SELECT key, value FROM meta ORDER BY key").fetchall()
    with pytest.raises(OSError) as info:
        Controller(robot, Options(db=db, arm="ideal", inline_check=True))
    assert info.value.errno == errno.EBUSY
    after = sqlite3.connect(db).execute("SELECT key, value FROM meta ORDER BY key").fetchall()
    assert after == before
    assert first.address  # still serving


def test_a_submitted_script_cannot_include_controller_files(robot):
    from runtime.controller.checker import check

    outcome = check('INCLUDE "/etc/passwd"\nHOME\n', "sent.robot", robot)
    assert outcome.errors and outcome.trajectory is None
    assert "INCLUDE is not available" in outcome.text
    assert "root:" not in outcome.text


def test_a_refused_include_says_to_use_send_not_where_files_are_looked_for(robot):
    """The controller reads no file, so "looked for" and "relative to the including file" misled."""
    from runtime.controller.checker import check

    outcome = check('INCLUDE "lib/stations.robot"\nHOME\n', "sent.robot", robot)
    (diagnostic,) = outcome.diagnostics
    assert diagnostic["code"] == "E015" and diagnostic["label"] == "no file is read here"
    assert diagnostic["notes"] == [] or diagnostic["notes"] == ()
    assert "robolang send" in diagnostic["help"] and "looked for" not in outcome.text


def test_rows_dropped_by_a_lagging_disk_are_recorded(tmp_path, monkeypatch):
    import sqlite3

    import runtime.controller.log as log

    monkeypatch.setattr(log, "QUEUE_MAX", 3)
    monkeypatch.setattr(log.LogWriter, "_run", lambda self: None)  # a disk that never keeps up
    db = str(tmp_path / "small.db")
    log.recover(db)
    writer = log.LogWriter(db)
    for seq in range(10):
        writer._put(("e", (seq, None, "x", "{}")))
    assert writer.dropped == 7  # seq 3..9 did not fit
    drained = [writer._queue.get_nowait() for _ in range(3)]
    writer._put(("e", (10, None, "x", "{}")))  # room again: the loss is queued first
    queued = [writer._queue.get_nowait() for _ in range(2)]
    assert queued[0] == ("lost", 3, 9, 7) and queued[1][1][0] == 10
    connection = log.connect(db)
    writer._commit(connection, drained + queued)
    connection.close()
    rows = sqlite3.connect(db).execute("SELECT key, value FROM meta WHERE key LIKE 'lost:%'").fetchall()
    assert rows == [("lost:3-9", "7")]
