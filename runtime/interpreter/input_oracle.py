"""An `Inputs` source as the language interpreter asks for inputs: at the program time reached.

The interpreter (lang.interpret) asks its oracle three things as it runs, passing the
instructions emitted so far: what an input reads now (`IF IN[2]`), how a WAIT ends, and that an
output changed. A scenario's inputs depend on program time, so `InputsOracle` times the emitted
instructions with the motion layer (`ProgramClock`: exactly the durations the dry run plans,
computed incrementally, each instruction once) and asks its `Inputs` at that time. Sources that
do not depend on time (`NoInputs`; the controller's `ClientInputs`, `needs_time = False`) are
asked without timing anything.

A WAIT that the source never satisfies and that has no TIMEOUT would hold forever: the oracle
ends it as a timeout of 0 s and records E094 at the WAIT in `diagnostics`, for the caller to
report with the interpreter's own.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING, Sequence

from lang import ir
from lang.diagnostics import Diagnostic, Label, Severity
from lang.source import Span

from .inputs import Inputs, NoInputs

if TYPE_CHECKING:
    from kinematics.robot import RobotModel


_NOWHERE = ir.Origin(Span("", 0, 0, 1, 1, 1, 1))  # stands in for every origin in memo keys


class ProgramClock:
    """Program time at the end of a growing list of instructions, as the planner times them.

    Each call times only the instructions added since the last one, starting from the joints
    and SPEED the earlier ones left (a joint move to those joints, timed apart, stands in for
    what came before). After an instruction the motion check rejects, times are lower bounds
    (`exact` is False); such a program is refused by the check anyway.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self.timed = 0  # instructions timed so far
        self.ticks = 0
        self.joints = tuple(float(v) for v in robot.home)
        self.speed = robot.default_speed_percent / 100.0
        self.exact = True
        # (start joints, SPEED, the instructions without their origins) -> (ticks, end joints,
        # SPEED after, exact): a loop's passes repeat the same stretch from the same pose, and
        # are timed once (a stretch's time depends on nothing else)
        self._memo: dict[tuple, tuple[int, tuple[float, ...], float, bool]] = {}

    def seconds(self, emitted: Sequence[ir.Instruction]) -> float:
        """Program time (s) when the instruction after `emitted` starts."""
        if len(emitted) > self.timed and self.exact:
            self._advance(tuple(emitted[self.timed:]))
        self.timed = max(self.timed, len(emitted))
        return self.ticks * self.robot.controller_period

    def _advance(self, new: tuple[ir.Instruction, ...]) -> None:
        key = (self.joints, self.speed, tuple(replace(i, origin=_NOWHERE) for i in new))
        found = self._memo.get(key)
        if found is None:
            found = self._memo[key] = self._time(new)
        ticks, self.joints, self.speed, exact = found
        self.ticks += ticks
        self.exact = self.exact and exact

    def _time(self, new: tuple[ir.Instruction, ...]) -> tuple[int, tuple[float, ...], float, bool]:
        """(ticks, end joints, SPEED after, exact) of `new` from the current joints and SPEED."""
        from runtime.motion.planner import build_plan
        from runtime.motion.targets import resolve_motion

        origin = new[0].origin
        prefix: list[ir.Instruction] = [ir.SetSpeed(self.speed, origin)]
        if any(abs(a - b) > 0.0 for a, b in zip(self.joints, self.robot.home)):
            prefix.append(ir.MoveJ(ir.JointTarget(self.joints, origin.span), origin))
        program = ir.Program((*prefix, *new), ())
        steps = resolve_motion(program, self.robot).steps
        good = next((k for k, s in enumerate(steps) if not s.ok), len(steps))
        exact = good == len(steps)
        if good <= len(prefix):
            return 0, self.joints, self.speed, exact
        plan = build_plan(program, steps[:good], self.robot)
        return (sum(s.ticks for s in plan.segments[len(prefix):]),
                tuple(float(v) for v in steps[good - 1].end), steps[good - 1].speed, exact)


class InputsOracle:
    """The interpreter's oracle (read, wait, output) over an `Inputs` source, in program time."""

    def __init__(self, inputs: Inputs, robot: RobotModel, source_name: str = "") -> None:
        self.inputs = inputs
        self.clock = ProgramClock(robot)
        self.source_name = source_name  # for messages: the scenario's file
        self.diagnostics: list[Diagnostic] = []
        self._timeless = isinstance(inputs, NoInputs) or not getattr(inputs, "needs_time", True)

    def _now(self, emitted: Sequence[ir.Instruction]) -> float:
        return 0.0 if self._timeless else self.clock.seconds(emitted)

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        return bool(self.inputs.value(channel, self._now(emitted)))

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        if isinstance(self.inputs, NoInputs):
            return "assumed", 0.0
        t = self._now(emitted)
        met = self.inputs.met_at(channel, on, t, timeout)
        if met is not None:
            return "met", max(met - t, 0.0)
        if timeout is not None:
            return "timeout", float(timeout)
        self.diagnostics.append(_never_met(channel, on, t, span, self.source_name))
        return "timeout", 0.0

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        self.inputs.output_changed(channel, on, self._now(emitted))


def _never_met(channel: int, on: bool, t: float, span: Span, source: str) -> Diagnostic:
    value = "ON" if on else "OFF"
    where = f" by {source}" if source else ""
    return Diagnostic(
        "E094", Severity.ERROR,
        f"WAIT IN[{channel}] {value} at {t:.2f} s is never met{where} and has no TIMEOUT: the "
        "program would wait forever", Label(span, "waits forever"), (),
        (f"in the scenario, IN[{channel}] never becomes {value} at or after {t:.2f} s",),
        f"give IN[{channel}] a change to {value} (a timeline change or a rule), or add "
        "`TIMEOUT 5 s` and an `ON TIMEOUT` branch")
