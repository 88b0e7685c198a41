"""Time-optimal time scaling of a sampled geometric path (MOVES / MOVEC).

The paper derives a MOVES step count from a difference of vector norms and ignores joint
limits. Here the path is given as joint-space samples on a grid of the path parameter s (arc
length in metres, say) and we find the fastest s(t), at rest at both ends, such that

    |dq/ds · ṡ| <= v_max,   |dq/ds · s̈ + d²q/ds² · ṡ²| <= a_max,   ṡ <= max_path_speed,
    |s̈| <= max_path_accel (optional).

Method: reachability analysis as in TOPP-RA (Pham & Pham 2018), written from scratch. With
x = ṡ² and u = s̈ the constraints are linear in (u, x) at each grid point, and u is constant
on each segment, so x_{i+1} = x_i + 2 u_i Δs_i. A backward pass computes the largest
controllable x at every grid point (each stage is a 2-D LP, solved in closed form as the
tightest pairwise intersection of its constraints); a forward pass then takes the largest u
that stays controllable. Acceleration constraints use the *interpolation* discretisation:
on segment i they are enforced at both s_i and s_{i+1}, so at every grid point the joint
acceleration on both sides (with the piecewise-constant s̈ actually returned) is within the
limits. Between grid points the joint rates follow the caller's geometry, which is not known
here; for smooth paths the excess is O(Δs²) and the caller controls Δs.

Limit codes (`PathTiming.limiting`, per grid point: what stops ṡ from being higher there):
``0`` path speed cap; ``k`` (1..n) joint k-1 velocity limit; ``-k`` joint k-1 acceleration
limit; ``n+1`` the path acceleration cap. Use `describe_limit` to turn one into words.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lang.construct import dict_constructor

LIMIT_PATH_SPEED = 0
_SINGLE_SEGMENT_SPLIT = 32


def describe_limit(code: int, n_joints: int) -> str:
    """Human-readable name of a `PathTiming.limiting` code (joints numbered from 1)."""
    if code == LIMIT_PATH_SPEED:
        return "requested path speed"
    if 1 <= code <= n_joints:
        return f"joint {code} velocity limit"
    if -n_joints <= code <= -1:
        return f"joint {-code} acceleration limit"
    if code == n_joints + 1:
        return "path acceleration limit"
    raise ValueError(f"unknown limit code {code} for {n_joints} joints")


@dataclass(frozen=True, eq=False)
class PathTimingProblem:
    """A sampled path and its limits. Arrays: s (K+1,), q, dq_ds, d2q_ds2 (K+1, n);
    max_velocity, max_acceleration (n,). s must be strictly increasing (or all equal: a
    zero-length path)."""

    s: np.ndarray
    q: np.ndarray
    dq_ds: np.ndarray
    d2q_ds2: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    max_path_speed: float
    max_path_accel: float | None = None


@dataclass(frozen=True, eq=False)
class PathTiming:
    """The time scaling: ṡ at grid points, constant s̈ per segment, grid-point times."""

    s: np.ndarray  # (K+1,) grid, as given (possibly with one inserted midpoint, see plan)
    s_dot: np.ndarray  # (K+1,) path speed at each grid point; 0 at both ends
    s_ddot: np.ndarray  # (K,) constant path acceleration on each segment
    times: np.ndarray  # (K+1,) time at which each grid point is reached
    limiting: np.ndarray  # (K+1,) int limit codes, see the module docstring
    n_joints: int

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def at(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, ṡ, s̈) at times `t` (vectorised; clamped to the rest states outside [0, T])."""
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        if tt.ndim != 1 or not np.all(np.isfinite(tt)):
            raise ValueError("t must be a finite scalar or 1-D array")
        s0, s_end = self.s[0], self.s[-1]
        if self.s_ddot.size == 0 or self.duration <= 0.0:
            return np.full(tt.shape, s_end), np.zeros(tt.shape), np.zeros(tt.shape)
        K = self.s_ddot.size
        # np.minimum/np.maximum rather than np.clip: same result, far less per-call overhead
        i = np.minimum(np.maximum(np.searchsorted(self.times, tt, side="right") - 1, 0), K - 1)
        t_i = self.times[i]
        tau = np.minimum(np.maximum(tt - t_i, 0.0), self.times[i + 1] - t_i)
        sd0, acc, sd1 = self.s_dot[i], self.s_ddot[i], self.s_dot[i + 1]
        s = np.minimum(np.maximum(self.s[i] + tau * (sd0 + 0.5 * acc * tau), self.s[i]), self.s[i + 1])
        sd = np.minimum(np.maximum(sd0 + acc * tau, np.minimum(sd0, sd1)), np.maximum(sd0, sd1))
        sdd = acc.copy()
        before, after = tt <= 0.0, tt >= self.duration
        s[before], sd[before], sdd[before] = s0, 0.0, 0.0
        s[after], sd[after], sdd[after] = s_end, 0.0, 0.0
        return s, sd, sdd


_new_timing = dict_constructor(PathTiming)  # PathTiming(...) without the frozen setattr (lang.construct)


def _check_array(name: str, arr, shape: tuple[int, ...]) -> np.ndarray:
    a = np.asarray(arr, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}, expected {shape}")
    if not np.isfinite(a).all():  # the method: the same test without np.all's wrapper
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(a))[0])
        raise ValueError(f"{name}{list(idx)} is {a[idx]}; every value must be finite")
    return a


def _positive(name: str, value: np.ndarray) -> None:
    bad = np.flatnonzero(~(value > 0.0))
    if bad.size:
        raise ValueError(f"{name}[{bad[0]}] is {value[bad[0]]}; limits must be positive")


def plan_path_timing(problem: PathTimingProblem, refine: bool = True) -> PathTiming:
    """Fastest rest-to-rest s(t) within the joint and path limits (see the module docstring).

    On a uniform grid the result is conservative by O(Δs) where the optimal s̈ switches inside
    a segment: a ramp from rest to a low cap that is shorter than a segment must still spread
    over the whole segment (16 mm at 5 mm/s on a 1 mm grid took 1.12 x the optimum). So the
    grid is refined where time can be lost: segments entering or leaving the velocity ceiling
    (or where s̈ changes sign) that could lose more than `REFINE_LOSS` of the duration are split
    into `REFINE_SPLIT`, up to `REFINE_ROUNDS` times (derivatives interpolated linearly, as the
    sampler interpolates them); the returned `PathTiming.s` is that refined grid. A path given
    as one segment is split into `_SINGLE_SEGMENT_SPLIT` first, because rest-to-rest motion with
    one constant s̈ per segment needs at least two segments. `refine=False`: the optimum on
    the given grid only.
    """
    return plan_path_timings([problem], refine)[0]


def plan_path_timings(problems, refine: bool = True) -> list[PathTiming]:
    """`plan_path_timing` for many paths at once, with the same results.

    The stage constraints are row-wise, so all paths' rows are built in one go; the backward and
    forward passes, sequential along each path, run for many paths side by side (numpy over
    paths instead of Python over one path's stages; in chunks of at most `BATCH_ROWS` stages, so
    memory stays bounded), and so do the checks of the input, the times and the search for
    segments to refine (`_time_chunk`). A program has thousands of short MOVES and MOVECs: this
    takes a few numpy steps per chunk where one path at a time took some hundred per path.
    """
    prepared = _prepare_many(problems)
    out, lossy = _time_prepared(prepared, refine)
    for _ in range(REFINE_ROUNDS if refine else 0):
        todo = [k for k, segments in lossy.items() if segments.size]
        if not todo:
            break
        for k in todo:
            prepared[k] = _refine(prepared[k], lossy[k])
        timings, again = _time_prepared([prepared[k] for k in todo], True)
        lossy = {}
        for j, k in enumerate(todo):
            out[k] = timings[j]
            lossy[k] = again[j]
    return out


REFINE_ROUNDS = 3
REFINE_SPLIT = 16
REFINE_LOSS = 5e-4  # share of the duration a segment may lose before it is split
# Stages timed side by side at most (about 1 kB each while their chunk is timed): enough paths
# per numpy step to amortise its overhead, a bounded share of memory however long the program.
BATCH_ROWS = 1 << 16
STAGE_ROWS = 4096  # stages whose constraint rows are built in one set of numpy steps


def _lossy_segments(prepared, timing: PathTiming) -> np.ndarray:
    """Segments where the discrete optimum may lose time to the continuous one: the speed enters
    or leaves its velocity ceiling there (or s̈ changes sign), and crossing the segment takes
    longer than at the higher of its end speeds by more than REFINE_LOSS of the duration."""
    s, ds, a, _, vmax, _, cap, _ = prepared
    x = timing.s_dot ** 2
    with np.errstate(divide="ignore", over="ignore"):
        ceiling = np.minimum(np.min(np.where(a != 0.0, (vmax / np.abs(a)) ** 2, np.inf), axis=1), cap * cap)
    at_ceiling = x >= ceiling * (1.0 - 1e-6)
    u = timing.s_ddot
    turning = np.zeros(u.size, dtype=bool)
    flips = u[:-1] * u[1:] < 0.0
    turning[:-1] |= flips
    turning[1:] |= flips
    candidate = (at_ceiling[:-1] != at_ceiling[1:]) | turning
    fastest = np.sqrt(np.maximum(x[:-1], x[1:]))
    with np.errstate(divide="ignore", invalid="ignore"):
        loss = np.diff(timing.times) - ds / fastest
    return np.flatnonzero(candidate & (loss > REFINE_LOSS * timing.duration))


def _refine(prepared, segments: np.ndarray):
    """`prepared` with each listed segment split into REFINE_SPLIT equal parts."""
    s, ds, a, b, vmax, amax, cap, ap = prepared
    w = np.arange(1, REFINE_SPLIT) / REFINE_SPLIT
    inserted = (s[segments, None] + ds[segments, None] * w[None, :]).ravel()
    new_s = np.sort(np.concatenate((s, inserted)))
    right = np.minimum(np.searchsorted(s, new_s, side="right"), s.size - 1)
    left = right - 1
    t = ((new_s - s[left]) / (s[right] - s[left]))[:, None]
    new_a = a[left] + (a[right] - a[left]) * t
    new_b = b[left] + (b[right] - b[left]) * t
    new_a[-1], new_b[-1] = a[-1], b[-1]
    return new_s, np.diff(new_s), new_a, new_b, vmax, amax, cap, ap


def _time_prepared(prepared: list, lossy: bool) -> tuple[list, dict[int, np.ndarray]]:
    """Time prepared paths (zero-length ones are already PathTimings), batched by shape; with
    `lossy`, also each timed path's segments to refine (`_lossy_segments`), by index.

    Within a shape the paths go longest first in chunks of at most `BATCH_ROWS` stages in all
    (a longer path is a chunk of its own): the stage rows of one chunk only are alive at a time,
    so peak memory follows the longest chunk, not the program's longest path times its path count.
    """
    out = list(prepared)
    segments: dict[int, np.ndarray] = {}
    groups: dict[tuple, list[int]] = {}
    for k, p in enumerate(prepared):  # paths with the same joint count and constraint set share arrays
        if not isinstance(p, PathTiming):
            groups.setdefault((p[4].size, p[7] is None), []).append(k)
    for members in groups.values():
        members.sort(key=lambda k: -prepared[k][1].size)
        start = 0
        while start < len(members):
            end, rows = start, 0
            while end < len(members) and (end == start or rows + prepared[members[end]][1].size <= BATCH_ROWS):
                rows += prepared[members[end]][1].size
                end += 1
            chunk = members[start:end]
            start = end
            if len(chunk) == 1:  # a long path alone: Python floats along its stages (`_passes`)
                k = chunk[0]
                out[k] = _finish(prepared[k], _passes(_stage_constraints(*prepared[k][1:])))
                if lossy:
                    segments[k] = _lossy_segments(prepared[k], out[k])
                continue
            timings, found = _time_chunk([prepared[k] for k in chunk], lossy)
            for j, k in enumerate(chunk):
                out[k] = timings[j]
                if found is not None:
                    segments[k] = found[j]
    return out, segments


_F64 = np.dtype(np.float64)


def _usual(problem: PathTimingProblem) -> bool:
    """Whether `_prepare_many` may check this problem with others: float64 arrays of the shapes
    the docstring of PathTimingProblem gives, three or more grid points, float limits."""
    s, v, am = problem.s, problem.max_velocity, problem.max_acceleration
    if not (type(s) is np.ndarray and type(v) is np.ndarray and type(am) is np.ndarray
            and s.ndim == 1 and s.size > 2 and v.ndim == 1 and am.shape == v.shape
            and s.dtype is _F64 and v.dtype is _F64 and am.dtype is _F64
            and isinstance(problem.max_path_speed, float)
            and (problem.max_path_accel is None or isinstance(problem.max_path_accel, float))):
        return False
    shape = (s.size, v.size)
    return all(type(m) is np.ndarray and m.shape == shape and m.dtype is _F64
               for m in (problem.q, problem.dq_ds, problem.d2q_ds2))


def _prepare_many(problems) -> list:
    """`_prepare` of every problem. The usual ones (`_usual`) are checked together, a joint count
    at a time: one set of numpy steps over their arrays concatenated (finite values, a strictly
    increasing grid, positive limits), instead of some twenty small numpy calls each. Any other
    problem, or one that fails a check, goes through `_prepare` itself, in order, so the first
    bad problem raises what it raises alone (and zero-length paths are finished there)."""
    out: list = [None] * len(problems)
    if not problems:
        return out
    groups: dict[int, list[int]] = {}
    for k, p in enumerate(problems):
        if _usual(p):
            cap, ap = p.max_path_speed, p.max_path_accel
            if 0.0 < cap < math.inf and (ap is None or 0.0 < ap < math.inf):
                groups.setdefault(p.max_velocity.size, []).append(k)
    batches = []
    for members in groups.values():  # bounded temporaries: at most about BATCH_ROWS grid points at once
        start, size = 0, 0
        for end, k in enumerate(members):
            if end > start and size + problems[k].s.size > BATCH_ROWS:
                batches.append(members[start:end])
                start, size = end, 0
            size += problems[k].s.size
        batches.append(members[start:])
    for members in batches:
        chosen = [problems[k] for k in members]
        counts = np.array([p.s.size for p in chosen])
        starts = np.cumsum(counts) - counts
        s = np.concatenate([p.s for p in chosen])
        good = np.isfinite(s)
        for name in ("q", "dq_ds", "d2q_ds2"):
            good &= np.isfinite(np.concatenate([getattr(p, name) for p in chosen])).all(axis=1)
        ds = s[1:] - s[:-1]  # across a boundary between paths: not a step of either
        rising = np.append(ds > 0.0, True)
        rising[starts[1:] - 1] = True
        ok = np.logical_and.reduceat(good & rising, starts)
        for name in ("max_velocity", "max_acceleration"):
            limits = np.array([getattr(p, name) for p in chosen])
            ok &= (np.isfinite(limits) & (limits > 0.0)).all(axis=1)
        for k, p, start, count, fine in zip(members, chosen, starts.tolist(), counts.tolist(), ok.tolist()):
            if fine:
                out[k] = (p.s, ds[start:start + count - 1], p.dq_ds, p.d2q_ds2, p.max_velocity,
                          p.max_acceleration, float(p.max_path_speed),
                          None if p.max_path_accel is None else float(p.max_path_accel))
    for k, p in enumerate(problems):
        if out[k] is None:
            out[k] = _prepare(p)
    return out


def _prepare(problem: PathTimingProblem):
    """Validated arrays (s, ds, a, b, vmax, amax, cap, ap), or the finished PathTiming of a
    zero-length path."""
    s = np.atleast_1d(np.asarray(problem.s, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"s must be a non-empty 1-D grid, got shape {s.shape}")
    vmax = np.atleast_1d(np.asarray(problem.max_velocity, dtype=float))
    n = vmax.size
    shape = (s.size, n)
    s = _check_array("s", s, (s.size,))
    q = _check_array("q", problem.q, shape)
    a = _check_array("dq_ds", problem.dq_ds, shape)
    b = _check_array("d2q_ds2", problem.d2q_ds2, shape)
    vmax = _check_array("max_velocity", vmax, (n,))
    amax = _check_array("max_acceleration", problem.max_acceleration, (n,))
    _positive("max_velocity", vmax)
    _positive("max_acceleration", amax)
    cap = float(problem.max_path_speed)
    if not (math.isfinite(cap) and cap > 0.0):
        raise ValueError(f"max_path_speed is {cap}; it must be finite and positive")
    ap = problem.max_path_accel
    if ap is not None:
        ap = float(ap)
        if not (math.isfinite(ap) and ap > 0.0):
            raise ValueError(f"max_path_accel is {ap}; it must be finite and positive (or None)")

    ds = s[1:] - s[:-1]  # np.diff's own subtraction
    if s.size == 1 or (ds == 0.0).all():  # zero-length path: nothing to time
        z = np.zeros(s.size)
        return PathTiming(s, z, np.zeros(s.size - 1), z.copy(), np.zeros(s.size, dtype=int), n)
    if (ds <= 0.0).any():
        i = int(np.flatnonzero(ds <= 0.0)[0])
        raise ValueError(f"s must be strictly increasing; s[{i + 1}] = {s[i + 1]} <= s[{i}] = {s[i]}")
    if s.size == 2:
        w = np.linspace(0.0, 1.0, _SINGLE_SEGMENT_SPLIT + 1)[:, None]
        s = s[0] + w[:, 0] * (s[1] - s[0])
        s[-1] = problem.s[-1]
        q, a, b = (m[0] + w * (m[1] - m[0]) for m in (q, a, b))
        ds = np.diff(s)
    return s, ds, a, b, vmax, amax, cap, ap


def _finish(prepared, passes) -> PathTiming:
    s, ds = prepared[0], prepared[1]
    n = prepared[4].size
    x, u, codes = passes
    sd = np.sqrt(x)
    denom = sd[:-1] + sd[1:]
    if (denom <= 0.0).any():
        i = int(np.flatnonzero(denom <= 0.0)[0])
        raise ValueError(
            f"the limits allow no motion on segment {i} (s = {s[i]} .. {s[i + 1]}); "
            "they are too small to represent"
        )
    dt = 2.0 * ds / denom
    times = np.concatenate([[0.0], np.cumsum(dt)])
    return PathTiming(s=s, s_dot=sd, s_ddot=u, times=times, limiting=codes, n_joints=n)


@dataclass(frozen=True, eq=False)
class _Stages:
    """Per-stage constraint rows of one path (all row-wise, so many paths can be stacked)."""

    ds: np.ndarray  # (K,)
    xs: np.ndarray  # (K,) static x ceiling per stage
    xs_code: np.ndarray  # (K,)
    code: np.ndarray  # (m,) limit code of each constraint row
    dyn_A: np.ndarray  # (K, m) backward pass: x <= A + B * x_next
    dyn_B: np.ndarray
    fw_G: np.ndarray  # (K, m_up) forward pass: u <= G - H * x
    fw_H: np.ndarray
    xv: np.ndarray  # (K,) the velocity ceiling alone at each stage's start (`_lossy_segments`)

    @staticmethod
    def empty(K: int, n: int, path_accel: bool, dynamic: bool = True) -> _Stages:
        """Room for K stages' rows of n joints (and a path acceleration cap, if any); without
        `dynamic`, none for dyn_A and dyn_B (the caller gives `_stage_rows` room of its own)."""
        m = 2 * n + path_accel
        code = np.concatenate([-(np.arange(n) + 1)] * 2 + ([np.array([n + 1])] if path_accel else []))
        kd = K if dynamic else 0
        return _Stages(np.empty(K), np.empty(K), np.empty(K, dtype=np.intp), code, np.empty((kd, m)),
                       np.empty((kd, m)), np.empty((K, m)), np.empty((K, m)), np.empty(K))


def _stage_constraints(ds, a, b, vmax, amax, cap, ap) -> _Stages:
    """The linear constraints of every stage of one path in (u, x) (see the module docstring)."""
    K, n = ds.size, vmax.size
    return _stage_rows(ds, a[:-1], a[1:], b[:-1], b[1:], vmax, amax, cap,
                       None if ap is None else np.full((K, 1), ap), _Stages.empty(K, n, ap is not None))


def _stage_rows(ds, a_lo, a_hi, b_lo, b_hi, vmax, amax, cap, ap, out: _Stages, at: int = 0,
                dynamic: tuple[np.ndarray, np.ndarray] | None = None) -> _Stages:
    """The constraint rows of stages given row-wise, written into `out` from row `at` on (and
    `out` returned): ds (K,), dq/ds and d²q/ds² at each stage's start (`a_lo`, `b_lo`) and end
    (`a_hi`, `b_hi`), (K, n); the limits per row or shared: vmax, amax (n,) or (K, n), cap a
    scalar or (K, 1), ap None or (K, 1); `dynamic`: (K, m) arrays the dyn_A and dyn_B rows go to
    instead of `out`'s. In-place ufuncs compute exactly the values of the plain
    expressions in the comments, with fewer passes: the limits are positive, so a guarded
    division `where(d != 0, v / |d|, inf)` is the plain one (v / 0 is inf), and `where=` (a
    masked loop, ten times slower than the division) is left to the rows it must guard."""
    K = ds.size
    n = a_lo.shape[1]
    rows = slice(at, at + K)
    out.ds[rows] = ds
    two_ds = 2.0 * ds[:, None]
    inf = np.inf

    # Velocity ceiling at every stage's start point: x <= min(cap², (v_k / |dq_k/ds|)²).
    with np.errstate(divide="ignore", over="ignore"):  # where(a_lo != 0, (vmax / |a_lo|) ** 2, inf)
        xv_joint = np.abs(a_lo)
        np.divide(vmax, xv_joint, out=xv_joint)
        np.square(xv_joint, out=xv_joint)
    kv = xv_joint.argmin(axis=1)
    xv_j = _row_values(xv_joint, kv)
    cap2 = cap * cap
    if np.ndim(cap2):
        cap2 = cap2[:, 0]
    xs, xs_code = out.xs[rows], out.xs_code[rows]
    np.minimum(xv_j, cap2, out=xs)
    out.xv[rows] = xs
    xs_code[:] = np.where(xv_j < cap2, kv + 1, LIMIT_PATH_SPEED)

    # Constraint lines per stage i: -γ <= α u + β x <= γ, normalised to α >= 0. Columns: the
    # joints at s_i, at s_{i+1} (with x_{i+1} = x + 2Δu: α = a_hi + 2Δ b_hi), the path cap.
    m_up = out.fw_G.shape[1]
    hi_al = np.multiply(two_ds, b_hi)
    np.add(a_hi, hi_al, out=hi_al)
    if ap is None:
        al = np.concatenate((a_lo, hi_al), axis=1)
        be = np.concatenate((b_lo, b_hi), axis=1)
        ga = np.concatenate((amax, amax), axis=-1)  # (m,) or (K, m): the same limit at both ends
    else:
        al = np.concatenate((a_lo, hi_al, np.ones((K, 1))), axis=1)
        be = np.concatenate((b_lo, b_hi, np.zeros((K, 1))), axis=1)
        ga = np.concatenate((np.broadcast_to(amax, (K, n)),) * 2 + (ap,), axis=1)
    ga = np.broadcast_to(ga, (K, m_up))
    code = out.code
    sgn = np.less(al, 0.0).astype(float)  # where(al < 0, -1, 1), as 1 - 2 (al < 0): the same floats
    np.multiply(sgn, -2.0, out=sgn)
    np.add(sgn, 1.0, out=sgn)
    np.multiply(al, sgn, out=al)
    np.multiply(be, sgn, out=be)  # now al >= 0: upper row (al, be, ga), lower row (-al, -be, ga)

    # Static x bound: every (lower j, upper l) pair gives c x <= d with
    # c = al_j be_l - al_l be_j,  d = ga_j al_l + ga_l al_j  (d >= 0 because (0, 0) is feasible).
    pair_min, jl = _pair_bounds(al, be, ga, two_ds, xs)
    better = pair_min < xs
    if better.any():
        # Label a pair by its lower row's constraint, or the upper's when the lower is x_{i+1} >= 0.
        j_idx, l_idx = np.divmod(jl[better], m_up)
        xs[better] = pair_min[better]
        xs_code[better] = np.where(j_idx == m_up, code[l_idx], code[np.minimum(j_idx, m_up - 1)])
    flat = (al == 0.0) & (be != 0.0)
    if flat.any():  # lines with α = 0 are plain x bounds: |β| x <= γ
        direct = np.full((K, m_up), inf)
        np.divide(ga, np.abs(be), out=direct, where=flat)
        kd = direct.argmin(axis=1)
        direct_min = _row_values(direct, kd)
        better = direct_min < xs
        if better.any():
            xs[better] = direct_min[better]
            xs_code[better] = code[kd[better]]

    # Dynamic part (x_{i+1} <= hi_{i+1}) against each lower row j:
    # x <= (2Δ ga_j + hi al_j) / (al_j - 2Δ be_j)  when the denominator is positive:
    # dyn_A = where(den > 0, 2Δ ga / den, inf), dyn_B = where(den > 0, al / den, 0).
    # Forward pass: u <= (ga_l - be_l x) / al_l for every upper row with al_l > 0:
    # fw_G = where(al > 0, ga / al, inf), fw_H = where(al > 0, be / al, 0).
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        den = np.multiply(two_ds, be)
        np.subtract(al, den, out=den)
        off_den = ~(den > 0.0)
        off_al = ~(al > 0.0)
        for field, num, by, masked, fill in (("dyn_A", np.multiply(two_ds, ga), den, off_den, inf),
                                              ("dyn_B", al, den, off_den, 0.0), ("fw_G", ga, al, off_al, inf),
                                              ("fw_H", be, al, off_al, 0.0)):
            if dynamic is not None and field in ("dyn_A", "dyn_B"):
                target = dynamic[0] if field == "dyn_A" else dynamic[1]
            else:
                target = getattr(out, field)[rows]
            np.divide(num, by, out=target)
            target[masked] = fill
    return out


def _row_values(table: np.ndarray, column: np.ndarray) -> np.ndarray:
    """table[k, column[k]] for every row k: with `column` its argmin, the row minima (numpy's
    min along a short last axis is several times slower than argmin and this gather)."""
    rows, width = table.shape
    values: np.ndarray = np.take(table, np.arange(0, rows * width, width) + column)
    return values


# Stage rows per block of the pairwise bound: its (rows, m + 1, m) temporaries stay in cache.
PAIR_BLOCK = 1024
# Relative slack on the floor of the pairwise bounds (`_pair_bounds`): far above their rounding
# (a few units in the last place), far below anything that changes which bound binds.
PAIR_FLOOR_SLACK = 1e-9


def _pair_bounds(al, be, ga, two_ds, xv) -> tuple[np.ndarray, np.ndarray]:
    """`_tightest_pairs` where it can matter: for the stages whose velocity ceiling `xv` it may
    undercut (elsewhere inf and 0, which lose to `xv` as the true values do).

    No pair bound lies below the floor min_j γ_j / |β_j|: with α >= 0 and γ >= 0,
    c = α_j β_l - α_l β_j <= α_j |β_l| + α_l |β_j|, and d = γ_j α_l + γ_l α_j is at least the floor
    times that (each γ is at least the floor times its |β|); the x_{i+1} >= 0 row's pairs have
    c = 2Δ β_l - α_l <= 2Δ |β_l| and d = 2Δ γ_l. Along a path the velocity ceiling binds almost
    everywhere (in a 10,000-line program's 230,000 stages a pair bound is below it at 29, its floor
    at 195), so the O(m²) pairs are computed for a few stages only; their rounding is within
    `PAIR_FLOOR_SLACK` of the floor, so no stage where a pair binds is left out."""
    K = al.shape[0]
    with np.errstate(divide="ignore", over="ignore"):  # min over j of where(be != 0, ga / |be|, inf)
        floor = np.abs(be)
        np.divide(ga, floor, out=floor)  # γ > 0: γ / 0 is inf
    floor = _row_values(floor, floor.argmin(axis=1))
    rows = np.flatnonzero(floor * (1.0 - PAIR_FLOOR_SLACK) < xv)
    pair_min = np.full(K, np.inf)
    jl = np.zeros(K, dtype=np.intp)
    if rows.size:
        a, b, g, t = al[rows], be[rows], ga[rows], two_ds[rows]
        # lower rows are the upper ones plus x_{i+1} >= 0:  -2Δ u - x <= 0  (α = 2Δ, β = 1, γ = 0)
        lo_al = np.concatenate([a, t], axis=1)
        lo_be = np.concatenate([b, np.ones((rows.size, 1))], axis=1)
        lo_ga = np.concatenate([g, np.zeros((rows.size, 1))], axis=1)
        pair_min[rows], jl[rows] = _tightest_pairs(a, b, g, lo_al, lo_be, lo_ga)
    return pair_min, jl


def _tightest_pairs(al, be, ga, lo_al, lo_be, lo_ga) -> tuple[np.ndarray, np.ndarray]:
    """Per stage, the smallest pairwise bound d / c over (lower j, upper l) with c > 0 (inf where
    none) and its flat index j * m + l: a block of rows at a time, with in-place products, so
    the (K, m + 1, m) arrays never leave the cache (the same values as whole-array numpy)."""
    K, m = al.shape
    pair_min = np.empty(K)
    jl = np.empty(K, dtype=np.intp)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for r0 in range(0, K, PAIR_BLOCK):
            r1 = min(r0 + PAIR_BLOCK, K)
            c = lo_al[r0:r1, :, None] * be[r0:r1, None, :]
            c -= al[r0:r1, None, :] * lo_be[r0:r1, :, None]
            d = lo_ga[r0:r1, :, None] * al[r0:r1, None, :]
            d += ga[r0:r1, None, :] * lo_al[r0:r1, :, None]
            pair = np.full(c.shape, np.inf)
            np.divide(d, c, out=pair, where=c > 0.0)
            flat = pair.reshape(r1 - r0, -1)
            best = np.argmin(flat, axis=1)
            jl[r0:r1] = best
            pair_min[r0:r1] = flat[np.arange(r1 - r0), best]
    return pair_min, jl


def _passes(st: _Stages):
    """Backward controllable sets, then the greedy forward pass, for one path.

    Sequential over stages: plain Python floats on lists are faster here than numpy ops on rows
    of ~2n+1 entries. `_time_chunk` is the same arithmetic over many paths at once (the tests
    hold the two equal). Returns x (K+1,), u (K,), codes (K+1,).
    """
    ds, K = st.ds, st.ds.size
    A_rows, B_rows = st.dyn_A.tolist(), st.dyn_B.tolist()
    G_rows, H_rows = st.fw_G.tolist(), st.fw_H.tolist()
    xs_l, xs_code_l, code_l, ds_l = st.xs.tolist(), st.xs_code.tolist(), st.code.tolist(), ds.tolist()

    # Backward pass: largest controllable x at each grid point (x_K = 0: stop at the end).
    hi = [0.0] * (K + 1)
    hi_code = [0] * (K + 1)
    dyn_code = [0] * K  # the deceleration constraint that binds on segment i
    h = 0.0
    for i in range(K - 1, -1, -1):
        cand = [p + r * h for p, r in zip(A_rows[i], B_rows[i])]
        best = min(cand)
        j = cand.index(best)
        dyn_code[i] = code_l[j] if best != math.inf else 0
        if best < xs_l[i]:
            h, hi_code[i] = best, code_l[j]
        else:
            h, hi_code[i] = xs_l[i], xs_code_l[i]
        if h < 0.0:
            h = 0.0
        hi[i] = h

    # Forward pass: from rest, take the largest u that keeps x_{i+1} controllable.
    x = [0.0] * (K + 1)
    codes = [0] * (K + 1)
    xi = 0.0
    for i in range(K):
        cand = [g - r * xi for g, r in zip(G_rows[i], H_rows[i])]
        u_static = min(cand)
        dsi2 = 2.0 * ds_l[i]
        h = hi[i + 1]
        if h - xi <= dsi2 * u_static:  # the controllable set binds: brake (or follow it)
            xn, codes[i + 1] = h, hi_code[i + 1]
        else:
            xn, codes[i + 1] = xi + dsi2 * u_static, code_l[cand.index(u_static)]
        if xn < 0.0:
            xn = 0.0
        elif xn > h:
            xn = h
        x[i + 1] = xn
        xi = xn
    x[K] = 0.0
    codes[0] = codes[1]  # leaving rest: labelled by what limits the first segment
    # Arriving at rest: the deceleration limit of the last segment (if any constraint has one).
    codes[K] = dyn_code[K - 1] if st.dyn_A[K - 1].min() < math.inf else codes[K - 1]
    x_arr = np.asarray(x)
    u = (x_arr[1:] - x_arr[:-1]) / (2.0 * ds)
    return x_arr, u, np.asarray(codes, dtype=int)


_NO_SEGMENTS = np.zeros(0, dtype=np.intp)


def _time_chunk(chunk: list, lossy: bool) -> tuple[list[PathTiming], list[np.ndarray] | None]:
    """`_finish(p, _passes(_stage_constraints(...)))` for many prepared paths (one joint count and
    constraint set, longest first) side by side, and with `lossy` each one's `_lossy_segments`:
    the same arithmetic, elementwise and row-wise, so the same floats (the tests hold them equal).

    Two layouts of the same rows: path-major (each path's grid points, or stages, in a run; what
    the results are sliced from) and stage-major, packed without padding: stage i of the paths
    longer than i is the contiguous block [off[i], off[i] + n_i), grid point i the block at
    goff[i], so each step of the passes along the paths is one numpy step over all of them.
    The constraint rows are built straight into the packed layout, STAGE_ROWS at a time; the
    passes carry only what the next stage needs (the labels are picked after them, at once).
    """
    P = len(chunk)
    n = chunk[0][4].size
    K = np.array([p[1].size for p in chunk])  # stages of each path, non-increasing
    S = int(K.sum())
    Kmax = int(K[0])
    path = np.arange(P)
    sstart = np.cumsum(K) - K  # path-major: stage i of path p is row sstart[p] + i
    gstart = sstart + path  # grid point i of path p is row gstart[p] + i
    sp = np.repeat(path, K)  # path of each stage row
    si = np.arange(S) - np.take(sstart, sp)  # index of each stage in its path
    lo = np.take(gstart, sp) + si  # grid row of each stage's first point
    gp = np.repeat(path, K + 1)
    running = np.searchsorted(-K, -np.arange(Kmax), side="left")  # running[i] = #paths with K > i
    off = np.concatenate(([0], np.cumsum(running)))  # packed: stage i of path p is row off[i] + p
    goff = np.concatenate(([0], np.cumsum(np.concatenate(([P], running)))))  # point i: goff[i] + p
    packed_point = np.take(goff, np.arange(S + P) - np.take(gstart, gp)) + gp  # path-major grid row -> packed
    dest = np.take(off, si) + sp  # path-major stage row -> packed
    source = np.empty(S, dtype=np.intp)  # packed stage row -> path-major
    source[dest] = np.arange(S)
    stage_of_row = np.repeat(np.arange(Kmax), running)  # packed stage row -> its stage i
    at_point = np.arange(S) + np.take(goff[:Kmax] - off[:Kmax], stage_of_row)  # packed row (i, p) -> point (i, p)
    at_next = np.arange(S) + np.take(goff[1:Kmax + 1] - off[:Kmax], stage_of_row)  # -> point (i + 1, p)
    inf = math.inf

    ds = np.concatenate([p[1] for p in chunk])
    a, b = np.empty((S + P, n)), np.empty((S + P, n))  # C order, whatever the paths' (column views)
    np.concatenate([p[2] for p in chunk], out=a)
    np.concatenate([p[3] for p in chunk], out=b)
    # a stage's dq/ds and d²q/ds² at its two points: gathers of whole rows as records (np.take of
    # a 2-D array along axis 0 is several times slower), each into a contiguous array (numpy's
    # loops over strided (K, n) views are several times slower than over contiguous ones)
    record = np.dtype((np.void, a.itemsize * n))
    a_rows, b_rows = a.view(record).ravel(), b.view(record).ravel()
    vmax = np.array([p[4] for p in chunk])
    amax = np.array([p[5] for p in chunk])
    cap = np.array([p[6] for p in chunk])
    ap = None if chunk[0][7] is None else np.array([p[7] for p in chunk])
    shared = bool((vmax == vmax[0]).all() and (amax == amax[0]).all())  # (the planner's case)

    st = _Stages.empty(S, n, ap is not None, dynamic=False)
    m_rows = st.fw_G.shape[1]
    bounds = [(int(m), int(r0), int(g0), int(g1)) for m, r0, g0, g1 in zip(running, off, goff, goff[1:])]
    scratch = np.empty((P, m_rows))
    base = np.arange(0, scratch.size, m_rows)  # where each row of `scratch` starts, flat
    flat = np.empty(P, dtype=np.intp)
    dyn_A, dyn_B = np.empty((STAGE_ROWS + P, m_rows)), np.empty((STAGE_ROWS + P, m_rows))
    xs, code = st.xs, st.code
    points = int(goff[-1])
    hi = np.zeros(points)  # at each path's last point: 0, the rest state the backward pass starts from
    best = np.empty(S)
    j_back = np.empty(S, dtype=np.intp)
    last_stage = np.take(off, K - 1) + path  # each path's last stage, packed
    brakes_at_end = np.empty(P, dtype=bool)  # whether its deceleration rows bound anything (min A < inf)
    off_l = off.tolist()
    top = Kmax
    while top > 0:  # stage groups [low, top), their rows built and walked back while in the cache
        low = top - 1
        while low > 0 and off_l[top] - off_l[low - 1] <= STAGE_ROWS:
            low -= 1
        b0, b1 = off_l[low], off_l[top]
        rows = source[b0:b1]
        first, owner = np.take(lo, rows), np.take(sp, rows)
        after = first + 1
        a_lo, a_hi = (np.take(a_rows, first).view(np.float64).reshape(-1, n),
                      np.take(a_rows, after).view(np.float64).reshape(-1, n))
        b_lo, b_hi = (np.take(b_rows, first).view(np.float64).reshape(-1, n),
                      np.take(b_rows, after).view(np.float64).reshape(-1, n))
        A, B = dyn_A[:b1 - b0], dyn_B[:b1 - b0]
        _stage_rows(np.take(ds, rows), a_lo, a_hi, b_lo, b_hi,
                    vmax[0] if shared else np.take(vmax, owner, axis=0),
                    amax[0] if shared else np.take(amax, owner, axis=0), np.take(cap, owner)[:, None],
                    None if ap is None else np.take(ap, owner)[:, None], st, b0, (A, B))
        ends_here = np.flatnonzero((last_stage >= b0) & (last_stage < b1))
        if ends_here.size:
            brakes_at_end[ends_here] = np.take(A, last_stage[ends_here] - b0, axis=0).min(axis=1) < inf
        for m, r0, g0, g1 in reversed(bounds[low:top]):  # backward: the largest controllable x at every point
            r1 = r0 + m
            cand = scratch[:m]  # A + B * h
            np.multiply(B[r0 - b0:r1 - b0], hi[g1:g1 + m, None], out=cand)
            np.add(A[r0 - b0:r1 - b0], cand, out=cand)
            j = cand.argmin(axis=1, out=j_back[r0:r1])
            np.add(j, base[:m], out=flat[:m])
            np.take(scratch, flat[:m], out=best[r0:r1])  # the row minima (`_row_values`)
            h = hi[g0:g0 + m]
            np.minimum(best[r0:r1], xs[r0:r1], out=h)  # = best where tighter, else xs
            np.maximum(h, 0.0, out=h)
        top = low
    G, H = st.fw_G, st.fw_H
    labels = np.take(code, j_back)
    hi_code = np.zeros(points, dtype=int)
    hi_code[at_point] = np.where(best < xs, labels, st.xs_code)

    x = np.zeros(points)
    brake = np.empty(S, dtype=bool)
    j_fore = np.empty(S, dtype=np.intp)
    dsi2 = 2.0 * st.ds
    u_room = np.empty(P)
    gap = np.empty(P)
    for m, r0, g0, g1 in bounds:  # forward: from rest, the largest u that keeps x_{i+1} controllable
        r1 = r0 + m
        xi, xn, h = x[g0:g0 + m], x[g1:g1 + m], hi[g1:g1 + m]
        cand = scratch[:m]  # G - H * x_i
        np.multiply(H[r0:r1], xi[:, None], out=cand)
        np.subtract(G[r0:r1], cand, out=cand)
        j = cand.argmin(axis=1, out=j_fore[r0:r1])
        np.add(j, base[:m], out=flat[:m])
        step = u_room[:m]
        np.take(scratch, flat[:m], out=step)  # u_static, the row minima
        np.multiply(dsi2[r0:r1], step, out=step)  # 2Δ u_static
        np.subtract(h, xi, out=gap[:m])
        np.less_equal(gap[:m], step, out=brake[r0:r1])  # the controllable set binds: brake (or follow it)
        np.add(xi, step, out=xn)
        np.copyto(xn, h, where=brake[r0:r1])
        np.maximum(xn, 0.0, out=xn)
        np.minimum(xn, h, out=xn)  # h >= 0, so this is the clamp of `_passes`
    codes = np.zeros(points, dtype=int)
    codes[at_next] = np.where(brake, np.take(hi_code, at_next), np.take(code, j_fore))

    # Back to path-major, with `_passes`' fix-ups at both ends of every path.
    last = gstart + K  # each path's last grid point
    x = np.take(x, packed_point)
    x[last] = 0.0
    codes = np.take(codes, packed_point)
    codes[gstart] = np.take(codes, gstart + 1)  # leaving rest: labelled by what limits the first segment
    ending = np.where(np.take(best, last_stage) != inf, np.take(labels, last_stage), 0)
    codes[last] = np.where(brakes_at_end, ending, np.take(codes, last - 1))
    x_lo, x_hi = np.take(x, lo), np.take(x, lo + 1)
    u = (x_hi - x_lo) / (2.0 * ds)
    sd = np.sqrt(x)
    denom = np.take(sd, lo) + np.take(sd, lo + 1)
    if (denom <= 0.0).any():  # the message of the first such path, as `_finish` words it
        for p in range(P):
            _finish(chunk[p], (x[gstart[p]:last[p] + 1], u[sstart[p]:sstart[p] + K[p]],
                               codes[gstart[p]:last[p] + 1]))
    dt = np.take(2.0 * ds / denom, source)  # packed
    t = np.zeros(points)
    for m, r0, g0, g1 in bounds:  # the times as np.cumsum adds them, one stage of every path at a time
        np.add(t[g0:g0 + m], dt[r0:r0 + m], out=t[g1:g1 + m])
    times = np.take(t, packed_point)

    g_list, s_list, k_list = gstart.tolist(), sstart.tolist(), K.tolist()
    timings = []
    for p, prepared in enumerate(chunk):
        g0, s0, k = g_list[p], s_list[p], k_list[p]
        timings.append(_new_timing(prepared[0], sd[g0:g0 + k + 1], u[s0:s0 + k], times[g0:g0 + k + 1],
                                   codes[g0:g0 + k + 1], n))
    if not lossy:
        return timings, None

    # `_lossy_segments` of every path at once (see there): the ceiling at a stage's first point
    # is its velocity ceiling `xv`; at each path's last point it is worked out here.
    x = sd ** 2
    ceiling = np.empty(S + P)
    ceiling[lo] = np.take(st.xv, dest)
    a_end = np.take(a, last, axis=0)
    with np.errstate(divide="ignore", over="ignore"):
        ceiling[last] = np.minimum(np.min(np.where(a_end != 0.0, (vmax / np.abs(a_end)) ** 2, np.inf), axis=1),
                                   cap * cap)
    at_ceiling = x >= ceiling * (1.0 - 1e-6)
    flips = np.zeros(S, dtype=bool)
    flips[:-1] = u[:-1] * u[1:] < 0.0
    flips[sstart + K - 1] = False  # a path's last segment has no next one
    turning = flips.copy()
    turning[1:] |= flips[:-1]
    candidate = (np.take(at_ceiling, lo) != np.take(at_ceiling, lo + 1)) | turning
    fastest = np.sqrt(np.maximum(np.take(x, lo), np.take(x, lo + 1)))
    with np.errstate(divide="ignore", invalid="ignore"):
        loss = (np.take(times, lo + 1) - np.take(times, lo)) - ds / fastest
    hit = np.flatnonzero(candidate & (loss > np.take(REFINE_LOSS * np.take(times, last), sp)))
    found = [_NO_SEGMENTS] * P
    if hit.size:
        owners = np.take(sp, hit)
        for group in np.split(hit, np.flatnonzero(np.diff(owners)) + 1):
            found[int(sp[group[0]])] = np.take(si, group)
    return timings, found
