"""Synchronised time-optimal point-to-point joint moves (MOVEJ).

The paper's MOVEJ steps every joint independently, so joints arrive at different times and the
tool wanders. Here every joint starts and stops together, at rest, with a trapezoidal (or
triangular) velocity profile inside its own velocity and acceleration limits.

Two synchronisations are offered (`JointMoveProblem.synchronization`):

* ``"phase"`` (default): every joint shares the same accelerate / cruise / decelerate phase
  times, i.e. ``q(t) = start + (goal - start) * sigma(t)`` for one normalised trapezoid
  ``sigma``. The arm therefore moves along the straight line in joint space, which makes the
  motion predictable, lets the checker sample one curve, and means every joint's velocity and
  acceleration are proportional (a single SPEED / ACCEL override scales them all alike). The
  duration is the minimum over all phase-synchronised trapezoids: with ``d_k = |goal_k -
  start_k|``, ``t_v = max_k d_k / v_k`` and ``t_a2 = max_k d_k / a_k``::

      T = 2 sqrt(t_a2)                if t_v**2 <= t_a2   (triangle)
      T = t_v + t_a2 / t_v            otherwise           (trapezoid, accel phase t_a2 / t_v)

  It equals the slowest joint's own optimum when one joint binds both its limits, and is at
  most 25 % longer than ``"time"`` when one joint binds velocity and another acceleration.
* ``"time"``: T is the slowest joint's own time-optimal duration; every other joint keeps its
  full acceleration and lowers its cruise velocity to finish at T. Joints arrive together but
  the path in joint space is not straight.

The API is shaped like ruckig: a problem, a planner function, a trajectory queried by time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import chain, repeat
from operator import sub, truediv
from typing import Literal, Sequence

import numpy as np
from numpy.typing import ArrayLike

from lang.construct import dict_constructor

Synchronization = Literal["phase", "time"]


@dataclass(frozen=True)
class JointMoveProblem:
    """A rest-to-rest joint move; limits are already scaled by SPEED / ACCEL (rad, rad/s, rad/s²)."""

    start: tuple[float, ...]
    goal: tuple[float, ...]
    max_velocity: tuple[float, ...]
    max_acceleration: tuple[float, ...]
    synchronization: Synchronization = "phase"


@dataclass(frozen=True)
class JointMove:
    """A planned move. Each joint k follows a trapezoid with accel/decel phase `accel_time[k]`
    and cruise velocity `peak_velocity[k]` (signed); all joints share `duration`."""

    start: tuple[float, ...]
    goal: tuple[float, ...]
    duration: float
    accel_time: tuple[float, ...]
    peak_velocity: tuple[float, ...]
    synchronization: Synchronization

    @property
    def n_joints(self) -> int:
        return len(self.start)

    @property
    def peak_acceleration(self) -> tuple[float, ...]:
        """Signed acceleration during each joint's first phase (0 for joints that do not move)."""
        return tuple(v / ta if ta > 0.0 else 0.0 for v, ta in zip(self.peak_velocity, self.accel_time))

    def at(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration at times `t`, each shaped (len(t), n_joints).

        Times outside [0, duration] give the start or goal at rest. `at(duration)` returns
        `goal` exactly and `at(0)` returns `start` exactly.
        """
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if tt.ndim != 1:
            raise ValueError(f"t must be a scalar or 1-D array, got shape {tt.shape}")
        if not np.all(np.isfinite(tt)):
            raise ValueError("t contains NaN or infinity")
        start = np.asarray(self.start, dtype=float)
        goal = np.asarray(self.goal, dtype=float)
        T = self.duration
        shape = (tt.size, start.size)
        if T <= 0.0:
            return np.broadcast_to(goal, shape).copy(), np.zeros(shape), np.zeros(shape)

        ta = np.asarray(self.accel_time, dtype=float)[None, :]
        vp = np.asarray(self.peak_velocity, dtype=float)[None, :]
        tau = np.clip(tt, 0.0, T)[:, None]
        back = T - tau  # time remaining; exact 0 at the end
        moving = ta > 0.0
        safe_ta = np.where(moving, ta, 1.0)
        acc = np.where(moving, vp / safe_ta, 0.0)  # per-joint phase acceleration

        in_acc = tau < ta
        in_dec = back < ta
        # Fractions of the accel phase, in [0, 1]: no overflow even for denormal phase times.
        r_acc = np.minimum(tau, ta) / safe_ta
        r_dec = np.minimum(back, ta) / safe_ta
        q_acc = start + 0.5 * vp * np.minimum(tau, ta) * r_acc
        q_dec = goal - 0.5 * vp * np.minimum(back, ta) * r_dec
        q_cru = start + vp * (tau - 0.5 * ta)
        q = np.where(in_dec, q_dec, np.where(in_acc, q_acc, q_cru))
        qd = np.where(in_dec, vp * r_dec, np.where(in_acc, vp * r_acc, vp))
        qdd = np.where(in_dec, -acc, np.where(in_acc, acc, 0.0))
        # Outside [0, T] the arm is at rest; a non-moving joint never leaves its start.
        rest = (tt <= 0.0) | (tt >= T)
        q = np.where(~moving, start, q)
        q[tt >= T] = goal
        q[tt <= 0.0] = start
        qd[rest] = 0.0
        qdd[rest] = 0.0
        qd = np.where(moving, qd, 0.0)
        qdd = np.where(moving, qdd, 0.0)
        return q, qd, qdd


def _as_vector(name: str, values: tuple[float, ...], n: int | None) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise ValueError(f"{name} must be a flat sequence of numbers, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"{name} has {arr.size} values, expected {n} (one per joint)")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}] is {arr[bad[0]]}; every value must be finite")
    return arr


def _single_joint_time(d: float, v: float, a: float) -> float:
    """Time-optimal rest-to-rest duration for distance d >= 0 with limits v, a."""
    if d <= 0.0:
        return 0.0
    tv = d / v
    ta2 = d / a
    if tv * tv <= ta2:
        return 2.0 * math.sqrt(ta2)
    return tv + ta2 / tv


_FLOAT = frozenset((float,))


def _floats(name: str, values: tuple[float, ...], n: int | None) -> tuple[float, ...]:
    """The values as finite Python floats. A tuple or list of floats is taken as is, which keeps a
    5-joint plan at a few µs (numpy's per-call overhead was most of it); anything else goes
    through `_as_vector`, whose checks and messages stay the reference. (A finite sum means every
    value is finite; a sum that overflows only sends finite values the slow way.)"""
    if (type(values) in (tuple, list) and _FLOAT.issuperset(map(type, values))
            and (n is None or len(values) == n) and math.isfinite(sum(values))):
        return tuple(values)
    return tuple(_as_vector(name, values, n).tolist())


# JointMove(...) without the frozen dataclass's six object.__setattr__ calls (a quarter of a
# plan's time; lang.construct), positional in its fields' order
_move = dict_constructor(JointMove)


def plan_joint_move(problem: JointMoveProblem) -> JointMove:
    """Plan the synchronised time-optimal rest-to-rest move (see the module docstring).

    Scalar float arithmetic, operation for operation what the numpy form computed (IEEE
    elementwise), so durations and profiles are bit-identical to it."""
    start, goal, vmax, amax = problem.start, problem.goal, problem.max_velocity, problem.max_acceleration
    n = len(start) if type(start) is tuple else -1
    if not (type(goal) is tuple and type(vmax) is tuple and type(amax) is tuple
            and len(goal) == n and len(vmax) == n and len(amax) == n
            and _FLOAT.issuperset(map(type, every := start + goal + vmax + amax))
            and math.isfinite(sum(every))):
        # not four tuples of finite floats of one length (a non-finite value makes the sum
        # non-finite): the per-vector path, which words every problem
        start = _floats("start", problem.start, None)
        n = len(start)
        goal = _floats("goal", problem.goal, n)
        vmax = _floats("max_velocity", problem.max_velocity, n)
        amax = _floats("max_acceleration", problem.max_acceleration, n)
    if n and not min(vmax + amax) > 0.0:
        for name, lim in (("max_velocity", vmax), ("max_acceleration", amax)):
            for k, x in enumerate(lim):
                if x <= 0.0:
                    raise ValueError(f"{name}[{k}] is {x}; limits must be positive")
    sync = problem.synchronization
    if sync not in ("phase", "time"):
        raise ValueError(f"synchronization must be 'phase' or 'time', got {sync!r}")
    disp = list(map(sub, goal, start))
    if not math.isfinite(sum(disp)) and not all(map(math.isfinite, disp)):
        raise ValueError("goal - start overflows; joint values are far outside any real range")
    dist = list(map(abs, disp))
    if not any(dist):
        return _move(start, goal, 0.0, (0.0,) * n, (0.0,) * n, sync)

    if sync == "phase":
        tv = max(map(truediv, dist, vmax))
        ta2 = max(map(truediv, dist, amax))
        if tv * tv <= ta2:  # triangle: the acceleration limit binds before cruise speed is reached
            t_acc = math.sqrt(ta2)
            T = 2.0 * t_acc
        else:
            t_acc = ta2 / tv
            T = tv + t_acc
        if not (T > 0.0 and t_acc > 0.0 and math.isfinite(T)):
            # Only reachable for sub-denormal displacements: nothing measurable moves.
            return _move(start, goal, 0.0, (0.0,) * n, (0.0,) * n, sync)
        cruise = T - t_acc
        accel = (t_acc,) * n if min(dist) > 0.0 else tuple([t_acc if d > 0.0 else 0.0 for d in dist])
        return _move(start, goal, T, accel, tuple(map(truediv, disp, repeat(cruise, n))), sync)

    # Time synchronisation: T from the slowest joint; others keep full acceleration.
    T = max([_single_joint_time(d, v, a) for d, v, a in zip(dist, vmax, amax)])
    if not (T > 0.0 and math.isfinite(T)):
        return _move(start, goal, 0.0, (0.0,) * n, (0.0,) * n, sync)
    ta = [0.0] * n
    vp = [0.0] * n
    for k in range(n):
        d, a = dist[k], amax[k]
        if d <= 0.0:
            continue
        # Cruise speed w solving d = w (T - w / a); the stable root of the quadratic.
        disc = max(T * T - 4.0 * (d / a), 0.0)
        w = 2.0 * d / (T + math.sqrt(disc))
        w = min(w, vmax[k])
        t_k = w / a
        if t_k <= 0.0:
            continue
        ta[k] = t_k
        vp[k] = math.copysign(d / (T - t_k), disp[k])  # exact-distance form of w
    return _move(start, goal, T, tuple(ta), tuple(vp), sync)


def plan_joint_moves(starts: Sequence[Sequence[float]] | np.ndarray, goals: Sequence[Sequence[float]] | np.ndarray,
                     max_velocity: Sequence[Sequence[float]] | np.ndarray, max_acceleration: ArrayLike,
                     synchronization: Synchronization = "phase") -> list[JointMove]:
    """`plan_joint_move` of many moves of one joint count at once: starts, goals and velocity
    limits (N, n), acceleration limits (n,) or (N, n). The planner has thousands of MOVEJ; one
    at a time, each pays Python's per-joint work and numpy nothing, here numpy does the joints of
    all moves in one step. The operations are `plan_joint_move`'s, elementwise in IEEE double
    (division, square root, max, min and copysign round alike in both), so the moves are the same
    floats. A move the batch cannot vouch for (a value not finite, a limit not positive, a step
    that would divide by zero) is planned by `plan_joint_move` itself, which words the problem."""
    if synchronization not in ("phase", "time"):
        raise ValueError(f"synchronization must be 'phase' or 'time', got {synchronization!r}")
    if len(starts) > MOVES_AT_ONCE:  # bounded temporaries, however long the program
        acceleration = np.asarray(max_acceleration, dtype=float)
        return [move for k in range(0, len(starts), MOVES_AT_ONCE) for move in plan_joint_moves(
            starts[k:k + MOVES_AT_ONCE], goals[k:k + MOVES_AT_ONCE], max_velocity[k:k + MOVES_AT_ONCE],
            acceleration if acceleration.ndim < 2 else acceleration[k:k + MOVES_AT_ONCE], synchronization)]
    start = np.array(starts, dtype=float, ndmin=2)
    goal = np.array(goals, dtype=float, ndmin=2)
    vmax = np.array(max_velocity, dtype=float, ndmin=2)
    amax = np.broadcast_to(np.asarray(max_acceleration, dtype=float), vmax.shape)
    count, n = start.shape
    if count == 0 or len(starts) == 0:
        return []
    with np.errstate(all="ignore"):
        disp = goal - start
        good = (np.isfinite(start).all(axis=1) & np.isfinite(goal).all(axis=1) & np.isfinite(disp).all(axis=1)
                & (np.isfinite(vmax) & (vmax > 0.0) & np.isfinite(amax) & (amax > 0.0)).all(axis=1))
        dist = np.abs(disp)
        if synchronization == "phase":
            tv = (dist / vmax).max(axis=1)
            ta2 = (dist / amax).max(axis=1)
            triangle = tv * tv <= ta2
            t_acc = np.where(triangle, np.sqrt(ta2), ta2 / tv)
            T = np.where(triangle, 2.0 * t_acc, tv + t_acc)
            moving = (T > 0.0) & (t_acc > 0.0) & np.isfinite(T)
            cruise = (T - t_acc)[:, None]
            good &= ~(moving & (cruise[:, 0] == 0.0))
            accel = np.where(moving[:, None] & (dist > 0.0), t_acc[:, None], 0.0)
            peak = np.where(moving[:, None], disp / cruise, 0.0)
        else:
            tv, ta2 = dist / vmax, dist / amax
            T = np.where(dist <= 0.0, 0.0, np.where(tv * tv <= ta2, 2.0 * np.sqrt(ta2), tv + ta2 / tv)).max(axis=1)
            moving = (T > 0.0) & np.isfinite(T)
            Tc = T[:, None]
            # cruise speed w solving d = w (T - w / a), the stable root, capped at the limit
            w = np.minimum(2.0 * dist / (Tc + np.sqrt(np.maximum(Tc * Tc - 4.0 * (dist / amax), 0.0))), vmax)
            t_k = w / amax
            joint = (dist > 0.0) & (t_k > 0.0) & moving[:, None]
            left = Tc - t_k
            good &= ~(joint & (left == 0.0)).any(axis=1)
            accel = np.where(joint, t_k, 0.0)
            peak = np.where(joint, np.copysign(dist / left, disp), 0.0)
    # Tuples straight from columns (no row lists); given tuples of floats are kept, as
    # `plan_joint_move` keeps them.
    starts = starts if _float_tuples(starts, n) else list(zip(*start.T.tolist()))
    goals = goals if _float_tuples(goals, n) else list(zip(*goal.T.tolist()))
    rows = zip(starts, goals, np.where(moving, T, 0.0).tolist(), zip(*accel.T.tolist()),
               zip(*peak.T.tolist()), good.tolist())
    out = []
    for k, (s, g, duration, ta, vp, fine) in enumerate(rows):
        if fine:
            out.append(_move(s, g, duration, ta, vp, synchronization))
        else:
            out.append(plan_joint_move(JointMoveProblem(tuple(s), tuple(g), tuple(vmax[k].tolist()),
                                                        tuple(amax[k].tolist()), synchronization)))
    return out


MOVES_AT_ONCE = 4096  # joint moves planned in one set of numpy steps


def _float_tuples(rows: Sequence[Sequence[float]] | np.ndarray, n: int) -> bool:
    """Whether `rows` is a list or tuple of tuples of n Python floats each."""
    return (type(rows) in (list, tuple) and all(type(r) is tuple and len(r) == n for r in rows)
            and _FLOAT.issuperset(map(type, chain.from_iterable(rows))))
