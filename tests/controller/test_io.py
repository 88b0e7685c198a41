"""Digital I/O in the controller (docs/io.md, docs/protocol.md): clients set inputs, programs set
outputs, and a WAIT really waits: the arm holds until the client-set input matches or the
timeout passes, whatever the planned trace's seconds. Every change and every wait's start and
end is an event in the stream and the log.

The language compiles SET and WAIT elsewhere; here the submitted program's trace is built by
hand (tests/io_support.py) and handed to the controller in place of the checker's."""

from __future__ import annotations

import time

import numpy as np
import pytest

from io_support import io_checked
from runtime.cli.main import main
from runtime.controller import trajectory as traj
from runtime.controller.checker import Outcome
from runtime.controller.client import Client, RequestFailed
from runtime.controller.io import WaitPoint
from runtime.controller.protocol import ProtocolError, parse_request

from ctl_helpers import events, next_of, wait_status

PROGRAM = """\
MOVEJ JOINTS(30, 90, -90, -60, 0)
SET OUT[1] ON
WAIT IN[3] ON TIMEOUT 5 s
SET OUT[1] OFF
SET OUT[2] ON
HOME
"""
PLANNED_HOLD = 2.5  # s the trace says the wait held; the controller must not use it


@pytest.fixture(scope="module")
def io_trajectory(robot):
    plan = io_checked(PROGRAM, robot, [(PLANNED_HOLD, "met")]).plan
    return traj.from_plan(plan)


@pytest.fixture(scope="module")
def no_timeout(robot):
    """The same program waiting with no timeout: a slow test machine cannot make it time out."""
    plan = io_checked(PROGRAM.replace(" TIMEOUT 5 s", ""), robot, [(PLANNED_HOLD, "met")]).plan
    return traj.from_plan(plan)


def _controller(make_controller, trajectory, **options):
    ctl = make_controller(**options)
    ctl.checker.check = lambda source, filename, inputs=None: Outcome(0, (), "", trajectory)
    return ctl




def test_the_trajectory_carries_its_io_points(io_trajectory):
    kinds = [(type(p).__name__, p.channel, p.on, p.line) for p in io_trajectory.io]
    assert kinds == [("OutputPoint", 1, True, 2), ("WaitPoint", 3, True, 3),
                     ("OutputPoint", 1, False, 4), ("OutputPoint", 2, True, 5)]
    wait = io_trajectory.io[1]
    assert isinstance(wait, WaitPoint) and wait.planned_ticks == 250 and wait.timeout == 5.0
    shifted = traj.concat(io_trajectory, io_trajectory)
    assert shifted.io[4].tick == io_trajectory.io[0].tick + io_trajectory.ticks


def test_a_wait_holds_the_arm_until_a_client_sets_the_input(make_controller, no_timeout):
    ctl = _controller(make_controller, no_timeout)
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        assert next_of(client, "output_changed")["on"] is True
        started = next_of(client, "wait_started")
        assert (started["channel"], started["on"], started["line"], started["timeout_s"]) == \
            (3, True, 3, None)
        first = client.request("status")
        deadline = time.monotonic() + 10
        while True:  # until it has held longer than the planned 2.5 s
            status = client.request("status")
            if status["io"]["waiting"]["s"] > PLANNED_HOLD + 0.5 or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert status["io"]["waiting"]["channel"] == 3 and status["io"]["outputs_on"] == [1]
        assert status["io"]["waiting"]["s"] > PLANNED_HOLD + 0.5
        assert status["q"] == first["q"] and status["line"] == 3  # held, at the WAIT's line
        assert status["run"]["id"] == run and status["state"] == "running"
        reply = client.request("set_input", channel=3, on=True)
        assert reply["changed"] is True and reply["inputs_on"] == [3]
        ended = next_of(client, "wait_ended")
        assert ended["outcome"] == "met" and ended["waited_s"] > PLANNED_HOLD
        done = wait_status(ctl.db_path, run)
        assert done["status"] == "completed"
        status = client.request("status")
        assert status["io"] == {"inputs_on": [3], "outputs_on": [2], "waiting": None}
    ctl.log.barrier(5.0)
    kinds = [e["event"] for e in events(ctl.db_path) if e["event"] in (
        "output_changed", "wait_started", "input_changed", "wait_ended", "run_completed")]
    assert kinds == ["output_changed", "wait_started", "input_changed", "wait_ended",
                     "output_changed", "output_changed", "run_completed"]
    # it waited, live, instead of the planned 2.5 s: the run took the wait's time, not the plan's
    waited = next(e for e in events(ctl.db_path, "wait_ended"))["waited_s"]
    assert done["duration_s"] == pytest.approx(done["planned_s"] - PLANNED_HOLD + waited, abs=0.03)


def test_an_input_already_on_meets_the_wait_at_once(make_controller, io_trajectory):
    ctl = _controller(make_controller, io_trajectory)
    with Client(*ctl.address) as client:
        client.request("set_input", channel=3, on=True)
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        done = wait_status(ctl.db_path, run)
    assert done["status"] == "completed"
    ctl.log.barrier(5.0)
    ended = events(ctl.db_path, "wait_ended")[0]
    assert ended["outcome"] == "met" and ended["waited_s"] == 0.0
    assert done["duration_s"] == pytest.approx(done["planned_s"] - PLANNED_HOLD, abs=0.02)


def test_a_timeout_stops_the_run_at_the_wait_with_its_line(make_controller, io_trajectory):
    ctl = _controller(make_controller, io_trajectory)
    with Client(*ctl.address) as client:
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        done = wait_status(ctl.db_path, run, timeout=20.0)
        status = client.request("status")
    assert done["status"] == "stopped"
    assert done["reason"] == "WAIT IN[3] ON at line 3 timed out after 5 s"
    ctl.log.barrier(5.0)
    ended = events(ctl.db_path, "wait_ended")[0]
    assert ended["outcome"] == "timeout" and ended["waited_s"] == pytest.approx(5.0)
    assert status["io"]["outputs_on"] == [1]  # OUT[1] OFF after the wait never ran
    wait_q = io_trajectory.at_tick(io_trajectory.io[1].tick).q
    assert np.allclose(status["q"], wait_q, atol=1e-6)  # held where the wait was


def test_pause_and_stop_during_a_wait(make_controller, no_timeout):
    ctl = _controller(make_controller, no_timeout)
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        next_of(client, "wait_started")
        client.request("pause")
        assert next_of(client, "run_paused")["at_rest"] is True
        client.request("set_input", channel=3, on=True)
        time.sleep(0.1)
        assert client.request("status")["io"]["waiting"] is not None  # paused: it holds
        client.request("resume", bind=False)
        assert next_of(client, "wait_ended")["outcome"] == "met"
        assert wait_status(ctl.db_path, run)["status"] == "completed"
        client.request("set_input", channel=3, on=False)
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        next_of(client, "wait_started")
        client.request("stop")
        done = wait_status(ctl.db_path, run)
    assert done["status"] == "stopped"


def test_wait_samples_say_they_wait(make_controller, no_timeout):
    ctl = _controller(make_controller, no_timeout)
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=True)
        client.request("submit", source="x", filename="io.robot", bind=False)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            event = client.next_event(timeout=0.5)
            if event and event.get("event") == "telemetry" and "wait" in event:
                assert event["wait"]["channel"] == 3 and event["line"] == 3
                break
        else:
            raise AssertionError("no telemetry sample carried the wait")
        client.request("stop")


@pytest.mark.parametrize("frame", [
    b'{"id": 1, "cmd": "set_input", "channel": 0, "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": 17, "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": 99999999999999999999, "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": "3", "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": true, "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": 3.0, "on": true}',
    b'{"id": 1, "cmd": "set_input", "channel": 3}',
    b'{"id": 1, "cmd": "set_input", "channel": 3, "on": 1}',
    b'{"id": 1, "cmd": "set_input", "channel": 3, "on": "ON"}',
    b'{"id": 1, "cmd": "set_input", "channel": 3, "on": true, "output": 1}',
])
def test_set_input_is_validated_at_the_boundary(frame):
    with pytest.raises(ProtocolError) as info:
        parse_request(frame)
    assert info.value.code == "bad_field"


def test_set_input_needs_the_control_token(make_controller):
    ctl = make_controller(token="secret")
    with Client(*ctl.address) as client:
        # loopback clients are trusted only when no token is set: with one, set_input needs it
        with pytest.raises(RequestFailed) as info:
            client.request("set_input", channel=3, on=True)
        assert info.value.code == "unauthorized"
        client.request("auth", token="secret")
        assert client.request("set_input", channel=3, on=True)["on"] is True


def test_cli_io_set_and_show(make_controller, no_timeout, capsys):
    ctl = _controller(make_controller, no_timeout)
    port = str(ctl.address[1])
    assert main(["io", "set", "IN[3]", "ON", "--port", port]) == 0
    assert capsys.readouterr().out == "IN[3] ON\n"
    assert main(["io", "set", "3", "on", "--port", port]) == 0
    assert "(it already was)" in capsys.readouterr().out
    assert main(["io", "show", "--port", port]) == 0
    out = capsys.readouterr().out
    assert "inputs ON:  IN[3]" in out and "outputs ON: none" in out
    assert main(["io", "set", "IN[3]", "OFF", "--port", port]) == 0
    capsys.readouterr()
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        client.request("submit", source="x", filename="io.robot", bind=False)
        next_of(client, "wait_started")
        assert main(["io", "show", "--port", port]) == 0
        assert "waiting for IN[3] ON at line 3" in capsys.readouterr().out
        client.request("stop")


@pytest.mark.parametrize("argv, message", [
    (["IN[17]", "ON"], "IN[17] does not exist"),
    (["OUT[1]", "ON"], "is an output"),
    (["IN[3]", "maybe"], "is not ON or OFF"),
    (["sensor", "ON"], "is not an input"),
])
def test_cli_io_set_bad_signals(argv, message, capsys):
    assert main(["io", "set", *argv, "--port", "1"]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_wait_first_and_a_set_last(make_controller, robot):
    plan = io_checked("WAIT IN[1] ON\nMOVEJ JOINTS(10, 100, -90, -80, 0)\nHOME\nSET OUT[16] ON\n",
                      robot, [(0.0, "assumed")]).plan
    trajectory = traj.from_plan(plan)
    assert [p.tick for p in trajectory.io] == [0, trajectory.ticks]
    ctl = _controller(make_controller, trajectory)
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        run = client.request("submit", source="x", filename="io.robot", bind=False)["run_id"]
        next_of(client, "wait_started")
        status = client.request("status")
        assert status["io"]["waiting"]["line"] == 1 and status["run"]["tau"] == 0.0
        client.request("set_input", channel=1, on=True)
        assert wait_status(ctl.db_path, run)["status"] == "completed"
        assert client.request("status")["io"]["outputs_on"] == [16]  # the SET after the last move


def test_relocate_renames_the_io_lines(io_trajectory):
    moved = traj.relocate(io_trajectory, lambda line: ("cell.robot", line + 100))
    assert [(p.file, p.line) for p in moved.io] == [("cell.robot", 102), ("cell.robot", 103),
                                                    ("cell.robot", 104), ("cell.robot", 105)]
    assert [p.tick for p in moved.io] == [p.tick for p in io_trajectory.io]


def test_cli_status_shows_the_io_when_any_is_on(make_controller, capsys):
    ctl = make_controller()
    port = str(ctl.address[1])
    assert main(["status", "--port", port]) == 0
    assert "inputs ON" not in capsys.readouterr().out  # nothing on: no line
    with Client(*ctl.address) as client:
        client.request("set_input", channel=7, on=True)
    assert main(["status", "--port", port]) == 0
    assert "inputs ON:  IN[7]; outputs ON: none; no WAIT holding the arm" in capsys.readouterr().out


def test_the_controllers_check_reads_the_inputs_clients_have_set(robot):
    # IF IN[2] takes the branch of the value at submission (runtime.controller.checker.check):
    # the ON branch holds 3 s longer, and the trajectory the loop gets says which ran
    from runtime.controller.checker import check

    text = ("MOVEJ JOINTS(30, 90, -90, -60, 0)\nIF IN[2] THEN\n  DELAY 3\nELSE\n  DELAY 0\n"
            "END\nHOME\n")
    off = check(text, "branch.robot", robot, {})
    on = check(text, "branch.robot", robot, {2: True})
    assert off.errors == 0 and on.errors == 0
    assert on.trajectory.duration == pytest.approx(off.trajectory.duration + 3.0, abs=0.02)
