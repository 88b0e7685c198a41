"""The dry-run summary: a row per executed command and the total cycle time, as data.

Peak joint speeds come from the plan itself (a joint move's cruise velocity; a path's joint
rates at its timing grid), so the summary needs no sampling.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lang import ir

from .motion.blend import Window
from .motion.motions import JointMotion, PathMotion, Stretched

COMMANDS = {ir.MoveJ: "MOVEJ", ir.MoveS: "MOVES", ir.MoveC: "MOVEC", ir.Home: "HOME",
            ir.SetSpeed: "SPEED", ir.Delay: "DELAY", ir.SetOutput: "SET", ir.WaitInput: "WAIT"}


@dataclass(frozen=True)
class Row:
    file: str
    line: int
    command: str  # the statement as written (first line)
    context: str  # "pass 2 of REPEAT at 12" / "in transfer", or ""
    start: float  # s
    duration: float  # s
    peak_percent: float  # the fastest joint's peak speed, percent of its limit
    peak_joint: str  # that joint's name ("" if the arm does not move)
    tool_speed: float | None  # m/s reached, MOVES/MOVEC
    requested_speed: float | None  # m/s requested
    #: SET and WAIT only: "OUT[1] ON", or how the wait ended ("met after 2.50 s", "timeout after
    #: 5.00 s", "assumed: no I/O scenario"); "" for every other command
    io: str = ""
    io_fields: tuple[tuple[str, object], ...] = ()  # the same as data, for the JSON form
    blend: bool = False  # the blend at the end of this line's move (its fly-by zone)


@dataclass(frozen=True)
class BlendRow:
    """One blend: where, between which moves, its zone, and the time it saved."""

    file: str
    line: int  # the move that ends in the zone
    next_line: int  # the move it joins
    kinds: str  # "MOVES -> MOVEJ"
    zone: float  # m, as written
    used: float  # m (less than `zone` where W059 shortened it)
    start: float  # s
    duration: float  # s
    saved: float  # s against stopping at the corner
    max_distance: float  # m, the blended path's farthest point from the corner (<= used)


@dataclass(frozen=True)
class Summary:
    rows: tuple[Row, ...]
    cycle_time: float
    setpoints: int
    period: float
    #: Said under the table when a WAIT was assumed met (no input source), else ""
    io_note: str = ""
    blends: tuple[BlendRow, ...] = ()


def _peak_velocity(motion, ticks: int = 0, period: float = 0.0) -> np.ndarray:
    if isinstance(motion, Window):  # part of a chain: its setpoints (a blend is short)
        _, qd, _ = motion.at(np.arange(ticks + 1) * period)
        return np.abs(qd).max(axis=0)
    factor = 1.0
    while isinstance(motion, Stretched):
        factor *= motion.factor
        motion = motion.motion
    if isinstance(motion, JointMotion):
        return np.abs(np.array(motion.move.peak_velocity)) * factor
    if isinstance(motion, PathMotion):
        return motion.peak_rates() * factor
    return np.zeros(5)


def _context(instruction) -> str:
    parts = []
    for frame in instruction.origin.chain:
        if frame.kind == "loop" and frame.name.startswith("FOR "):  # "FOR row = 1": its value
            parts.append(f"{frame.name} at {frame.span.line}")
        elif frame.kind == "loop":  # REPEAT, WHILE
            parts.append(f"pass {frame.iteration} of {frame.name} at {frame.span.line}")
        else:
            parts.append(f"in {frame.name} from {frame.span.line}")
    return "; ".join(parts)


def _statement_text(instruction, sources) -> str:
    span = instruction.origin.span
    source = sources.get(span.file)
    if source is None:
        return COMMANDS.get(type(instruction), type(instruction).__name__.upper())
    text = source.text[span.start:span.end].split("\n", 1)[0].strip()
    return " ".join(text.split())


def _io(instruction, seconds: float) -> tuple[str, tuple[tuple[str, object], ...]]:
    """How a SET or WAIT went: words for the row, and the same as fields for JSON."""
    from .io_trace import signal

    if isinstance(instruction, ir.SetOutput):
        return (signal("OUT", instruction.channel, instruction.on, instruction.name),
                (("kind", "set"), ("channel", instruction.channel), ("on", instruction.on),
                 ("name", instruction.name)))
    if not isinstance(instruction, ir.WaitInput):
        return "", ()
    what = signal("IN", instruction.channel, instruction.on, instruction.name)
    fields = (("kind", "wait"), ("channel", instruction.channel), ("on", instruction.on),
              ("name", instruction.name), ("timeout_s", instruction.timeout),
              ("outcome", instruction.outcome), ("held_s", seconds))
    if instruction.outcome == "assumed":
        return f"{what}: assumed, no input source", fields
    return f"{what}: {instruction.outcome} after {seconds:.2f} s", fields


def summarize(plan, sources) -> Summary:
    robot = plan.robot
    limits = np.array(robot.max_speeds)
    rows = []
    assumed = 0
    for segment in plan.segments:
        instruction = segment.instruction
        if isinstance(instruction, ir.SetSpeed):
            continue
        peak = _peak_velocity(segment.motion, segment.ticks, plan.period) / limits \
            if segment.motion is not None else np.zeros(5)
        k = int(np.argmax(peak))
        span = instruction.origin.span
        blend = segment.blend is not None
        text = _statement_text(instruction, sources)
        rows.append(Row(span.file, span.line, f"~ blend (ZONE {segment.blend.used * 1000:g} mm)"
                        if segment.blend is not None else text,
                        _context(instruction), segment.start_tick * plan.period,
                        segment.ticks * plan.period, float(peak[k] * 100),
                        robot.joints[k].name if peak[k] > 0 else "",
                        segment.reached_speed, segment.requested_speed,
                        *_io(instruction, segment.ticks * plan.period), blend))
        assumed += isinstance(instruction, ir.WaitInput) and instruction.outcome == "assumed"
    note = (f"{assumed} WAIT(s) assumed met at once: no I/O scenario, so inputs read OFF and "
            "waits do not hold (docs/io.md)") if assumed else ""
    blends = tuple(_blend_row(plan, b) for b in plan.blends)
    return Summary(tuple(rows), plan.duration, plan.ticks + 1, plan.period, note, blends)


def _blend_row(plan, blend) -> BlendRow:
    first = plan_instruction(plan, blend.index)
    second = plan_instruction(plan, blend.next_index)
    return BlendRow(first.origin.span.file, first.origin.span.line, second.origin.span.line,
                    " -> ".join(blend.kinds), blend.zone, blend.used,
                    blend.start_tick * plan.period, (blend.end_tick - blend.start_tick) * plan.period,
                    blend.saved, blend.max_distance)


def plan_instruction(plan, index: int):
    """The instruction of the step `index` (the plan's segments carry them)."""
    for segment in plan.segments:
        if segment.index == index:
            return segment.instruction
    raise KeyError(index)


def render_summary(summary: Summary, width: int = 44) -> str:
    lines = [f"{'line':>5}  {'command':<{width}} {'start s':>8} {'time s':>7} {'peak':>6}  "
             f"{'fastest joint':<13} {'tool mm/s':>15}"]
    for row in summary.rows:
        command = row.command if len(row.command) <= width else row.command[:width - 1] + "…"
        speed = ""
        if row.tool_speed is not None and row.requested_speed is not None:  # both or neither (a path)
            speed = f"{row.tool_speed * 1000:.0f}/{row.requested_speed * 1000:.0f}"
        lines.append(f"{row.line:>5}  {command:<{width}} {row.start:>8.2f} {row.duration:>7.2f} "
                     f"{row.peak_percent:>5.0f}%  {row.peak_joint:<13} {speed:>15}"
                     + (f"  [{row.io}]" if row.io else "")
                     + (f"  ({row.context})" if row.context else ""))
    if summary.io_note:
        lines.append(summary.io_note)
    lines.append(f"cycle time {summary.cycle_time:.2f} s, {summary.setpoints:,} setpoints at "
                 f"{1 / summary.period:.0f} Hz")
    if summary.blends:
        lines += render_blends(summary.blends)
    return "\n".join(lines) + "\n"


def render_blends(blends: tuple[BlendRow, ...]) -> list[str]:
    """The blend table: one row per blend with the time it saved against a stop at the corner."""
    saved = sum(b.saved for b in blends)
    lines = [f"{len(blends)} blend(s) (fly-by zones), saving {saved:.2f} s against stopping at "
             "every corner:",
             f"{'line':>5}  {'into':>4}  {'moves':<15} {'zone mm':>8} {'start s':>8} {'time s':>7} "
             f"{'saved s':>8} {'max from corner mm':>19}"]
    for b in blends:
        zone = f"{b.used * 1000:.1f}" + ("" if b.used == b.zone else f"/{b.zone * 1000:.1f}")
        lines.append(f"{b.line:>5}  {b.next_line:>4}  {b.kinds:<15} {zone:>8} {b.start:>8.2f} "
                     f"{b.duration:>7.2f} {b.saved:>8.2f} {b.max_distance * 1000:>19.1f}")
    return lines


def summary_json(summary: Summary) -> dict:
    document = {"cycle_time_s": summary.cycle_time, "setpoints": summary.setpoints,
            "period_s": summary.period,
            "rows": [{"file": r.file, "line": r.line, "command": r.command, "context": r.context,
                      "start_s": r.start, "duration_s": r.duration,
                      "peak_joint_speed_percent": r.peak_percent, "peak_joint": r.peak_joint,
                      "tool_speed_mm_s": None if r.tool_speed is None else r.tool_speed * 1000,
                      "requested_speed_mm_s": None if r.requested_speed is None else r.requested_speed * 1000,
                      **({"io": {"text": r.io, **dict(r.io_fields)}} if r.io else {}),
                      **({"blend": True} if r.blend else {})}
                     for r in summary.rows]}
    if summary.io_note:
        document["io_note"] = summary.io_note
    if summary.blends:
        document["blends"] = [{"file": b.file, "line": b.line, "next_line": b.next_line,
                               "moves": b.kinds, "zone_mm": b.zone * 1000, "used_mm": b.used * 1000,
                               "start_s": b.start, "duration_s": b.duration, "saved_s": b.saved,
                               "max_distance_from_corner_mm": b.max_distance * 1000}
                              for b in summary.blends]
    return document
