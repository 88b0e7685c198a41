"""Fault injection (issue 11), bounded to run in a minute or two on 2 cores: randomized link
losses under every policy, a controller killed with SIGKILL and restarted, hostile frames, many
watchers, and the resource limits (connections, buffered bytes, unfinished frames), the token
beyond loopback. Timeouts are generous; nothing asserts on wall time."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time

import pytest

from runtime.controller.client import Client, LinkError, RequestFailed
from runtime.controller.lifeline import descendants
from runtime.controller.protocol import ProtocolError, encode, parse_request

from ctl_helpers import (ROOT, SHORT, events, front_status, harness_cmd, raw_socket,
                         read_frames, start_cli_controller, wait_status)
from fault_trials import (HOSTILE, Watchers, completed_runs_have_every_sample, disconnect_trial,
                          hostile_session, log_has_no_gaps)

TRIALS = 24  # per policy


@pytest.mark.parametrize("policy", ["continue", "hold", "stop"])
def test_randomized_disconnects(make_controller, policy):
    ctl = make_controller(link_loss=policy, time_scale=30.0, heartbeat=0.25)
    rng = random.Random(f"disconnects-{policy}")
    trials = [disconnect_trial(ctl, rng, policy) for _ in range(TRIALS)]
    failed = [t for t in trials if not t.ok]
    assert not failed, failed
    assert any(t.applied for t in trials) and any(not t.applied for t in trials) or \
        policy == "continue"
    assert log_has_no_gaps(ctl.db_path)
    assert completed_runs_have_every_sample(ctl.db_path) == []


def test_hostile_frames_each_get_one_reply_and_the_run_goes_on(make_controller):
    ctl = make_controller(time_scale=10.0)
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT, bind=False)
        replies, errors, alive = hostile_session(ctl.address)
        assert alive and replies == len(HOSTILE) + 1
        assert errors == len(HOSTILE) - 2  # the duplicate-key stop and the \r status are fine
        assert client.request("ping")["ok"]
    row = wait_status(ctl.db_path, started["run_id"], statuses=("completed", "stopped"))
    assert row["status"] in ("completed", "stopped")  # one hostile frame is a valid `stop`


@pytest.mark.parametrize("frame", [
    b'{"cmd": "subscribe", "from_seq": 100000000000000000000}',
    b'{"cmd": "subscribe", "from_seq": 9223372036854775808}',
    b'{"cmd": "subscribe", "from_seq": -1}',
    b'{"cmd": "subscribe", "every": 0}',
    b'{"cmd": "runs", "before": 9223372036854775808}',
    b'{"cmd": "runs", "run_id": 9223372036854775808}',
    b'{"cmd": "runs", "limit": -1}',
])
def test_huge_integers_are_bad_field_at_the_boundary(frame):
    with pytest.raises(ProtocolError) as info:
        parse_request(frame)
    assert info.value.code == "bad_field"


def test_an_integer_of_5000_digits_is_bad_json():
    with pytest.raises(ProtocolError) as info:
        parse_request(b'{"cmd": "runs", "limit": ' + b"9" * 5000 + b"}")
    assert info.value.code == "bad_json"


def test_huge_integers_on_the_wire_get_bad_field_and_the_connection_lives(make_controller):
    ctl = make_controller()
    sock = raw_socket(ctl)
    try:
        for rid, frame in enumerate([
                {"cmd": "subscribe", "from_seq": 10 ** 20},
                {"cmd": "runs", "before": 2 ** 63}, {"cmd": "runs", "run_id": 2 ** 63}], 1):
            sock.sendall(encode({"id": rid, **frame}))
        sock.sendall(encode({"id": "end", "cmd": "ping"}))
        got = read_frames(sock, lambda f: f.get("id") == "end", timeout=10)
    finally:
        sock.close()
    replies = {f["id"]: f for f in got if "ok" in f}
    assert [replies[i]["error"]["code"] for i in (1, 2, 3)] == ["bad_field"] * 3
    assert replies["end"]["ok"]


def test_subscribe_from_seq_answers_once(make_controller):
    ctl = make_controller()
    sock = raw_socket(ctl)
    try:
        sock.sendall(encode({"id": 7, "cmd": "subscribe", "from_seq": 0}))
        sock.sendall(encode({"id": 8, "cmd": "ping"}))
        got = read_frames(sock, lambda f: f.get("id") == 8, timeout=10)
        time.sleep(0.3)
        sock.settimeout(0.5)
        got += read_frames(sock, lambda f: False, timeout=0.5)
    finally:
        sock.close()
    assert len([f for f in got if f.get("id") == 7 and "ok" in f]) == 1


def test_subscribe_beyond_the_end_delivers_nothing_earlier(make_controller):
    ctl = make_controller()
    ahead = ctl.stream.next_seq + 300  # about 1.5 s of idle telemetry and events
    with Client(*ctl.address) as client:
        reply = client.request("subscribe", from_seq=ahead)
        assert reply["from_seq"] == ahead and reply["next_seq"] < ahead
        started = client.request("submit", source=SHORT, bind=False)  # events and samples
        seen = []
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            event = client.next_event(timeout=1.0)
            if event is not None:
                seen.append(event["seq"])
                if len(seen) > 20:
                    break
    assert seen and min(seen) >= ahead, seen[:5]
    assert seen == sorted(seen) and len(set(seen)) == len(seen)
    wait_status(ctl.db_path, started["run_id"])


def test_a_replay_that_dies_tells_the_client(make_controller, monkeypatch):
    import runtime.controller.log as log

    ctl = make_controller(front_process=False)  # the patch must reach the front's code

    def broken(self, *args, **kwargs):
        raise OverflowError("Python int too large to convert to SQLite INTEGER")

    monkeypatch.setattr(log.LogReader, "frames", broken)
    with Client(*ctl.address) as client:
        client.request("subscribe", from_seq=0)
        with pytest.raises(LinkError):  # the link is closed after the error: never a silent wait
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                client.next_event(timeout=0.5)
    deadline = time.monotonic() + 10
    while not [e for e in events(ctl.db_path, "client_lost") if e["reason"] == "replay_failed"]:
        assert time.monotonic() < deadline, "the connection was not closed as replay_failed"
        time.sleep(0.05)


def test_the_replay_error_reaches_the_client_as_a_reply(make_controller, monkeypatch):
    import runtime.controller.log as log

    ctl = make_controller(front_process=False)  # the patch must reach the front's code
    monkeypatch.setattr(log.LogReader, "frames", lambda self, *a, **k: 1 / 0)
    sock = raw_socket(ctl)
    try:
        sock.sendall(encode({"id": 5, "cmd": "subscribe", "from_seq": 0}))
        got = read_frames(sock, lambda f: f.get("ok") is False, timeout=10)
    finally:
        sock.close()
    errors = [f for f in got if f.get("ok") is False]
    assert errors and errors[0]["id"] == 5 and errors[0]["error"]["code"] == "internal"


def test_a_control_loop_that_dies_answers_every_command(make_controller, monkeypatch):
    ctl = make_controller()

    def broken_tick():
        raise RuntimeError("a bug in the loop")

    monkeypatch.setattr(ctl.runner, "_tick", broken_tick)
    deadline = time.monotonic() + 10
    while ctl.runner.died is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert ctl.runner.died and "a bug in the loop" in ctl.runner.died
    with Client(*ctl.address) as client:
        for cmd in ("pause", "stop", "home"):
            with pytest.raises(RequestFailed) as info:
                client.request(cmd, timeout=10)
            assert info.value.code == "internal" and "control loop has stopped" in str(info.value)


def _alive(pid: int, start: int) -> bool:
    from runtime.controller.lifeline import _stat

    info = _stat(pid)
    if info is None or info[1] != start:
        return False
    with open(f"/proc/{pid}/stat", "rb") as handle:  # a zombie is dead, just not reaped yet
        state = handle.read().rsplit(b")", 1)[1].split()[0]
    return state != b"Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_kill_9_takes_the_children_and_restart_requires_home(tmp_path):
    db = str(tmp_path / "log.db")
    proc, port = start_cli_controller(db)  # checks in a worker process, as users run it
    try:
        with Client("127.0.0.1", port) as client:
            started = client.request("submit", source=SHORT, bind=False, timeout=60)
            time.sleep(0.5)
        children = descendants(proc.pid)
        names = []
        for pid in children:
            with open(f"/proc/{pid}/cmdline", "rb") as handle:
                names.append(handle.read().replace(b"\0", b" ").decode(errors="replace"))
        assert any("runtime.controller.checker" in n for n in names), names  # the checker's worker
        assert any("runtime.controller.front" in n for n in names), names  # the sockets' process
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 30
        while any(_alive(p, s) for p, s in children.items()) and time.monotonic() < deadline:
            time.sleep(0.1)
        survivors = [p for p, s in children.items() if _alive(p, s)]
        for pid in survivors:
            os.kill(pid, signal.SIGKILL)
        assert not survivors, f"children outlived the controller: {survivors}"
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(timeout=10)
        proc.stdout.close()
        proc.stderr.close()
    proc, port = start_cli_controller(db)
    try:
        wait_status(db, started["run_id"], statuses=("interrupted",), timeout=20)
        with Client("127.0.0.1", port) as client:
            status = client.request("status")
            assert status["at_home"] is False and status["homed"] is False
            with pytest.raises(RequestFailed) as info:
                client.request("submit", source=SHORT, timeout=60)
            assert info.value.code == "not_at_home"
            assert "did not stop cleanly" in str(info.value) and "robolang home" in str(info.value)
            home = client.request("home", bind=False)
            wait_status(db, home["run_id"], timeout=30)
            assert client.request("status")["at_home"] is True
            again = client.request("submit", source=SHORT, bind=False, timeout=60)
            assert wait_status(db, again["run_id"], timeout=60)["status"] == "completed"
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        proc.stdout.close()
        proc.stderr.close()
    assert descendants(proc.pid) == {}


def test_a_clean_stop_needs_no_home(robot, tmp_path):
    from runtime.controller.app import Controller, Options

    options = Options(db=str(tmp_path / "clean.db"), arm="ideal", inline_check=True,
                      time_scale=20.0)
    Controller(robot, options).start().close()
    second = Controller(robot, options).start()
    try:
        assert second.runner.homed and second.runner.snapshot["at_home"]
    finally:
        second.close()


def test_many_watchers_all_see_the_run_and_it_keeps_every_sample(make_controller):
    import threading

    # a loaded test machine can starve this process's readers for seconds: generous limits
    ctl = make_controller(time_scale=5.0, heartbeat=5.0, client_queue=65536)
    watchers = Watchers(ctl.address, 300)
    started: dict = {}
    try:
        deadline = time.monotonic() + 60
        while front_status(ctl)["subscribers"] < 300 and time.monotonic() < deadline:
            watchers.pump(0.1, ping_every=1.0)
        assert front_status(ctl)["subscribers"] == 300

        def submit() -> None:  # on a thread: the watchers keep reading meanwhile
            with Client(*ctl.address, timeout=30) as client:
                started.update(client.request("submit", source=SHORT, bind=False, timeout=60))

        thread = threading.Thread(target=submit)
        thread.start()
        watchers.pump(90, ping_every=1.0, until_event="run_completed")
        thread.join(timeout=60)
        assert watchers.lost == 0
        assert len(watchers.done) == 300
    finally:
        watchers.close()
    row = wait_status(ctl.db_path, started["run_id"])
    assert row["status"] == "completed"
    assert completed_runs_have_every_sample(ctl.db_path) == []


def test_connections_beyond_the_cap_are_refused(make_controller):
    ctl = make_controller(max_connections=3)
    held = [raw_socket(ctl) for _ in range(3)]
    try:
        for sock in held:
            assert read_frames(sock, lambda f: f.get("event") == "hello")[0]["event"] == "hello"
        extra = raw_socket(ctl)
        frames = read_frames(extra, lambda f: "ok" in f)
        extra.close()
        assert frames and frames[0]["error"]["code"] == "too_many_connections"
        held[0].sendall(encode({"id": "s", "cmd": "status"}))  # a fourth link would be refused
        status = read_frames(held[0], lambda f: f.get("id") == "s")[-1]
        assert status["refused_connections"] == 1 and status["connections"] == 3
    finally:
        for sock in held:
            sock.close()


def test_slowloris_unfinished_frame_is_dropped(make_controller):
    ctl = make_controller(frame_timeout=0.5, heartbeat=1.0)
    sock = raw_socket(ctl)
    try:
        deadline = time.monotonic() + 20
        closed = False
        while time.monotonic() < deadline and not closed:
            try:
                sock.sendall(b" ")  # a byte at a time, never a newline; never silent
            except OSError:
                closed = True
            time.sleep(0.1)
            closed = closed or not any(c["peer"].endswith(str(sock.getsockname()[1]))
                                       for c in front_status(ctl)["clients"])
    finally:
        sock.close()
    assert closed
    deadline = time.monotonic() + 10
    while not [e for e in events(ctl.db_path, "client_lost") if e["reason"] == "incomplete_frame"]:
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_unfinished_frames_are_capped_globally(make_controller):
    ctl = make_controller(max_buffered=3 << 20, frame_timeout=30.0, heartbeat=2.0)
    socks = [raw_socket(ctl) for _ in range(8)]
    try:
        chunk = b"x" * (900 * 1024)  # under the 1 MiB frame limit, no newline
        for sock in socks:
            try:
                sock.sendall(chunk)
            except OSError:
                pass
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            overloaded = [e for e in events(ctl.db_path, "client_lost")
                          if e["reason"] == "overloaded"]
            if len(overloaded) >= 5:
                break
            time.sleep(0.1)
        assert len(overloaded) >= 5  # 3 MiB holds three of the eight
        assert front_status(ctl)["buffered_bytes"] <= 3 << 20
    finally:
        for sock in socks:
            sock.close()
    with Client(*ctl.address) as client:  # still serving
        assert client.request("ping")["ok"]


def test_state_changes_need_the_token(make_controller):
    ctl = make_controller(token="s3cret")
    with Client(*ctl.address) as client:
        assert client.hello["auth"] == "control"
        assert client.request("status")["state"] == "idle"  # read-only: no token needed
        client.request("subscribe", telemetry=False)
        for cmd, fields in (("submit", {"source": SHORT}), ("stop", {}), ("home", {}),
                            ("pause", {}), ("resume", {}), ("release", {})):
            with pytest.raises(RequestFailed) as info:
                client.request(cmd, **fields)
            assert info.value.code == "unauthorized"
    with Client(*ctl.address) as wrong:
        with pytest.raises(RequestFailed) as info:
            wrong.request("auth", token="guess")
        assert info.value.code == "unauthorized"
        with pytest.raises(LinkError):  # one guess per connection
            for _ in range(50):
                wrong.request("ping", timeout=1)
                time.sleep(0.05)
    with Client(*ctl.address, token="s3cret") as client:
        started = client.request("submit", source=SHORT, bind=False)
        assert wait_status(ctl.db_path, started["run_id"])["status"] == "completed"


def test_a_read_token_guards_telemetry(make_controller):
    ctl = make_controller(token="control-secret", read_token="read-secret")
    with Client(*ctl.address) as client:
        with pytest.raises(RequestFailed) as info:
            client.request("status")
        assert info.value.code == "unauthorized"
    with Client(*ctl.address, token="read-secret") as reader:
        assert reader.request("status")["state"] == "idle"
        with pytest.raises(RequestFailed):
            reader.request("stop")


def test_beyond_loopback_without_a_token_is_refused(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROBOLANG_CONTROLLER")}
    out = subprocess.run(harness_cmd("controller", "--host", "0.0.0.0", "--port", "0", "--arm",
                                     "ideal", "--db", str(tmp_path / "x.db")),
                         cwd=ROOT, capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 2
    assert "token" in out.stderr and "Traceback" not in out.stderr
    assert not (tmp_path / "x.db").exists()  # refused before binding or opening anything


def test_beyond_loopback_with_a_token_warns(tmp_path):
    token = tmp_path / "token"
    token.write_text("s3cret\n")
    # 192.0.2.1 (TEST-NET-1, RFC 5737) is on no interface here: the warning is printed, then
    # the bind fails (exit 2); no traffic leaves loopback
    out = subprocess.run(harness_cmd("controller", "--host", "192.0.2.1", "--port", "0", "--arm",
                                     "ideal", "--db", str(tmp_path / "x.db"), "--token-file",
                                     str(token)),
                         cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert "warning" in out.stderr and "beyond loopback" in out.stderr
    assert out.returncode == 2 and "Traceback" not in out.stderr


def test_cli_clients_send_the_token(make_controller, tmp_path, capsys, monkeypatch):
    from runtime.cli.main import main

    ctl = make_controller(token="s3cret")
    port = str(ctl.address[1])
    monkeypatch.delenv("ROBOLANG_CONTROLLER_TOKEN", raising=False)
    assert main(["stop", "--port", port]) == 1
    assert "unauthorized" in capsys.readouterr().err
    token = tmp_path / "token"
    token.write_text("s3cret\n")
    assert main(["stop", "--port", port, "--token-file", str(token)]) == 0
    monkeypatch.setenv("ROBOLANG_CONTROLLER_TOKEN", "s3cret")
    assert main(["home", "--port", port]) == 0
    assert main(["status", "--port", port]) == 0
