"""The interpreter's oracle over an Inputs source (runtime/interpreter/input_oracle.py): program
time from the emitted instructions equals the dry run's plan, and a scenario's inputs are read,
waited for and told of outputs at that time."""

from __future__ import annotations

from pathlib import Path

import pytest

from io_support import PICK, io_checked, io_compile
from lang import ir
from lang.compiler import compile_file
from lang.source import SourceFile
from runtime.controller.io import ClientInputs
from runtime.interpreter.input_oracle import InputsOracle, ProgramClock
from runtime.interpreter.inputs import NoInputs
from runtime.io_scenario import ScenarioInputs, parse_scenario

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def robot():
    from kinematics import load_robot

    return load_robot(None)


def scenario(text: str) -> ScenarioInputs:
    found, _ = parse_scenario(SourceFile.from_text("s.toml", text))
    assert found is not None
    return ScenarioInputs(found)


@pytest.mark.parametrize("name", ["pick_and_place", "square_moves", "circle_movec"])
def test_clock_matches_the_plan_at_every_instruction(robot, name):
    from runtime.motion.check import check_compiled

    result = compile_file(str(ROOT / "examples" / f"{name}.robot"))
    plan = check_compiled(result, robot).plan
    assert plan is not None
    instructions = result.program.instructions
    clock = ProgramClock(robot)
    # asked at uneven steps, as an interpreter meets its I/O statements
    cuts = sorted({0, 1, 2, 5, len(instructions) // 2, len(instructions) - 1, len(instructions)})
    for k in cuts:
        if k < len(plan.segments):
            want = plan.segments[k].start_tick * plan.period
        else:
            want = plan.duration
        assert clock.seconds(instructions[:k]) == pytest.approx(want, abs=1e-9), (name, k)
    assert clock.exact


def test_clock_counts_waits_as_they_held(robot):
    checked = io_checked(PICK, robot, [(2.5, "met"), (0.0, "assumed")])
    program = checked.result.program
    clock = ProgramClock(robot)
    for k, segment in enumerate(checked.plan.segments):
        assert clock.seconds(program.instructions[:k]) == pytest.approx(
            segment.start_tick * checked.plan.period, abs=1e-9)


def test_oracle_reads_waits_and_hears_outputs_in_program_time(robot):
    inputs = scenario('[[input]]\nchannel = 3\nchanges = [[5.0, true]]\n'
                      '[[rule]]\nwhen = "OUT[1] ON"\nthen = "IN[4] ON"\nafter = 0.5\n')
    oracle = InputsOracle(inputs, robot, "s.toml")
    program = io_compile(PICK).program
    before_wait = program.instructions[:3]  # SPEED, MOVEJ (3.15 s), SET OUT[1] ON
    span = program.instructions[3].origin.span
    assert oracle.read(3, span, before_wait) is False  # at 3.15 s IN[3] is still OFF
    outcome, held = oracle.wait(3, True, 5.0, span, before_wait)
    assert outcome == "met" and held == pytest.approx(5.0 - 3.15)
    assert oracle.wait(3, True, 1.0, span, before_wait) == ("timeout", 1.0)
    oracle.output(1, True, program.instructions[:2])  # OUT[1] ON at 3.15 s
    outcome, held = oracle.wait(4, True, None, span, before_wait)
    assert outcome == "met" and held == pytest.approx(0.5)
    assert not oracle.diagnostics


def test_a_wait_never_met_without_timeout_is_e094(robot):
    oracle = InputsOracle(scenario("[[input]]\nchannel = 2\n"), robot, "s.toml")
    span = io_compile(PICK).program.instructions[3].origin.span
    assert oracle.wait(2, True, None, span, ()) == ("timeout", 0.0)
    (d,) = oracle.diagnostics
    assert d.code == "E094" and d.primary.span == span and "s.toml" in d.message and d.help


def test_timeless_sources_time_nothing(robot):
    for inputs in (NoInputs(), ClientInputs({2: True})):
        oracle = InputsOracle(inputs, robot)
        huge = [ir.Delay(1.0, ir.Origin(io_compile(PICK).program.instructions[0].origin.span))] * 10
        assert oracle.read(2, huge[0].origin.span, huge) is isinstance(inputs, ClientInputs)
        assert oracle.clock.timed == 0  # nothing was planned
    assert InputsOracle(NoInputs(), robot).wait(1, True, 5.0, huge[0].origin.span, huge) == \
        ("assumed", 0.0)
    assert InputsOracle(ClientInputs({}), robot).wait(1, True, 5.0, huge[0].origin.span, huge) == \
        ("met", 0.0)


def test_clock_after_an_unreachable_target_is_a_lower_bound(robot):
    program = io_compile("MOVEJ JOINTS(30, 90, -90, -60, 0)\nMOVES XYZPR(2000, 0, 0, -90, 0)\n"
                         "DELAY 1 s\n").program
    clock = ProgramClock(robot)
    t = clock.seconds(program.instructions)
    assert not clock.exact and t > 0


def test_clock_in_a_loop_times_each_repeated_stretch_once(robot):
    from lang.compiler import compile_source
    from runtime.motion.check import check_compiled

    result = compile_source("SPEED 40\nREPEAT 30\n  MOVEJ JOINTS(30, 90, -90, -60, 0)\n"
                            "  MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s\n  CLOSE\n  HOME\n"
                            "  OPEN\nEND\n", "loop.robot")
    plan = check_compiled(result, robot).plan
    instructions = result.program.instructions
    clock = ProgramClock(robot)
    for k in range(0, len(instructions), 5):  # a WAIT every 5 instructions, as a loop would
        assert clock.seconds(instructions[:k]) == pytest.approx(
            plan.segments[k].start_tick * plan.period, abs=1e-9), k
    assert len(clock._memo) <= 6  # 5 and 150 share a period: the passes repeat a few stretches
