"""How well the simulated arm followed the plan: the tracking report, as data.

Per joint the largest and RMS error; the tool tip's largest Cartesian deviation (forward
kinematics of actual vs planned joints) and the source line where it happened; at every stop
point (the end of each move) the error left and how long the arm took to settle; pass or fail
against a tolerance, by default the paper's 32.5 mm gripper radius.

The tool tip is the tool centre point the plan was made for: the program's `TOOL`, if it sets
one (`measured_tool`), else the robot file's. A longer tool turns the same orientation error
into a larger tip error, and the tolerance applies there.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import math
from dataclasses import dataclass

import numpy as np

if TYPE_CHECKING:
    from kinematics.robot import RobotModel

DEFAULT_TOLERANCE = 0.0325  # m: the gripper radius the paper judges its tracking by
SETTLE_BAND = 0.0005  # m: settled once the tip stays within 0.5 mm of the setpoint


@dataclass(frozen=True)
class JointError:
    name: str
    max_error: float  # rad
    rms_error: float  # rad


@dataclass(frozen=True)
class StopPoint:
    line: int
    time: float  # s, when the move's setpoints reach the target
    error: float  # m, tip error at that moment
    settle_time: float | None  # s after `time` until within SETTLE_BAND for good; None: the next move began first
    final: bool = False  # the program's last move: the run ends here
    wait: float | None = None  # s the in-position wait held the next instruction (FINE), if waited
    in_position: bool | None = None  # whether that wait ended in the band (False: its timeout)


@dataclass(frozen=True)
class TrackingReport:
    joints: tuple[JointError, ...]
    max_tip_error: float  # m
    max_tip_time: float  # s
    worst_line: int
    rms_tip_error: float  # m
    stops: tuple[StopPoint, ...]
    tolerance: float  # m
    duration: float  # s
    #: m, the program's TOOL (tool centre point from the wrist pitch axis) the tip errors are
    #: measured at; None: the robot file's tool
    tool: float | None = None

    @property
    def passed(self) -> bool:
        return self.max_tip_error <= self.tolerance

    def render(self, setup: RunSetup | None = None) -> str:
        """The table `robolang run` prints (with `setup`, its first line too)."""
        return render_report(self, setup)


@dataclass(frozen=True)
class RunSetup:
    """What was simulated, for the report's first line (a bare table says none of it)."""
    script: str
    arm: str
    feedforward: bool
    gravity: bool
    quantize: bool
    duration: float  # s of program time
    period: float  # s, the controller period
    waits: float = 0.0  # s the FINE stops' in-position waits added to the run

    def describe(self) -> str:
        control = ("PID per joint + gravity and velocity/acceleration feedforward" if self.feedforward
                   else "PID per joint, no feedforward")
        waited = f" (+{self.waits:.2f} s of in-position waits)" if self.waits else ""
        return (f"simulated {self.script} on the {self.arm} for {self.duration:.2f} s{waited}: {control}, "
                f"{1 / self.period:.0f} Hz, gravity {'on' if self.gravity else 'off'}, "
                f"encoders {'quantized' if self.quantize else 'ideal'}")

    def to_json(self) -> dict:
        return {"script": self.script, "arm": self.arm, "controller": "pid", "feedforward": self.feedforward,
                "gravity": self.gravity, "quantize": self.quantize, "duration_s": self.duration,
                "period_s": self.period, **({"in_position_wait_s": self.waits} if self.waits else {})}


def measured_tool(robot: RobotModel, plan) -> RobotModel:
    """`robot` with the tool centre point the plan was made for (a program's `TOOL` line puts it
    in the plan's robot): the arm whose tool tip the errors are measured at. Only the tool
    changes; the simulated masses stay those of `robot`."""
    length = getattr(getattr(plan, "robot", None), "tool_length", None)
    if length is None or length == robot.tool_length:
        return robot
    return robot.with_tool(length)


def tip_errors(record, geometry) -> np.ndarray:
    """Distance between the planned and the actual tool tip of every row (m)."""
    from kinematics import tip_positions

    return np.linalg.norm(tip_positions(geometry, record.q) - tip_positions(geometry, record.q_ref), axis=1)


def _stop_ticks(plan) -> list[tuple[int, int, int]]:
    """(end tick, tick the next move starts, line) for every move: the arm holds the target
    in between (DELAY, OPEN, CLOSE), which is when it can settle."""
    from lang import ir

    moves = [s for s in plan.segments if s.ticks and isinstance(s.instruction, (ir.MoveJ, ir.MoveS, ir.MoveC, ir.Home))]
    out = []
    for k, segment in enumerate(moves):
        if not segment.ends_at_rest or segment.blend is not None:
            continue  # flies by into a blend: not a stop point
        horizon = moves[k + 1].start_tick if k + 1 < len(moves) else plan.ticks
        out.append((segment.end_tick, horizon, segment.instruction.origin.span.line))
    return out


def tracking_report(record, plan, robot: RobotModel, tolerance: float = DEFAULT_TOLERANCE) -> TrackingReport:
    errors = record.q - record.q_ref
    joints = tuple(JointError(name, float(np.abs(errors[:, k]).max()), float(np.sqrt(np.mean(errors[:, k] ** 2))))
                   for k, name in enumerate(record.joint_names))
    tool = measured_tool(robot, plan)
    tip = tip_errors(record, tool.geometry)
    worst = int(np.argmax(tip))
    stops = []
    waits = {w.plan_tick: w for w in getattr(record, "waits", ())}
    for end_tick, horizon_tick, line in _stop_ticks(plan):
        end, horizon = record.row_of(end_tick), record.row_of(horizon_tick, after_wait=True)
        wait = waits.get(end_tick)
        after = tip[end:horizon + 1]
        outside = np.flatnonzero(after > SETTLE_BAND)
        if outside.size == 0:
            settle = 0.0
        elif outside[-1] + 1 < after.size:
            settle = float((outside[-1] + 1) * plan.period)
        else:
            settle = None
        stops.append(StopPoint(line, end * plan.period, float(tip[end]), settle,
                               horizon_tick >= plan.ticks, None if wait is None else wait.seconds,
                               None if wait is None else wait.in_position))
    return TrackingReport(joints, float(tip[worst]), float(record.time[worst]), int(record.line[worst]),
                          float(np.sqrt(np.mean(tip ** 2))), tuple(stops), tolerance,
                          float(record.time[-1]) if record.time.size else 0.0,
                          None if tool is robot else tool.tool_length)


def render_report(report: TrackingReport, setup: RunSetup | None = None) -> str:
    lines = [setup.describe()] if setup is not None else []
    lines.append(f"{'joint':<12} {'max error deg':>14} {'RMS deg':>9}")
    for j in report.joints:
        lines.append(f"{j.name:<12} {math.degrees(j.max_error):>14.3f} {math.degrees(j.rms_error):>9.3f}")
    where = "tool tip" if report.tool is None else f"tool tip (TOOL {report.tool * 1000:g} mm)"
    lines.append(f"{where}: max deviation {report.max_tip_error * 1000:.2f} mm at {report.max_tip_time:.2f} s "
                 f"(line {report.worst_line}), RMS {report.rms_tip_error * 1000:.2f} mm")
    waited = any(stop.wait is not None for stop in report.stops)
    if report.stops:
        lines.append(f"{'stop at line':>12} {'time s':>8} {'error mm':>9} {'settled after s':>16}"
                     + (f" {'FINE wait s':>12}" if waited else ""))
        for stop in report.stops:
            settle = f"{stop.settle_time:.2f}" if stop.settle_time is not None else (
                "program ended" if stop.final else "next move began")
            wait = "" if not waited else " " + (
                f"{stop.wait:>12.2f}" if stop.in_position else
                f"{f'{stop.wait:.2f} timeout':>12}" if stop.wait is not None else f"{'-':>12}")
            lines.append(f"{stop.line:>12} {stop.time:>8.2f} {stop.error * 1000:>9.3f} {settle:>16}"
                         + wait)
        lines.append(f"settled: the tool tip stays within {SETTLE_BAND * 1000:g} mm of its setpoint from then on")
        if waited:
            total = sum(stop.wait or 0.0 for stop in report.stops)
            lines.append(f"FINE wait: each stop held the next instruction until the tool tip was in "
                         f"position (the robot file's band), {total:.2f} s in all")
    verdict = "PASS" if report.passed else "FAIL"
    lines.append(f"{verdict}: max tool-tip deviation {report.max_tip_error * 1000:.2f} mm "
                 f"{'within' if report.passed else 'beyond'} the tolerance of {report.tolerance * 1000:.1f} mm")
    return "\n".join(lines) + "\n"


def report_json(report: TrackingReport) -> dict:
    return {
        "passed": report.passed, "tolerance_mm": report.tolerance * 1000,
        "max_tip_error_mm": report.max_tip_error * 1000, "max_tip_time_s": report.max_tip_time,
        "worst_line": report.worst_line, "rms_tip_error_mm": report.rms_tip_error * 1000,
        "duration_s": report.duration, "settle_band_mm": SETTLE_BAND * 1000,
        **({} if report.tool is None else {"tool_mm": report.tool * 1000}),
        "joints": [{"name": j.name, "max_error_deg": math.degrees(j.max_error),
                    "rms_error_deg": math.degrees(j.rms_error)} for j in report.joints],
        "stops": [{"line": s.line, "time_s": s.time, "error_mm": s.error * 1000,
                   "settle_time_s": s.settle_time,
                   **({} if s.wait is None else {"fine_wait_s": s.wait, "in_position": s.in_position})}
                  for s in report.stops],
    }
