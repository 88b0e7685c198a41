"""runtime.interpreter.run: a checked program run against an input source, with program time
from planning what ran before each question (no scenario file needed: a small Inputs here)."""

from __future__ import annotations

import pytest

from kinematics import load_robot
from lang import ir
from runtime.interpreter.inputs import NoInputs
from runtime.interpreter.run import run_with_inputs
from runtime.motion.check import check_source


class AfterOutput:
    """IN[3] goes ON `delay` s after OUT[1] goes ON (a valve and its sensor)."""

    description = "test rule"

    def __init__(self, delay: float):
        self.delay = delay
        self.on_at: float | None = None
        self.questions: list[float] = []

    def value(self, channel, t):
        self.questions.append(t)
        return self.on_at is not None and t >= self.on_at

    def met_at(self, channel, on, t, timeout):
        self.questions.append(t)
        if self.on_at is None:
            return None
        met = max(t, self.on_at)
        return met if timeout is None or met - t <= timeout else None

    def output_changed(self, channel, on, t):
        if channel == 1 and on:
            self.on_at = t + self.delay


SCRIPT = """POS p = XYZPR(330, 20, 100, -90, 0)
MOVEJ p
SET OUT[1] ON
WAIT IN[3] ON TIMEOUT 5 s
ON TIMEOUT
  OPEN
END
IF IN[3] THEN
  HOME
END
"""


@pytest.fixture(scope="module")
def robot():
    return load_robot(None)


def _run(text, robot, inputs):
    checked = check_source(text, "t.robot", robot)
    assert checked.plan is not None, checked.render()
    return checked, run_with_inputs(checked, robot, inputs)


def test_wait_is_met_after_the_rule_delay_at_planned_time(robot):
    inputs = AfterOutput(1.5)
    checked, ran = _run(SCRIPT, robot, inputs)
    wait = next(i for i in ran.result.program.instructions if isinstance(i, ir.WaitInput))
    assert wait.outcome == "met" and wait.seconds == pytest.approx(1.5)
    move_time = checked.plan.segments[0].ticks * checked.plan.period
    assert inputs.questions[0] == pytest.approx(move_time)  # asked after the MOVEJ's time
    kinds = [type(i).__name__ for i in ran.result.program.instructions]
    assert kinds == ["MoveJ", "SetOutput", "WaitInput", "Home"]
    held = ran.plan.segments[2]
    assert isinstance(held.instruction, ir.WaitInput)
    assert held.ticks * ran.plan.period == pytest.approx(1.5)  # the planner holds the arm


def test_timeout_runs_the_handler(robot):
    _, ran = _run(SCRIPT, robot, AfterOutput(9.0))
    kinds = [type(i).__name__ for i in ran.result.program.instructions]
    assert kinds == ["MoveJ", "SetOutput", "WaitInput", "Grip"]
    assert ran.result.program.instructions[2].outcome == "timeout"


def test_timeout_without_handler_is_e056(robot):
    _, ran = _run("SET OUT[2] ON\nWAIT IN[3] ON TIMEOUT 1 s\nHOME\n", robot, AfterOutput(0.1))
    assert ran.plan is None
    assert [d.code for d in ran.diagnostics if d.is_error] == ["E056"]


def test_no_inputs_is_the_stated_default(robot):
    _, ran = _run(SCRIPT, robot, NoInputs())
    wait = next(i for i in ran.result.program.instructions if isinstance(i, ir.WaitInput))
    assert wait.outcome == "assumed" and wait.seconds == 0.0


def test_programs_without_io_keep_their_plan(robot):
    checked = check_source("HOME\n", "t.robot", robot)
    assert run_with_inputs(checked, robot, AfterOutput(1.0)) is checked


def test_check_explores_both_values_of_an_input(robot):
    text = ("POS ok = XYZPR(330, 20, 100, -90, 0)\nPOS far = XYZPR(900, 0, 100, -90, 0)\n"
            "IF IN[2] THEN\n  MOVEJ far\nELSE\n  MOVEJ ok\nEND\n")
    checked = check_source(text, "t.robot", robot)
    assert [(d.code, d.primary.span.line) for d in checked.diagnostics if d.is_error] == \
        [("E020", 4)]  # only the IN[2] ON story reaches it: checked before anything moves


def test_unfollowed_forks_are_reported(robot):
    text = "".join(f"IF IN[{k}] THEN\n  OPEN\nEND\n" for k in range(1, 8))  # 128 stories
    checked = check_source(text, "t.robot", robot)
    lines = [d.primary.span.line for d in checked.diagnostics if d.code == "I070"]
    assert lines and set(lines) <= {1, 4, 7, 10, 13, 16, 19}  # at IF lines, each noted once
    assert len(lines) == len(set(lines))
    assert checked.plan is not None


def test_a_polled_input_is_followed_a_few_reads_then_noted(robot):
    text = "FOR i = 1 TO 8\n  IF IN[1] THEN\n    OPEN\n  END\nEND\n"
    checked = check_source(text, "t.robot", robot)
    assert [(d.code, d.primary.span.line) for d in checked.diagnostics] == [("I073", 2)]
    polling = check_source("WHILE NOT IN[2]\n  DELAY 0.1\nEND\nHOME\n", "t.robot", robot)
    assert not polling.has_errors and polling.plan is not None


def _cli(*args, cwd=None):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    return subprocess.run([sys.executable, "-m", "runtime.cli.main", *args], cwd=cwd or root,
                          capture_output=True, text=True, timeout=120)


def test_dryrun_states_the_default_inputs(tmp_path):
    script = tmp_path / "a.robot"
    script.write_text("WAIT IN[3] ON\nHOME\n")
    done = _cli("dryrun", str(script))
    assert done.returncode == 0, done.stderr
    assert "inputs: no I/O scenario: inputs read OFF, every WAIT is satisfied at once" in done.stderr


def test_dryrun_io_option_is_wired(tmp_path):
    script = tmp_path / "a.robot"
    script.write_text("WAIT IN[3] ON\nHOME\n")
    scenario = tmp_path / "s.toml"
    scenario.write_text("")
    done = _cli("dryrun", str(script), "--io", str(scenario))
    try:
        import runtime.io_scenario  # noqa: F401  (branch i13io)
    except ImportError:
        assert done.returncode == 2 and "--io needs runtime/io_scenario.py" in done.stderr
    else:
        assert done.returncode in (0, 1, 2) and "Traceback" not in done.stderr


def test_compile_emits_code_and_instructions(tmp_path):
    import json

    script = tmp_path / "a.robot"
    script.write_text("FOR i = 1 TO 2\n  OPEN\nEND\n")
    done = _cli("compile", str(script))
    document = json.loads(done.stdout)
    assert document["code"]["main"][0]["node"] == "for"
    assert [i["op"] for i in document["instructions"]] == ["grip", "grip"]


def test_piecewise_times_equal_the_whole_plan(robot):
    """Each output change is reported at the time the whole plan gives its instruction."""
    class Recorder(AfterOutput):
        def __init__(self):
            super().__init__(0.0)
            self.changes: list[float] = []

        def output_changed(self, channel, on, t):
            self.changes.append(t)

    text = ("POS p = XYZPR(330, 20, 100, -90, 0)\nSPEED 30\nMOVEJ p\nSET OUT[1] ON\n"
            "MOVES OFFS(p, 0, 40, 0) SPEED 50 mm/s\nDELAY 0.5\nCLOSE\nSET OUT[2] ON\nHOME\n"
            "SET OUT[1] OFF\n")
    recorder = Recorder()
    _, ran = _run(text, robot, recorder)
    plan = ran.plan
    expected = [s.start_tick * plan.period for s in plan.segments
                if isinstance(s.instruction, ir.SetOutput)]
    assert recorder.changes == pytest.approx(expected, abs=1e-9)


def test_a_wait_without_timeout_that_the_source_never_satisfies_is_e094_at_the_wait():
    # nothing sets OUT[1], so AfterOutput never gives IN[3]: the WAIT would hold the arm forever
    text = "INPUT part = IN[3]\nMOVEJ 0, 90, -90, -90, 0\nWAIT part ON\nHOME\n"
    robot = load_robot(None)
    checked = check_source(text, "never.robot", robot)
    assert checked.plan is not None  # without a source every WAIT is met at once
    run = run_with_inputs(checked, robot, AfterOutput(0.5))
    found = [d for d in run.diagnostics if d.code == "E094"]
    assert len(found) == 1 and found[0].primary.span.line == 3
    assert run.plan is None
