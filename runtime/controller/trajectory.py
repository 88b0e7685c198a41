"""A run's motion as pieces queried by program time τ, so it can be slowed, held and resumed.

The runner normally steps τ on the integer tick grid (exactly the setpoints `runtime.motion.setpoints`
yields); after a pause or a stop ramp τ is off the grid and the pieces are evaluated at any τ.
Derivatives are with respect to τ: the runner multiplies by the speed rate r = dτ/dt.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from kinematics.robot import RobotModel
from lang import ir
from runtime.motion.motions import Motion, fit_to_ticks
from runtime.motion.planner import Plan, joint_motion

from .io import IoPoint, io_points
from .io import moved as later


@dataclass(frozen=True, eq=False)
class Piece:
    start_tick: int
    ticks: int
    motion: Motion
    gripper_start: float  # opening, m
    gripper_end: float
    line: int | None  # source line running
    file: str | None = None  # the file of `line` (a script's INCLUDEd files have their own)
    fine: bool = False  # a move that ends at rest (FINE): the runner waits there until in position


@dataclass(frozen=True, eq=False)
class Point:
    q: np.ndarray  # (dof,) rad
    dq: np.ndarray  # dq/dτ
    ddq: np.ndarray  # d²q/dτ²
    gripper: float
    line: int | None
    file: str | None = None


@dataclass(frozen=True, eq=False)
class Trajectory:
    pieces: tuple[Piece, ...]
    period: float
    start_q: tuple[float, ...]
    start_gripper: float
    start_line: int | None
    start_file: str | None = None
    io: tuple[IoPoint, ...] = ()  # SET and WAIT points in program order (runtime.controller.io)
    #: The tool centre point the plan was made for (the last DH d, m: a program's TOOL), so the
    #: tip error is measured where the program put the tool; None: the robot file's own
    tcp: float | None = None

    @property
    def ticks(self) -> int:
        return self.pieces[-1].start_tick + self.pieces[-1].ticks if self.pieces else 0

    @property
    def fine_ticks(self) -> frozenset[int]:
        """The ticks at which a FINE move reaches its target (in-position waits)."""
        return frozenset(p.start_tick + p.ticks for p in self.pieces if p.fine)

    @property
    def duration(self) -> float:
        return self.ticks * self.period

    def at_tick(self, tick: int) -> Point:
        """Exactly the plan's setpoint `tick` (integer arithmetic: no drift)."""
        if tick <= 0 or not self.pieces:
            return self._start()
        if tick >= self.ticks:
            return self._end()
        piece = self.pieces[self._index(tick)]
        local = tick - piece.start_tick
        return self._eval(piece, local * self.period, local / piece.ticks)

    def at(self, tau: float) -> Point:
        """The setpoint at any program time τ in [0, duration]."""
        if tau <= 0.0 or not self.pieces:
            return self._start()
        if tau >= self.duration:
            return self._end()
        piece = self.pieces[self._index(tau / self.period)]
        local = tau - piece.start_tick * self.period
        span = piece.ticks * self.period
        return self._eval(piece, min(max(local, 0.0), span), min(max(local / span, 0.0), 1.0))

    def _index(self, tick: float) -> int:
        """The piece with start < tick <= end."""
        ends = self._ends
        return min(bisect.bisect_left(ends, tick), len(ends) - 1)

    @property
    def _ends(self) -> list[int]:
        cached = self.__dict__.get("_ends_cache")
        if cached is None:
            cached = [p.start_tick + p.ticks for p in self.pieces]
            object.__setattr__(self, "_ends_cache", cached)
        return cached

    def _eval(self, piece: Piece, t_local: float, fraction: float) -> Point:
        q, qd, qdd = piece.motion.at(np.array([t_local]))
        grip = piece.gripper_start + (piece.gripper_end - piece.gripper_start) * fraction
        return Point(q[0], qd[0], qdd[0], float(grip), piece.line, piece.file)

    def _start(self) -> Point:
        zero = np.zeros(len(self.start_q))
        return Point(np.array(self.start_q, dtype=float), zero, zero.copy(), self.start_gripper,
                     self.start_line, self.start_file)

    def _end(self) -> Point:
        piece = self.pieces[-1]
        q, _, _ = piece.motion.at(np.array([piece.ticks * self.period]))
        zero = np.zeros(q.shape[1])
        return Point(q[0], zero, zero.copy(), piece.gripper_end, piece.line, piece.file)


def _line(instruction) -> int | None:
    origin = getattr(instruction, "origin", None)
    return origin.span.line if origin is not None else None


def _file(instruction) -> str | None:
    origin = getattr(instruction, "origin", None)
    return origin.span.file if origin is not None else None


def from_plan(plan: Plan, gripper: float | None = None) -> Trajectory:
    """A checked program's plan: one piece per segment that takes time. `gripper`: the opening
    where a plan of a program's rest starts (a plan starts open), up to its first OPEN/CLOSE."""
    opening = float(plan.robot.gripper.max_opening) if gripper is None else gripper
    pieces = []
    for s in plan.segments:
        start, end = (s.gripper_start, s.gripper_end) if gripper is None else (gripper, gripper)
        if gripper is not None and isinstance(s.instruction, ir.Grip):
            end, gripper = s.gripper_end, None  # from here on the plan's openings are right
        if s.ticks > 0 and s.motion is not None:
            pieces.append(Piece(s.start_tick, s.ticks, s.motion, start, end, _line(s.instruction),
                                _file(s.instruction), s.fine))
    first = plan.segments[0].instruction if plan.segments else None
    return Trajectory(tuple(pieces), plan.period, tuple(plan.robot.home), opening, _line(first),
                      _file(first), io_points(plan), float(plan.robot.joints[-1].dh.d))


def relocate(trajectory: Trajectory, locate) -> Trajectory:
    """The same motion with each (line) replaced by `locate(line)` -> (file, line): a
    flattened program's lines named as the operator wrote them (runtime.controller.bundle)."""
    def where(line):
        return (None, None) if line is None else locate(line)

    pieces = tuple(Piece(p.start_tick, p.ticks, p.motion, p.gripper_start, p.gripper_end,
                         where(p.line)[1], where(p.line)[0], p.fine) for p in trajectory.pieces)
    file, line = where(trajectory.start_line)
    return Trajectory(pieces, trajectory.period, trajectory.start_q, trajectory.start_gripper,
                      line, file, tuple(later(p, 0, locate) for p in trajectory.io), trajectory.tcp)


def home_move(robot: RobotModel, start: Sequence[float] | np.ndarray, gripper: float,
              fraction: float = 0.5) -> Trajectory:
    """A synchronised joint move from `start` to the robot's home (the `home` command), planned
    by the planner as a HOME in a program is."""
    start = tuple(float(v) for v in start)
    motion, ticks = fit_to_ticks(joint_motion(robot, start, robot.home, fraction),
                                 robot.controller_period)
    pieces = (Piece(0, ticks, motion, gripper, gripper, None),) if ticks else ()
    return Trajectory(pieces, robot.controller_period, start, gripper, None)


def concat(first: Trajectory, second: Trajectory) -> Trajectory:
    """`second` after `first` (a home move before a program that starts at home)."""
    offset = first.ticks
    moved = tuple(Piece(p.start_tick + offset, p.ticks, p.motion, p.gripper_start, p.gripper_end,
                        p.line, p.file, p.fine) for p in second.pieces)
    return Trajectory(first.pieces + moved, first.period, first.start_q, first.start_gripper,
                      first.start_line, first.start_file,
                      first.io + tuple(later(p, offset) for p in second.io), second.tcp)
