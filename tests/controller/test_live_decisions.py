"""Live decisions in the controller (runtime/controller/live.py, docs/io.md): a run reads each
input when it gets there and takes a WAIT's `ON TIMEOUT` branch when the input does not come,
re-planning the rest of the program from where the arm is held, with the same interpreter as
`dryrun` and `run`.

The programs are checked by the real checker (inline), so what is tested is what a client gets.
Timings are program time at 20 × real time: a 1 s TIMEOUT is 50 ms of wall time.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from runtime.controller.client import Client
from runtime.controller.io import HorizonPoint, ReadPoint, WaitPoint
from runtime.controller.live import Answer, LiveOracle, Start, plan_live, splice
from runtime.motion.check import check_source

from ctl_helpers import events, next_of, wait_status

BRANCH = """\
SPEED 50
MOVEJ JOINTS(30, 90, -90, -60, 0)
CLOSE
IF IN[2] THEN
  MOVEJ JOINTS(-30, 90, -90, -60, 0)
ELSE
  MOVEJ JOINTS(0, 100, -90, -60, 0)
END
WAIT IN[3] ON TIMEOUT 2 s
ON TIMEOUT
  MOVEJ JOINTS(10, 90, -90, -60, 0)
  OPEN
END
HOME
"""




def _checked(text: str, robot):
    checked = check_source(text, "live.robot", robot)
    assert not checked.has_errors, checked.render()
    return checked.result


# --- the plan and its splice (no controller) ------------------------------------------------


def test_every_question_is_a_point_of_the_plan_in_program_order(robot):
    plan = plan_live(_checked(BRANCH, robot), robot, {}).trajectory
    kinds = [(type(p).__name__, p.question, p.line) for p in plan.io]
    assert kinds == [("ReadPoint", 0, 4), ("WaitPoint", 1, 9)]
    read = plan.io[0]
    assert read.value is False and read.at_rest  # after the FINE move and the CLOSE
    assert read.tick < plan.io[1].tick  # the ELSE branch's move lies between them


@pytest.mark.parametrize("decided", ["read", "wait"])
def test_the_rest_spliced_in_equals_a_plan_of_the_same_story_from_the_start(robot, decided):
    """Planning only the rest, from the joints and gripper where the arm stands, gives exactly
    the setpoints the whole story planned from home gives (no jump at the splice)."""
    result = _checked(BRANCH, robot)
    running = plan_live(result, robot, {}).trajectory
    if decided == "read":
        point, replay = running.io[0], (Answer("read", 2, True),)
        first, inputs = point.instruction, {2: True}
    else:
        point, replay = running.io[1], (Answer("read", 2, False), Answer("wait", 3, "timeout"))
        first, inputs = point.instruction + 1, {}
    here = running.at_tick(point.tick)
    rest = plan_live(result, robot, inputs, replay, Start(first, tuple(here.q), here.gripper))
    assert rest.trajectory is not None
    spliced = splice(running, point.tick, running.io.index(point), rest.trajectory)
    whole = plan_live(result, robot, inputs, replay).trajectory
    # the whole story holds the timed-out WAIT for its 2 s; the live run has held it already
    held = 200 if decided == "wait" else 0
    assert spliced.ticks + held == whole.ticks
    for tick in range(spliced.ticks + 1):
        other = tick + (held if tick > point.tick else 0)
        assert np.array_equal(spliced.at_tick(tick).q, whole.at_tick(other).q), tick
        assert spliced.at_tick(tick).gripper == whole.at_tick(other).gripper, tick
    if decided == "read":  # the ON branch: the WAIT that follows is still a question, number 1
        assert [(type(p).__name__, p.question) for p in spliced.io] == [("WaitPoint", 1)]


def test_the_oracle_replays_then_reads_the_inputs_then_suspends():
    from lang.interpret import Suspend

    oracle = LiveOracle([Answer("read", 2, True)], {2: False, 3: True}, horizon=2)
    span = None
    assert oracle.read(2, span, []) is True  # replayed
    assert oracle.read(3, span, [1, 2]) is True  # the inputs as they are
    assert oracle.wait(4, True, 5.0, span, []) == ("met", 0.0)  # held live by the loop
    with pytest.raises(Suspend):
        oracle.read(2, span, [])
    assert [a.instruction for a in oracle.asked] == [0, 2, 0]


def test_a_replay_that_asks_another_question_is_a_bug_reported_as_such():
    from runtime.controller.live import Diverged

    oracle = LiveOracle([Answer("wait", 2, "met")], {})
    with pytest.raises(Diverged):
        oracle.read(2, None, [])


def test_a_polling_loop_is_planned_to_a_horizon_not_refused(robot):
    """`WHILE NOT IN[1]` with the input OFF would run forever: the plan stops at the horizon
    (checked in `check` with I073; a dry run without a scenario says E077)."""
    from runtime.controller.checker import check

    outcome = check("WHILE NOT IN[1]\n  DELAY 0.5\nEND\nSET OUT[1] ON\n", "poll.robot", robot, {})
    assert outcome.errors == 0, outcome.text
    io = outcome.trajectory.io
    assert isinstance(io[-1], HorizonPoint) and io[-1].progress and io[-1].at_rest
    reads = [p for p in io if isinstance(p, ReadPoint)]
    assert len(reads) == 64 and all(p.value is False for p in reads)
    assert outcome.trajectory.duration == pytest.approx(64 * 0.5)  # a DELAY after each read


# --- the controller --------------------------------------------------------------------------


def test_a_wait_that_times_out_runs_its_on_timeout_branch(make_controller):
    ctl = make_controller()
    text = ("MOVEJ JOINTS(30, 90, -90, -60, 0)\nWAIT IN[3] ON TIMEOUT 1 s\nON TIMEOUT\n"
            "  SET OUT[5] ON\n  MOVEJ JOINTS(10, 90, -90, -60, 0)\nEND\nSET OUT[6] ON\nHOME\n")
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        decision = next_of(client, "decision")
        assert decision["what"] == "WAIT IN[3] ON at line 2 timed out" and decision["line"] == 2
        replanned = next_of(client, "replanned")
        done = wait_status(ctl.db_path, reply["run_id"])
        status = client.request("status")
    assert done["status"] == "completed", done
    assert status["io"]["outputs_on"] == [5, 6]  # the branch ran, then the rest
    assert replanned["planned_s"] > reply["planned_s"]  # the branch's move was added
    assert status["at_home"] is True


def test_an_input_read_when_the_run_gets_there_takes_the_live_branch(make_controller):
    ctl = make_controller()
    text = ("WAIT IN[1] ON\nIF IN[2] THEN\n  SET OUT[2] ON\n  MOVEJ JOINTS(-30, 90, -90, -60, 0)\n"
            "ELSE\n  SET OUT[3] ON\nEND\nHOME\n")
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        assert reply["planned_s"] < 0.5  # planned with IN[2] OFF: no move
        next_of(client, "wait_started")
        client.request("set_input", channel=2, on=True)  # after submission, before the IF
        client.request("set_input", channel=1, on=True)
        decision = next_of(client, "decision")
        assert decision["what"] == "IN[2] read ON at line 2"
        done = wait_status(ctl.db_path, reply["run_id"])
        status = client.request("status")
    assert done["status"] == "completed"
    assert status["io"]["outputs_on"] == [2]
    assert done["duration_s"] > 1.0  # the move to -30 degrees and home ran


def test_a_read_as_planned_costs_no_re_plan(make_controller):
    ctl = make_controller()
    text = "WAIT IN[1] ON\nIF IN[2] THEN\n  SET OUT[2] ON\nELSE\n  SET OUT[3] ON\nEND\n"
    with Client(*ctl.address) as client:
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        client.request("set_input", channel=1, on=True)
        assert wait_status(ctl.db_path, reply["run_id"])["status"] == "completed"
        assert client.request("status")["io"]["outputs_on"] == [3]
    ctl.log.barrier(5.0)
    assert events(ctl.db_path, "decision") == [] and events(ctl.db_path, "replanned") == []


def test_a_polling_loop_runs_until_the_input_comes(make_controller):
    ctl = make_controller()
    text = "WHILE NOT IN[1]\n  DELAY 0.5\nEND\nSET OUT[1] ON\nMOVEJ JOINTS(30, 90, -90, -60, 0)\n"
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        time.sleep(0.3)  # 6 s of program time: some polls, all OFF
        assert client.request("status")["state"] == "running"
        client.request("set_input", channel=1, on=True)
        done = wait_status(ctl.db_path, reply["run_id"], timeout=30.0)
        status = client.request("status")
    assert done["status"] == "completed"
    assert status["io"]["outputs_on"] == [1]
    assert np.allclose(status["q"], np.radians([30, 90, -90, -60, 0]), atol=1e-6)


def test_a_polling_loop_without_delay_waits_for_an_input_change(make_controller):
    """A plan that took no time comes out the same while the inputs stay: it is re-planned
    once an input changes, not over and over."""
    ctl = make_controller()
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source="WHILE NOT IN[1]\nEND\nSET OUT[1] ON\n",
                               filename="t.robot", bind=False)
        assert next_of(client, "decision")["waits_for_input"] is True
        time.sleep(0.3)
        client.request("set_input", channel=4, on=True)  # another input: planned again, same
        time.sleep(0.3)
        client.request("set_input", channel=1, on=True)
        done = wait_status(ctl.db_path, reply["run_id"])
        assert client.request("status")["io"]["outputs_on"] == [1]
    assert done["status"] == "completed"
    ctl.log.barrier(5.0)
    assert len(events(ctl.db_path, "replanned")) == 2  # one per input change, not a spin


def test_a_timeout_without_a_handler_stops_the_run_with_its_error(make_controller):
    ctl = make_controller()
    text = "MOVEJ JOINTS(30, 90, -90, -60, 0)\nWAIT IN[3] ON TIMEOUT 0.5 s\nHOME\n"
    with Client(*ctl.address) as client:
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        done = wait_status(ctl.db_path, reply["run_id"], timeout=20.0)
        status = client.request("status")
    assert done["status"] == "stopped"
    assert "E056 at t.robot:2: WAIT for IN[3] ON timed out after 0.5 s" in done["reason"]
    assert np.allclose(status["q"], np.radians([30, 90, -90, -60, 0]), atol=1e-6)


def test_a_read_decided_otherwise_inside_a_fly_by_stops_the_run(make_controller):
    ctl = make_controller()
    text = ("WAIT IN[1] ON\nMOVEJ JOINTS(30, 90, -90, -60, 0) ZONE 20 mm\nIF IN[2] THEN\n"
            "  MOVEJ JOINTS(-30, 90, -90, -60, 0)\nELSE\n  MOVEJ JOINTS(0, 100, -90, -60, 0)\n"
            "END\n")
    with Client(*ctl.address) as client:
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        client.request("set_input", channel=2, on=True)
        client.request("set_input", channel=1, on=True)
        done = wait_status(ctl.db_path, reply["run_id"], timeout=20.0)
    assert done["status"] == "stopped"
    assert "IN[2] read ON at line 3, not as planned, where the arm flies by" in done["reason"]


def test_stopping_while_the_rest_is_planned_stops_there(make_controller):
    ctl = make_controller()
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source="WHILE NOT IN[1]\nEND\nHOME\n",
                               filename="t.robot", bind=False)
        next_of(client, "decision")  # held, waiting for an input change
        client.request("stop")
        done = wait_status(ctl.db_path, reply["run_id"])
    assert done["status"] == "stopped"


def test_wait_points_number_their_questions_for_the_loop(robot):
    plan = plan_live(_checked("WAIT IN[1] ON\nWAIT IN[2] OFF TIMEOUT 1 s\nON TIMEOUT\nEND\n",
                              robot), robot, {}).trajectory
    waits = [p for p in plan.io if isinstance(p, WaitPoint)]
    assert [(w.question, w.instruction, w.channel) for w in waits] == [(0, 0, 1), (1, 1, 2)]


def test_a_waits_timeout_branch_is_planned_while_it_holds_so_the_arm_goes_on_at_once(
        make_controller):
    ctl = make_controller()
    text = ("MOVEJ JOINTS(30, 90, -90, -60, 0)\nWAIT IN[3] ON TIMEOUT 30 s\nON TIMEOUT\n"
            "  SET OUT[5] ON\nEND\nHOME\n")
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        prepared = next_of(client, "rest_prepared")  # 1.5 s of wall time before the timeout
        assert prepared["planned"] is True and prepared["what"] == "WAIT IN[3] ON at line 2 (timeout)"
        decision = next_of(client, "decision")
        replanned = next_of(client, "replanned")
        done = wait_status(ctl.db_path, reply["run_id"])
    assert decision["planned_ahead"] is True and decision["what"].endswith("timed out")
    assert replanned["t"] == decision["t"]  # on the same tick: the arm was not held for it
    assert done["status"] == "completed"


def test_a_wait_met_as_planned_drops_the_prepared_rest(make_controller):
    ctl = make_controller()
    text = ("WAIT IN[3] ON TIMEOUT 30 s\nON TIMEOUT\n  SET OUT[5] ON\nEND\nSET OUT[6] ON\n")
    with Client(*ctl.address) as client:
        client.request("subscribe", telemetry=False)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        next_of(client, "rest_prepared")
        client.request("set_input", channel=3, on=True)
        done = wait_status(ctl.db_path, reply["run_id"])
        assert client.request("status")["io"]["outputs_on"] == [6]  # not the timeout's OUT[5]
    assert done["status"] == "completed"


def test_a_run_time_error_of_the_rest_names_its_loop_pass(make_controller):
    """As compile-time findings do: "in pass i = 2 of FOR at file:line:col". Pass 1 waits for
    IN[3], which is ON; pass 2 for IN[4], which is not."""
    ctl = make_controller()
    text = ("FOR i = 1 TO 3\n  MOVEJ JOINTS(10 * i, 90, -90, -60, 0)\n"
            "  WAIT IN[2 + i] ON TIMEOUT 0.5 s\nEND\n")
    with Client(*ctl.address) as client:
        client.request("set_input", channel=3, on=True)
        reply = client.request("submit", source=text, filename="t.robot", bind=False)
        done = wait_status(ctl.db_path, reply["run_id"], timeout=20.0)
        status = client.request("status")
    assert done["status"] == "stopped"
    assert done["reason"].endswith("E056 at t.robot:3: WAIT for IN[4] ON timed out after 0.5 s "
                                   "(in pass i = 2 of FOR at t.robot:1:1)")
    assert np.allclose(status["q"], np.radians([20, 90, -90, -60, 0]), atol=1e-6)
