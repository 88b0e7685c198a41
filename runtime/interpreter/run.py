"""Running a checked program against an input source, with program time at every question.

`check` explored every input story without time (lang/explore.py); a dry run or a simulation
with an I/O scenario runs the program once more, asking the scenario (inputs.py's protocol) at
each input read, WAIT and output change. Time comes from planning what was executed so far,
so a rule such as "IN[3] goes ON 2 s after OUT[1] goes ON" sees the arm's real timing. Programs
that never ask are not run again: their plan is the checked one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

from lang import ir
from lang.compiler import CompileResult, in_source_order
from lang.interpret import execute
from lang.source import Span

from .inputs import Inputs, NoInputs

if TYPE_CHECKING:
    from kinematics.robot import RobotModel
    from runtime.motion.check import Checked


@dataclass
class TimedOracle:
    """The interpreter's questions, answered by `inputs` at the program time reached so far."""

    inputs: Inputs
    robot: RobotModel
    files: tuple[str, ...]
    _known: tuple[int, float] = (0, 0.0)  # (instructions planned, their duration)
    log: list = field(default_factory=list)  # (t, what) for reports and tests

    def now(self, emitted: Sequence[ir.Instruction]) -> float:
        from runtime.motion.planner import build_plan
        from runtime.motion.targets import resolve_motion

        count, seconds = self._known
        if count == len(emitted):
            return seconds
        program = ir.Program(tuple(emitted), self.files)
        resolution = resolve_motion(program, self.robot)
        if any(d.is_error for d in resolution.diagnostics):
            return seconds  # reported by the check of the whole trace afterwards
        seconds = build_plan(program, resolution.steps, self.robot).duration
        self._known = (len(emitted), seconds)
        return seconds

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        t = self.now(emitted)
        value = self.inputs.value(channel, t)
        self.log.append((t, f"IN[{channel}] read {'ON' if value else 'OFF'}"))
        return value

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        t = self.now(emitted)
        if isinstance(self.inputs, NoInputs):
            self.log.append((t, f"WAIT IN[{channel}] assumed"))
            return "assumed", 0.0
        met = self.inputs.met_at(channel, on, t, timeout)
        if met is None:
            self.log.append((t, f"WAIT IN[{channel}] timed out"))
            return "timeout", float(timeout or 0.0)
        self.log.append((met, f"WAIT IN[{channel}] met"))
        return "met", max(0.0, met - t)

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        t = self.now(emitted)
        self.log.append((t, f"OUT[{channel}] {'ON' if on else 'OFF'}"))
        self.inputs.output_changed(channel, on, t)


def run_with_inputs(checked: Checked, robot: RobotModel, inputs: Inputs) -> Checked:
    """The checked program run against `inputs`: its trace, motion-checked and planned.

    `checked` must have passed (a plan); a program that asks no input question keeps it."""
    from runtime.motion.check import check_compiled

    result = checked.result
    if not result.reads_inputs or not result.code or result.program is None:
        return checked
    timing = robot.with_tool(result.tool) if result.tool is not None else robot
    oracle = TimedOracle(inputs, timing, result.program.files)
    run = execute(result.code, result.program.files, dof=robot.dof,
                  max_tool_speed=robot.max_cartesian_speed, oracle=oracle)
    language = tuple(d for d in result.diagnostics if d.code.startswith(("W0", "I0"))
                     and not d.code.startswith(("W03", "W04", "W06")))
    seen = {(d.code, d.primary.span, d.message) for d in language}
    extra = tuple(d for d in run.diagnostics if (d.code, d.primary.span, d.message) not in seen)
    traced = CompileResult(run.program, in_source_order(language + extra, result.sources),
                           result.sources, (), result.tool, result.code, True)
    return check_compiled(traced, robot)
