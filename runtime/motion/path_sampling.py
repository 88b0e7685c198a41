"""`PathMotion.at` with everything that does not depend on time prepared once per motion, for
one motion (`PathSampler.at`) or for the path motions of a window of setpoints (`sample_many`).

Sampling a MOVES of a second and a half (150 setpoints) is some seventy numpy calls, so the
calls, not the arithmetic, set the rate. Each call here is the elementwise operation
`PathTiming.at`, `PathMotion` and `kinematics.inverse.branch_raw` perform, in their order, so
every value is the same float (tests/motion/test_path_sampling.py holds them equal, bit for bit,
to a copy of the step-by-step evaluation); what changed is the number of calls:

- the time scaling is one table with a column per segment plus one before the start and one
  after the end, whose coefficients give the rest states exactly, so one search and one gather
  replace the segment clamp, the time clamp and the two masks of `PathTiming.at`;
- the grid interval's 40 values (its left end and width, joints, rates and the Hermite cubics
  of pitch and roll) are gathered in one call, component-major ((columns, samples) arrays:
  numpy's loops then run along the samples, not along inner axes of 2 to 15 values);
- clamps that cannot act on a given motion (s outside [0, scale], w outside [0, 1]) and the
  base-axis test of a line that stays away from the axis are decided once, when built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np
from numpy.typing import NDArray

from kinematics.cartesian_path import CartesianPath
from kinematics.inverse import TWO_PI, Solver, branch_rows

from .path_timing import PathTiming

if TYPE_CHECKING:
    from .motions import PathMotion

Array = NDArray[np.float64]
Sample = tuple[Array, Array, Array]

# A line whose tip stays this far (m) from the base axis never meets `AXIS_EPS` (1e-12 m), even
# with the positions' rounding: its base angle needs no seed.
AXIS_CLEARANCE = 1e-6
_FIRST_AFTER_ZERO = 5e-324  # the smallest positive float: t <= 0 searches below it
_TWO_PI = np.array(TWO_PI)  # 0-d: see kinematics.inverse.SolverArrays
TIMING_ROWS = 9
PER_ROW = 10  # sample_many's per-row constants
GRID_ROWS = 40
# Times evaluated per set of numpy calls: their temporaries (about 1 kB a time) then stay under
# the size at which the allocator hands memory back to the system after each call, so a long
# move does not page-fault its way through every call (2 M/s above 1,000 times, 5 M/s at 512).
CHUNK = 512


def timing_table(timing: PathTiming) -> tuple[Array, Array] | None:
    """`PathTiming.at` as one search and one gather: (bounds (K+1,), rows (9, K+2)). Column i+1
    of `rows` is segment i: t_i, s_i, ṡ_i, s̈_i / 2, s̈_i, then the clamps of s and ṡ, lower
    (s_i, min of ṡ_i, ṡ_i+1) and upper (s_i+1, max of ṡ_i, ṡ_i+1), each pair in adjacent rows so
    that s and ṡ are evaluated as one (2, N) array; column 0 is the state before the start and
    column K+1 the state after the end (every coefficient zero, s fixed). None where the layout
    cannot give `PathTiming.at`'s values (no motion, or a time scaling that does not start at
    t = 0 with a first segment of some length)."""
    times, s, s_dot, s_ddot = timing.times, timing.s, timing.s_dot, timing.s_ddot
    k = s_ddot.size
    if k == 0 or not timing.duration > 0.0 or times[0] != 0.0 or not times[1] > 0.0:
        return None
    rows = np.zeros((TIMING_ROWS, k + 2))
    rows[0, 1:-1] = times[:k]
    rows[1, 1:-1] = rows[5, 1:-1] = s[:k]
    rows[2, 1:-1] = s_dot[:k]
    rows[3, 1:-1], rows[4, 1:-1] = 0.5 * s_ddot, s_ddot
    rows[6, 1:-1] = np.minimum(s_dot[:k], s_dot[1:k + 1])
    rows[7, 1:-1] = s[1:k + 1]
    rows[8, 1:-1] = np.maximum(s_dot[:k], s_dot[1:k + 1])
    rows[[1, 5, 7], 0], rows[[1, 5, 7], -1] = s[0], s[-1]
    return np.concatenate(([_FIRST_AFTER_ZERO], times[1:k], [timing.duration])), rows


def _timing_values(row: Array, t: Array) -> tuple[Array, Array, Array]:
    """(s, ṡ, s̈) from the gathered timing columns at finite times t. Inside segment i, t - t_i
    lies in [0, t_i+1 - t_i] already (rounding is monotonic), so `PathTiming.at`'s clamp of it
    is the identity; before and after, the zero coefficients give s_first or s_last, 0, 0.
    s = clamp(s_i + τ (ṡ_i + s̈_i/2 τ)) and ṡ = clamp(ṡ_i + s̈_i τ) share their form: one (2, N)
    array holds both, each sum and product the other way round (the same floats)."""
    tau = t - row[0]
    both = row[3:5] * tau  # s̈/2 τ, s̈ τ
    both += row[2]
    both[0] *= tau
    both[0] += row[1]
    np.maximum(both, row[5:7], out=both)
    np.minimum(both, row[7:9], out=both)
    return both[0], both[1], row[4]


@dataclass(frozen=True, eq=False)
class PathSampler:
    """What `PathMotion.at` reads, laid out for the fewest numpy calls (see the module)."""

    timing: PathTiming
    bounds: Array | None  # timing_table's; None: `timing.at` itself
    rows: Array | None
    grid_bounds: Array  # PathMotion.s[1:-1]: its search is the clamped grid interval
    grid: Array  # (40, G-1) per interval: s_left, width, then PathMotion.interval_table()'s 38 columns
    widths_positive: bool
    clamp_s: bool  # s can leave [0, scale]
    clamp_w: bool  # s can leave the grid, so w can leave [0, 1]
    scale: float
    path: CartesianPath
    line: tuple[Array, ...]  # start x y z, end - start x y z, as 0-d arrays (see SolverArrays)
    constants: tuple[float, ...]  # scale, then the line's six values, as floats (sample_many's rows)
    axis_free: bool  # a line that stays AXIS_CLEARANCE away from the base axis
    solver: Solver
    branch: int
    first: Array  # (5,) joints at u = 0
    last: Array  # (5,) joints at u = 1

    @classmethod
    def of(cls, motion: PathMotion) -> PathSampler:
        timing, s, path = motion.timing, motion.s, motion.path
        table = timing_table(timing)
        if table is not None:
            low, high = float(timing.s.min()), float(timing.s.max())
        elif timing.s_ddot.size == 0 or timing.duration <= 0.0:
            low = high = float(timing.s[-1])
        else:  # PathTiming.at's own evaluation: no bounds assumed
            low, high = -math.inf, math.inf
        clamp_s = not (low >= 0.0 and high <= motion.scale)
        if clamp_s:
            low, high = min(max(low, 0.0), motion.scale), min(max(high, 0.0), motion.scale)
        widths = np.diff(s)
        grid = np.ascontiguousarray(np.column_stack((s[:-1], widths, motion.interval_table()[:-1])).T)
        start = np.asarray(path.start, dtype=float)
        delta = np.asarray(path.end - path.start, dtype=float)
        line = tuple(np.array(v) for v in (*start, *delta))
        return cls(timing, None if table is None else table[0], None if table is None else table[1],
                   np.ascontiguousarray(s[1:-1]), grid, bool((widths > 0).all()), clamp_s,
                   not (low >= s[0] and high <= s[-1]), motion.scale, path, line,
                   (float(motion.scale), *(float(v) for v in (*start, *delta))),
                   path.arc is None and _axis_distance(start[:2], delta[:2]) > AXIS_CLEARANCE,
                   motion.solver, motion.branch, motion.joints[0], motion.joints[-1])

    @property
    def batchable(self) -> bool:
        """`sample_many` takes it: a timing table and a positive scale."""
        return self.rows is not None and self.scale > 0

    def at(self, t: Array) -> Sample:
        """q, qd, qdd (N, 5) at times t (N,), N > 0, as `PathMotion.at`; CHUNK times at a time.
        The arrays are transposed views of (5, N) ones: numpy writes rows of samples fastest."""
        n = t.size
        q, qd, qdd = np.empty((5, n)), np.empty((5, n)), np.empty((5, n))
        if n <= CHUNK:
            self._into(t, q, qd, qdd)
        else:
            for a in range(0, n, CHUNK):
                b = min(a + CHUNK, n)
                self._into(t[a:b], q[:, a:b], qd[:, a:b], qdd[:, a:b])
        return q.T, qd.T, qdd.T

    def _into(self, t: Array, q: Array, qd: Array, qdd: Array) -> None:
        """The samples at t (N,) written into q, qd, qdd (5, N)."""
        if self.rows is None or self.bounds is None or not np.isfinite(t).all():
            s, sd, sdd = self.timing.at(t)  # its own validation and evaluation
        else:
            s, sd, sdd = _timing_values(self.rows.take(self.bounds.searchsorted(t, "right"), axis=1), t)
        if self.clamp_s:
            s = np.minimum(np.maximum(s, 0.0), self.scale)
        u = s / self.scale if self.scale > 0 else np.ones_like(s)
        row = self.grid.take(self.grid_bounds.searchsorted(s, "right"), axis=1)  # (40, N)
        seeds, d1, d2, pitch, roll = _grid_values(row, s, self.widths_positive, self.clamp_w)
        at_end = u >= 1.0
        ends = bool(at_end.any())
        if self.path.arc is None:  # CartesianPath.positions of a line
            sx, sy, sz, dx, dy, dz = self.line
            x, y, z = sx + u * dx, sy + u * dy, sz + u * dz
            if ends:
                x[at_end], y[at_end], z[at_end] = self.path.end
        else:
            x, y, z = self.path.positions(u).T
        _joints(self.solver, self.branch, x, y, z, pitch, roll, seeds, None if self.axis_free else seeds[0],
                d1, d2, sd, sdd, q, qd, qdd)
        if ends:
            q[:, at_end] = self.last[:, None]
        at_start = u <= 0.0
        if at_start.any():
            q[:, at_start] = self.first[:, None]


def _grid_values(row: Array, s: Array, widths_positive: bool, clamp_w: bool
                 ) -> tuple[Array, Array, Array, Array, Array]:
    """Seeds, dq/ds, d²q/ds² (5, N) each, pitch and roll (N,) from the gathered grid columns:
    `PathMotion._weights`, then its row interpolated (linearly, and the angles' cubics)."""
    if widths_positive:
        w = (s - row[0]) / row[1]
    else:
        w = np.divide(s - row[0], row[1], out=np.zeros_like(s), where=row[1] > 0)
    if clamp_w:
        w = np.minimum(np.maximum(w, 0.0), 1.0)
    values = row[17:32] * w  # its own array: the caller can let the (40, N) rows go
    values += row[2:17]  # row + change * w, added the other way round: the same sum
    # pitch and roll together: rows 32..39 are their cubics' coefficients, interleaved
    angles = row[38:40] * w  # ((c3 w + c2) w + c1) w + c0, each sum the other way round
    angles += row[36:38]
    angles *= w
    angles += row[34:36]
    angles *= w
    angles += row[32:34]
    return values[0:5], values[5:10], values[10:15], angles[0], angles[1]


def _joints(solver: Solver, branch: int, x: Array, y: Array, z: Array, pitch: Array, roll: Array,
            seeds: Array, seed_base: Array | None, d1: Array, d2: Array, sd: Array, sdd: Array,
            q: Array, qd: Array, qdd: Array) -> None:
    """`solve_on_branch` (each joint on the winding nearest its seed) and the rates, written
    into q, qd, qdd (5, N)."""
    raw, _ = branch_rows(solver, x, y, z, pitch, roll, branch, seed_base)
    turns = np.subtract(seeds, raw)  # raw + 2 pi round((seeds - raw) / 2 pi), in one buffer
    turns /= _TWO_PI
    np.rint(turns, out=turns)  # np.round(x) is np.rint(x)
    turns *= _TWO_PI
    np.add(raw, turns, out=q)
    np.multiply(d1, sd, out=qd)
    np.multiply(d2, sd * sd, out=qdd)
    d1 *= sdd  # d1 is spent: d2 ṡ² + d1 s̈
    qdd += d1


def sample_many(items: Sequence[tuple[PathSampler, float | None, float, np.ndarray]]) -> list[Sample] | None:
    """Each (sampler, factor, duration, t) at its times t, as `Stretched(motion, factor).at(t)`
    (`motion.at(t)` when factor is None; duration is the motion's), every value the same, for
    samplers that are `batchable` and share one solver and branch. None when a time is not finite
    (each motion then validates its own). The arrays are views of the batch's (5, N) ones.

    Each numpy call here costs about a microsecond whatever its size, a window's arrays are a
    thousand or so setpoints long: the fewer calls, the faster (the three coordinates, pitch
    and roll are computed as one array each; the bounds are Python ints)."""
    counts = [t.size for _, _, _, t in items]
    bounds = [0]
    for c in counts:
        bounds.append(bounds[-1] + c)
    spans = list(zip(bounds[:-1], bounds[1:]))
    n = bounds[-1]
    first = items[0][0]
    stretched = any(f is not None for _, f, _, _ in items)
    # One array for the window's gathered values, let go once they are spent: per row the
    # stretch factor, the motion's duration, its scale, the line's start and change, the factor
    # squared (PER_ROW), then the timing and grid columns. It is the window's largest; glibc's
    # malloc keeps freed memory for reuse up to twice the largest block it has handed back, so
    # the window's temporaries at their peak (about 800 bytes a setpoint with the previous
    # window's results) stay below that and are not given back to the system and page-faulted
    # in again at every stream (the seeds, rates and angles are arrays of their own).
    gathered = np.empty((PER_ROW + TIMING_ROWS + GRID_ROWS, n))
    middle = PER_ROW + TIMING_ROWS
    per_row, timing, grid = gathered[:PER_ROW], gathered[PER_ROW:middle], gathered[middle:]
    # (Stretched.at: the motion's own time; t * 1.0 and min(t, inf) are t itself, so a window
    # without a stretched motion skips them)
    per_row[:] = np.repeat(np.array([(1.0, math.inf, *p.constants, 1.0) if f is None else (f, d, *p.constants, f * f)
                                     for p, f, d, _ in items]).T, counts, axis=1)
    t_all = np.concatenate([t for _, _, _, t in items])
    if not math.isfinite(t_all.sum()) and not np.isfinite(t_all).all():  # (a finite sum: all are)
        return None
    if stretched:
        t_all *= per_row[0]
        np.minimum(t_all, per_row[1], out=t_all)
    for (p, _, _, _), (a, b) in zip(items, spans):
        assert p.rows is not None and p.bounds is not None
        timing[:, a:b] = p.rows.take(p.bounds.searchsorted(t_all[a:b], "right"), axis=1)
    s, sd, sdd = _timing_values(timing, t_all)
    sdd = sdd.copy()
    del t_all
    if any(p.clamp_s for p, _, _, _ in items):  # the identity where it cannot act
        s = np.minimum(np.maximum(s, 0.0), per_row[2])
    for (p, _, _, _), (a, b) in zip(items, spans):
        grid[:, a:b] = p.grid.take(p.grid_bounds.searchsorted(s[a:b], "right"), axis=1)
    u = s / per_row[2]
    seeds, d1, d2, pitch, roll = _grid_values(grid, s, all(p.widths_positive for p, _, _, _ in items),
                                              any(p.clamp_w for p, _, _, _ in items))
    at_end = u >= 1.0
    xyz = per_row[6:9] * u  # start + u * change, the three coordinates in one call
    xyz += per_row[3:6]
    rates = per_row[[0, 9]] if stretched else None  # (a copy)
    del gathered, per_row, timing, grid
    ends = bool(at_end.any())
    if ends:
        seg = np.repeat(np.arange(len(items)), counts)
        xyz[:, at_end] = np.array([p.path.end for p, _, _, _ in items])[seg[at_end]].T
    for (p, _, _, _), (a, b) in zip(items, spans):
        if p.path.arc is not None:
            xyz[:, a:b] = p.path.positions(u[a:b]).T
    axis_free = all(p.axis_free for p, _, _, _ in items)
    out = np.empty((3, 5, n))
    q, qd, qdd = out[0], out[1], out[2]
    _joints(first.solver, first.branch, xyz[0], xyz[1], xyz[2], pitch, roll, seeds,
            None if axis_free else seeds[0], d1, d2, sd, sdd, q, qd, qdd)
    if ends:
        q[:, at_end] = np.array([p.last for p, _, _, _ in items])[seg[at_end]].T
    if u.min() <= 0.0:
        start = u <= 0.0
        q[:, start] = np.array([p.first for p, _, _, _ in items])[np.repeat(np.arange(len(items)), counts)[start]].T
    if rates is not None:  # Stretched.at: rates scaled by the stretch
        qd *= rates[0]
        qdd *= rates[1]
    return [(q[:, a:b].T, qd[:, a:b].T, qdd[:, a:b].T) for a, b in spans]


def _axis_distance(start: Array, delta: Array) -> float:
    """Least distance (m) of start + u delta, u in [0, 1], from the origin (2-D)."""
    squared = float(delta @ delta)
    u = 0.0 if squared == 0.0 else min(max(-float(start @ delta) / squared, 0.0), 1.0)
    return float(np.hypot(*(start + u * delta)))
