"""Live decisions: a controller run answers its input questions when the arm reaches them.

`check` explored every input story before the submission was accepted (lang/explore.py). The
controller then runs ONE story, decided by the inputs as they are when the program gets to each
question, with the same interpreter as `dryrun` and `run` (lang.interpret):

- The plan is made ahead, answering every question with the inputs as clients have set them
  (a read takes the value now; a WAIT is planned as met at once, since the loop holds the arm
  there until the input matches). Every question becomes a point of the trajectory
  (io.ReadPoint, io.WaitPoint with its question number), so the loop knows what the plan took.
- Where the live answer differs (the input read differently by the time the arm got there; a
  WAIT timed out, so its `ON TIMEOUT` branch runs), the loop holds the arm at rest there and
  asks for the rest of the program to be planned again (`plan_rest`): the interpreter runs the
  program again from its start, replaying the answers the run actually had (`LiveOracle`), so it
  reaches the same point in the same state, takes the live answer and goes on. Only the part
  after the decision is motion-checked and planned, from the joints where the arm stands.
- A plan answers at most HORIZON questions ahead; there it stops (io.HorizonPoint) and is
  planned further when the arm gets there. A loop polling an input (`WHILE NOT IN[1]`) is
  therefore a sequence of plans, not an endless one; a plan that took no time at all (a polling
  loop without a DELAY) would come out the same again, so it is re-planned when an input
  changes, not before.

The arm must be at rest where a read decides differently (the end of a FINE move, a WAIT, a
DELAY): inside a fly-by chain the rest cannot be re-planned from a standing start, and the run
stops there with that reason (docs/io.md).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np

from lang import ir
from lang.interpret import Suspend
from lang.resolver import MAX_INSTRUCTIONS
from lang.source import Span
from runtime.interpreter.run import home_as_joint_move, run_traced

from .io import HorizonPoint, IoPoint, OutputPoint, ReadPoint, WaitPoint
from .trajectory import Trajectory, from_plan

if TYPE_CHECKING:
    from kinematics.robot import RobotModel
    from lang.compiler import CompileResult
    from runtime.motion.check import Checked
    from runtime.motion.planner import Plan

HORIZON = 64  # questions a plan answers ahead of the arm
#: A live run may poll an input for as long as the operator takes (check and dryrun keep
#: lang.interpret.MAX_WHILE_PASSES): the trace's own size bound (E016) still holds.
LIVE_WHILE_PASSES = MAX_INSTRUCTIONS


@dataclass(frozen=True)
class Answer:
    """What a question of the run got: a read's value, or a WAIT's outcome."""

    kind: str  # "read" or "wait"
    channel: int
    value: bool | str  # read: the input; wait: "met" or "timeout"


@dataclass(frozen=True)
class Asked:
    """A question as the interpreter asked it while the plan was made."""

    number: int
    instruction: int  # len(trace) when asked: the read sits before this instruction
    answer: Answer
    span: Span


class Diverged(Exception):
    """A replayed run asked another question than the one recorded: the program is not the
    one the run started with (a bug of ours, never the user's)."""


class LiveOracle:
    """The interpreter's questions: first the answers the run already had (`replay`), then the
    inputs as they are (`inputs`), for at most `horizon` questions; then Suspend."""

    def __init__(self, replay: Sequence[Answer], inputs: Mapping[int, bool],
                 horizon: int = HORIZON) -> None:
        self.replay = tuple(replay)
        self.inputs = dict(inputs)
        self.horizon = horizon
        self.asked: list[Asked] = []

    def _answer(self, kind: str, channel: int, default: bool | str, span: Span,
                emitted: Sequence[ir.Instruction]) -> Answer:
        number = len(self.asked)
        if number < len(self.replay):
            answer = self.replay[number]
            if (answer.kind, answer.channel) != (kind, channel):
                raise Diverged(f"question {number} is {kind} IN[{channel}], the run had "
                               f"{answer.kind} IN[{answer.channel}]")
        elif number - len(self.replay) >= self.horizon:
            raise Suspend
        else:
            answer = Answer(kind, channel, default)
        self.asked.append(Asked(number, len(emitted), answer, span))
        return answer

    def read(self, channel: int, span: Span, emitted: Sequence[ir.Instruction]) -> bool | None:
        value = self._answer("read", channel, bool(self.inputs.get(channel, False)), span,
                             emitted).value
        return bool(value)

    def wait(self, channel: int, on: bool, timeout: float | None, span: Span,
             emitted: Sequence[ir.Instruction]) -> tuple[ir.WaitOutcome, float]:
        answer = self._answer("wait", channel, "met", span, emitted)
        if answer.value == "timeout":
            return "timeout", float(timeout or 0.0)
        return "met", 0.0  # the loop holds the arm at the WAIT for as long as it takes

    def output(self, channel: int, on: bool, emitted: Sequence[ir.Instruction]) -> None:
        return None


@dataclass(frozen=True)
class Start:
    """Where a re-plan starts: the trace's instruction and question, and the arm there."""

    instruction: int
    joints: tuple[float, ...]
    gripper: float  # opening, m


@dataclass(frozen=True, eq=False)
class LivePlan:
    checked: Checked  # the planned piece's check (diagnostics; a plan when it passed)
    trajectory: Trajectory | None  # from the piece's start (tick 0), when it passed


def plan_live(result: CompileResult, robot: RobotModel, inputs: Mapping[int, bool],
              replay: Sequence[Answer] = (), start: Start | None = None,
              horizon: int = HORIZON) -> LivePlan:
    """The program's story as far as `horizon` questions ahead, planned from `start` (None:
    the whole program from home, as at submission). `result` is the checked program."""
    oracle = LiveOracle(replay, inputs, horizon)
    first = 0 if start is None else start.instruction

    def piece(program: ir.Program) -> tuple[ir.Program, RobotModel]:
        if start is None:
            return program, robot
        return _rest(program, robot, start)

    checked, run = run_traced(result, robot, oracle, max_while_passes=LIVE_WHILE_PASSES,
                              piece=piece)
    if checked.plan is None or checked.has_errors or run.program is None:
        return LivePlan(checked, None)
    shift = 0 if start is None else 1  # _rest puts the SPEED in force first
    trajectory = from_plan(checked.plan, gripper=None if start is None else start.gripper)
    asked = oracle.asked if start is None else oracle.asked[len(replay):]  # the rest's own
    io = _question_points(checked.plan, trajectory, asked, first, shift,
                          run.suspended, len(run.program.instructions))
    return LivePlan(checked, replace(trajectory, io=io))


def _rest(program: ir.Program, robot: RobotModel, start: Start) -> tuple[ir.Program, RobotModel]:
    """The trace from `start.instruction` on, as a program that starts where the arm stands
    (with the SPEED then in force); HOME stays a move to the robot's home."""
    trace = program.instructions
    speed = robot.default_speed_percent / 100.0
    for instruction in trace[:start.instruction]:
        if isinstance(instruction, ir.SetSpeed):
            speed = instruction.fraction
    rest: list[ir.Instruction] = []
    for instruction in trace[start.instruction:]:
        if isinstance(instruction, ir.Home):
            instruction = home_as_joint_move(instruction, robot.home)
        rest.append(instruction)
    origin = rest[0].origin if rest else ir.Origin(Span(program.files[0], 0, 0, 1, 1, 1, 1))
    return (ir.Program((ir.SetSpeed(speed, origin), *rest), program.files),
            replace(robot, home=tuple(start.joints)))


def _question_points(plan: Plan, trajectory: Trajectory, asked: Sequence[Asked], first: int,
                     shift: int, suspended: bool, length: int) -> tuple[IoPoint, ...]:
    """The plan's SET and WAIT points and its reads (and the horizon), in program order, each
    question numbered. Instruction indices are the trace's; the plan's are `shift` later."""
    starts: dict[int, int] = {}
    for segment in plan.segments:
        starts.setdefault(segment.index - shift + first, segment.start_tick)

    def tick_of(instruction: int) -> int:
        return starts.get(instruction, plan.ticks)

    waits = iter([a for a in asked if a.answer.kind == "wait"])
    keyed: list[tuple[float, IoPoint]] = []
    for segment in plan.segments:
        i, where = segment.instruction, segment.instruction.origin.span
        index = segment.index - shift + first
        if isinstance(i, ir.SetOutput):
            keyed.append((index, OutputPoint(segment.start_tick, i.channel, i.on, where.line,
                                             where.file, i.name)))
        elif isinstance(i, ir.WaitInput):
            number = next(waits).number
            keyed.append((index, WaitPoint(segment.start_tick, segment.ticks, i.channel, i.on,
                                           i.timeout, i.outcome, where.line, where.file, i.name,
                                           number, index)))
    for a in asked:
        if a.answer.kind == "read":
            tick = tick_of(a.instruction)
            keyed.append((a.instruction - 0.5, ReadPoint(
                tick, a.answer.channel, bool(a.answer.value), a.number, a.instruction,
                _at_rest(trajectory, tick), a.span.line, a.span.file)))
    if suspended:
        tick = tick_of(length)
        number = asked[-1].number + 1 if asked else 0
        line = asked[-1].span.line if asked else None
        keyed.append((length - 0.25, HorizonPoint(tick, number, length, _at_rest(trajectory, tick),
                                                  trajectory.ticks > 0, line,
                                                  asked[-1].span.file if asked else None)))
    keyed.sort(key=lambda pair: pair[0])
    return tuple(point for _, point in keyed)


def _at_rest(trajectory: Trajectory, tick: int) -> bool:
    """Whether the arm stands still at `tick` (the motion ending there does; the plan's motions
    are continuous in velocity, so the next one starts from rest too)."""
    return bool(np.max(np.abs(trajectory.at_tick(tick).dq)) < 1e-9)


def splice(running: Trajectory, tick: int, keep: int, rest: Trajectory) -> Trajectory:
    """`running` up to `tick` (its first `keep` I/O points), then `rest` from there on."""
    from .trajectory import Piece

    pieces = tuple(p for p in running.pieces if p.start_tick + p.ticks <= tick)
    later = tuple(Piece(p.start_tick + tick, p.ticks, p.motion, p.gripper_start, p.gripper_end,
                        p.line, p.file, p.fine) for p in rest.pieces)
    io = running.io[:keep] + tuple(replace(p, tick=p.tick + tick) for p in rest.io)
    return replace(running, pieces=pieces + later, io=io)


@dataclass(frozen=True)
class Decision:
    """The loop's request for the rest of a run (handed to the controller's re-planner)."""

    run_id: int
    serial: int  # the run's decisions are numbered, so a late answer is not taken for another
    replay: tuple[Answer, ...]  # every answer the run has had, the deciding one last
    start: Start
    tick: int  # where the rest begins, on the running trajectory's grid
    keep: int  # the running trajectory's I/O points before the decision
    inputs: dict  # the inputs when it was decided (the rest's plan reads them)
    what: str  # for events: "IN[2] read ON at line 4", "WAIT IN[3] ON timed out", ...
    line: int | None = None  # where the arm is held for it (telemetry's line)
    file: str | None = None
