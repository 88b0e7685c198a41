"""The controller from the CLI as a new user meets it (issue 10): one-shot commands never bind
a run, scripts with INCLUDE are sent as one program with its file table, refusals name the
flag to type, `runs --run` reads as text, usage errors exit 2 with the subcommand's usage, and
the default log lives in the user's state directory."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest

from runtime.cli.main import main
from runtime.controller.client import Client, RequestFailed

from ctl_helpers import ROOT, SHORT, events, wait_status

PALLET = open(os.path.join(ROOT, "examples", "palletize.robot")).read()  # 90 s planned


def _port(ctl) -> str:
    return str(ctl.address[1])


def _bound_and_lost(ctl):
    """Submit bound to a link, then close it: policy hold pauses the run."""
    client = Client(*ctl.address)
    reply = client.request("submit", source=PALLET, filename="p.robot", timeout=60)
    client.close()
    wait_status(ctl.db_path, reply["run_id"], statuses=("paused",), timeout=20)
    return reply


def test_resume_from_the_cli_does_not_bind_the_run_to_its_own_link(make_controller, capsys):
    ctl = make_controller(link_loss="hold", time_scale=20.0, heartbeat=1.0)
    reply = _bound_and_lost(ctl)
    assert main(["resume", "--port", _port(ctl)]) == 0
    assert "resume: run" in capsys.readouterr().out
    time.sleep(1.0)  # long past the one-shot link's close
    assert ctl.runner.snapshot["state"] == "running", ctl.runner.snapshot
    assert ctl.runner.snapshot["run"]["bound"] is False
    applied = events(ctl.db_path, "policy_applied")
    assert len(applied) == 1  # only the submitter's loss, not the resumer's
    assert main(["stop", "--port", _port(ctl)]) == 0
    wait_status(ctl.db_path, reply["run_id"], timeout=20)


def test_home_from_the_cli_does_not_bind_the_home_run(make_controller, capsys):
    ctl = make_controller(link_loss="hold", time_scale=2.0)
    with Client(*ctl.address) as client:  # leave the arm away from home
        started = client.request("submit", source="SPEED 50\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n",
                                 bind=False)
        wait_status(ctl.db_path, started["run_id"], timeout=30)
    assert main(["home", "--port", _port(ctl)]) == 0
    home_run = ctl.runner.snapshot["run"] or {}
    time.sleep(0.5)
    assert not events(ctl.db_path, "policy_applied")
    deadline = time.monotonic() + 30
    while not ctl.runner.snapshot["at_home"] and time.monotonic() < deadline:
        time.sleep(0.05)
    assert ctl.runner.snapshot["at_home"], (home_run, ctl.runner.snapshot)


@pytest.fixture
def included(tmp_path):
    lib = tmp_path / "lib"
    lib.mkdir()
    (lib / "stations.robot").write_text(
        "POS above = XYZPR(300, 0, 250, -90, 0)\nPROC visit\n  MOVEJ above\n"
        "  MOVES XYZPR(300, 0, 200, -90, 0) SPEED 50 mm/s\nEND\n")
    main_file = tmp_path / "main.robot"
    main_file.write_text('SPEED 40\nINCLUDE "lib/stations.robot"\nCALL visit\nHOME\n')
    return tmp_path, main_file


def test_send_with_include_runs_and_telemetry_names_the_included_file(make_controller, included,
                                                                       capsys, monkeypatch):
    folder, _ = included
    monkeypatch.chdir(folder)
    ctl = make_controller()
    assert main(["send", "main.robot", "--follow", "--port", _port(ctl)]) == 0
    out = capsys.readouterr().out
    assert "completed" in out
    assert "lib/stations.robot:3" in out  # MOVEJ above, inside the included PROC
    ctl.log.barrier()
    import json
    import sqlite3
    with sqlite3.connect(ctl.db_path) as db:
        rows = [json.loads(r[0]) for r in db.execute("SELECT body FROM telemetry WHERE run_id "
                                                      "IS NOT NULL ORDER BY seq")]
    places = {(r["file"], r["line"]) for r in rows if r["line"] is not None}
    assert ("lib/stations.robot", 3) in places and ("lib/stations.robot", 4) in places
    assert ("main.robot", 4) in places  # HOME


def test_send_with_include_diagnostics_name_the_file_and_line(make_controller, included, capsys,
                                                               monkeypatch):
    folder, main_file = included
    (folder / "lib" / "stations.robot").write_text(
        "PROC visit\n  MOVEJ JOINTS(0, 0)\nEND\n")  # E012 on line 2 of the included file
    monkeypatch.chdir(folder)
    ctl = make_controller()
    assert main(["send", "main.robot", "--port", _port(ctl)]) == 1
    out = capsys.readouterr().out
    assert "E012" in out and "lib/stations.robot:2:" in out
    assert "MOVEJ JOINTS(0, 0)" in out  # the code frame shows the included file's line
    with Client(*ctl.address) as client:
        run = client.request("runs", limit=1)["runs"][0]
        full = client.request("runs", run_id=run["id"])["run"]
    assert full["diagnostics"][0]["span"]["file"] == "lib/stations.robot"
    assert full["diagnostics"][0]["span"]["line"] == 2


def test_send_with_a_missing_include_is_reported_locally(make_controller, tmp_path, capsys):
    script = tmp_path / "main.robot"
    script.write_text('INCLUDE "nowhere.robot"\nHOME\n')
    ctl = make_controller()
    assert main(["send", str(script), "--port", _port(ctl)]) == 1
    out = capsys.readouterr().out
    assert "E015" in out and "main.robot:1" in out
    assert ctl.stream.next_seq > 0 and not events(ctl.db_path, "run_submitted")


def test_the_controller_still_refuses_include_in_submitted_text(make_controller):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        with pytest.raises(RequestFailed) as info:
            client.request("submit", source='INCLUDE "/etc/passwd"\nHOME\n',
                           files=["a.robot"], lines=[[0, 1, 3]])
    assert info.value.code == "check_failed"
    assert "INCLUDE is not available" in info.value.error["text"]


@pytest.mark.parametrize("files, lines", [
    (["a.robot"], [[0, 1, 2]]),  # covers 2 of 3 lines
    (["a.robot"], [[1, 1, 3]]),  # no file 1
    ([], [[0, 1, 3]]),
    (["a.robot"], [[0, 1, "3"]]),
    (["a.robot"], None),
])
def test_a_bad_file_table_is_bad_field(make_controller, files, lines):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        with pytest.raises(RequestFailed) as info:
            client.request("submit", source="SPEED 50\nHOME\n", files=files, lines=lines)
    assert info.value.code == "bad_field"


def test_not_at_home_refusal_names_the_cli_flag(make_controller, tmp_path, capsys):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        started = client.request("submit", source="SPEED 50\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n",
                                 bind=False)
        wait_status(ctl.db_path, started["run_id"])
    script = tmp_path / "s.robot"
    script.write_text(SHORT)
    assert main(["send", str(script), "--port", _port(ctl)]) == 1
    err = capsys.readouterr().err
    assert "--home" in err and "home_first" not in err
    assert main(["send", str(script), "--home", "--port", _port(ctl)]) == 0


def test_runs_run_prints_human_times_and_no_none(make_controller, capsys):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT, bind=False)
        wait_status(ctl.db_path, started["run_id"])
    assert main(["runs", "--run", str(started["run_id"]), "--port", _port(ctl)]) == 0
    out = capsys.readouterr().out
    assert "None" not in out
    assert re.search(r"submitted: \d{4}-\d\d-\d\d \d\d:\d\d:\d\d", out), out
    assert not re.search(r": 1\d{9}\.", out)  # no raw Unix timestamp


def test_watch_every_zero_is_a_usage_error(capsys):
    assert main(["watch", "--every", "0", "--port", "1"]) == 2
    assert "--every" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["send", "watch", "runs", "status", "controller"])
def test_a_wrong_subcommand_flag_prints_that_subcommands_usage(command):
    out = subprocess.run([sys.executable, "-m", "runtime.cli.main", command, "--no-such-flag",
                          "x.robot"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert f"usage: robolang {command}" in out.stderr
    assert "--no-such-flag" in out.stderr


def test_default_db_is_in_the_users_state_directory(tmp_path):
    env = {**os.environ, "XDG_STATE_HOME": str(tmp_path / "state")}
    help_text = subprocess.run([sys.executable, "-m", "runtime.cli.main", "controller", "--help"],
                               cwd=ROOT, capture_output=True, text=True, timeout=60, env=env).stdout
    assert "XDG_STATE_HOME" in help_text and "~/.local/state/robolang" in help_text
    work = tmp_path / "cwd"
    work.mkdir()
    proc = subprocess.Popen([sys.executable, os.path.join(ROOT, "tests", "controller",
                                                          "cli_harness.py"),
                             "controller", "--port", "0", "--arm", "ideal"],
                            cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        assert str(tmp_path / "state" / "robolang" / "controller.db") in line, line
    finally:
        proc.terminate()
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()
    assert os.path.exists(tmp_path / "state" / "robolang" / "controller.db")
    assert os.listdir(work) == []  # nothing written where the user stood
