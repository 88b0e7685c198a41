"""Trajectory generation: setpoints per second for MOVEJ, MOVES and MOVEC, and MOVES/MOVEC
durations against TOPP-RA on the same paths and limits.

Run: python benchmarks/bench_trajectory.py [--moves N]
     python benchmarks/bench_trajectory.py --stream-against /path/to/other/checkout [--passes N]
     python benchmarks/bench_trajectory.py --stream-faults [--passes N]
Goals (issue 4): >= 1 million setpoints/s for MOVES expansion including IK (vectorised over
time); durations within 5 % of TOPP-RA's and never faster than the limits allow.
`toppra` is a benchmark-only dependency (`pip install toppra`); without it that part is skipped.
Best of several repeats (the machine is shared and noisy).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from kinematics import default_robot  # noqa: E402
from runtime.motion.motions import PathMotion, Stretched  # noqa: E402
from runtime.motion.path_timing import PathTimingProblem, plan_path_timing  # noqa: E402
from runtime.motion.check import check_source  # noqa: E402
from runtime.motion.planner import LIMIT_MARGIN  # noqa: E402
from timing import best_of  # noqa: E402  (benchmarks/timing.py)


def program(kind: str, moves: int, seed: int = 0) -> str:
    rng = random.Random(seed)
    lines = ["SPEED 50", "MOVEJ XYZPR(350, 0, 200, -90, 0)"]
    for i in range(moves):
        x, y, z = rng.uniform(280, 420), rng.uniform(-120, 120), rng.uniform(120, 280)
        if kind == "MOVEJ":
            lines.append(f"MOVEJ {rng.uniform(-40, 40):.2f}, {rng.uniform(60, 100):.2f}, "
                         f"{rng.uniform(-100, -70):.2f}, {rng.uniform(-100, -60):.2f}, {rng.uniform(-90, 90):.2f}")
        elif kind == "MOVES":
            lines.append(f"MOVES XYZPR({x:.1f}, {y:.1f}, {z:.1f}, -90, {rng.uniform(-60, 60):.1f}) SPEED 100 mm/s")
        else:
            side = 1 if i % 2 == 0 else -1
            lines.append("MOVES XYZPR(300, 0, 200, -90, 0) SPEED 100 mm/s")
            lines.append(f"MOVEC XYZPR(400, 0, 200, -90, 0) VIA XYZPR(350, {50 * side}, 200, -90, 0) "
                         "SPEED 100 mm/s")
    return "\n".join(lines) + "\n"


def expansion(robot, kind: str, moves: int, repeats: int) -> None:
    checked = check_source(program(kind, moves), f"{kind}.robot", robot)
    assert checked.plan is not None, [d.message for d in checked.diagnostics]
    plan = checked.plan
    wanted = {"MOVEJ": "MoveJ", "MOVES": "MoveS", "MOVEC": "MoveC"}[kind]
    segments = [s for s in plan.segments if type(s.instruction).__name__ == wanted and s.ticks]
    count = sum(s.ticks for s in segments)

    def sample() -> None:
        for segment in segments:
            segment.motion.at(np.arange(1, segment.ticks + 1) * plan.period)

    t_plan = best_of(1, lambda: check_source(program(kind, moves), f"{kind}.robot", robot))
    t_sample = best_of(repeats, sample)
    print(f"{kind}: {len(segments)} moves, {count:,} setpoints; sampling incl. IK "
          f"{count / t_sample / 1e6:.2f} M setpoints/s; check + plan of the program {t_plan * 1000:.0f} ms")


def toppra_ratio(robot) -> None:
    if importlib.util.find_spec("toppra") is None:
        print("TOPP-RA comparison skipped: `pip install toppra` to run it")
        return
    import toppra
    import toppra.algorithm
    import toppra.constraint

    toppra.setup_logging("ERROR")
    vmax = np.array(robot.max_speeds) * LIMIT_MARGIN
    amax = np.array(robot.max_accels) * LIMIT_MARGIN
    ratios = []
    for path in sorted((ROOT / "examples").glob("*.robot")):
        checked = check_source(path.read_text(), str(path), robot)
        for segment in checked.plan.segments:
            motion = segment.motion
            while isinstance(motion, Stretched):
                motion = motion.motion
            if not isinstance(motion, PathMotion) or motion.scale == 0:
                continue
            # Same samples, same limits, no tool-speed cap (TOPP-RA has none): joint limits only.
            ours = plan_path_timing(PathTimingProblem(
                s=motion.s, q=motion.joints, dq_ds=motion.dq_ds, d2q_ds2=motion.d2q_ds2,
                max_velocity=vmax, max_acceleration=amax, max_path_speed=1e6)).duration
            spline = toppra.SplineInterpolator(motion.s, motion.joints)
            constraints = [toppra.constraint.JointVelocityConstraint(np.stack((-vmax, vmax), axis=1)),
                           toppra.constraint.JointAccelerationConstraint(np.stack((-amax, amax), axis=1))]
            instance = toppra.algorithm.TOPPRA(constraints, spline, gridpoints=motion.s)
            trajectory = instance.compute_trajectory(0, 0)
            if trajectory is None:
                continue
            ratios.append((ours / trajectory.duration, path.name, segment.instruction.origin.span.line))
    values = np.array([r for r, _, _ in ratios])
    print(f"MOVES/MOVEC timing vs TOPP-RA on the same grid samples (examples/, {len(values)} paths), "
          f"joint limits only (no tool-speed cap; the exact-path comparison with the cap is "
          f"bench_path_timing.py): ratio ours/toppra min {values.min():.4f}, median "
          f"{np.median(values):.4f}, max {values.max():.4f}")


def _other_stream(root: Path):
    """`iter_blocks` of another checkout at `root` (its runtime/motion/setpoints.py and
    path_sampling.py, loaded beside this tree's under other names; its samplers built by its
    own `PathSampler.of`, the rest of the motion code this tree's)."""
    def load(name: str, file: Path):
        spec = importlib.util.spec_from_file_location(f"runtime.motion.{name}", file)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
        return module

    sampling = load("_other_path_sampling", root / "runtime" / "motion" / "path_sampling.py")
    setpoints = load("_other_setpoints", root / "runtime" / "motion" / "setpoints.py")
    setpoints.sample_many = sampling.sample_many
    samplers: dict[int, tuple] = {}

    def batchable(motion):
        factor = None
        if isinstance(motion, Stretched):
            factor, motion = motion.factor, motion.motion
        if isinstance(motion, PathMotion) and motion.s.size >= 2:
            if id(motion) not in samplers:  # (the motion kept alive beside its sampler)
                samplers[id(motion)] = (sampling.PathSampler.of(motion), motion)
            sampler = samplers[id(motion)][0]
            if sampler.batchable:
                return sampler, factor, motion.duration
        return None

    setpoints._batchable = batchable
    return setpoints.iter_blocks


def stream_against(robot, root: Path, moves: int, passes: int) -> None:
    """The setpoint stream (`iter_blocks`) of the MOVES program, this tree's and the checkout
    at `root`'s, passes interleaved in one process (CPU time): the same setpoints, bit for bit,
    and the paired speed ratio."""
    import time

    from runtime.motion.setpoints import iter_blocks

    plan = check_source(program("MOVES", moves), "moves.robot", robot).plan
    other = _other_stream(root)
    names = ("tick", "time", "q", "qd", "qdd", "gripper", "instruction")
    for a, b in zip(iter_blocks(plan), other(plan), strict=True):
        for name in names:
            x, y = np.ascontiguousarray(getattr(a, name)), np.ascontiguousarray(getattr(b, name))
            assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name
    total = plan.ticks + 1
    ours, theirs = [], []
    for k in range(passes):
        for stream, times in ((iter_blocks, ours), (other, theirs))[::1 if k % 2 else -1]:
            start = time.process_time()
            sum(len(block) for block in stream(plan))
            times.append(time.process_time() - start)
    ratios = sorted(b / a for a, b in zip(ours, theirs))
    print(f"setpoint stream, {moves} MOVES ({total:,} setpoints), {passes} interleaved passes: the same "
          f"setpoints bit for bit; this tree best {total / min(ours) / 1e6:.2f} M/s (median "
          f"{total / sorted(ours)[passes // 2] / 1e6:.2f}), {root} best {total / min(theirs) / 1e6:.2f} M/s "
          f"(median {total / sorted(theirs)[passes // 2] / 1e6:.2f}); speed ratio per pair median "
          f"{ratios[passes // 2]:.2f} [{ratios[passes // 10]:.2f}-{ratios[-1 - passes // 10]:.2f}, 10-90 %]")


def stream_faults(robot, moves: int, passes: int) -> None:
    """The setpoint stream's speed beside the minor page faults of each pass (getrusage), its
    passes alone and then each after a pass of motion-by-motion sampling (as peers.py runs
    them): a pass whose temporaries the allocator gave back to the system at the previous
    pass's end faults them in again, and whether that happens depends on what the process
    allocated before: a slow median with hundreds of faults a pass is the allocator, not the
    code (the same passes run a third faster without them)."""
    import resource
    import statistics
    import time

    from runtime.motion.setpoints import iter_blocks

    plan = check_source(program("MOVES", moves), "moves.robot", robot).plan
    segments = [s for s in plan.segments if type(s.instruction).__name__ == "MoveS" and s.ticks]
    total = plan.ticks + 1

    def each() -> None:
        for segment in segments:
            segment.motion.at(np.arange(1, segment.ticks + 1) * plan.period)

    def faults() -> int:
        return resource.getrusage(resource.RUSAGE_SELF).ru_minflt

    each()  # the motions' tables built (and the allocator's state left) as peers.py leaves them
    sum(len(b) for b in iter_blocks(plan))
    for label, between in (("alone", None), ("after motion-by-motion sampling", each)):
        rates, counts = [], []
        for _ in range(passes):
            if between is not None:
                between()
            before, start = faults(), time.process_time()
            sum(len(b) for b in iter_blocks(plan))
            rates.append(total / (time.process_time() - start) / 1e6)
            counts.append(faults() - before)
        print(f"setpoint stream, {moves} MOVES ({total:,} setpoints), {label}: best {max(rates):.2f} M/s, "
              f"median {statistics.median(rates):.2f} M/s; minor page faults a pass: median "
              f"{statistics.median(counts):.0f}, max {max(counts)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--stream-against", type=Path, metavar="CHECKOUT",
                        help="only the setpoint stream, paired against another checkout's")
    parser.add_argument("--passes", type=int, default=200, help="passes of each stream (--stream-against)")
    parser.add_argument("--stream-faults", action="store_true",
                        help="only the setpoint stream, with the page faults of each pass")
    args = parser.parse_args()
    robot = default_robot()
    if args.stream_faults:
        stream_faults(robot, args.moves, min(args.passes, 60))
        return
    if args.stream_against is not None:
        stream_against(robot, args.stream_against.resolve(), args.moves, args.passes)
        return
    for kind in ("MOVEJ", "MOVES", "MOVEC"):
        expansion(robot, kind, args.moves, args.repeats)
    toppra_ratio(robot)


if __name__ == "__main__":
    main()
