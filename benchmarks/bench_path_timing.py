"""Benchmark `runtime.motion.path_timing`: planning time, and durations against toppra if installed.

Run:  python benchmarks/bench_path_timing.py [--moves N]
      python benchmarks/bench_path_timing.py --plan [--lines N] [--repeats R] [--tree DIR]
      python benchmarks/bench_path_timing.py --fingerprint [--tree DIR]

`--fingerprint`: one SHA-256 per program of everything `robolang check` plans for it (every
segment's fields, every motion's numbers and arrays, blends, diagnostics as rendered, and for
the small programs the setpoints at every tick), for generate(10,000), generate_structured(6,000),
part 2's random MOVES (those that check, as one program), examples/*.robot and every .robot
under tests/, with the code of DIR (default: this tree)
imported. Run it in two trees and compare the lines: a faster plan phase must print the same.

`--plan` (issue 17): the plan phase alone (`runtime.motion.planner.build_plan`) of the program
of benchmarks/bench_check.py generate(lines), compiled and checked once beforehand: the best CPU
time of R runs with `robolang check`'s collector setting (check_cmd.collect_young_only, entered),
and in the best run the CPU time of its batched parts (the functions it calls that exist in the
tree). The previous run's plan is freed before the clock starts (a check keeps its plan). With
`--tree DIR` the code of another checkout plans (run both, one after the other, for a ratio).

Part 2 (issue 9): random MOVES of the real arm as the planner times them (its grid, its
refinement, its limits including the tool-speed cap), against TOPP-RA on a fine grid (4000
segments) of the exact path: every fine point solved by IK of the line and its SLERP frame. The
tool-speed cap enters TOPP-RA as a sixth coordinate equal to s (dq/ds = 1, velocity limit = the
cap, no acceleration limit). The paths include short (2-20 mm) and slow (1-20 mm/s) moves.
Prints the worst ratio ours / TOPP-RA (goal: <= 1.01).

Part 1:

Each case is a random smooth 5-joint path sampled on K+1 points. Both planners see the same
cubic spline through the samples (scipy's not-a-knot CubicSpline, which is what
`toppra.SplineInterpolator` uses), the same grid and the same joint limits; the path speed cap
is set out of reach because toppra has no such constraint. For every case the script also
re-checks both solutions against the limits at the grid points (our model: s̈ constant per
segment, acceleration checked at both ends of every segment), so a faster toppra result can be
told apart from a limit violation.
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import os
import random
import sys
from pathlib import Path
import time

import numpy as np
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from runtime.motion.path_timing import PathTimingProblem, plan_path_timing  # noqa: E402
from timing import CALIBRATION_LOOP, add_cpu_time, best_of, machine_speed  # noqa: E402  (benchmarks/timing.py)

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


FINE_SEGMENTS = 4000  # TOPP-RA's grid on the exact path


def random_moves(count: int, seed: int = 9):
    """(program text, label) for random MOVES: a reachable start, a target 2-150 mm away with a
    changed orientation, and a speed that is often slow."""
    rng = random.Random(seed)
    out = [  # the cases first: 16 mm at 5 mm/s, 20 mm at 20 mm/s, 20 mm at SPEED 1
        ("MOVEJ XYZPR(350, 0, 200, -90, 0)\nMOVES XYZPR(366, 0, 200, -90, 0) SPEED 5 mm/s\n",
         "  16.0 mm at   5 mm/s (issue 9)"),
        ("MOVEJ XYZPR(350, 0, 200, -90, 0)\nMOVES XYZPR(350, 20, 200, -90, 0) SPEED 20 mm/s\n",
         "  20.0 mm at  20 mm/s (issue 9)"),
        ("MOVEJ XYZPR(350, 0, 200, -90, 0)\nMOVES XYZPR(350, 0, 220, -90, 0) SPEED 1\n",
         "  20.0 mm at SPEED 1 (issue 9)"),
    ]
    speeds = ["1 mm/s", "5 mm/s", "20 mm/s", "50 mm/s", "100 mm/s", "300 mm/s", "600 mm/s"]
    while len(out) < count + 3:
        x, y, z = rng.uniform(280, 420), rng.uniform(-150, 150), rng.uniform(120, 300)
        pitch, roll = rng.uniform(-90, -30), rng.uniform(-90, 90)
        length = rng.choice([rng.uniform(2, 20), rng.uniform(2, 150)])
        d = np.array([rng.gauss(0, 1) for _ in range(3)])
        d *= length / np.linalg.norm(d)
        speed = rng.choice(speeds)
        turn = rng.choice([0.0, rng.uniform(-20, 20)])
        text = (f"MOVEJ XYZPR({x:.2f}, {y:.2f}, {z:.2f}, {pitch:.2f}, {roll:.2f})\n"
                f"MOVES XYZPR({x + d[0]:.2f}, {y + d[1]:.2f}, {z + d[2]:.2f}, {pitch + turn:.2f}, "
                f"{roll - 2 * turn:.2f}) SPEED {speed}\n")
        out.append((text, f"{length:6.1f} mm at {speed:>8}, turn {turn:5.1f} deg"))
    return out


def exact_fine_path(motion, solver):
    """Joints on FINE_SEGMENTS + 1 points of the exact path (line and SLERP frame projected,
    solved on the move's branch), and their path parameter s."""
    from kinematics import project
    from kinematics.path_ik import solve_on_branch, unwrap

    u = np.linspace(0.0, 1.0, FINE_SEGMENTS + 1)
    s = u * motion.scale
    positions = motion.path.positions(u)
    frame = project(positions, motion.path.rotations(u), motion.joints[0, 0])
    seeds = np.column_stack([np.interp(s, motion.s, motion.joints[:, j]) for j in range(5)])
    q, ok = solve_on_branch(solver, positions, unwrap(frame.pitch), unwrap(frame.roll),
                            motion.branch, seeds, frame.azimuth)
    assert ok.all()
    return s, q


def toppra_duration(s, q, vmax, amax, cap):
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    coords = np.column_stack((q, s))  # the sixth coordinate is s itself: its speed is ṡ
    v = np.append(vmax, cap)
    a = np.append(amax, 1e9)
    path = toppra.SplineInterpolator(s, coords)
    cons = [constraint.JointVelocityConstraint(np.column_stack((-v, v))),
            constraint.JointAccelerationConstraint(np.column_stack((-a, a)))]
    trajectory = algo.TOPPRA(cons, path, gridpoints=s).compute_trajectory(0, 0)
    return trajectory.duration if trajectory is not None else float("nan")


def real_moves_against_toppra(count: int) -> None:
    from kinematics import Solver, default_robot
    from runtime.motion.motions import PathMotion, Stretched
    from runtime.motion.check import check_source
    from runtime.motion.planner import LIMIT_MARGIN

    robot = default_robot()
    solver = Solver.from_model(robot)
    vmax = np.array(robot.max_speeds) * LIMIT_MARGIN
    amax = np.array(robot.max_accels) * LIMIT_MARGIN
    ratios = []
    for text, label in random_moves(count):
        checked = check_source(text, "random.robot", robot)
        if checked.plan is None:
            continue
        motion = checked.plan.segments[1].motion
        while isinstance(motion, Stretched):
            motion = motion.motion
        if not isinstance(motion, PathMotion):
            continue
        length = motion.path.length
        cap = float(checked.plan.segments[1].requested_speed) * motion.scale / length
        s, q = exact_fine_path(motion, solver)
        optimum = toppra_duration(s, q, vmax, amax, cap)
        ratios.append((motion.duration / optimum, label, motion.duration, optimum))
        if "issue" in label:
            print(f"  {label}: ours {motion.duration:.4f} s, TOPP-RA {optimum:.4f} s, "
                  f"ratio {motion.duration / optimum:.4f}")
    ratios.sort()
    print(f"\nMOVES of the arm (the issue's 3 and random ones; {len(ratios)} that check clean): planner "
          f"duration / TOPP-RA on a {FINE_SEGMENTS}-segment grid of the exact path, worst five:")
    for ratio, label, ours, optimum in ratios[-5:]:
        print(f"  {label}: ours {ours:.4f} s, TOPP-RA {optimum:.4f} s, ratio {ratio:.4f}")
    values = np.array([r[0] for r in ratios])
    print(f"ratio ours/TOPP-RA over {len(values)} paths: min {values.min():.4f}, median "
          f"{np.median(values):.4f}, worst {values.max():.4f} (goal: <= 1.01)")


def plan_phase(lines: int, repeats: int) -> None:
    """CPU time of build_plan on generate(lines), best of `repeats`, and its parts (see the docstring)."""
    import gc
    import importlib

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_check import generate

    from kinematics import default_robot
    from lang import ir
    from lang.compiler import compile_source
    from runtime.motion import planner
    from runtime.motion.targets import resolve_motion

    robot = default_robot()
    text = generate(lines)
    result = compile_source(text, "bench.robot", dof=robot.dof, max_tool_speed=robot.max_cartesian_speed)
    assert result.program is not None and not result.has_errors
    steps = resolve_motion(result.program, robot).steps
    parts = (("runtime.motion.planner", "plan_path_timings", "path time scaling (path_timing)"),
             ("runtime.motion.planner", "path_derivatives", "path derivatives (gradients)"),
             ("runtime.motion.planner", "plan_joint_moves", "MOVEJ profiles, batched (profiles)"),
             ("runtime.motion.planner", "joint_motion", "MOVEJ profiles, one by one (joint_motion)"),
             ("runtime.motion.planner", "plan_chains", "fly-by zones (blend.plan_chains)"))
    spent: dict[str, float] = {}
    for module_name, name, label in parts:
        module = importlib.import_module(module_name)
        if hasattr(module, name):
            add_cpu_time(module, name, label, spent)
    try:
        from runtime.cli.check_cmd import collect_young_only
    except ImportError:  # a tree from before issue 17's collector setting: the default collector
        import contextlib
        collect_young_only = contextlib.nullcontext  # type: ignore[assignment]
    best, best_parts = math.inf, {}
    plan = None
    with collect_young_only():
        for _ in range(max(1, repeats)):
            spent.clear()
            plan = None  # the previous run's plan freed outside the clock (a check keeps its plan)
            gc.collect(0)
            start = time.process_time()
            plan = planner.build_plan(result.program, steps, robot)
            seconds = time.process_time() - start
            if seconds < best:
                best, best_parts = seconds, dict(spent)
    assert plan is not None
    paths = sum(1 for s in plan.segments if isinstance(s.instruction, (ir.MoveS, ir.MoveC)))
    print(f"plan phase of generate({lines:,}) by {Path(planner.__file__).parents[2]}: {len(steps):,} steps, "
          f"{paths:,} MOVES/MOVEC executed; CPU time, best of {repeats} (load {os.getloadavg()[0]:.2f}; "
          f"machine speed: sum(range({CALIBRATION_LOOP:,})) in {machine_speed():.3f} s CPU):")
    print(f"  {'build_plan':44s} {best * 1000:7.1f} ms")
    for label, seconds in best_parts.items():
        print(f"    {label:42s} {seconds * 1000:7.1f} ms")
    print(f"    {'rest of build_plan':42s} {(best - sum(best_parts.values())) * 1000:7.1f} ms")


def _feed(digest, value, seen: set[int]) -> None:
    """Every number and array reachable from `value` (dataclass fields, sequences, dicts) into
    `digest`, exactly (float.hex, array bytes with dtype and shape); other objects by type."""
    import dataclasses
    import enum

    if isinstance(value, np.ndarray):
        digest.update(f"a{value.dtype.str}{value.shape}".encode())
        digest.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, bool) or value is None or isinstance(value, (int, str, enum.Enum)):
        digest.update(repr(value).encode())
    elif isinstance(value, float):
        digest.update(value.hex().encode())
    elif isinstance(value, np.generic):
        _feed(digest, value.item(), seen)
    elif isinstance(value, (tuple, list)):
        digest.update(b"(")
        for item in value:
            _feed(digest, item, seen)
        digest.update(b")")
    elif isinstance(value, dict):
        for key, item in value.items():
            _feed(digest, key, seen)
            _feed(digest, item, seen)
    elif dataclasses.is_dataclass(value) and not isinstance(value, type):
        digest.update(type(value).__name__.encode())
        if id(value) in seen:  # shared (a path run by many loop passes): once is enough
            return
        seen.add(id(value))
        for f in dataclasses.fields(value):
            if f.name not in ("robot", "solver", "instruction", "path", "origin"):
                _feed(digest, getattr(value, f.name), seen)
    else:
        digest.update(type(value).__name__.encode())


def use_tree(tree: str) -> None:
    """Import the project from `tree` from now on (a checkout of another commit, to compare)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import bench_check  # noqa: F401  (it puts this checkout first on the path: import it before)

    sys.path.insert(0, str(Path(tree).resolve()))
    for name in [m for m in list(sys.modules) if m.split(".")[0] in ("runtime", "lang", "kinematics")]:
        del sys.modules[name]


def fingerprint(tree: str) -> None:
    """Print one SHA-256 per program of its checked plan (see the module docstring)."""
    import hashlib

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_check import generate, generate_structured

    from kinematics import default_robot
    from lang.render import render
    from runtime.motion.check import check_source

    robot = default_robot()
    root = Path(__file__).resolve().parents[1]
    programs: list[tuple[str, str, Path | None]] = [("generate(10000)", generate(10_000), None),
                ("generate_structured(6000)", generate_structured(6_000), None),
                ("random_moves(300) that check, as one program",
                 "".join(text for text, _ in random_moves(300)
                         if not check_source(text, "move.robot", robot, motion=False).result.has_errors
                         and check_source(text, "move.robot", robot).plan is not None), None)]
    for path in sorted((root / "examples").glob("*.robot")) + sorted((root / "tests").rglob("*.robot")):
        programs.append((str(path.relative_to(root)), path.read_bytes().decode("utf-8", "replace"), path))
    import runtime.motion.check as check_module

    print(f"plans with the code of {Path(check_module.__file__).resolve().parents[2]}")
    for label, text, path in programs:
        digest = hashlib.sha256()
        checked = check_source(text, str(path or label), robot)  # INCLUDEs from beside the file
        digest.update(render(checked.result.diagnostics, checked.result.sources).encode())
        plan = checked.plan
        if plan is not None:
            seen: set[int] = set()
            _feed(digest, (plan.period, plan.segments, plan.blends, plan.diagnostics), seen)
            if path is not None:  # every setpoint of a small program
                sample = plan.at_ticks(np.arange(0, min(plan.ticks, 200_000) + 1))
                _feed(digest, (sample.q, sample.qd, sample.qdd, sample.gripper, sample.instruction), seen)
        print(f"{digest.hexdigest()}  {label}  ({plan.ticks if plan is not None else 'no'} ticks)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=60, help="random MOVES for part 2")
    parser.add_argument("--plan", action="store_true", help="the plan phase of a generated program only")
    parser.add_argument("--lines", type=int, default=10_000, help="with --plan: the program's lines")
    parser.add_argument("--repeats", type=int, default=5, help="with --plan: runs, the best is shown")
    parser.add_argument("--fingerprint", action="store_true", help="a hash of each program's plan")
    parser.add_argument("--tree", default=str(Path(__file__).resolve().parents[1]),  # this checkout
                        help="with --fingerprint or --plan: the checkout whose code plans")
    args = parser.parse_args()
    if Path(args.tree).resolve() != Path(__file__).resolve().parents[1]:
        use_tree(args.tree)
    if args.fingerprint:
        fingerprint(args.tree)
        return
    if args.plan:
        plan_phase(args.lines, args.repeats)
        return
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
    if have_toppra:
        real_moves_against_toppra(args.moves)


if __name__ == "__main__":
    main()
