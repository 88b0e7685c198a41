"""Properties of live decisions over random programs with reads and WAITs (hypothesis):

- the rest planned from any question, decided the other way, spliced into the running plan,
  gives exactly the setpoints of that whole story planned from home;
- with the inputs constant, the controller's story is the dry run's: the same interpreter, the
  same trace (`dryrun --io` with those inputs and the controller cannot disagree).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from kinematics import load_robot
from runtime.controller.io import ReadPoint, WaitPoint
from runtime.controller.live import Answer, Start, plan_live, splice
from runtime.interpreter.run import run_with_inputs
from runtime.motion.check import check_source

ROBOT = load_robot(None)

joints = st.tuples(st.integers(-40, 40), st.integers(80, 110), st.integers(-100, -80),
                   st.integers(-80, -50), st.integers(-30, 30))


def _move(j) -> str:
    return f"MOVEJ JOINTS({j[0]}, {j[1]}, {j[2]}, {j[3]}, {j[4]})"


@st.composite
def statements(draw, depth: int = 0) -> list[str]:
    out: list[str] = []
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["move", "delay", "grip", "set", "if", "wait"]
                                    if depth < 2 else ["move", "delay", "grip", "set"]))
        if kind == "move":
            out.append(_move(draw(joints)))
        elif kind == "delay":
            out.append(f"DELAY {draw(st.sampled_from(['0.1', '0.5']))}")
        elif kind == "grip":
            out.append(draw(st.sampled_from(["OPEN", "CLOSE"])))
        elif kind == "set":
            out.append(f"SET OUT[{draw(st.integers(1, 3))}] {draw(st.sampled_from(['ON', 'OFF']))}")
        elif kind == "if":
            out.append(f"IF IN[{draw(st.integers(1, 3))}] THEN")
            out += ["  " + s for s in draw(statements(depth + 1))]
            if draw(st.booleans()):
                out.append("ELSE")
                out += ["  " + s for s in draw(statements(depth + 1))]
            out.append("END")
        else:
            out.append(f"WAIT IN[{draw(st.integers(1, 3))}] ON TIMEOUT 1 s")
            out.append("ON TIMEOUT")
            out += ["  " + s for s in draw(statements(depth + 1))]
            out.append("END")
    return out


def _program(lines: list[str]) -> str:
    return "SPEED 60\n" + "\n".join(lines) + "\nHOME\n"


def _checked(text: str):
    checked = check_source(text, "prop.robot", ROBOT)
    return None if checked.has_errors else checked


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(statements(), st.data())
def test_a_rest_spliced_in_at_any_question_is_the_whole_story(lines, data):
    checked = _checked(_program(lines))
    if checked is None:
        return
    running = plan_live(checked.result, ROBOT, {}).trajectory
    questions = [p for p in running.io if isinstance(p, (ReadPoint, WaitPoint))]
    if not questions:
        return
    point = data.draw(st.sampled_from(questions))
    # the answers the run had before it: as planned (reads OFF, waits met)
    before = tuple(Answer("read", p.channel, p.value) if isinstance(p, ReadPoint)
                   else Answer("wait", p.channel, "met")
                   for p in questions if p.question < point.question)
    if isinstance(point, ReadPoint):
        if not point.at_rest:
            return
        flipped, first = Answer("read", point.channel, not point.value), point.instruction
        inputs = {point.channel: not point.value}
    else:
        flipped, first = Answer("wait", point.channel, "timeout"), point.instruction + 1
        inputs = {}
    replay = before + (flipped,)
    here = running.at_tick(point.tick)
    rest = plan_live(checked.result, ROBOT, inputs, replay, Start(first, tuple(here.q),
                                                                   here.gripper)).trajectory
    whole = plan_live(checked.result, ROBOT, inputs, replay).trajectory
    assert rest is not None and whole is not None
    spliced = splice(running, point.tick, running.io.index(point), rest)
    held = 100 if isinstance(point, WaitPoint) else 0  # the story holds the timed-out WAIT 1 s
    assert spliced.ticks + held == whole.ticks
    for tick in range(0, spliced.ticks + 1, 7):
        other = tick + (held if tick > point.tick else 0)
        assert np.allclose(spliced.at_tick(tick).q, whole.at_tick(other).q, atol=1e-12, rtol=0)
        assert spliced.at_tick(tick).gripper == whole.at_tick(other).gripper


class _Constant:
    """Inputs that never change (a dry run's scenario with constant timelines)."""

    description = "constant inputs"

    def __init__(self, values: dict[int, bool]) -> None:
        self.values = values

    def value(self, channel: int, t: float) -> bool:
        return self.values.get(channel, False)

    def met_at(self, channel: int, on: bool, t: float, timeout):
        return t if self.values.get(channel, False) == on else None

    def output_changed(self, channel: int, on: bool, t: float) -> None:
        return None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(statements(), st.dictionaries(st.integers(1, 3), st.booleans()))
def test_with_constant_inputs_the_controllers_story_is_the_dry_runs(lines, values):
    text = _program(lines)
    for channel in range(1, 4):  # a WAIT for an input that stays OFF is decided live: not here
        if not values.get(channel, False):
            text = text.replace(f"WAIT IN[{channel}] ON", f"WAIT IN[{channel}] OFF")
    checked = _checked(text)
    if checked is None:
        return
    dry = run_with_inputs(checked, ROBOT, _Constant(values))
    live = plan_live(checked.result, ROBOT, values, horizon=10_000)
    assert dry.plan is not None and live.checked.plan is not None
    ours = [s.instruction for s in live.checked.plan.segments]
    theirs = [s.instruction for s in dry.plan.segments]
    strip = lambda i: (type(i).__name__, getattr(i, "origin", None))  # noqa: E731
    assert [strip(i) for i in ours] == [strip(i) for i in theirs]
    assert live.checked.plan.ticks == dry.plan.ticks
