"""The same closed-form inverse kinematics for one pose, in plain Python floats.

For a single pose numpy's per-call overhead dominates (about 1 us per operation), so the checker
and the per-target paths use this; the tests hold it equal to `inverse.solve_batch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .failure import FailureKind, IKFailure
from .inverse import AXIS_EPS, ELBOW_SNAP, LIMIT_EPS, REACH_EPS, TWO_PI, Solver


@dataclass(frozen=True)
class IKSolution:
    joints: tuple[float, ...]  # the seed when the solve failed
    branch: int  # index into inverse.BRANCH_NAMES, -1 when failed
    failure: IKFailure | None

    @property
    def ok(self) -> bool:
        return self.failure is None


def _fit(solver: Solver, raw: tuple[float, ...], seed) -> list[float] | None:
    """Wrap a candidate into the joint limits (clamping within LIMIT_EPS); None if it does not fit."""
    out = []
    for v, (lo, hi, full, centre, above, below), q in zip(raw, solver.fit_table, seed):
        if full:
            w = q + math.remainder(v - q, TWO_PI)
            if w > above:
                w -= TWO_PI
            elif w < below:
                w += TWO_PI
        else:
            w = centre + math.remainder(v - centre, TWO_PI)
        if w > hi:
            if w > above:
                return None
            w = hi
        elif w < lo:
            if w < below:
                return None
            w = lo
        out.append(w)
    return out


def _wrapped(solver: Solver, raw: tuple[float, ...], seed) -> list[float]:
    """Each joint on the winding the limit test looks at (without clamping)."""
    out = []
    for j, (v, q) in enumerate(zip(raw, seed)):
        lo, hi = solver.lower[j], solver.upper[j]
        if solver.full_turn[j]:
            w = q + math.remainder(v - q, TWO_PI)
            w = w - TWO_PI if w > hi + LIMIT_EPS else (w + TWO_PI if w < lo - LIMIT_EPS else w)
        else:
            w = 0.5 * (lo + hi) + math.remainder(v - 0.5 * (lo + hi), TWO_PI)
        out.append(w)
    return out


def _worst_violation(solver: Solver, raw: tuple[float, ...], seed) -> tuple[float, int, float]:
    """(radians, joint, limit) of the joint furthest outside its limits, for the failure report."""
    worst = (-math.inf, -1, 0.0)
    for j, w in enumerate(_wrapped(solver, raw, seed)):
        amount, limit = _violation(solver, j, w)
        if amount > worst[0]:
            worst = (amount, j, limit)
    return worst


def _violation(solver: Solver, j: int, w: float) -> tuple[float, float]:
    """(radians outside the limits, the limit crossed); <= 0 inside. Mirrors inverse._limit_violation."""
    lo, hi = solver.lower[j], solver.upper[j]
    over, under = w - hi, lo - w
    if solver.full_turn[j] or (over <= 0 and under <= 0):
        return (over, hi) if over >= under else (under, lo)
    if over > 0:
        return (over, hi) if over <= under + TWO_PI else (under + TWO_PI, lo)
    return (under, lo) if under <= over + TWO_PI else (over + TWO_PI, hi)


def _plane(s: Solver, x: float, y: float, z: float, pitch: float, seed, axis_base):
    """(base angle, cos pitch, wrist-centre height) of a pose: what both base branches share."""
    rho = math.hypot(x, y)
    if rho < AXIS_EPS:
        base = seed[0] if axis_base is None else axis_base
    else:
        base = math.atan2(y, x)
    return rho, base, math.cos(pitch), z - s.d1 - s.d5 * math.sin(pitch)


def _elbow(s: Solver, xw: float, zw: float):
    """(reach excess, too close, q3, shoulder angle, k) for a wrist centre at (xw, zw) in the
    arm plane; q3 is exactly 0 or pi for a stretched or folded elbow (see inverse.ELBOW_SNAP)."""
    dist = math.hypot(xw, zw)
    outer, inner = dist - (s.a2 + s.a3), abs(s.a2 - s.a3) - dist
    c3 = (dist * dist - (s.a2 * s.a2 + s.a3 * s.a3)) / (2.0 * s.a2 * s.a3)
    if c3 > 1.0 - ELBOW_SNAP:
        c3 = 1.0
    elif c3 < ELBOW_SNAP - 1.0:
        c3 = -1.0
    q3 = math.acos(c3)
    k = math.atan2(s.a3 * math.sin(q3), s.a2 + s.a3 * c3)
    return max(outer, inner), inner > outer, q3, math.atan2(zw, xw), k


# One branch of a pose: (branch, raw joints or None, fitted joints or None, reach failure or None)
_Branch = tuple[int, tuple[float, ...] | None, list[float] | None, IKFailure | None]


def _branches(s: Solver, x: float, y: float, z: float, pitch: float, roll: float, seed,
              axis_base: float | None) -> list[_Branch]:
    """Per branch (in BRANCH_NAMES order): (branch, raw joints, fitted joints or None, reach
    failure or None). Raw joints are None when the branch is out of reach."""
    rho, base, cp, zw = _plane(s, x, y, z, pitch, seed, axis_base)
    reach_tol = REACH_EPS * (s.a2 + s.a3)
    out: list[_Branch] = []
    for b in (0, 1):
        xw = (rho - s.a1 - s.d5 * cp) if b == 0 else (-rho - s.a1 + s.d5 * cp)
        excess, too_close, q3, shoulder, k = _elbow(s, xw, zw)
        if excess > reach_tol:
            far = IKFailure(FailureKind.OUT_OF_REACH, excess, too_close=too_close)
            out += [(2 * b, None, None, far), (2 * b + 1, None, None, far)]
            continue
        plane_pitch = pitch if b == 0 else math.pi - pitch
        for e, sign in ((0, -1.0), (1, 1.0)):
            q2 = shoulder - sign * k
            raw = (base + b * math.pi, q2, sign * q3, plane_pitch - q2 - sign * q3, roll + b * math.pi)
            out.append((2 * b + e, raw, _fit(s, raw, seed), None))
    return out


def solve_one(solver: Solver, x: float, y: float, z: float, pitch: float, roll: float,
              seed: tuple[float, ...], axis_base: float | None = None,
              memo: dict | None = None) -> IKSolution:
    """Solve one pose (metres, radians); choose the valid branch nearest `seed`.

    With the tip on the base axis the base angle is `axis_base` (the frame's azimuth for a
    six-value target), or the seed's when None. `memo`: a dict that keeps each pose's raw
    candidates, which do not depend on the seed (off the base axis), for the next solve of the
    same pose from another seed (a program's moves return to the same positions). (`_branches`
    without its bookkeeping: this is the checker's hot path.)"""
    s = solver
    finite = math.isfinite
    if not (finite(x) and finite(y) and finite(z) and finite(pitch) and finite(roll)):
        return IKSolution(tuple(seed), -1, IKFailure(FailureKind.NON_FINITE))
    if memo is None:
        found = _raw_candidates(s, x, y, z, pitch, roll, seed, axis_base)
    else:
        key: tuple[float | None, ...] = (x, y, z, pitch, roll, axis_base)
        if 0.0 in key:  # 0.0 and -0.0 are one key; their signs can matter
            key += tuple(math.copysign(1.0, v) if v == 0.0 else 0.0 for v in key if v is not None)
        if math.hypot(x, y) < AXIS_EPS and axis_base is None:  # the seed's base angle is used
            key += (seed[0],)
        cached: _Candidates | None = memo.get(key)
        if cached is not None:
            found = cached
        else:
            if len(memo) >= MEMO_POSES:
                memo.clear()
            found = memo[key] = _raw_candidates(s, x, y, z, pitch, roll, seed, axis_base)
    candidates, nearest_reach = found
    best: tuple[float, ...] | None = None
    best_dist = math.inf
    best_branch = -1
    unfit: list[tuple[float, ...]] = []  # candidates past a limit: measured only if no candidate fits (the report)
    for branch, raw in candidates:
        cand = _fit(s, raw, seed)
        if cand is None:
            unfit.append(raw)
            continue
        d = ((cand[0] - seed[0]) ** 2 + (cand[1] - seed[1]) ** 2 + (cand[2] - seed[2]) ** 2
             + (cand[3] - seed[3]) ** 2 + (cand[4] - seed[4]) ** 2)
        if d < best_dist:
            best, best_dist, best_branch = tuple(cand), d, branch
    if best is not None:
        return IKSolution(best, best_branch, None)
    least_violation: tuple[float, int, float] = (math.inf, -1, 0.0)
    for rejected in unfit:  # in branch order, as the candidates were tried
        worst = _worst_violation(s, rejected, seed)
        if worst[0] < least_violation[0]:
            least_violation = worst
    if least_violation[1] >= 0:
        amount, j, lim = least_violation
        return IKSolution(tuple(seed), -1, IKFailure(FailureKind.JOINT_LIMIT, amount, j, lim))
    return IKSolution(tuple(seed), -1, IKFailure(FailureKind.OUT_OF_REACH, nearest_reach[0],
                                                 too_close=nearest_reach[1]))


MEMO_POSES = 65_536  # poses a memo keeps before it starts again (bounded memory)


# a pose's branches in reach with their raw joints, and the nearest reach excess (too close?)
_Candidates = tuple[tuple[tuple[int, tuple[float, ...]], ...], tuple[float, bool]]


def _raw_candidates(s: Solver, x: float, y: float, z: float, pitch: float, roll: float, seed,
                    axis_base: float | None) -> _Candidates:
    """The raw joints of each branch in reach, in branch order, and the nearest reach excess
    (with whether the wrist centre is too close) for the report when none is."""
    rho, base, cp, zw = _plane(s, x, y, z, pitch, seed, axis_base)
    nearest_reach: tuple[float, bool] = (math.inf, False)
    reach_tol = REACH_EPS * (s.a2 + s.a3)
    out = []
    for b in (0, 1):
        xw = (rho - s.a1 - s.d5 * cp) if b == 0 else (-rho - s.a1 + s.d5 * cp)
        excess, too_close, q3, shoulder, k = _elbow(s, xw, zw)
        if excess > reach_tol:
            if excess < nearest_reach[0]:
                nearest_reach = (excess, too_close)
            continue
        plane_pitch = pitch if b == 0 else math.pi - pitch
        for e, sign in ((0, -1.0), (1, 1.0)):
            q2 = shoulder - sign * k
            out.append((2 * b + e, (base + b * math.pi, q2, sign * q3, plane_pitch - q2 - sign * q3,
                                    roll + b * math.pi)))
    return tuple(out), nearest_reach


def solve_branches(solver: Solver, x: float, y: float, z: float, pitch: float, roll: float,
                   seed: tuple[float, ...], axis_base: float | None = None) -> tuple[IKSolution, ...]:
    """Every branch of one pose, in BRANCH_NAMES order: its joints (wrapped into the limits) if
    valid, else the reason (out of reach, or the worst joint past a limit) with the joints the
    limit test saw.
    What `solve_one` chooses from, for showing all of them."""
    if not all(math.isfinite(v) for v in (x, y, z, pitch, roll)):
        return tuple(IKSolution(tuple(seed), -1, IKFailure(FailureKind.NON_FINITE)) for _ in range(4))
    out = []
    for branch, raw, cand, far in _branches(solver, x, y, z, pitch, roll, seed, axis_base):
        if raw is None:  # out of reach (`far` says by how much): no joints
            out.append(IKSolution(tuple(seed), branch, far))
        elif cand is None:
            amount, j, lim = _worst_violation(solver, raw, seed)
            out.append(IKSolution(tuple(_wrapped(solver, raw, seed)), branch,
                                  IKFailure(FailureKind.JOINT_LIMIT, amount, j, lim)))
        else:
            out.append(IKSolution(tuple(cand), branch, None))
    return tuple(out)
