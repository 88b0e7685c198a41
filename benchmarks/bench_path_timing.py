"""Benchmark `runtime.path_timing`: planning time, and durations against toppra if installed.

Run:  python benchmarks/bench_path_timing.py

Each case is a random smooth 5-joint path sampled on K+1 points. Both planners see the same
cubic spline through the samples (scipy's not-a-knot CubicSpline, which is what
`toppra.SplineInterpolator` uses), the same grid and the same joint limits; the path speed cap
is set out of reach because toppra has no such constraint. For every case the script also
re-checks both solutions against the limits at the grid points (our model: s̈ constant per
segment, acceleration checked at both ends of every segment), so a faster toppra result can be
told apart from a limit violation.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
import time

import numpy as np
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from runtime.path_timing import PathTimingProblem, plan_path_timing  # noqa: E402
from timing import best_of  # noqa: E402  (benchmarks/timing.py)

N_JOINTS = 5
VMAX = np.array([1.3, 1.1, 1.6, 2.5, 3.0])  # rad/s, roughly SCORBOT-like
AMAX = np.array([3.0, 2.5, 4.0, 6.0, 8.0])  # rad/s²


def random_path(rng: np.random.Generator, K: int) -> tuple[np.ndarray, np.ndarray]:
    """K+1 samples of a smooth path on s in [0, L] (sum of a few sinusoids per joint)."""
    L = rng.uniform(0.3, 2.0)
    s = np.linspace(0.0, L, K + 1)
    amp = rng.uniform(-1.0, 1.0, (3, N_JOINTS))
    freq = rng.uniform(0.5, 4.0, (3, N_JOINTS))
    phase = rng.uniform(0.0, 2 * np.pi, (3, N_JOINTS))
    q = np.sum(amp[None] * np.sin(freq[None] * s[:, None, None] + phase[None]), axis=1)
    q += s[:, None] * rng.uniform(-1.0, 1.0, N_JOINTS)
    return s, q


def problem_from_spline(s: np.ndarray, q: np.ndarray) -> PathTimingProblem:
    spl = CubicSpline(s, q, bc_type="not-a-knot")
    return PathTimingProblem(
        s=s, q=q, dq_ds=spl(s, 1), d2q_ds2=spl(s, 2),
        max_velocity=VMAX, max_acceleration=AMAX, max_path_speed=1e6,
    )


def worst_violation(p: PathTimingProblem, s_dot: np.ndarray) -> float:
    """Largest relative excess over the limits at the grid points (<= 0 means within)."""
    x = s_dot**2
    ds = np.diff(p.s)
    u = (x[1:] - x[:-1]) / (2 * ds)
    vel = np.abs(p.dq_ds * s_dot[:, None]) / VMAX
    acc0 = np.abs(p.dq_ds[:-1] * u[:, None] + p.d2q_ds2[:-1] * x[:-1, None]) / AMAX
    acc1 = np.abs(p.dq_ds[1:] * u[:, None] + p.d2q_ds2[1:] * x[1:, None]) / AMAX
    return float(max(vel.max(), acc0.max(), acc1.max()) - 1.0)


def duration_from_sdot(s: np.ndarray, s_dot: np.ndarray) -> float:
    return float(np.sum(2 * np.diff(s) / (s_dot[:-1] + s_dot[1:])))


def main() -> None:
    rng = np.random.default_rng(20180204)
    have_toppra = importlib.util.find_spec("toppra") is not None
    if have_toppra:
        import toppra
        import toppra.algorithm as algo
        import toppra.constraint as constraint

        toppra.setup_logging("WARNING")
    else:
        print("toppra not installed: duration comparison skipped (pip install toppra to enable)")

    print(f"{'K':>6} {'case':>4} {'ours ms':>8} {'T ours s':>9} {'viol ours':>10}", end="")
    print(f" {'toppra ms':>9} {'T toppra s':>10} {'viol toppra':>11} {'ratio':>8}" if have_toppra else "")
    ratios = []
    for K in (1000, 10000):
        for case in range(5):
            s, q = random_path(rng, K)
            p = problem_from_spline(s, q)
            ours_ms = 1e3 * best_of(3, lambda: plan_path_timing(p))
            timing = plan_path_timing(p)
            line = f"{K:>6} {case:>4} {ours_ms:>8.1f} {timing.duration:>9.4f} {worst_violation(p, timing.s_dot):>10.1e}"
            if have_toppra:
                path = toppra.SplineInterpolator(s, q)
                cons = [
                    constraint.JointVelocityConstraint(np.column_stack([-VMAX, VMAX])),
                    constraint.JointAccelerationConstraint(np.column_stack([-AMAX, AMAX])),
                ]

                def run_toppra():
                    inst = algo.TOPPRA(cons, path, gridpoints=s, parametrizer="ParametrizeConstAccel")
                    return inst, inst.compute_trajectory(0, 0)

                tp_ms = 1e3 * best_of(1, run_toppra)
                inst, traj = run_toppra()
                sd_tp = np.asarray(inst.problem_data.sd_vec, dtype=float)
                T_tp = traj.duration if traj is not None else float("nan")
                viol_tp = worst_violation(p, sd_tp)
                ratio = timing.duration / T_tp
                ratios.append(ratio)
                line += f" {tp_ms:>9.1f} {T_tp:>10.4f} {viol_tp:>11.1e} {ratio:>8.6f}"
                # Cross-check: toppra's duration recomputed from its grid speeds the same way.
                assert abs(duration_from_sdot(s, sd_tp) / T_tp - 1) < 1e-6
            print(line)
    if ratios:
        r = np.asarray(ratios)
        print(f"duration ratio ours/toppra: min {r.min():.6f}  max {r.max():.6f}  (goal: within 5 %)")
    print("viol = max relative excess over the limits at grid points (negative = inside the limits)")


if __name__ == "__main__":
    main()
