"""The controller's digital I/O: the input and output state, and a run's I/O points.

Clients set inputs (`set_input`); programs set outputs (a trace's SetOutput) and wait for inputs
(a trace's WaitInput). The state is owned by the control loop's thread like everything the loop
touches, so no lock: other threads see it in the loop's snapshot. A trajectory carries its I/O
as points on its tick grid (`OutputPoint`, `WaitPoint`), in program order; the loop applies an
output when it reaches its tick and holds the arm at a wait until the input matches or the
timeout passes, however long the plan thought the wait would take.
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

    @property
    def end_tick(self) -> int:
        return self.tick + self.planned_ticks


IoPoint = Union[OutputPoint, WaitPoint]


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


def describe(point: IoPoint) -> str:
    """`WAIT IN[3] ON` / `SET valve (OUT[1]) ON` with its line, for events and reasons."""
    kind = "IN" if isinstance(point, WaitPoint) else "OUT"
    signal = f"{kind}[{point.channel}]" if not point.name else f"{point.name} ({kind}[{point.channel}])"
    verb = "WAIT" if isinstance(point, WaitPoint) else "SET"
    where = f" at line {point.line}" if point.line is not None else ""
    return f"{verb} {signal} {'ON' if point.on else 'OFF'}{where}"


def channels_on(state: Mapping[int, bool]) -> list[int]:
    return sorted(c for c, on in state.items() if on)


class ClientInputs:
    """The controller's inputs as its clients set them, as an `Inputs` source for planning a
    submitted program (runtime.interpreter.inputs): an input reads what a client last set
    (`IF IN[2]` takes the branch of the value at submission); a WAIT is planned as met at once,
    since the control loop holds the arm at it until the live input matches (or times out).
    Built from a copy of the state, so it can be pickled to the checker's worker process."""

    needs_time = False  # what it answers does not depend on program time (runtime.interpreter.run)

    def __init__(self, inputs: Mapping[int, bool]) -> None:
        self._inputs = dict(inputs)

    @property
    def description(self) -> str:
        on = channels_on(self._inputs)
        state = ", ".join(f"IN[{c}]" for c in on) + " ON" if on else "all OFF"
        return (f"the controller's inputs as clients set them ({state}); each WAIT is decided "
                "live, when the program reaches it")

    def value(self, channel: int, t: float) -> bool:
        return bool(self._inputs.get(channel, False))

    def met_at(self, channel: int, on: bool, t: float, timeout: float | None) -> float | None:
        return t

    def output_changed(self, channel: int, on: bool, t: float) -> None:
        return None
