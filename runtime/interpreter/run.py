"""Running a checked program against an input source, with program time at every question.

`check` explored every input story without time (lang/explore.py); a dry run or a simulation
with an I/O scenario runs the program once more, asking the scenario (inputs.py's protocol) at
each input read, WAIT and output change. Time comes from planning what was executed so far,
so a rule such as "IN[3] goes ON 2 s after OUT[1] goes ON" sees the arm's real timing. Programs
that never ask are not run again: their plan is the checked one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

from lang import ir
from lang.compiler import CompileResult, in_source_order
from lang.interpret import MAX_WHILE_PASSES, Execution, Oracle, execute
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
    #: What is planned so far: instructions, their duration, the joints and SPEED at the end.
    _count: int = 0
    _seconds: float = 0.0
    _joints: tuple[float, ...] | None = None
    _speed: float | None = None
    log: list = field(default_factory=list)  # (t, what) for reports and tests

    def now(self, emitted: Sequence[ir.Instruction]) -> float:
        """Program time after `emitted`: the new instructions are planned as one piece from
        where the last piece ended (so a polling loop costs one piece per read, not the whole
        program again); HOME is planned as the joint move it is."""
        from dataclasses import replace

        from runtime.motion.planner import build_plan
        from runtime.motion.targets import resolve_motion

        if self._count == len(emitted):
            return self._seconds
        start = self._joints if self._joints is not None else tuple(self.robot.home)
        robot = replace(self.robot, home=start)
        piece: list[ir.Instruction] = []
        if self._speed is not None:
            piece.append(ir.SetSpeed(self._speed, emitted[self._count].origin))
        speed = self._speed
        for instruction in emitted[self._count:]:
            if isinstance(instruction, ir.Home):
                instruction = home_as_joint_move(instruction, self.robot.home)
            elif isinstance(instruction, ir.SetSpeed):
                speed = instruction.fraction
            piece.append(instruction)
        program = ir.Program(tuple(piece), self.files)
        resolution = resolve_motion(program, robot)
        if any(d.is_error for d in resolution.diagnostics) or not resolution.steps:
            return self._seconds  # reported by the check of the whole trace afterwards
        self._seconds += build_plan(program, resolution.steps, robot).duration
        self._joints = tuple(resolution.steps[-1].end)
        self._speed = speed
        self._count = len(emitted)
        return self._seconds

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        if isinstance(self.inputs, NoInputs):
            return False  # no time needed: every input reads OFF
        t = self.now(emitted)
        value = self.inputs.value(channel, t)
        self.log.append((t, f"IN[{channel}] read {'ON' if value else 'OFF'}"))
        return value

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        if isinstance(self.inputs, NoInputs):
            return "assumed", 0.0
        t = self.now(emitted)
        met = self.inputs.met_at(channel, on, t, timeout)
        if met is None:
            self.log.append((t, f"WAIT IN[{channel}] timed out"))
            return "timeout", float(timeout or 0.0)
        self.log.append((met, f"WAIT IN[{channel}] met"))
        return "met", max(0.0, met - t)

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        if isinstance(self.inputs, NoInputs):
            return
        t = self.now(emitted)
        self.log.append((t, f"OUT[{channel}] {'ON' if on else 'OFF'}"))
        self.inputs.output_changed(channel, on, t)


def home_as_joint_move(home: ir.Home, joints: Sequence[float]) -> ir.MoveJ:
    """HOME as the joint move it is, for planning a piece of a trace from a start other than
    home (the piece's robot has its start as `home`)."""
    return ir.MoveJ(ir.JointTarget(tuple(joints), home.origin.span), home.origin, home.speed,
                    home.zone)


def run_with_inputs(checked: Checked, robot: RobotModel, inputs: Inputs) -> Checked:
    """The checked program run against `inputs`: its trace, motion-checked and planned.

    `checked` must have passed (a plan); a program that asks no input question keeps it."""
    result = checked.result
    if not result.reads_inputs or not result.code or result.program is None:
        return checked
    timing = robot.with_tool(result.tool) if result.tool is not None else robot
    oracle = TimedOracle(inputs, timing, result.program.files)
    return run_traced(result, robot, oracle)[0]


def run_traced(result: CompileResult, robot: RobotModel, oracle: Oracle, *,
               max_while_passes: int = MAX_WHILE_PASSES,
               piece: Callable[[ir.Program], tuple[ir.Program, RobotModel]] | None = None,
               ) -> tuple[Checked, Execution]:
    """Run the checked program's code once with `oracle` answering, then motion-check and plan
    the trace (or the part `piece` cuts from it, with the robot it starts from: the
    controller plans a live run's rest from where the arm stands). The check's language
    warnings are kept, the run's own findings added once."""
    from runtime.motion.check import check_compiled

    assert result.program is not None
    run = execute(result.code, result.program.files, dof=robot.dof,
                  max_tool_speed=robot.max_cartesian_speed, oracle=oracle,
                  max_while_passes=max_while_passes)
    language = tuple(d for d in result.diagnostics if d.code.startswith(("W0", "I0"))
                     and not d.code.startswith(("W03", "W04", "W06")))
    seen = {(d.code, d.primary.span, d.message) for d in language}
    extra = tuple(d for d in run.diagnostics if (d.code, d.primary.span, d.message) not in seen)
    program = run.program
    if program is not None and piece is not None:
        program, robot = piece(program)
    traced = CompileResult(program, in_source_order(language + extra, result.sources),
                           result.sources, (), result.tool, result.code, True)
    return check_compiled(traced, robot), run
