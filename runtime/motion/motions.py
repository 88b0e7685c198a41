"""The motions a plan is made of, each a trajectory you query by time (ruckig-style).

Every motion implements `Motion`: it starts and ends at rest, has a `duration` and answers
`at(t) -> (q, qd, qdd)` for an array of times in [0, duration], vectorised; `at_ticks` samples
it on the controller's integer tick grid (what the setpoint writer, the simulator and the
controller all read). `Stretched` slows a motion to a whole number of controller periods
so each move ends exactly on a setpoint: velocities scale by f, accelerations by f², f <= 1, so
limits that held still hold.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from kinematics.cartesian_path import CartesianPath
from kinematics.inverse import Solver
from lang.construct import dict_constructor

from .path_sampling import PathSampler
from .path_timing import PathTiming
from .profiles import JointMove

Array = NDArray[np.float64]
Sample = tuple[Array, Array, Array]  # q, qd, qdd: (n, dof) each


class Motion(Protocol):
    """A piece of trajectory from rest to rest, queried by time since its start."""

    @property
    def duration(self) -> float: ...

    def at(self, t: ArrayLike) -> Sample: ...


def at_ticks(motion: Motion, ticks: ArrayLike, period: float) -> Sample:
    """The motion at whole controller periods since its start (tick k is t = k * period)."""
    return motion.at(np.asarray(ticks, dtype=np.int64) * period)

# Pure rotation has no length: its path parameter is the angle times this length, so the
# timing problem stays well scaled. Only the joint limits bound such a move.
ROTATION_LENGTH = 0.1  # m per rad


@dataclass(frozen=True, eq=False)
class Hold:
    """The arm at rest (DELAY, OPEN, CLOSE)."""

    joints: Array  # (5,)
    duration: float

    def at(self, t: ArrayLike) -> Sample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q = np.broadcast_to(self.joints, (t.size, self.joints.size)).copy()
        zero = np.zeros_like(q)
        return q, zero, zero.copy()


@dataclass(frozen=True, eq=False)
class JointMotion:
    """MOVEJ and HOME: a synchronised trapezoid in joint space (runtime.motion.profiles)."""

    move: JointMove

    @property
    def duration(self) -> float:
        return self.move.duration

    def at(self, t: ArrayLike) -> Sample:
        return self.move.at(np.asarray(t, dtype=float))


@dataclass(frozen=True, eq=False)
class PathMotion:
    """MOVES and MOVEC: a tool path timed along its samples; every setpoint solved exactly.

    Positions are exact: IK of the path point at s(t), so the tip is on the line or circle to
    rounding, on the branch the move was checked on, each joint continuing its neighbouring grid
    sample. The orientation there is the grid's SLERP-projected pitch and roll interpolated by
    cubic Hermite in s (slopes from the grid), so the joints are continuously differentiable in
    s and the positions' finite differences follow the exported velocities and accelerations
    (those come from the grid's path derivatives and the timing). Linear interpolation put a
    kink into every joint at every grid sample: the positions' second differences exceeded the
    limits that qdd met (issue 9). Evaluating SLERP and the projection at every setpoint gives
    the same agreement at 1.75 x the sampling cost.
    """

    path: CartesianPath
    s: np.ndarray  # (K,) path parameter of the grid samples, s = u * scale
    scale: float  # total path parameter
    joints: np.ndarray  # (K, 5) joints at the grid samples
    pitch: np.ndarray  # (K,) ACL pitch at the grid samples
    roll: np.ndarray  # (K,)
    dq_ds: np.ndarray  # (K, 5)
    d2q_ds2: np.ndarray  # (K, 5)
    branch: int
    timing: PathTiming
    solver: Solver

    @property
    def duration(self) -> float:
        return self.timing.duration

    def interval_table(self) -> np.ndarray:
        """Per grid interval (K-1 rows; the last sample repeated so an index K-1 is valid), all
        gathered at once: joints (the IK's seeds), dq/ds, d2q/ds2 at its left end (15) and their
        change across it (15), then pitch and roll as cubics in the interval's w in [0, 1]
        (cubic Hermite with slopes from the grid), coefficients of w^0..w^3 (8). Not kept:
        `sampler` holds its own copy, laid out for sampling."""
        grid = np.column_stack((self.joints, self.dq_ds, self.d2q_ds2))
        width = np.diff(self.s)[:, None]
        angles = np.column_stack((self.pitch, self.roll))
        if self.s.size > 2:
            slopes = np.gradient(angles, self.s, axis=0, edge_order=2)
        else:
            slopes = np.broadcast_to((angles[-1] - angles[0]) / (self.s[-1] - self.s[0]), angles.shape)
        p0, p1 = angles[:-1], angles[1:]
        m0, m1 = slopes[:-1] * width, slopes[1:] * width  # slopes per unit of w
        cubic = (p0, m0, 3.0 * (p1 - p0) - 2.0 * m0 - m1, 2.0 * (p0 - p1) + m0 + m1)
        table = np.column_stack((grid[:-1], np.diff(grid, axis=0), *cubic))
        return np.vstack((table, table[-1:]))

    def _weights(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Grid interval and position inside it for every s (linear interpolation)."""
        right = np.minimum(np.maximum(np.searchsorted(self.s, s, side="right"), 1), self.s.size - 1)
        left = right - 1
        width = self.s[right] - self.s[left]
        w = np.divide(s - self.s[left], width, out=np.zeros_like(s), where=width > 0)
        return left, np.minimum(np.maximum(w, 0.0), 1.0)

    @functools.cached_property
    def sampler(self) -> PathSampler:
        """This motion's evaluation with its time-independent work done (built on first use)."""
        return PathSampler.of(self)

    def at(self, t: ArrayLike) -> Sample:
        """Joints, rates and accelerations at times t: `timing.at(t)`, then per time the grid
        interval and the position w in it (`_weights`), the interval's row of `_table`
        interpolated (the seeds and path derivatives linearly, pitch and roll by their cubics),
        the IK of the path point on `branch` (`kinematics.path_ik.solve_on_branch`), the first
        and last samples the grid's ends exactly; qd = dq/ds ṡ, qdd = d²q/ds² ṡ² + dq/ds s̈.
        `path_sampling.PathSampler` evaluates exactly this with the per-motion work done once."""
        t = np.asarray(t, dtype=float)
        if t.ndim != 1:
            t = np.atleast_1d(t)
            if t.ndim != 1:
                raise ValueError("t must be a finite scalar or 1-D array")
        if self.s.size < 2:
            self.timing.at(t)  # the same validation of t
            q = np.broadcast_to(self.joints[-1], (t.size, 5)).copy()
            return q, np.zeros_like(q), np.zeros_like(q)
        if t.size == 0:
            return np.empty((0, 5)), np.empty((0, 5)), np.empty((0, 5))
        return self.sampler.at(t)

    def peak_rates(self) -> np.ndarray:
        """Largest |joint velocity| (5,) at the timing's grid points (which refine this grid)."""
        s = self.timing.s
        if s.size == 0 or self.s.size < 2:
            return np.zeros(5)
        left, w = self._weights(s)
        d1 = self.dq_ds[left] + (self.dq_ds[left + 1] - self.dq_ds[left]) * w[:, None]
        peak: np.ndarray = (np.abs(d1) * self.timing.s_dot[:, None]).max(axis=0)
        return peak

    def tool_speed(self, t: ArrayLike) -> np.ndarray:
        """Linear speed of the tool tip (m/s) at times t."""
        _, sd, _ = self.timing.at(np.atleast_1d(np.asarray(t, dtype=float)))
        length = self.path.length
        return sd * (length / self.scale) if self.scale > 0 else np.zeros_like(sd)


@dataclass(frozen=True, eq=False)
class Stretched:
    """`motion` slowed by `factor` (<= 1) to last `duration` = motion.duration / factor."""

    motion: Motion
    factor: float
    duration: float

    def at(self, t: ArrayLike) -> Sample:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        q, qd, qdd = self.motion.at(np.minimum(t * self.factor, self.motion.duration))
        return q, qd * self.factor, qdd * (self.factor * self.factor)


_new_stretched = dict_constructor(Stretched)  # Stretched(...) without the frozen setattr (lang.construct)


def ticks_for(duration: float, period: float) -> int:
    """Whole controller periods a motion takes (a move never ends between two setpoints)."""
    if duration <= 0.0:
        return 0
    return max(1, math.ceil(duration / period - 1e-9))


def fit_to_ticks(motion: Motion, period: float) -> tuple[Motion, int]:
    """The motion stretched to a whole number of periods, and that number.

    `ticks_for` and `math.isclose(total, duration, rel_tol=0, abs_tol=1e-12)` written out (a
    plan calls this for each of its thousands of steps), and the Stretched made without the
    frozen dataclass's `object.__setattr__` calls: the same ticks, factors and durations."""
    duration = motion.duration
    if duration <= 0.0:
        return motion, 0
    ticks = max(1, math.ceil(duration / period - 1e-9))
    total = ticks * period
    if total == duration or abs(total - duration) <= 1e-12:
        return motion, ticks
    return _new_stretched(motion, duration / total, total), ticks
