"""Many MOVES/MOVEC motions sampled in one set of numpy steps, the same values as each alone.

A MOVES of a second and a half is 150 setpoints; sampling it alone (`PathMotion.at`: the time
scaling, the grid interpolation, the IK of every setpoint) is some ninety numpy calls, so the
calls, not the arithmetic, set the rate (about 1 M setpoints/s against 4 M/s on one long move).
The setpoint stream (`setpoints.iter_blocks`) gathers the path motions of a window of segments
and samples them here together: per motion only its two grid searches, everything else once
over all rows. Each step is the elementwise operation `PathMotion.at`, `PathTiming.at`,
`Stretched.at` and `kinematics.inverse.branch_raw` perform, in their order, so every value is
the same float (tests/motion/test_path_batch.py holds them equal bit for bit).
"""

from __future__ import annotations

import math

import numpy as np

from kinematics.inverse import AXIS_EPS, TWO_PI, Solver, elbow_cosine

from .motions import Motion, PathMotion, Sample, Stretched


def batchable(motion: Motion) -> tuple[PathMotion, float | None] | None:
    """(path motion, stretch factor or None) when `sample_paths` takes this motion, else None
    (degenerate paths and anything else go through their own `at`)."""
    factor = None
    if isinstance(motion, Stretched):
        factor, motion = motion.factor, motion.motion
    if (isinstance(motion, PathMotion) and motion.s.size >= 2 and motion.scale > 0
            and motion.timing.s_ddot.size > 0 and motion.timing.duration > 0.0):
        return motion, factor
    return None


def sample_paths(items: list[tuple[PathMotion, float | None, np.ndarray]]) -> list[Sample]:
    """Each (motion, factor, t) sampled at its times t, as `Stretched(motion, factor).at(t)`
    (or `motion.at(t)` when factor is None); the motions must share one solver's geometry."""
    if not items:
        return []
    counts = np.array([t.size for _, _, t in items])
    bounds = np.concatenate(([0], np.cumsum(counts)))
    seg = np.repeat(np.arange(len(items)), counts)  # the item of every row

    def per_row(values: list[float]) -> np.ndarray:
        return np.repeat(np.asarray(values, dtype=float), counts)

    # Stretched.at: the motion's own time
    tt = np.concatenate([t if f is None else np.minimum(t * f, m.duration) for m, f, t in items])
    # PathTiming.at: the segment of the time scaling each time falls in
    timings = [m.timing for m, _, _ in items]
    grid_off = np.concatenate(([0], np.cumsum([x.times.size for x in timings])))[:-1]
    acc_off = np.concatenate(([0], np.cumsum([x.s_ddot.size for x in timings])))[:-1]
    local = np.concatenate([np.minimum(np.maximum(np.searchsorted(x.times, tt[a:b], side="right") - 1, 0),
                                       x.s_ddot.size - 1)
                            for x, a, b in zip(timings, bounds[:-1], bounds[1:])])
    g = local + np.repeat(grid_off, counts)
    ga = local + np.repeat(acc_off, counts)
    times = np.concatenate([x.times for x in timings])
    grid = np.concatenate([x.s for x in timings])
    s_dot = np.concatenate([x.s_dot for x in timings])
    s_ddot = np.concatenate([x.s_ddot for x in timings])
    t_i = times[g]
    tau = np.minimum(np.maximum(tt - t_i, 0.0), times[g + 1] - t_i)
    sd0, acc, sd1 = s_dot[g], s_ddot[ga], s_dot[g + 1]
    s = np.minimum(np.maximum(grid[g] + tau * (sd0 + 0.5 * acc * tau), grid[g]), grid[g + 1])
    sd = np.minimum(np.maximum(sd0 + acc * tau, np.minimum(sd0, sd1)), np.maximum(sd0, sd1))
    sdd = acc.copy()
    before, after = tt <= 0.0, tt >= per_row([x.duration for x in timings])
    s[before], sd[before], sdd[before] = per_row([x.s[0] for x in timings])[before], 0.0, 0.0
    s[after], sd[after], sdd[after] = per_row([x.s[-1] for x in timings])[after], 0.0, 0.0

    # PathMotion.at: the grid interval, its interpolated table row, the IK of the path point
    motions = [m for m, _, _ in items]
    s = np.minimum(np.maximum(s, 0.0), per_row([m.scale for m in motions]))
    u = s / per_row([m.scale for m in motions])
    path_off = np.concatenate(([0], np.cumsum([m.s.size for m in motions])))[:-1]
    right = np.concatenate([np.minimum(np.maximum(np.searchsorted(m.s, s[a:b], side="right"), 1), m.s.size - 1)
                            for m, a, b in zip(motions, bounds[:-1], bounds[1:])])
    right += np.repeat(path_off, counts)
    left = right - 1
    path_s = np.concatenate([m.s for m in motions])
    width = path_s[right] - path_s[left]
    w = np.divide(s - path_s[left], width, out=np.zeros_like(s), where=width > 0)
    w = np.minimum(np.maximum(w, 0.0), 1.0)
    # component-major from here ((columns, rows) arrays): numpy's loops then run along the rows,
    # not along inner axes of 2 to 5 values
    table = np.ascontiguousarray(np.concatenate([m._table for m in motions]).T)
    col = np.take(table, left, axis=1)
    values = col[:15] + col[15:30] * w
    seeds, d1, d2 = values[0:5], values[5:10], values[10:15]
    angles = ((col[36:38] * w + col[34:36]) * w + col[32:34]) * w + col[30:32]
    x, y, z = _positions(motions, u, seg, bounds)
    branch = np.repeat(np.array([m.branch for m in motions]), counts)
    raw = _branch_rows(motions[0].solver, x, y, z, angles[0], angles[1], branch, seeds[0])
    q_t = raw + TWO_PI * np.round((seeds - raw) / TWO_PI)
    qd_t = d1 * sd
    qdd_t = d2 * (sd * sd) + d1 * sdd
    # Stretched.at: rates scaled by the stretch
    factors = [1.0 if f is None else f for _, f, _ in items]
    if any(f is not None for _, f, _ in items):
        qd_t = qd_t * per_row(factors)
        qdd_t = qdd_t * per_row([f * f for f in factors])
    q, qd, qdd = (np.ascontiguousarray(a.T) for a in (q_t, qd_t, qdd_t))
    last, first = u >= 1.0, u <= 0.0
    q[last] = np.array([m.joints[-1] for m in motions])[seg[last]]
    q[first] = np.array([m.joints[0] for m in motions])[seg[first]]
    return [(q[a:b], qd[a:b], qdd[a:b]) for a, b in zip(bounds[:-1], bounds[1:])]


def _positions(motions: list[PathMotion], u: np.ndarray, seg: np.ndarray,
               bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, z of `CartesianPath.positions(u)` of every row's path: lines all at once (start +
    u (end - start), the end exactly at u >= 1), arcs one by one."""
    starts = np.array([m.path.start for m in motions])
    deltas = np.array([m.path.end - m.path.start for m in motions])
    ends = np.array([m.path.end for m in motions])
    at_end = u >= 1.0
    out = []
    for c in range(3):
        v = starts[seg, c] + u * deltas[seg, c]
        v[at_end] = ends[seg[at_end], c]
        out.append(v)
    for k, m in enumerate(motions):
        if m.path.arc is not None:
            a, b = bounds[k], bounds[k + 1]
            points = m.path.positions(u[a:b])
            for c in range(3):
                out[c][a:b] = points[:, c]
    return out[0], out[1], out[2]


def _branch_rows(solver: Solver, x: np.ndarray, y: np.ndarray, z: np.ndarray, pitch: np.ndarray,
                 roll: np.ndarray, branch: np.ndarray, seed_base: np.ndarray) -> np.ndarray:
    """`kinematics.inverse.branch_raw` with a branch per row: raw joints (5, N)."""
    s = solver
    back = branch >= 2
    down = (branch % 2) == 1
    rho = np.hypot(x, y)
    base = np.where(rho < AXIS_EPS, seed_base, np.arctan2(y, x))
    cp, sp = np.cos(pitch), np.sin(pitch)
    zw = z - s.d1 - s.d5 * sp
    xw = np.where(back, -rho - s.a1 + s.d5 * cp, rho - s.a1 - s.d5 * cp)
    dist = np.hypot(xw, zw)
    with np.errstate(over="ignore", invalid="ignore"):
        c3 = elbow_cosine((dist * dist - (s.a2 * s.a2 + s.a3 * s.a3)) / (2.0 * s.a2 * s.a3))
    q3 = np.arccos(c3) * np.where(down, 1.0, -1.0)
    q2 = np.arctan2(zw, xw) - np.arctan2(s.a3 * np.sin(q3), s.a2 + s.a3 * c3)
    half_turn = np.where(back, math.pi, 0.0)  # math.pi * back of branch_raw
    raw = np.empty((5, x.size))
    raw[0] = base + half_turn
    raw[1] = q2
    raw[2] = q3
    raw[3] = np.where(back, math.pi - pitch, pitch) - q2 - q3
    raw[4] = roll + half_turn
    return raw
