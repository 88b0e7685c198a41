"""FINE stops on the controller (issue 14): the run loop holds each FINE target until the tip
is in the robot file's band, exactly as the simulator does, and reports every wait."""

from __future__ import annotations

import importlib.util

import pytest

from kinematics import default_robot
from runtime.motion.check import check_source

ROBOT = default_robot()
PROGRAM = ("POS a = XYZPR(300, -80, 200, -90, 0)\nPOS b = XYZPR(360, 0, 200, -90, 0)\n"
           "POS c = XYZPR(300, 80, 220, -90, 0)\n"
           "MOVES a\nMOVES b ZONE 20 mm\nMOVES c\nDELAY 0.1\n")


def plan_of(text: str):
    checked = check_source(text, "t.robot", ROBOT)
    assert checked.plan is not None
    return checked.plan


def _controller_run(arm_kind: str, plan):
    from runtime.controller.arm import make_arm
    from runtime.controller.runner import Command, Runner
    from runtime.controller.trajectory import from_plan

    class Stream:
        next_seq = 1
        done: dict = {}

        def telemetry(self, *args, **kwargs):
            return 1

        def event(self, name, *args, **kwargs):
            if name.startswith("run_completed"):
                Stream.done = kwargs
            return 1

    class Log:
        def update_run(self, *args, **kwargs):
            pass

    runner = Runner(make_arm(arm_kind, ROBOT), ROBOT, Stream(), Log())
    runner.commands.put(Command("start", None, {"trajectory": from_plan(plan), "run_id": 1,
                                                "kind": "program", "bind": False}))
    runner._tick()
    while runner.active is not None:  # the loop's ticks, without its clock
        runner._tick()
    return Stream.done


@pytest.mark.skipif(importlib.util.find_spec("mujoco") is None,
                    reason="the MuJoCo simulator is not installed")
def test_controller_waits_at_fine_stops_as_the_simulator_does():
    from runtime.sim.simulator import SimOptions, simulate

    plan = plan_of(PROGRAM)
    done = _controller_run("sim", plan)
    run = simulate(plan, ROBOT, SimOptions(in_position=True))
    assert [(w["line"], w["wait_s"]) for w in done["in_position_waits"]] == \
        [(w.line, round(w.seconds, 6)) for w in run.waits]
    assert done["max_tip_error_mm"] == pytest.approx(run.report().max_tip_error * 1000, abs=1e-3)
    ideal = _controller_run("ideal", plan)  # an ideal arm is always in position
    assert [w["wait_s"] for w in ideal["in_position_waits"]] == [0.0, 0.0]
