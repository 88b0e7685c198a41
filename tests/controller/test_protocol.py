"""Hostile and malformed input never stops the controller or the running program; two
clients at once; a script with errors is refused with its diagnostics."""

from __future__ import annotations

import json
import socket
import time

import pytest

from runtime.controller.client import Client, RequestFailed
from runtime.controller.protocol import (MAX_FRAME, FrameReader, FrameTooLarge, ProtocolError,
                                         encode, parse_request)

from ctl_helpers import SHORT, check_log, raw_socket, read_frames, wait_status


@pytest.mark.parametrize("frame, code", [
    (b"{not json", "bad_json"),
    (b"\xff\xfe\x00garbage", "bad_json"),
    (b"[1, 2]", "bad_request"),
    (b'{"id": 1}', "bad_request"),
    (b'{"id": 1, "cmd": "launch_missiles"}', "unknown_command"),
    (b'{"id": 1, "cmd": "submit"}', "bad_field"),
    (b'{"id": 1, "cmd": "submit", "source": 42}', "bad_field"),
    (b'{"id": 1, "cmd": "subscribe", "from_seq": "zero"}', "bad_field"),
    (b'{"id": 1, "cmd": "subscribe", "from_seq": true}', "bad_field"),
    (b'{"id": 1, "cmd": "ping", "extra": 1}', "bad_field"),
    (b'{"id": [1], "cmd": "ping"}', "bad_field"),
    (b"[" * 100000 + b"]" * 100000, "bad_json"),
])
def test_parse_request_errors(frame, code):
    with pytest.raises(ProtocolError) as info:
        parse_request(frame)
    assert info.value.code == code


def test_frame_reader_limits():
    reader = FrameReader(limit=10)
    assert reader.feed(b'{"a":1}\n{"b"') == [b'{"a":1}']
    assert reader.feed(b":2}\n") == [b'{"b":2}']
    with pytest.raises(FrameTooLarge):
        reader.feed(b"x" * 11)


def test_bad_messages_never_stop_the_controller(make_controller):
    ctl = make_controller(time_scale=10.0)
    with Client(*ctl.address) as client:
        started = client.request("submit", source=SHORT, filename="short.robot")
        sock = raw_socket(ctl)
        garbage = [b"{not json", b"\x00\xff\x13\x37" * 50, b"[]", b'{"cmd": 7}',
                   b'{"id": 2, "cmd": "nope"}', b'{"id": 3, "cmd": "runs", "limit": "all"}',
                   b'{"id": 4, "cmd": "subscribe", "every": 0}']
        for frame in garbage:
            sock.sendall(frame + b"\n")
        sock.sendall(b'{"id": 99, "cmd": "ping"}\n')
        frames = read_frames(sock, lambda f: f.get("id") == 99)
        errors = [f for f in frames if f.get("ok") is False]
        assert len(errors) == len(garbage)
        assert {e["error"]["code"] for e in errors} >= {"bad_json", "bad_request",
                                                         "unknown_command", "bad_field"}
        assert frames[-1]["ok"] is True
        # a frame over the limit closes that connection only
        huge = raw_socket(ctl)
        try:
            huge.sendall(b"x" * (MAX_FRAME + 10))
        except OSError:
            pass
        closed = read_frames(huge, lambda f: False, timeout=3)
        assert not closed or closed[-1]["error"]["code"] == "frame_too_large"
        huge.close()
        sock.close()
        assert client.request("ping")["ok"]
        row = wait_status(ctl.db_path, started["run_id"])
    assert row["status"] == "completed"
    check_log(ctl, started["run_id"], started["planned_s"])


def test_two_clients_see_the_same_stream(make_controller):
    ctl = make_controller()
    a, b = Client(*ctl.address), Client(*ctl.address)
    try:
        a.request("subscribe")
        b.request("subscribe")
        started = a.request("submit", source=SHORT)
        got = {}
        for name, client in (("a", a), ("b", b)):
            seqs = []
            while True:
                event = client.next_event(timeout=5)
                assert event is not None
                seqs.append(event["seq"])
                if event["event"] == "run_completed":
                    break
            got[name] = seqs
        assert got["a"] == got["b"]
        assert got["a"] == list(range(got["a"][0], got["a"][-1] + 1))
        assert len(b.request("status")["clients"]) == 2
    finally:
        a.close()
        b.close()
    check_log(ctl, started["run_id"], started["planned_s"])


def test_script_with_errors_is_refused_with_diagnostics(make_controller):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        with pytest.raises(RequestFailed) as info:
            client.request("submit", source="SPEED 50\nMOVEJ JOINTS(0, 0)\n", filename="bad.robot")
        error = info.value.error
        assert info.value.code == "check_failed"
        assert [d["code"] for d in error["diagnostics"]] == ["E012"]
        assert "bad.robot:2" in error["text"]
        run = client.request("runs", run_id=error["run_id"])["run"]
        assert run["status"] == "refused" and run["diagnostics"][0]["code"] == "E012"
        assert client.request("status")["state"] == "idle"


def test_cli_send_refused_prints_diagnostics(make_controller, tmp_path, capsys):
    from cli_harness import main

    ctl = make_controller()
    bad = tmp_path / "bad.robot"
    bad.write_text("MOVEJ JOINTS(0, 0)\n")
    assert main(["send", str(bad), "--port", str(ctl.address[1])]) == 1
    out = capsys.readouterr().out
    assert "E012" in out and "refused" in out
    good = tmp_path / "good.robot"
    good.write_text(SHORT)
    assert main(["send", str(good), "--follow", "--port", str(ctl.address[1])]) == 0
    out = capsys.readouterr().out
    assert "completed" in out and "max tool-tip error 0.000 mm" in out
    assert main(["runs", "--port", str(ctl.address[1])]) == 0
    assert "refused" in capsys.readouterr().out
    assert main(["status", "--port", str(ctl.address[1]), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["state"] == "idle"


def test_cli_connection_refused_is_exit_2(capsys):
    from cli_harness import main

    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    assert main(["status", "--port", str(port)]) == 2
    assert "cannot connect" in capsys.readouterr().err
    time.sleep(0)


def test_follow_reports_joint_error_in_degrees_not_radians():
    """`send --follow` spoke rad while every other command prints degrees (audit)."""
    from runtime.cli.controller_cmd import tracking_line

    line = tracking_line({"max_tip_error_mm": 4.221, "max_joint_error_rad": 0.016110})
    assert line == ("tracking: max tool-tip error 4.221 mm, max joint error 0.923 deg "
                    "(setpoint vs actual)")
