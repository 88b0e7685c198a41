"""The controller's digital I/O: the input and output state, and a run's I/O points.

Clients set inputs (`set_input`); programs set outputs (a trace's SetOutput) and wait for inputs
(a trace's WaitInput). The state is owned by the control loop's thread like everything the loop
touches, so no lock: other threads see it in the loop's snapshot. A trajectory carries its I/O
as points on its tick grid (`OutputPoint`, `WaitPoint`, and for a live run its reads and
horizon: `ReadPoint`, `HorizonPoint`, runtime.controller.live), in program order; the loop
applies an output when it reaches its tick, holds the arm at a wait until the input matches or
the timeout passes, however long the plan thought the wait would take, and has the rest
re-planned where a question comes out otherwise than planned.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Union

from lang import ir


@dataclass(frozen=True)
class OutputPoint:
    tick: int  # on the trajectory's grid: the output changes when the run reaches it
    channel: int
    on: bool
    line: int | None = None
    file: str | None = None
    name: str | None = None


@dataclass(frozen=True)
class WaitPoint:
    tick: int  # where the wait starts (the arm is at rest there)
    planned_ticks: int  # how long the plan held it: skipped, the live wait decides
    channel: int
    on: bool
    timeout: float | None  # s
    outcome: str  # the plan's outcome: "met"/"assumed" expect the input, "timeout" expects none
    line: int | None = None
    file: str | None = None
    name: str | None = None
    #: The wait's number among the run's input questions (runtime.controller.live), so an
    #: outcome other than the plan's is decided live; None: a plan with no story to re-plan
    question: int | None = None
    instruction: int = 0  # the WaitInput's index in the planned trace

    @property
    def end_tick(self) -> int:
        return self.tick + self.planned_ticks


@dataclass(frozen=True)
class ReadPoint:
    """An input read (`IF IN[2]`, `WHILE NOT part`) where the run reaches it: the plan took
    `value`; the loop compares the live input and has the rest re-planned when it differs."""

    tick: int
    channel: int
    value: bool  # what the plan read
    question: int
    instruction: int  # the trace's index of the instruction after the read
    at_rest: bool  # the arm stands still there, so the rest can be re-planned from it
    line: int | None = None
    file: str | None = None


@dataclass(frozen=True)
class HorizonPoint:
    """Where a live plan stops: its oracle answered as many questions ahead as it may
    (live.HORIZON). The loop has the program planned further from here; a plan that took no
    time since its start (a loop polling an input) is re-planned only once an input changes."""

    tick: int
    question: int  # the next question's number
    instruction: int  # the trace's length there
    at_rest: bool
    progress: bool  # whether the plan's piece up to here takes any time
    line: int | None = None
    file: str | None = None


IoPoint = Union[OutputPoint, WaitPoint, ReadPoint, HorizonPoint]


def io_points(plan) -> tuple[IoPoint, ...]:
    """A plan's SET and WAIT segments as points, in program order."""
    out: list[IoPoint] = []
    for s in plan.segments:
        i = s.instruction
        where = i.origin.span
        if isinstance(i, ir.SetOutput):
            out.append(OutputPoint(s.start_tick, i.channel, i.on, where.line, where.file, i.name))
        elif isinstance(i, ir.WaitInput):
            out.append(WaitPoint(s.start_tick, s.ticks, i.channel, i.on, i.timeout, i.outcome,
                                 where.line, where.file, i.name))
    return tuple(out)


def moved(point: IoPoint, offset: int = 0, locate=None) -> IoPoint:
    """The point `offset` ticks later, its line renamed by `locate(line) -> (file, line)`."""
    from dataclasses import replace

    file, line = point.file, point.line
    if locate is not None and line is not None:
        file, line = locate(line)
    return replace(point, tick=point.tick + offset, file=file, line=line)


def describe(point: OutputPoint | WaitPoint) -> str:
    """`WAIT IN[3] ON` / `SET valve (OUT[1]) ON` with its line, for events and reasons."""
    kind = "IN" if isinstance(point, WaitPoint) else "OUT"
    signal = f"{kind}[{point.channel}]" if not point.name else f"{point.name} ({kind}[{point.channel}])"
    verb = "WAIT" if isinstance(point, WaitPoint) else "SET"
    where = f" at line {point.line}" if point.line is not None else ""
    return f"{verb} {signal} {'ON' if point.on else 'OFF'}{where}"


def channels_on(state: Mapping[int, bool]) -> list[int]:
    return sorted(c for c, on in state.items() if on)
