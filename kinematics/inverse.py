"""Closed-form inverse kinematics (the paper's MCI and Validate blocks), vectorised over poses.

Input per pose: tip position, ACL pitch P (tool elevation above the horizontal) and roll, i.e.
the five values a 5-DOF arm can always honour when in reach; `orientation.py` turns a full
roll-pitch-yaw request into these. Every pose gets four candidates (front/back base branch times
elbow up/down), wrapped into the joint limits, and the valid one nearest the seed is chosen.

Documented behaviour at the edges:
- tip on the base axis (x = y = 0 within `AXIS_EPS`): the position leaves the base angle free; it
  is the caller's `axis_base` (a six-value target's frame fixes it), else the seed's.
- arm fully stretched or folded (|cos q3| within `ELBOW_SNAP` of 1): both elbows coincide; q3 is
  exactly 0 or pi (rounding of the input alone would leave ~1e-8 rad), no NaN.
- on a joint limit: values within `LIMIT_EPS` of a limit count as inside and are clamped onto it.
- failed poses return the seed as joints (never NaN) and say why in `kind`, `amount`, `joint`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .failure import FailureKind, IKFailure
from .robot import RobotModel

AXIS_EPS = 1e-12  # m: tip this close to the base axis leaves the base angle to the seed
REACH_EPS = 1e-12  # slack on |cos q3| <= 1 for poses exactly at full stretch
# |cos q3| this close to 1 is a stretched or folded elbow: q3 = 0 or pi exactly. Snapping moves
# the tip by about a2 a3 / (a2 + a3) * ELBOW_SNAP (1e-13 m here), far below any tolerance.
ELBOW_SNAP = 1e-12
LIMIT_EPS = 1e-9  # rad: joint values this close outside a limit are clamped onto it
TWO_PI = 2.0 * math.pi
CHUNK = 8192  # poses per vectorised block: amortises numpy call overhead, stays in cache

BRANCH_NAMES = ("front, elbow up", "front, elbow down", "back, elbow up", "back, elbow down")


@dataclass(frozen=True)
class Solver:
    """Constants of one arm, prepared once; solving is then pure arithmetic."""

    d1: float
    a1: float
    a2: float
    a3: float
    d5: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    full_turn: tuple[bool, ...]  # joint range spans 2 pi or more: choose the winding nearest the seed

    @classmethod
    def from_model(cls, model: RobotModel) -> "Solver":
        g = model.geometry
        return cls(g.d1, g.a1, g.a2, g.a3, g.d5, model.lower, model.upper,
                   tuple(u - l >= TWO_PI for l, u in zip(model.lower, model.upper)))

    @functools.cached_property
    def fit_table(self) -> tuple[tuple[float, float, bool, float, float, float], ...]:
        """Per joint (lower, upper, full turn, centre, upper + LIMIT_EPS, lower - LIMIT_EPS): what
        `inverse_scalar` wraps and tests every candidate against, computed once."""
        return tuple((lo, hi, full, 0.5 * (lo + hi), hi + LIMIT_EPS, lo - LIMIT_EPS)
                     for lo, hi, full in zip(self.lower, self.upper, self.full_turn))

    @functools.cached_property
    def arrays(self) -> "SolverArrays":
        """The constants `branch_rows` uses, as 0-d arrays (built on first use)."""
        return SolverArrays.of(self)


@dataclass(frozen=True, eq=False)
class SolverArrays:
    """A solver's constants as 0-d float64 arrays: a ufunc takes one of those without converting
    a Python float on every call (a fifth of the cost of an operation on a move's samples), and
    computes the same values."""

    d1: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    a3: np.ndarray
    d5: np.ndarray
    squares: np.ndarray  # a2² + a3²
    product: np.ndarray  # 2 a2 a3
    turn: tuple[np.ndarray, np.ndarray]  # pi * back for back = 0, 1

    @classmethod
    def of(cls, s: Solver) -> "SolverArrays":
        return cls(np.array(s.d1), np.array(s.a1), np.array(s.a2), np.array(s.a3), np.array(s.d5),
                   np.array(s.a2 * s.a2 + s.a3 * s.a3), np.array(2.0 * s.a2 * s.a3),
                   (np.array(0.0), np.array(math.pi)))


@dataclass(frozen=True)
class IKBatch:
    """Solutions for N poses. Failed rows hold the seed in `joints` and the reason alongside."""

    joints: np.ndarray  # (N, 5)
    ok: np.ndarray  # (N,) bool
    branch: np.ndarray  # (N,) int8: index into BRANCH_NAMES, -1 when failed
    kind: np.ndarray  # (N,) int8 FailureKind
    amount: np.ndarray  # (N,) metres (reach) or radians (limits)
    joint: np.ndarray  # (N,) int8 offending joint, -1 if none
    limit: np.ndarray  # (N,) the crossed limit, radians (NaN if none)
    too_close: np.ndarray  # (N,) bool

    def failure(self, i: int) -> IKFailure | None:
        kind = FailureKind(int(self.kind[i]))
        if kind is FailureKind.NONE:
            return None
        joint = int(self.joint[i])
        return IKFailure(kind, float(self.amount[i]), joint if joint >= 0 else None,
                         float(self.limit[i]) if joint >= 0 else None, bool(self.too_close[i]))


def elbow_cosine(c3: np.ndarray) -> np.ndarray:
    """cos q3 clipped to [-1, 1], NaN as 1, and snapped onto +-1 within ELBOW_SNAP, in place."""
    np.minimum(np.maximum(c3, -1.0, out=c3), 1.0, out=c3)  # cheaper than np.clip on short rows
    nan = np.isnan(c3)
    if nan.any():
        c3[nan] = 1.0
    near = np.abs(c3) > 1.0 - ELBOW_SNAP
    if near.any():
        c3[near] = np.sign(c3[near])
    return c3


def elbow_cosine_reached(c3: np.ndarray) -> np.ndarray:
    """`elbow_cosine` for the one branch a path was checked on, where every sample is reached and
    the elbow rarely straight: two reductions say when clipping and snapping change nothing
    (`candidates` keeps the plain version: there the other branches are often out of reach)."""
    inside = 1.0 - ELBOW_SNAP
    if c3.size and -inside <= c3.min() and c3.max() <= inside:  # a NaN fails the test
        return c3
    return elbow_cosine(c3)


def candidates(solver: Solver, positions, pitch, roll, seed_base) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw joint values of the four branches, joint-major (5, 4, N), before wrapping.

    `seed_base` (N,) is the base angle used where the tip is on the base axis.

    Returns (raw, reach_excess, too_close): reach_excess (2, N) per base branch (front, back) is
    how far (m) the wrist centre lies outside the annulus the upper arm and forearm can reach
    (<= 0: reachable); too_close says it lies inside the inner circle rather than beyond reach.
    """
    s = solver
    x, y, z = np.ascontiguousarray(positions.T)  # contiguous rows: the ufuncs' fast loops
    rho = np.hypot(x, y)
    base = np.arctan2(y, x)
    on_axis = rho < AXIS_EPS
    if on_axis.any():
        base = np.where(on_axis, seed_base, base)
    cp, sp = np.cos(pitch), np.sin(pitch)
    zw = z - s.d1 - s.d5 * sp
    xw = np.empty((2, positions.shape[0]))  # front, back
    np.subtract(rho - s.a1, s.d5 * cp, out=xw[0])
    np.add(-rho - s.a1, s.d5 * cp, out=xw[1])
    dist = np.hypot(xw, zw)
    outer = dist - (s.a2 + s.a3)
    inner = abs(s.a2 - s.a3) - dist
    with np.errstate(over="ignore", invalid="ignore"):
        c3 = elbow_cosine((dist * dist - (s.a2 * s.a2 + s.a3 * s.a3)) / (2.0 * s.a2 * s.a3))
    q3 = np.arccos(c3)
    shoulder = np.arctan2(zw, xw)
    k = np.arctan2(s.a3 * np.sin(q3), s.a2 + s.a3 * c3)

    n = positions.shape[0]
    raw = np.empty((5, 4, n))
    raw[0, 0:2] = base
    raw[0, 2:4] = base + math.pi
    raw[4, 0:2] = roll
    raw[4, 2:4] = roll + math.pi
    for b, plane_pitch in ((0, pitch), (1, math.pi - pitch)):
        up, down = 2 * b, 2 * b + 1  # elbow up: q3 < 0
        raw[1, up] = shoulder[b] + k[b]
        raw[1, down] = shoulder[b] - k[b]
        raw[2, up] = -q3[b]
        raw[2, down] = q3[b]
        raw[3, up] = plane_pitch - raw[1, up] + q3[b]
        raw[3, down] = plane_pitch - raw[1, down] - q3[b]
    return raw, np.maximum(outer, inner), inner > outer


def branch_raw(solver: Solver, positions, pitch, roll, branch: int, seed_base) -> tuple[np.ndarray, np.ndarray]:
    """Raw joints (5, N) of one branch only, and its reach excess (N,): `candidates` for one
    column, for sampling a path whose branch is already known (a quarter of the work)."""
    s = solver
    with np.errstate(over="ignore", invalid="ignore"):
        raw, dist = branch_rows(solver, positions[:, 0], positions[:, 1], positions[:, 2], pitch, roll,
                                branch, seed_base)
    excess = np.maximum(dist - (s.a2 + s.a3), abs(s.a2 - s.a3) - dist)
    return raw, excess


def branch_rows(solver: Solver, x: np.ndarray, y: np.ndarray, z: np.ndarray, pitch: np.ndarray,
                roll: np.ndarray, branch: int, seed_base: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """`branch_raw` on the coordinates as separate rows (N,) each: raw joints (5, N) and the
    wrist centre's distance from the shoulder (N,), without the reach excess. Finite input
    cannot overflow (a sampled path calls it without `np.errstate`, which costs more than a
    ufunc on a move's samples); `branch_raw` wraps it for any input. `seed_base` None: the
    caller knows no tip is within AXIS_EPS of the base axis (so none needs the seed's angle)."""
    c = solver.arrays
    back, down = divmod(branch, 2)
    raw = np.empty((5, x.shape[0]))  # each row written in place by the ufunc that computes it
    rho = np.hypot(x, y)
    base = np.arctan2(y, x) if seed_base is None else np.where(rho < AXIS_EPS, seed_base, np.arctan2(y, x))
    np.add(base, c.turn[back], out=raw[0])  # + pi * back
    cp, sp = np.cos(pitch), np.sin(pitch)
    zw = z - c.d1 - c.d5 * sp
    xw = (-rho - c.a1 + c.d5 * cp) if back else (rho - c.a1 - c.d5 * cp)
    dist = np.hypot(xw, zw)
    c3 = elbow_cosine_reached((dist * dist - c.squares) / c.product)
    q3 = raw[2]
    if down:
        np.arccos(c3, out=q3)
    else:  # elbow up: the negative angle (x * -1.0, exactly -x)
        np.negative(np.arccos(c3), out=q3)
    q2 = raw[1]
    np.subtract(np.arctan2(zw, xw), np.arctan2(c.a3 * np.sin(q3), c.a2 + c.a3 * c3), out=q2)
    np.subtract((c.turn[1] - pitch if back else pitch) - q2, q3, out=raw[3])
    np.add(roll, c.turn[back], out=raw[4])
    return raw, dist


def _wrap_joint(solver: Solver, j: int, v: np.ndarray, seed_j: np.ndarray) -> np.ndarray:
    """The winding of joint j nearest its limits' centre, or, for joints that turn fully, the seed."""
    lo, hi = solver.lower[j], solver.upper[j]
    centre = seed_j if solver.full_turn[j] else 0.5 * (lo + hi)
    w = v - TWO_PI * np.rint((v - centre) * (1.0 / TWO_PI))
    if solver.full_turn[j]:  # in place where needed: the same values as two np.where, fewer passes
        np.subtract(w, TWO_PI, out=w, where=w > hi + LIMIT_EPS)
        np.add(w, TWO_PI, out=w, where=w < lo - LIMIT_EPS)
    return w


def _limit_violation(solver: Solver, j: int, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far (rad) the wrapped joint j lies outside its limits (<= 0 inside), and which limit.

    For a joint that turns less than fully the distance is the shorter way round the circle.
    """
    lo, hi = solver.lower[j], solver.upper[j]
    over, under = w - hi, lo - w
    inside = np.where(over >= under, over, under), np.where(over >= under, hi, lo)
    if solver.full_turn[j]:
        return inside
    round_to_lo, round_to_hi = under + TWO_PI, over + TWO_PI
    above, below = over > 0, under > 0
    amount = np.where(above, np.minimum(over, round_to_lo),
                      np.where(below, np.minimum(under, round_to_hi), inside[0]))
    crossed = np.where(above, np.where(over <= round_to_lo, hi, lo),
                       np.where(below, np.where(under <= round_to_hi, lo, hi), inside[1]))
    return amount, crossed


def _solve_block(solver: Solver, positions, pitch, roll, seed, axis_base) -> IKBatch:
    n = positions.shape[0]
    # whole-array tests first (cheap reductions); the per-pose mask only when something is off
    all_finite = bool(np.isfinite(positions).all() and np.isfinite(pitch).all() and np.isfinite(roll).all())
    finite = None
    if not all_finite:
        finite = np.isfinite(positions).all(axis=1) & np.isfinite(pitch) & np.isfinite(roll)
        positions = np.where(finite[:, None], positions, 0.0)
        pitch = np.where(finite, pitch, 0.0)
        roll = np.where(finite, roll, 0.0)
    seed_t = np.ascontiguousarray(seed.T)
    raw, excess, too_close = candidates(solver, positions, pitch, roll,
                                        seed_t[0] if axis_base is None else axis_base)
    reachable = excess <= REACH_EPS * (solver.a2 + solver.a3)  # (2, N)
    # Joints 0 and 4 are the same for both elbows of a base branch (see `candidates`): they are
    # wrapped, tested and measured on the two base branches only (rows (2, N), the others (4, N)).
    valid2 = reachable.copy()
    unclipped: list[Any] = [None] * 5  # per joint: (2, N) for joints 0 and 4, else (4, N)
    clipped: list[Any] = [None] * 5
    square: list[Any] = [None] * 5
    for j in (0, 4, 1, 2, 3):
        if j == 1:
            valid = np.repeat(valid2, 2, axis=0)  # (4, N), branch-major as `raw`
        w = unclipped[j] = _wrap_joint(solver, j, raw[j, 0::2] if j in (0, 4) else raw[j], seed_t[j])
        lo, hi = solver.lower[j], solver.upper[j]
        inside = w >= lo - LIMIT_EPS
        inside &= w <= hi + LIMIT_EPS
        (valid2 if j in (0, 4) else valid).__iand__(inside)
        c = clipped[j] = np.minimum(np.maximum(w, lo), hi)  # np.clip's values, less call overhead
        d = square[j] = c - seed_t[j]
        np.multiply(d, d, out=d)
    # summed in joint order 0..4, as one accumulation over the joints would
    dist = square[1].reshape(2, 2, n)
    dist += square[0][:, None]
    for j in (2, 3):
        dist += square[j].reshape(2, 2, n)
    dist += square[4][:, None]
    dist = dist.reshape(4, n)
    np.copyto(dist, np.inf, where=~valid)
    best = dist.argmin(axis=0)
    cols = np.arange(n)
    flat4 = best * n + cols  # (branch, pose) as one index into the (4 N) rows
    flat2 = (best >> 1) * n + cols  # the base branch's row of joints 0 and 4
    ok = valid.reshape(-1)[flat4]
    if not all_finite:
        ok &= finite
    joints = np.empty((5, n))
    for j in range(5):
        np.take(clipped[j].reshape(-1), flat2 if j in (0, 4) else flat4, out=joints[j])
    joints = joints.T
    if not ok.all():
        joints = np.where(ok[:, None], joints, seed)
    branch = np.where(ok, best, -1).astype(np.int8)

    kind = np.zeros(n, dtype=np.int8)
    amount = np.zeros(n)
    joint = np.full(n, -1, dtype=np.int8)
    limit = np.full(n, np.nan)
    close = np.zeros(n, dtype=bool)
    failed = np.flatnonzero(~ok)
    if failed.size:
        every = np.stack([np.repeat(w, 2, axis=0) if j in (0, 4) else w
                          for j, w in enumerate(unclipped)])
        if finite is None:
            finite = np.ones(n, dtype=bool)
        _explain(solver, failed, every, reachable, excess, too_close, finite,
                 kind, amount, joint, limit, close)
    return IKBatch(joints, ok, branch, kind, amount, joint, limit, close)


def _explain(solver, failed, unclipped, reachable, excess, too_close, finite,
             kind, amount, joint, limit, close) -> None:
    """Fill in why each failed pose failed (only the failed rows pay for this)."""
    viol = np.empty((5, 4, failed.size))
    crossed = np.empty_like(viol)
    for j in range(5):
        viol[j], crossed[j] = _limit_violation(solver, j, unclipped[j][:, failed])
    reach4 = np.repeat(reachable[:, failed], 2, axis=0)  # (4, F)
    worst = np.where(reach4, viol.max(axis=0), np.inf)  # (4, F)
    cand = worst.argmin(axis=0)
    cols = np.arange(failed.size)
    worst_joint = viol[:, cand, cols].argmax(axis=0)
    limited = reach4.any(axis=0)
    rows = failed[limited]
    kind[rows] = FailureKind.JOINT_LIMIT
    amount[rows] = worst[cand, cols][limited]
    joint[rows] = worst_joint[limited]
    limit[rows] = crossed[worst_joint, cand, cols][limited]
    far = failed[~limited]
    nearest = excess[:, far].argmin(axis=0)
    kind[far] = FailureKind.OUT_OF_REACH
    amount[far] = excess[nearest, far]
    close[far] = too_close[nearest, far]
    bad = failed[~finite[failed]]
    kind[bad] = FailureKind.NON_FINITE
    amount[bad] = 0.0
    joint[bad] = -1
    close[bad] = False


def solve_batch(solver: Solver, positions, pitch, roll, seed, axis_base=None) -> IKBatch:
    """Solve N poses: positions (N, 3) m, pitch and roll (N,) rad, seed (N, 5) or (5,);
    `axis_base` (N,) is the base angle for tips on the base axis (default: the seed's)."""
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    n = positions.shape[0]
    pitch = np.broadcast_to(np.asarray(pitch, dtype=float), (n,))
    roll = np.broadcast_to(np.asarray(roll, dtype=float), (n,))
    seed = np.broadcast_to(np.asarray(seed, dtype=float), (n, 5))
    if axis_base is not None:
        axis_base = np.broadcast_to(np.asarray(axis_base, dtype=float), (n,))
    if n <= CHUNK:
        return _solve_block(solver, positions, pitch, roll, seed, axis_base)
    blocks = [_solve_block(solver, positions[i:i + CHUNK], pitch[i:i + CHUNK], roll[i:i + CHUNK],
                           seed[i:i + CHUNK], None if axis_base is None else axis_base[i:i + CHUNK])
              for i in range(0, n, CHUNK)]
    return IKBatch(*(np.concatenate([getattr(b, f) for b in blocks])
                     for f in IKBatch.__dataclass_fields__))
