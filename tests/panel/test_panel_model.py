"""The panel's parts without a browser: address parsing, the arm picture, the model that
decimates for drawing and never for the numbers, who holds a run, the CLI's usage errors."""

from __future__ import annotations

import asyncio
import math
import os
import subprocess
import time
import sys

import numpy as np
import pytest
from hypothesis import given, strategies as st

from kinematics import forward, load_robot, tip_positions
from runtime.panel.geometry import joint_frames, picture
from runtime.panel.link import parse_address
from runtime.panel.model import DRAW_POINTS, PanelModel

from panel_harness import ROOT

ROBOT = load_robot(None)
HOME = list(ROBOT.home)


def sample(seq, run=7, tau=0.0, err=0.1, q=None, state="running", line=3):
    q = q or HOME
    tip = (tip_positions(ROBOT.geometry, q)[0] * 1000).tolist()
    return {"event": "telemetry", "seq": seq, "t": tau, "state": state, "run": run, "line": line,
            "tau": tau, "rate": 1.0, "q_ref": q, "q": q, "tip_mm": tip, "tip_error_mm": err,
            "gripper_ref_mm": 75.0, "gripper_mm": 75.0}


def model() -> PanelModel:
    return PanelModel(ROBOT, "127.0.0.1:7421", lambda run_id: None)


def started(m: PanelModel, run=7, conn=3, bound=True, planned=100.0, seq=1) -> None:
    m.on_event({"event": "run_submitted", "seq": seq, "run": run, "kind": "program",
                "filename": "a.robot", "conn": conn, "chars": 10})
    m.on_event({"event": "run_started", "seq": seq + 1, "run": run, "kind": "program",
                "planned_s": planned, "samples": int(planned * 100) + 1, "bound": bound,
                "policy": "continue"})


@pytest.mark.parametrize("text, host, port", [
    ("127.0.0.1:7421", "127.0.0.1", 7421), ("cell-7:9000", "cell-7", 9000),
    ("[::1]:7000", "::1", 7000), ("robot", "robot", 7421), (":7500", "127.0.0.1", 7500)])
def test_parse_address(text, host, port):
    address = parse_address(text)
    assert (address.host, address.port) == (host, port)


@pytest.mark.parametrize("text", ["host:", "host:0", "host:70000", "host:12a", "host:-1"])
def test_parse_address_rejects_bad_ports(text):
    with pytest.raises(ValueError, match="HOST:PORT"):
        parse_address(text)


@given(st.lists(st.floats(-3.0, 3.0), min_size=5, max_size=5))
def test_joint_frames_end_at_the_kinematics_tip_and_links_keep_their_lengths(q):
    frames = joint_frames(ROBOT, q)
    g = ROBOT.geometry
    assert np.allclose(frames[-1], tip_positions(g, q)[0], atol=1e-12)
    lengths = np.linalg.norm(np.diff(frames, axis=0), axis=1)
    assert np.allclose(lengths, [g.d1, abs(g.a1), g.a2, g.a3, g.d5], atol=1e-9)


def test_picture_gives_the_tool_pose_and_fingers_as_wide_as_the_gripper():
    q = [0.3, 1.2, -0.9, -0.8, 0.4]
    arm = picture(ROBOT, q, 40.0)
    pose = forward(ROBOT.geometry, q)
    assert arm.pitch_deg == pytest.approx(math.degrees(pose.pitch[0]), abs=1e-3)
    assert arm.roll_deg == pytest.approx(math.degrees(pose.roll[0]), abs=1e-3)
    left, right = np.array(arm.fingers_mm[0]), np.array(arm.fingers_mm[3])
    assert np.linalg.norm(left - right) == pytest.approx(40.0, abs=1e-2)


def test_picture_of_a_closed_gripper_and_a_negative_opening_is_closed():
    for opening in (0.0, -5.0):
        arm = picture(ROBOT, HOME, opening)
        assert arm.fingers_mm[1] == arm.fingers_mm[2]


def test_model_decimates_points_to_draw_but_shows_every_newest_sample():
    m = model()
    started(m, planned=100.0)
    n = 10_001  # 100 s at 100 Hz
    for k in range(n):
        m.on_event(sample(10 + k, tau=k * 0.01, err=0.1))
        assert m.latest["seq"] == 10 + k  # the numbers: always the newest sample
    assert m.received == n
    assert DRAW_POINTS * 0.9 <= len(m.run.points) <= DRAW_POINTS + 2
    assert m.live()["seq"] == 10 + n - 1


def test_a_tracking_error_spike_between_drawn_points_is_kept():
    m = model()
    started(m, planned=100.0)
    for k in range(2000):
        err = 9.5 if k == 1234 else 0.1
        m.on_event(sample(10 + k, tau=k * 0.01, err=err))
    assert max(p[17] for p in m.run.points) == 9.5


def test_delta_sends_each_point_once_and_a_new_run_resets():
    m = model()
    started(m)
    for k in range(50):
        m.on_event(sample(10 + k, tau=k * 0.07))
    cursor: dict = {}
    first = m.delta(cursor)
    assert first["reset"] and first["run"]["id"] == 7 and len(first["points"]) == 50
    assert m.delta(cursor)["points"] == [] and "run" not in m.delta(cursor)
    m.on_event(sample(60, tau=50 * 0.07))
    assert len(m.delta(cursor)["points"]) == 1
    started(m, run=8, seq=100)
    assert m.delta(cursor)["reset"]


def test_rejected_submission_does_not_replace_the_run_on_show():
    # a second panel's `send` while a run is open is rejected (busy): run 7 stays on show
    m = model()
    started(m, run=7, conn=3)
    m.on_event({"event": "run_submitted", "seq": 20, "run": 8, "kind": "program",
                "filename": "b.robot", "conn": 4, "chars": 10})
    m.on_event({"event": "run_rejected", "seq": 21, "run": 8, "code": "busy", "reason": "busy"})
    assert m.run.id == 7 and m.run.holder == 3


def test_holder_follows_binding_resume_and_policy():
    m = model()
    m.set_link(True, {"conn": 3}, "")
    started(m, conn=3)
    m.set_status({"run": {"id": 7, "bound": True},
                  "clients": [{"conn": 3, "client": "robolang panel", "peer": "127.0.0.1:1"}]})
    assert m.holder_text() == "this panel (conn 3)"
    m.set_status({"run": {"id": 7, "bound": False}, "clients": []})  # released
    assert m.holder_text().startswith("nobody")
    m.on_event({"event": "run_resumed", "seq": 30, "run": 7, "t": 1.0, "conn": 5})
    m.set_status({"run": {"id": 7, "bound": True},
                  "clients": [{"conn": 5, "client": "robolang resume", "peer": "127.0.0.1:2"}]})
    assert m.holder_text() == "conn 5: robolang resume at 127.0.0.1:2"
    m.on_event({"event": "run_completed", "seq": 40, "run": 7, "t": 2.0, "duration_s": 1.0})
    assert m.holder_text() == "no open run" and m.run.status == "completed"


def test_holder_is_the_controllers_bound_by_and_release_unbinds_at_once():
    m = model()
    m.set_link(True, {"conn": 3}, "")
    late = {"conn": 8, "client": "robolang panel 127.0.0.1:9000", "peer": "127.0.0.1:5"}
    m.on_event(sample(5, run=9))  # joined mid-run: who bound it was never seen...
    m.set_status({"run": {"id": 9, "bound": True, "bound_by": late}, "clients": []})
    # ...but the controller says, even though `clients` did not list it
    assert m.holder_text() == "conn 8: robolang panel 127.0.0.1:9000 at 127.0.0.1:5"
    m.on_event({"event": "run_released", "seq": 6, "run": 9, "conn": 8})
    assert m.holder_text().startswith("nobody")  # from the event, before the next status
    m.on_event({"event": "run_resumed", "seq": 7, "run": 9, "t": 1.0, "conn": 4,
                "bound_by": None})  # resumed with bind false: still nobody's
    assert m.holder_text().startswith("nobody")
    m.set_status({"run": {"id": 9, "bound": True, "bound_by": {"conn": 3, "client": "p",
                                                             "peer": "127.0.0.1:6"}}})
    assert m.holder_text() == "this panel (conn 3)"


def test_run_started_names_the_bound_conn_not_the_submitter():
    m = model()
    m.on_event({"event": "run_submitted", "seq": 1, "run": 7, "kind": "program",
                "filename": "a.robot", "conn": 3, "chars": 10})
    m.on_event({"event": "run_started", "seq": 2, "run": 7, "kind": "program", "planned_s": 1.0,
                "samples": 101, "bound": False, "bound_by": None, "policy": "continue"})
    assert m.run.holder is None


@pytest.mark.parametrize("mode, role, given, rejected, control, watch, starts", [
    ("none", None, False, False, True, True, "control"),
    ("control", "control", True, False, True, True, "control (token accepted)"),
    ("control", None, False, False, False, True, "read-only: no token"),
    ("control", None, True, True, False, True, "read-only: the controller rejected the token"),
    ("control+read", "read", True, False, False, True, "read-only: the token given is the read"),
    ("control+read", None, False, False, False, False, "no access: no token"),
])
def test_access_from_the_greeting_and_the_auth_answer(mode, role, given, rejected, control,
                                                       watch, starts):
    from runtime.panel.link import access_for

    access = access_for(mode, role, given, rejected)
    assert (access.control, access.watch) == (control, watch)
    assert access.text.startswith(starts)
    if not control:
        assert "--token-file" in access.text  # says how to give one


def test_unbound_run_and_a_run_the_panel_joined_late():
    m = model()
    started(m, bound=False)
    assert m.holder_text().startswith("nobody")
    late = model()  # joined after the start: bound, but by whom was not seen
    late.on_event(sample(5, run=9))
    late.set_status({"run": {"id": 9, "bound": True}, "clients": []})
    assert late.holder_text() == "a client this panel did not see bind it"


def test_wait_change_wakes_on_an_event_and_times_out_without_one():
    async def scenario():
        m = model()
        version = m.version
        waiter = asyncio.create_task(m.wait_change(version, 5.0))
        await asyncio.sleep(0)
        m.on_event(sample(1, run=None, state="idle"))
        await asyncio.wait_for(waiter, 1.0)
        before = asyncio.get_running_loop().time()
        await m.wait_change(m.version, 0.05)
        return asyncio.get_running_loop().time() - before

    assert asyncio.run(scenario()) >= 0.04


@pytest.mark.parametrize("args, message", [
    (["--controller", "host:99999"], "--controller"),
    (["--http", "70000"], "--http must be 0..65535")])
def test_panel_cli_usage_errors_exit_2_with_a_message(args, message):
    done = subprocess.run([sys.executable, "-m", "runtime.cli.main", "panel", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr


def test_browser_tests_fail_in_ci_when_the_browser_is_missing():
    env = {**os.environ, "CI": "true", "ROBOLANG_CHROMIUM": "/nonexistent/chromium"}
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           "tests/panel/test_panel_browser.py::test_page_loads_with_plotly_from_"
                           "the_panel_and_nothing_from_the_network"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stdout
    assert "browser tests cannot run in CI" in done.stdout


def test_panel_with_no_controller_says_unreachable_and_refuses_commands_with_503():
    import json
    import urllib.error
    import urllib.request

    from panel_harness import PanelProcess, free_port

    panel = PanelProcess(f"127.0.0.1:{free_port()}")  # nothing listens there
    try:
        deadline = time.monotonic() + 20
        while True:
            with urllib.request.urlopen(panel.url + "api/state", timeout=10) as reply:
                state = json.load(reply)
            if "cannot connect" in state["link"]["error"] or time.monotonic() > deadline:
                break
            time.sleep(0.2)
        assert state["link"]["up"] is False and "cannot connect" in state["link"]["error"]
        request = urllib.request.Request(panel.url + "api/command/pause", data=b"{}",
                                         method="POST")
        with pytest.raises(urllib.error.HTTPError) as failure:
            urllib.request.urlopen(request, timeout=10)
        assert failure.value.code == 503
        assert json.load(failure.value)["error"]["code"] == "unreachable"
        bad = urllib.request.Request(panel.url + "api/command/format_disk", data=b"{}",
                                     method="POST")
        with pytest.raises(urllib.error.HTTPError) as failure:
            urllib.request.urlopen(bad, timeout=10)
        assert failure.value.code == 400
    finally:
        assert panel.stop() == 0


def test_a_panel_not_started_says_so():
    # found by mypy (model and link are made by `start`): it was an AttributeError on None
    from runtime.panel.app import Panel

    panel = Panel(ROBOT, parse_address("127.0.0.1:7421"))
    with pytest.raises(RuntimeError, match="not been started"):
        panel.model.delta({})
    with pytest.raises(RuntimeError, match="not been started"):
        _ = panel.link.up


def test_the_picture_is_in_mm_rounded_to_the_micrometre():
    pic = picture(ROBOT, HOME, 40.0)
    tip = tip_positions(ROBOT.geometry, HOME)[0]
    assert pic.tip_mm == tuple(round(float(v) * 1000.0, 3) for v in tip)
    assert all(len(p) == 3 for p in pic.frames_mm + pic.fingers_mm)


def test_io_strip_follows_events_and_status():
    m = model()
    assert m.delta({})["io"] == {"inputs_on": [], "outputs_on": [], "waiting": None}
    m.on_event({"event": "input_changed", "seq": 1, "run": None, "channel": 3, "on": True})
    m.on_event({"event": "output_changed", "seq": 2, "run": 7, "channel": 1, "on": True})
    m.on_event({"event": "output_changed", "seq": 3, "run": 7, "channel": 2, "on": True})
    m.on_event({"event": "wait_started", "seq": 4, "run": 7, "channel": 4, "on": False,
                "timeout_s": 5.0, "line": 9, "file": "a.robot"})
    io = m.delta({})["io"]
    assert io["inputs_on"] == [3] and io["outputs_on"] == [1, 2]
    assert io["waiting"]["channel"] == 4 and io["waiting"]["line"] == 9
    m.on_event({"event": "output_changed", "seq": 5, "run": 7, "channel": 1, "on": False})
    m.on_event({"event": "wait_ended", "seq": 6, "run": 7, "channel": 4, "outcome": "met"})
    io = m.delta({})["io"]
    assert io["outputs_on"] == [2] and io["waiting"] is None
    m.set_status({"state": "idle", "io": {"inputs_on": [5], "outputs_on": [], "waiting": None}})
    assert m.delta({})["io"]["inputs_on"] == [5]  # the controller's word wins
    m.set_status({"state": "idle"})  # an older controller without `io`: the strip stays
    assert m.delta({})["io"]["inputs_on"] == [5]


def test_a_live_re_plan_updates_the_runs_planned_length():
    """The controller re-planned the rest after a live decision (docs/io.md): the panel's
    progress is measured against the new plan, not the submission's."""
    m = model()
    started(m, planned=6.3)
    m.on_event({"event": "decision", "seq": 5, "run": 7, "what": "WAIT IN[3] ON timed out"})
    m.on_event({"event": "replanned", "seq": 6, "run": 7, "serial": 1, "latency_s": 0.01,
                "rest_s": 4.8, "planned_s": 7.98})
    assert m.run.planned_s == 7.98
    assert "what=WAIT IN[3] ON timed out" in m.events[-2]["text"]
