"""The motions a plan is made of, each a trajectory you query by time (ruckig-style).

Every motion starts and ends at rest and answers `at(t) -> (q, qd, qdd)` for an array of times
in [0, duration], vectorised. `Stretched` slows a motion to a whole number of controller periods
so each move ends exactly on a setpoint: velocities scale by f, accelerations by f², f <= 1, so
limits that held still hold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# Pure rotation has no length: its path parameter is the angle times this length, so the
# timing problem stays well scaled. Only the joint limits bound such a move.
ROTATION_LENGTH = 0.1  # m per rad


@dataclass(frozen=True, eq=False)
class Hold:
    """The arm at rest (DELAY, OPEN, CLOSE)."""

    joints: np.ndarray  # (5,)
    duration: float

    def at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.broadcast_to(self.joints, (t.size, self.joints.size)).copy()
        zero = np.zeros_like(q)
        return q, zero, zero.copy()


@dataclass(frozen=True, eq=False)
class JointMotion:
    """MOVEJ and HOME: a synchronised trapezoid in joint space (runtime.profiles)."""

    move: object  # profiles.JointMove

    @property
    def duration(self) -> float:
        return self.move.duration

    def at(self, t):
        return self.move.at(t)


@dataclass(frozen=True, eq=False)
class PathMotion:
    """MOVES and MOVEC: a tool path timed along its samples; every setpoint solved exactly.

    Positions are exact IK of the path point at s(t) (so the tip is on the line or circle to
    rounding), on the branch the move was checked on, each joint continuing its neighbouring
    grid sample. Velocities and accelerations come from the grid's path derivatives and the
    timing's s-dot and s-ddot.
    """

    path: object  # kinematics.cartesian_path.CartesianPath
    s: np.ndarray  # (K,) path parameter of the grid samples, s = u * scale
    scale: float  # total path parameter
    joints: np.ndarray  # (K, 5) joints at the grid samples
    dq_ds: np.ndarray  # (K, 5)
    d2q_ds2: np.ndarray  # (K, 5)
    branch: int
    timing: object  # path_timing.PathTiming
    solver: object  # kinematics.Solver

    @property
    def duration(self) -> float:
        return self.timing.duration

    def at(self, t):
        from kinematics import project
        from kinematics.path_ik import solve_on_branch

        t = np.atleast_1d(np.asarray(t, dtype=float))
        s, sd, sdd = self.timing.at(t)
        s = np.clip(s, 0.0, self.scale)
        u = s / self.scale if self.scale > 0 else np.ones_like(s)
        seeds = np.stack([np.interp(s, self.s, self.joints[:, j]) for j in range(5)], axis=1)
        positions = self.path.positions(u)
        projection = project(positions, self.path.rotations(u), seeds[:, 0])
        q, _ = solve_on_branch(self.solver, positions, projection.pitch, projection.roll,
                               self.branch, seeds)
        q[u >= 1.0] = self.joints[-1]
        q[u <= 0.0] = self.joints[0]
        d1 = np.stack([np.interp(s, self.s, self.dq_ds[:, j]) for j in range(5)], axis=1)
        d2 = np.stack([np.interp(s, self.s, self.d2q_ds2[:, j]) for j in range(5)], axis=1)
        qd = d1 * sd[:, None]
        qdd = d2 * (sd * sd)[:, None] + d1 * sdd[:, None]
        return q, qd, qdd

    def tool_speed(self, t) -> np.ndarray:
        """Linear speed of the tool tip (m/s) at times t."""
        _, sd, _ = self.timing.at(np.atleast_1d(np.asarray(t, dtype=float)))
        length = self.path.length
        return sd * (length / self.scale) if self.scale > 0 else np.zeros_like(sd)


@dataclass(frozen=True, eq=False)
class Stretched:
    """`motion` slowed by `factor` (<= 1) to last `duration` = motion.duration / factor."""

    motion: object
    factor: float
    duration: float

    def at(self, t):
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = self.motion.at(np.minimum(t * self.factor, self.motion.duration))
        return q, qd * self.factor, qdd * (self.factor * self.factor)


def ticks_for(duration: float, period: float) -> int:
    """Whole controller periods a motion takes (a move never ends between two setpoints)."""
    if duration <= 0.0:
        return 0
    return max(1, math.ceil(duration / period - 1e-9))


def fit_to_ticks(motion, period: float):
    """The motion stretched to a whole number of periods, and that number."""
    ticks = ticks_for(motion.duration, period)
    if ticks == 0:
        return motion, 0
    total = ticks * period
    if math.isclose(total, motion.duration, rel_tol=0.0, abs_tol=1e-12):
        return motion, ticks
    return Stretched(motion, motion.duration / total, total), ticks
